//! Helpers shared by the test modules.

use quadsim::{Metrics, Scenario, Simulation};

/// The paper's scenario with `overrides`.
pub fn paper_with(overrides: &[&str]) -> Scenario {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scenario::paper().with_overrides(&overrides).expect("valid overrides")
}

/// Runs a scenario without outputs.
pub fn run(scenario: &Scenario) -> Metrics {
    Simulation::new(scenario).run(&mut ())
}

/// Asserts |a − b| ≤ tol, with a message.
#[track_caller]
pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (difference {:e} > {tol:e})", (a - b).abs());
}

/// The repository root, where `scenarios/` lives.
pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}
