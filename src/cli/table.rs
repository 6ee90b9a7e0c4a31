//! Plain-text metric tables for the terminal.

use super::console::say;
use crate::metrics::{Metrics, format_value};

/// `text` padded with spaces to `width` columns as a terminal shows it: combining marks (d̂) take none.
fn pad(text: &str, width: usize) -> String {
    let shown = text.chars().filter(|c| !('\u{300}'..='\u{36f}').contains(c)).count();
    format!("{text}{}", " ".repeat(width.saturating_sub(shown)))
}

/// The metrics of one run, a row per metric and a column per axis; the label column as wide as its
/// longest label, so that no row pushes its values out of line.
pub fn print_run(m: &Metrics) {
    let rows = m.rows();
    let width = rows.iter().map(|r| r.metric.label.chars().count()).max().unwrap_or(0).max(6);
    say!(
        "{} {:>12} {:>11} {:>11} {:>11} {:>11}",
        pad("metric", width),
        "unit",
        "x / φ / u1",
        "y / θ / u2",
        "z / ψ / u3",
        "u4"
    );
    for row in rows {
        let cells: Vec<String> = row.values.iter().map(|v| format!("{:>11}", format_value(*v))).collect();
        say!("{} {:>12} {}", pad(row.metric.label, width), row.metric.unit, cells.join(" "));
    }
}

/// The paper's Table 4 beside ours.
pub fn print_table4(m: &Metrics) {
    let rows = crate::analysis::paper::table4_rows(m);
    say!();
    say!("The paper's Table 4 (SMC-IESO, whole run) beside this run ({}):", m.controller);
    say!("{:<52} {:>26}   {:>26}", "indicator", "paper  x / y / z", "quadsim  x / y / z");
    for (label, paper, ours) in rows {
        let fmt = |v: [f64; 3]| {
            v.iter().map(|x| format!("{:>8}", format_value(x.is_finite().then_some(*x)))).collect::<Vec<_>>().join(" ")
        };
        say!("{label:<52} {}   {}", fmt(paper), fmt(ours));
    }
    say!("(attitude disturbance against the paper's truth, eq. 46; see docs/src/paper.md for what differs and why)");
}

/// One table for several runs: a row per metric and axis, a column per controller.
pub fn print_compare(runs: &[&Metrics]) {
    if runs.is_empty() {
        return;
    }
    let mut header = format!("{:<52}", "metric");
    for m in runs {
        header += &format!(" {:>11}", m.controller);
    }
    say!("{header}");
    let rows: Vec<Vec<crate::metrics::Row>> = runs.iter().map(|m| m.rows()).collect();
    for (i, row) in rows[0].iter().enumerate() {
        let metric = row.metric;
        // A per-rotor metric has as many components as the vehicle has rotors.
        let count = rows.iter().map(|r| r[i].values.len()).max().unwrap_or(0).max(1);
        for (axis, label) in metric.shape.axes().iter().enumerate().take(count) {
            let name = if label.is_empty() {
                format!("{} ({})", metric.label, metric.unit)
            } else {
                format!("{} {label} ({})", metric.label, metric.unit_of(axis))
            };
            let mut line = format!("{name:<52}");
            for r in &rows {
                line += &format!(" {:>11}", format_value(r[i].values.get(axis).copied().flatten()));
            }
            say!("{line}");
        }
    }
}
