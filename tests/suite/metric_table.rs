//! The metric registry against what it must agree with: the documented keys and order (docs/src/metrics.md), the JSON,
//! the units the keys' suffixes promise, and the selectors.

use quadsim::metrics::registry::Window;
use quadsim::metrics::{METRICS, MetricDef, Shape};
use quadsim::{Scenario, Simulation};

use crate::common::{paper_with, root};

/// The keys of the Metrics reference (`docs/src/metrics.md`), in order, read from the page itself.
fn readme_keys() -> Vec<String> {
    let page = std::fs::read_to_string(root().join("docs/src/metrics.md")).unwrap();
    let section = page.split("\n## ").next().unwrap();
    let mut keys = Vec::new();
    for line in section.lines().filter(|l| l.starts_with("| `")) {
        let first_cell = line.trim_start_matches('|').split(" | ").next().unwrap();
        keys.extend(first_cell.split('`').skip(1).step_by(2).map(str::to_string));
    }
    keys
}

#[test]
fn the_registry_is_the_readmes_table_and_the_json() {
    let registry: Vec<String> = METRICS.iter().map(|d| d.key.to_string()).collect();
    assert_eq!(readme_keys(), registry, "docs/src/metrics.md's table lists the registry's keys in its order");
    let mut unique = registry.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), registry.len(), "one definition per key");
}

#[test]
fn a_metrics_window_is_what_its_key_says() {
    for d in METRICS {
        let after = d.key.contains("_after_transient_");
        assert_eq!(d.window == Window::After, after, "{}: window {:?}", d.key, d.window);
    }
}

#[test]
fn keys_carry_the_unit_of_their_registry_entry() {
    let suffix_units = [
        ("_rad_s2", "rad/s²"),
        ("_rad_s", "rad/s"),
        ("_m_s", "m/s"),
        ("_per_s", "N/s | N·m/s"),
        ("_nm", "N·m"),
        ("_wh", "Wh"),
        ("_v", "V"),
        ("_deg", "deg"),
        ("_fraction", "fraction"),
        ("_pct", "%"),
        ("_m", "m"),
        ("_n", "N"),
        ("_s", "s"),
    ];
    for d in METRICS.iter().filter(|d| !d.unit.is_empty()) {
        let (_, unit) = suffix_units
            .iter()
            .find(|(suffix, _)| d.key.ends_with(suffix))
            .unwrap_or_else(|| panic!("{} has a unit but no unit suffix", d.key));
        assert_eq!(d.unit, *unit, "{}", d.key);
    }
}

#[test]
fn every_numeric_metric_reads_back_as_the_json_has_it() {
    // The JSON (serde's own encoding of each typed getter) and the numeric view the tables and selectors use
    // must agree component by component, null for null, for a run with observers and one without.
    for kind in ["smc-ieso", "pid"] {
        let m = Simulation::new(&paper_with(&["sim.duration=1", &format!("controller.kind={kind}")])).run(&mut ());
        let json = serde_json::to_value(&m).unwrap();
        for d in METRICS.iter().filter(|d| d.is_numeric()) {
            let values = d.values(&m).unwrap();
            // A per-rotor metric has one component per rotor: the paper's vehicle has four.
            let components = if d.shape == Shape::Rotors { 4 } else { d.shape.components() };
            assert_eq!(values.len(), components, "{}", d.key);
            let from_json: Vec<Option<f64>> = match &json[d.key] {
                serde_json::Value::Array(a) => a.iter().map(|v| v.as_f64()).collect(),
                serde_json::Value::Null => vec![None; components],
                serde_json::Value::Bool(b) => vec![Some(f64::from(u8::from(*b)))],
                v => vec![v.as_f64()],
            };
            assert_eq!(values, from_json, "{} ({kind})", d.key);
        }
    }
}

#[test]
fn selectors_resolve_to_registry_entries_and_read_their_getters() {
    use quadsim::analysis::spec::MetricSelector;
    let s = MetricSelector::parse("position_rmse_m.norm").unwrap();
    assert_eq!(s.metric, MetricDef::find("position_rmse_m").unwrap());
    assert_eq!(s.metric.shape, Shape::Position);
    let m = Simulation::new(&Scenario::paper().with_overrides(&["sim.duration=2".into()]).unwrap()).run(&mut ());
    let [x, y, z] = m.position_rmse_m;
    assert_eq!(s.eval(&m), (x * x + y * y + z * z).sqrt());
    assert_eq!(MetricSelector::parse("tilt_limited_fraction").unwrap().eval(&m), m.tilt_limited_fraction);
    assert_eq!(MetricSelector::parse("diverged").unwrap().eval(&m), 0.0);
    let e = MetricSelector::parse("divergence_cause").unwrap_err().to_string();
    assert!(e.contains("is not numeric"), "{e}");
    let e = MetricSelector::parse("position_rmse").unwrap_err().to_string();
    assert!(e.contains("is not a metric; known: ") && e.contains("position_rmse_m"), "{e}");
}

#[test]
fn the_run_table_has_one_row_per_label_and_a_value_per_axis_even_without_observers() {
    let m = Simulation::new(&paper_with(&["sim.duration=0.5", "controller.kind=pid"])).run(&mut ());
    let rows = m.rows();
    let mut labels: Vec<&str> = rows.iter().map(|r| r.metric.label).collect();
    labels.sort();
    labels.dedup();
    assert_eq!(labels.len(), rows.len(), "labels tell the rows apart");
    for r in &rows {
        let axes = if r.metric.shape == Shape::Rotors { 4 } else { r.metric.shape.axes().len() };
        assert_eq!(r.values.len(), axes, "{}", r.metric.label);
    }
    let observed = rows.iter().find(|r| r.metric.key == "force_disturbance_estimation_rmse_n").unwrap();
    assert_eq!(observed.values, vec![None; 3], "no observer: n/a per axis, not a missing cell");
}

#[test]
fn the_metrics_json_carries_the_runs_warnings() {
    // mocap_mems asks its rotors for speeds outside [0, max_speed] nearly all the time; the paper's spiral
    // only in its first 0.12 s (123 of 60,000 steps, under the 1 % that warns).
    let load = |file: &str, duration: &str| {
        Scenario::load(&root().join(file), &[format!("sim.duration={duration}").parse().unwrap()]).unwrap()
    };
    let saturating = Simulation::new(&load("scenarios/mocap_mems.toml", "2")).run(&mut ());
    assert!(saturating.rotor_command_unrealisable_fraction > 0.5);
    let json = serde_json::to_value(&saturating).unwrap();
    let listed: Vec<&str> = json["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap()).collect();
    assert_eq!(listed, saturating.warnings());
    assert!(listed.iter().any(|w| w.contains("asked the rotors for more than they can give")), "{listed:?}");
    let paper = Simulation::new(&load("scenarios/paper_spiral.toml", "60")).run(&mut ());
    assert!(paper.rotor_command_unrealisable_fraction > 0.0 && paper.rotor_command_unrealisable_fraction < 0.01);
    assert_eq!(serde_json::to_value(&paper).unwrap()["warnings"], serde_json::json!([]));
}
