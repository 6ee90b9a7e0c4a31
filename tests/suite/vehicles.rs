//! Vehicle presets (`vehicles/`, `vehicle.preset`) and a vehicle's derived figures, checked against the
//! files themselves and against hand computations.

use quadsim::Scenario;
use quadsim::model::figures::Figures;
use quadsim::scenario::preset::Preset;

use crate::common::{assert_close, root};

/// Every preset is a file of `vehicles/` whose every value carries its source in a comment, and a scenario
/// that names it has exactly the file's values.
#[test]
fn each_preset_is_its_file_with_a_source_for_every_value() {
    for preset in Preset::ALL {
        let path = root().join(format!("vehicles/{}.toml", preset.name()));
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(text, preset.text(), "{} is built in as it is", path.display());
        let values = text.lines().filter(|l| l.contains(" = ") && !l.starts_with('#') && !l.starts_with("description"));
        for line in values {
            assert!(line.contains('#'), "{}: a value without its source: {line}", path.display());
        }
        let file: toml::Table = text.parse().unwrap();
        let s = Scenario::from_toml_str(&format!("[vehicle]\npreset = \"{}\"\n", preset.name()), "t.toml", &[])
            .unwrap_or_else(|e| panic!("{preset}: {e}"));
        assert_eq!(s.vehicle.preset, Some(preset));
        let v = &s.vehicle;
        let num = |key: &str| file[key].as_float().unwrap();
        assert_eq!(v.params.mass, num("mass"), "{preset}");
        assert_eq!(v.params.lift_coefficient, num("lift_coefficient"), "{preset}");
        assert_eq!(v.params.drag_coefficient, num("drag_coefficient"), "{preset}");
        assert_eq!(v.params.arm_length, num("arm_length"), "{preset}");
        let inertia: Vec<f64> = file["inertia"].as_array().unwrap().iter().map(|x| x.as_float().unwrap()).collect();
        assert_eq!(v.params.inertia.to_array().to_vec(), inertia, "{preset}");
        let rotors = file["rotors"].as_table().unwrap();
        assert_eq!(v.rotors.max_speed, rotors["max_speed"].as_float().unwrap(), "{preset}");
        assert_eq!(v.rotors.time_constant, rotors["time_constant"].as_float().unwrap(), "{preset}");
        assert!(s.warnings().iter().all(|w| !w.contains("cannot hover")), "{preset} hovers");
    }
    // The paper's preset is quadsim's default vehicle.
    let paper = Scenario::from_toml_str("[vehicle]\npreset = \"paper\"\n", "t.toml", &[]).unwrap();
    let defaults = Scenario::default();
    assert_eq!(paper.vehicle.params, defaults.vehicle.params);
    assert_eq!(paper.vehicle.rotors, defaults.vehicle.rotors);
}

/// The scenario's own keys and `--set` win over the preset, and a `--set vehicle.preset` loads one over
/// the file's vehicle; a preset that does not exist is refused with the list.
#[test]
fn a_preset_is_a_starting_point_that_any_key_overrides() {
    let file = "[vehicle]\npreset = \"x500\"\nmass = 2.2\n[vehicle.rotors]\nmin_speed = 150.0\n";
    let s = Scenario::from_toml_str(file, "t.toml", &[]).unwrap();
    assert_eq!(s.vehicle.params.mass, 2.2, "the file's key wins");
    assert_eq!(s.vehicle.rotors.min_speed, 150.0);
    assert_eq!(s.vehicle.rotors.max_speed, 1000.0, "the preset's other rotor keys stay");
    assert_eq!(s.vehicle.rotors.time_constant_down, Some(0.025));
    assert_eq!(s.vehicle.params.frame, quadsim::model::Frame::X);

    let set = ["vehicle.preset=crazyflie".parse().unwrap(), "vehicle.rotors.max_speed=2600".parse().unwrap()];
    let s = Scenario::load(&root().join("scenarios/hover_gust.toml"), &set).unwrap();
    assert_eq!(s.vehicle.params.mass, 0.03);
    assert_eq!(s.vehicle.rotors.max_speed, 2600.0, "a later --set wins");
    let back = Scenario::from_toml_str(&s.to_toml(), "shown.toml", &[]).unwrap();
    assert_eq!(back, s, "`quadsim show` of a preset scenario loads as it is");

    let error = Scenario::from_toml_str("[vehicle]\npreset = \"x5000\"\n", "t.toml", &[]).unwrap_err().to_string();
    assert!(error.contains("t.toml") && error.contains("vehicle.preset") && error.contains("x500, racer5"), "{error}");
}

