//! Helpers shared by the test modules.

use quadsim::{Metrics, Scenario, Simulation};

/// The paper's scenario with `overrides`.
pub fn paper_with(overrides: &[&str]) -> Scenario {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scenario::paper().with_overrides(&overrides).expect("valid overrides")
}

/// The paper's vehicle on real rotors hovering at 1 m without disturbances, with `extra`: the hover the
/// hand computations of trim, faults and the battery start from.
pub fn quiet_hover(extra: &[&str]) -> Scenario {
    let base = [
        "trajectory.kind=hover",
        "trajectory.yaw_amplitude=0",
        "disturbance.force.amplitude=0",
        "disturbance.torque.amplitude=0",
        "vehicle.initial_position=[0, 0, 1]",
        "vehicle.actuation=rotors",
    ];
    paper_with(&[&base[..], extra].concat())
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
