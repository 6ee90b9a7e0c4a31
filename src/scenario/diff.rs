//! What differs between two scenarios, key by key: the leaves of their TOML tables (the file's own keys
//! and layout) that are not equal, in the first scenario's key order, then the keys only the second has.
//! An array is one leaf (a per-axis vector differs as a whole); a key absent on one side is `None`.
//! This names a change for people: the app's undo and its pinned runs' labels.

use super::Scenario;

/// One key whose value differs.
#[derive(Clone, Debug, PartialEq)]
pub struct Difference {
    /// The dotted key, as `--set` takes it (`controller.position.k_s`).
    pub key: String,
    pub from: Option<toml::Value>,
    pub to: Option<toml::Value>,
}

impl Difference {
    /// `position.k_s 0.5 -> 2`: the key's last two segments (one would not tell the position loop's `k_s`
    /// from the attitude loop's, nor the vehicle's mass from the model's) and both values, vectors with
    /// equal components as one.
    pub fn label(&self) -> String {
        let segments: Vec<&str> = self.key.split('.').collect();
        let name = segments[segments.len().saturating_sub(2)..].join(".");
        let show = |v: &Option<toml::Value>| v.as_ref().map_or("—".to_string(), short);
        // ASCII arrow: the app's font has no →.
        format!("{name} {} -> {}", show(&self.from), show(&self.to))
    }
}

/// A value in few characters: numbers as Rust prints them, or to four significant digits where that is
/// longer (a tuner's 60.93505859375 reads 60.94), an array of equal numbers as one.
fn short(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => {
            let exact = format!("{x}");
            if exact.len() <= 7 || !x.is_finite() || *x == 0.0 {
                return exact;
            }
            let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
            if x.abs() >= 1e6 || x.abs() < 1e-3 { format!("{x:.3e}") } else { format!("{x:.decimals$}") }
        }
        toml::Value::Integer(i) => format!("{i}"),
        toml::Value::String(s) => s.clone(),
        toml::Value::Boolean(b) => format!("{b}"),
        toml::Value::Array(items) if !items.is_empty() && items.iter().all(|x| x == &items[0]) => {
            if items.len() > 1 && matches!(items[0], toml::Value::Float(_) | toml::Value::Integer(_)) {
                short(&items[0])
            } else {
                format!("[{}]", items.iter().map(short).collect::<Vec<_>>().join(", "))
            }
        }
        toml::Value::Array(items) => format!("[{}]", items.iter().map(short).collect::<Vec<_>>().join(", ")),
        other => other.to_string(),
    }
}

/// The change from `a` to `b` in a few words: its first three keys' labels, then how many more; None
/// when nothing differs.
pub fn describe(a: &Scenario, b: &Scenario) -> Option<String> {
    let all = differences(a, b);
    let mut parts: Vec<String> = all.iter().take(3).map(Difference::label).collect();
    if all.len() > 3 {
        parts.push(format!("and {} more", all.len() - 3));
    }
    (!parts.is_empty()).then(|| parts.join(", "))
}

/// The keys whose values differ from `a` to `b`.
pub fn differences(a: &Scenario, b: &Scenario) -> Vec<Difference> {
    let mut out = Vec::new();
    walk("", Some(&a.to_table()), Some(&b.to_table()), &mut out);
    out
}

fn walk(prefix: &str, a: Option<&toml::Table>, b: Option<&toml::Table>, out: &mut Vec<Difference>) {
    let empty = toml::Table::new();
    let (a, b) = (a.unwrap_or(&empty), b.unwrap_or(&empty));
    let keys = a.keys().chain(b.keys().filter(|k| !a.contains_key(*k)));
    for key in keys {
        let dotted = if prefix.is_empty() { key.clone() } else { format!("{prefix}.{key}") };
        match (a.get(key), b.get(key)) {
            (x, y) if x == y => {}
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => walk(&dotted, Some(x), Some(y), out),
            (Some(toml::Value::Table(x)), None) => walk(&dotted, Some(x), None, out),
            (None, Some(toml::Value::Table(y))) => walk(&dotted, None, Some(y), out),
            (x, y) => out.push(Difference { key: dotted, from: x.cloned(), to: y.cloned() }),
        }
    }
}