/// The derived figures against the hand computation, on the paper's "+" vehicle and on the x500's "x"
/// frame with an idle speed.
#[test]
fn a_vehicles_figures_are_the_hand_computation() {
    let paper = Scenario::default();
    let f = Figures::of(&paper.vehicle.params, &paper.vehicle.rotors);
    // √(1.2 · 9.81 / (4 · 1.2e-6)) and 4 · 1.2e-6 · 2500² / (1.2 · 9.81).
    assert_close(f.hover_speed, 1566.046, 1e-3, "hover speed");
    assert_close(f.thrust_to_weight, 30.0 / 11.772, 1e-12, "T/W");
    assert_close(f.max_level_tilt_deg.unwrap(), (11.772f64 / 30.0).acos().to_degrees(), 1e-9, "level tilt");
    // "+": one rotor at ω_max², its opposite at 0: l b ω_max² / I; yaw: two rotors at ω_max², d.
    let a = f.max_angular_acceleration;
    assert_close(a.x, 0.25 * 7.5 / 0.035, 1e-9, "roll");
    assert_close(a.y, 0.25 * 7.5 / 0.045, 1e-9, "pitch");
    assert_close(a.z, 2.0 * 2.3e-8 * 6.25e6 / 0.055, 1e-9, "yaw");
    assert_eq!(f.motor_bandwidth_hz, None);

    let x500 = paper.with_overrides(&["vehicle.preset=x500".into(), "vehicle.rotors.min_speed=150".into()]).unwrap();
    let f = Figures::of(&x500.vehicle.params, &x500.vehicle.rotors);
    let (b, l, d) = (8.54858e-6, 0.246073, 1.3677728e-7);
    let (hi, lo) = (1000.0f64.powi(2), 150.0f64.powi(2));
    // "x": two rotors on each side, each at a lever l sin 45°.
    let roll = 2.0 * l * std::f64::consts::FRAC_1_SQRT_2 * b * (hi - lo) / 0.02166666666666667;
    assert_close(f.max_angular_acceleration.x, roll, 1e-9 * roll, "x500 roll");
    assert_close(f.max_angular_acceleration.z, 2.0 * d * (hi - lo) / 0.04000000000000001, 1e-9, "x500 yaw");
    let (up, down) = f.motor_bandwidth_hz.unwrap();
    assert_close(up, 1.0 / (std::f64::consts::TAU * 0.0125), 1e-9, "spinning up");
    assert_close(down, 1.0 / (std::f64::consts::TAU * 0.025), 1e-9, "spinning down");
}

/// A vehicle whose rotors cannot lift it is said before the run, with the numbers.
#[test]
fn a_vehicle_that_cannot_hover_is_said_with_the_numbers() {
    let weak = Scenario::default().with_overrides(&["vehicle.rotors.max_speed=1000".into()]).unwrap();
    let said: Vec<String> = weak.warnings().into_iter().filter(|w| w.contains("cannot hover")).collect();
    // 4 · 1.2e-6 · 1000² = 4.80 N against 11.77 N, and 1566 rad/s to hover.
    assert_eq!(said.len(), 1, "{:?}", weak.warnings());
    assert!(said[0].contains("4.80 N") && said[0].contains("11.77 N") && said[0].contains("1566 rad/s"), "{said:?}");
    let strong = Scenario::default().with_overrides(&["vehicle.rotors.max_speed=1600".into()]).unwrap();
    assert!(strong.warnings().iter().all(|w| !w.contains("cannot hover")));
}

/// Picking another preset leaves nothing of the last one behind (the x500's spin-down lag and rotor drag
/// used to stay on a Crazyflie, and x500 → paper was refused, its time_constant_down left over), and a
/// `--set vehicle.preset` replaces the file's airframe while keeping where it starts and its actuation.
#[test]
fn a_preset_picked_over_another_replaces_it_whole() {
    let x500 = Scenario::default().with_overrides(&["vehicle.preset=x500".into()]).unwrap();
    let paper = x500.with_overrides(&["vehicle.preset=paper".into()]).unwrap();
    assert_eq!(paper.vehicle.params, Scenario::default().vehicle.params);
    assert_eq!(paper.vehicle.rotors, Scenario::default().vehicle.rotors);
    assert_eq!(paper.vehicle.drag, Scenario::default().vehicle.drag);
    let crazyflie = x500.with_overrides(&["vehicle.preset=crazyflie".into()]).unwrap();
    assert_eq!(crazyflie.vehicle.rotors.time_constant_down, None, "no spin-down lag of the x500's");
    assert_eq!(crazyflie.vehicle.rotors.drag.z, 7.553e-7, "the Crazyflie's own rotor drag");
    let file =
        "[vehicle]\ninitial_position = [1.0, 2.0, 3.0]\nactuation = \"wrench\"\n[vehicle.rotors]\nmax_speed = 2200.0\n";
    let s = Scenario::from_toml_str(file, "t.toml", &["vehicle.preset=x500".parse().unwrap()]).unwrap();
    assert_eq!(s.vehicle.rotors.max_speed, 1000.0, "the preset's rotors in place of the file's");
    assert_eq!(s.vehicle.initial_position.to_array(), [1.0, 2.0, 3.0], "the file's start stays");
    assert_eq!(s.vehicle.actuation, quadsim::model::Actuation::Wrench, "and its actuation");
}
