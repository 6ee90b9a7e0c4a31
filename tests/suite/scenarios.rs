//! Scenario files and `--set`: defaults, round trips, and every kind of bad input with its message.

use quadsim::Scenario;
use quadsim::scenario::ScenarioError;

fn load_str(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_str(text, "test.toml", &[])
}

fn message(result: Result<Scenario, ScenarioError>) -> String {
    result.expect_err("an error").to_string()
}

#[test]
fn an_empty_file_is_the_paper_experiment() {
    assert_eq!(load_str("").unwrap(), Scenario::paper());
}

#[test]
fn scenarios_round_trip_through_toml() {
    let s = Scenario::paper()
        .with_overrides(&["trajectory.kind=lemniscate".into(), "model.mass=1.0".into(), "sim.control_dt=0.002".into()])
        .unwrap();
    let back = Scenario::from_toml_str(&s.to_toml(), "round trip", &[]).unwrap();
    assert_eq!(back, s);
}

#[test]
fn malformed_toml_names_the_file_and_line() {
    let m = message(load_str("[sim]\nduration = = 3\n"));
    assert!(m.starts_with("test.toml: not valid TOML"), "{m}");
    assert!(m.contains("line 2"), "{m}");
}

#[test]
fn unknown_keys_are_rejected_with_their_path() {
    let m = message(load_str("[vehicle]\nmas = 1.2\n"));
    assert!(m.contains("test.toml") && m.contains("vehicle") && m.contains("mas"), "{m}");
    assert!(m.contains("unknown field"), "{m}");
    let m = message(load_str("[controller.position]\nks = [1, 1, 1]\n"));
    assert!(m.contains("controller.position") && m.contains("ks"), "{m}");
}

#[test]
fn wrong_types_name_the_key() {
    let m = message(load_str("[controller]\nswitching = \"bang\"\n"));
    assert!(m.contains("controller.switching") && m.contains("sign"), "{m}");
    let m = message(load_str("[vehicle]\ninertia = [1, 2]\n"));
    assert!(m.contains("vehicle.inertia"), "{m}");
}

#[test]
fn out_of_range_values_name_key_value_and_range() {
    let m = message(load_str("[vehicle]\nmass = -1.0\n"));
    assert_eq!(m, "test.toml: vehicle.mass = -1 kg is out of range: allowed (0, 1000] kg");
    let m = message(load_str("[vehicle]\ninertia = [0.035, 0.0, 0.055]\n"));
    assert!(m.contains("vehicle.inertia[1] = 0 kg·m² is out of range: allowed (0, 1000] kg·m²"), "{m}");
    let m = message(load_str("[sim]\ndt = 0.001\ncontrol_dt = 0.0025\n"));
    assert!(m.contains("sim.control_dt") && m.contains("whole multiple"), "{m}");
    let m = message(load_str("[disturbance.force]\nfrequency = [0.6, 900.0, 0.4]\n"));
    assert!(m.contains("disturbance.force.frequency[1]") && m.contains("500"), "{m}");
    // Several problems are all reported.
    let m = message(load_str("[vehicle]\nmass = 0.0\narm_length = -2.0\n"));
    assert!(m.contains("vehicle.mass") && m.contains("vehicle.arm_length"), "{m}");
}

#[test]
fn nan_is_rejected() {
    let m = message(load_str("[controller]\nboundary_layer = nan\n"));
    assert!(m.contains("controller.boundary_layer is not a number"), "{m}");
}

#[test]
fn overrides_use_dotted_keys_with_the_files_checks() {
    let s = Scenario::paper()
        .with_overrides(&[
            "vehicle.mass=1.4".into(),
            "controller.position.k_s=[1, 2, 3]".into(),
            "controller.attitude.c=7".into(),
            "vehicle.inertia[2]=0.06".into(),
            "controller.kind=smc".into(),
        ])
        .unwrap();
    assert_eq!(s.vehicle.mass, 1.4);
    assert_eq!(s.controller.position.k_s.to_array(), [1.0, 2.0, 3.0]);
    assert_eq!(s.controller.attitude.c.to_array(), [7.0; 3], "a scalar sets every component");
    assert_eq!(s.vehicle.inertia.z, 0.06);
    assert_eq!(s.controller.kind, quadsim::ControllerKind::Smc);
    let m = Scenario::paper().with_overrides(&["vehicle.mass=-3".into()]).unwrap_err().to_string();
    assert!(m.contains("vehicle.mass = -3 kg is out of range"), "{m}");
    let m = Scenario::paper().with_overrides(&["vehicle.mass".into()]).unwrap_err().to_string();
    assert!(m.starts_with("--set vehicle.mass: expected KEY=VALUE"), "{m}");
    let m = Scenario::paper().with_overrides(&["vehicle.mass.x=1".into()]).unwrap_err().to_string();
    assert!(m.contains("`vehicle.mass` is a value, not a table"), "{m}");
    let m = Scenario::paper().with_overrides(&["vehicle.inertia[3]=1".into()]).unwrap_err().to_string();
    assert!(m.contains("index 3 is out of range"), "{m}");
    let m = Scenario::paper().with_overrides(&["vehicle.colour=red".into()]).unwrap_err().to_string();
    assert!(m.contains("colour"), "{m}");
}

#[test]
fn unstable_observer_gains_are_not_an_error() {
    let s = Scenario::paper().with_overrides(&["controller.attitude.beta=[10, 10, 1e6]".into()]).unwrap();
    let sim = quadsim::Simulation::new(&s);
    let reports = sim.observer_reports();
    let attitude = reports.iter().find(|r| r.name == "attitude").unwrap();
    assert!(!attitude.stable);
    assert!(attitude.violation().unwrap().contains("β1·β2 > β3"), "{:?}", attitude.violation());
    let m = quadsim::Simulation::new(&s).run(&mut ());
    assert!(!m.observer_stable);
    assert!(m.steps > 0, "the run went on");
}

#[test]
fn bandwidth_replaces_beta() {
    let s = Scenario::paper().with_overrides(&["controller.position.omega0=50".into()]).unwrap();
    let sim = quadsim::Simulation::new(&s);
    let position = sim.observer_reports().into_iter().find(|r| r.name == "position").unwrap();
    for p in &position.poles {
        assert!((p[0] + 50.0).abs() < 0.01 && p[1].abs() < 0.01, "poles {:?}", position.poles);
    }
}
