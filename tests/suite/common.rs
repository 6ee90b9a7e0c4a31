//! Helpers shared by the test modules.

use quadsim::{Metrics, Scenario, Simulation};

/// The paper's scenario with `overrides`.
pub fn paper_with(overrides: &[&str]) -> Scenario {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scenario::paper().with_overrides(&overrides).expect("valid overrides")
}

/// The paper's vehicle hovering at 1 m without disturbances on the paper's ideal wrench, with `extra`.
pub fn hover(extra: &[&str]) -> Scenario {
    let base = [
        "trajectory.kind=hover",
        "trajectory.yaw_amplitude=0",
        "disturbance.force.amplitude=0",
        "disturbance.torque.amplitude=0",
        "vehicle.initial_position=[0, 0, 1]",
    ];
    paper_with(&[&base[..], extra].concat())
}

/// [`hover`] on real rotors, with `extra`: the hover the hand computations of trim, faults and the battery
/// start from.
pub fn quiet_hover(extra: &[&str]) -> Scenario {
    hover(&[&["vehicle.actuation=rotors"][..], extra].concat())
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

/// Every step of `scenario`.
pub fn trace(scenario: &Scenario) -> Vec<quadsim::StepRecord> {
    let mut sim = Simulation::new(scenario);
    let mut trace = quadsim::Trace::new(1, sim.total_steps());
    sim.run(&mut trace);
    trace.records
}

/// Flies `scenario` recording every step: whether it diverged, and its largest pitch error (rad) from
/// `from` seconds on (how the loop-margin tests tell a loop that settles from one that blows up).
pub fn pitch_error_after(scenario: &Scenario, from: f64) -> (bool, f64) {
    let mut trace = quadsim::Trace::new(1, scenario.sim.steps() + 1);
    let m = Simulation::new(scenario).run(&mut trace);
    let late = trace.records.iter().filter(|r| r.t >= from).map(|r| r.attitude_error().y.abs()).fold(0.0, f64::max);
    (m.diverged, late)
}

/// A key with its list indices (`[i]`, `[0]`) dropped.
pub fn without_indices(key: &str) -> String {
    let mut out = String::new();
    let mut depth = 0;
    for c in key.chars() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    out
}

/// The block of `file` (from the repository's root) between `<!-- NAME:begin ... -->` and
/// `<!-- NAME:end -->` is `generated`; with QUADSIM_WRITE_DOCS=1 it is written there instead.
pub fn generated_block(file: &str, name: &str, generated: &str) {
    // Tests run in parallel and two may write blocks of one file: one read-modify-write at a time.
    static WRITING: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = WRITING.lock().unwrap_or_else(|e| e.into_inner());
    let path = root().join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let (begin, end) = (format!("<!-- {name}:begin"), format!("<!-- {name}:end -->"));
    let at = text.find(&begin).unwrap_or_else(|| panic!("{file} has no {begin} marker"));
    let start = at + text[at..].find('\n').unwrap() + 1;
    let stop = text.find(&end).unwrap_or_else(|| panic!("{file} has no {end} marker"));
    if std::env::var_os("QUADSIM_WRITE_DOCS").is_some() {
        std::fs::write(&path, format!("{}{generated}{}", &text[..start], &text[stop..])).unwrap();
        return;
    }
    assert_eq!(
        text[start..stop],
        *generated,
        "{file}'s {name} block is not what the code makes; QUADSIM_WRITE_DOCS=1 writes it"
    );
}
