//! Numbers for people: metric values in tables, bounds in error messages. One place decides how many
//! digits a reader sees.

/// A metric value for tables: four significant digits, "—" when not applicable, "n/a" when undefined
/// (NaN: an empty window, such as "after transient" in a run no longer than the transient; null in JSON).
pub fn format_value(v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(x) if x.is_nan() => "n/a".into(),
        Some(x) if !x.is_finite() => format!("{x}"),
        Some(0.0) => "0".into(),
        Some(x) if x.abs() >= 1e5 || x.abs() < 1e-3 => format!("{x:.3e}"),
        Some(x) => {
            let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
            format!("{x:.digits$}")
        }
    }
}

/// `x` rounded to `digits` significant digits (through its decimal form, so that 0.49999999999999994
/// rounded to 12 is 0.5 exactly).
pub fn round_sig(x: f64, digits: usize) -> f64 {
    format!("{x:.*e}", digits.max(1) - 1).parse().unwrap_or(x)
}

/// A bound or a parameter as an error message shows it: short decimals as typed (`0.001`, `1e6`), ±π/2
/// by name, anything longer to six significant digits.
pub fn format_number(x: f64) -> String {
    let half_pi = std::f64::consts::FRAC_PI_2;
    if (x.abs() - half_pi).abs() < 1e-12 {
        return if x < 0.0 { "−π/2".into() } else { "π/2".into() };
    }
    let plain = format!("{x}");
    if plain.len() <= 10 { plain } else { format!("{x:.6e}").replace("e0", "") }
}
