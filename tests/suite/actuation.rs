//! Actuation as a vehicle has it (`vehicle.actuation`): real rotors by default — speeds within
//! [ω_min, ω_max], thrust never negative, what is recorded is what acted — and the paper's ideal wrench only
//! where a scenario names it. Checked against eq. 3 written out by hand for the "+" frame, and the motor
//! lag against its closed-form first-order response.

use quadsim::model::dynamics::{Environment, integrate_step};
use quadsim::model::{Actuation, Plant, PlantInput, RotorParams, State, VehicleParams};
use quadsim::{Scenario, Simulation, StepRecord, Trace};

use crate::common::{assert_close, paper_with, root};

/// Every step of `scenario` for `seconds`.
fn trace(scenario: &Scenario, seconds: f64) -> Vec<StepRecord> {
    let scenario = scenario.with_overrides(&[format!("sim.duration={seconds}")]).unwrap();
    let mut sim = Simulation::new(&scenario);
    let mut trace = Trace::new(1, sim.total_steps());
    sim.run(&mut trace);
    trace.records
}

/// Eq. 3 of the "+" frame by hand: rotor 1 on +x, 2 on −y, 3 on −x, 4 on +y.
fn plus_wrench(p: &VehicleParams, w: quadsim::model::PerRotor) -> [f64; 4] {
    let s = w.map(|w| w * w);
    let (l, b, d) = (p.arm_length, p.lift_coefficient, p.drag_coefficient);
    [b * (s[0] + s[1] + s[2] + s[3]), l * b * (s[3] - s[1]), l * b * (s[2] - s[0]), d * (s[0] - s[1] + s[2] - s[3])]
}

/// Its inverse by hand: the squared speeds a command needs.
fn plus_demand(p: &VehicleParams, u: [f64; 4]) -> [f64; 4] {
    let (l, b, d) = (p.arm_length, p.lift_coefficient, p.drag_coefficient);
    let (t, r, q, y) = (u[0] / (4.0 * b), u[1] / (2.0 * l * b), u[2] / (2.0 * l * b), u[3] / (4.0 * d));
    [t - q + y, t - r - y, t + q + y, t + r - y]
}

/// The defaults fly real rotors: on the MEMS/motion-capture spiral, where the paper's gains ask for far
/// more than the rotors have (the defaults used to apply −45.8 N of thrust there and record speeds whose
/// thrust disagreed with the applied one by over 1 N in 19,998 of 20,000 rows), every recorded speed is in
/// range, and the thrust and torques recorded are what those speeds make, to rounding.
#[test]
fn the_default_rotors_make_what_is_recorded() {
    let scenario = Scenario::load(&root().join("scenarios/mocap_mems.toml"), &[]).unwrap();
    assert_eq!(scenario.vehicle.actuation, Actuation::Rotors);
    let max = scenario.vehicle.rotors.max_speed;
    let records = trace(&scenario, 3.0);
    let mut saturated = 0;
    for r in &records {
        let speed = r.rotor_speed.expect("real rotors have speeds");
        assert!(speed.iter().all(|w| (0.0..=max).contains(w)), "t = {}: {speed:?}", r.t);
        let made = plus_wrench(&scenario.vehicle.params, speed);
        for (i, (applied, made)) in r.applied.iter().zip(made).enumerate() {
            let scale = if i == 0 { 30.0 } else { 2.0 };
            assert_close(*applied, made, 1e-12 * scale, &format!("t = {} s, u{}", r.t, i + 1));
        }
        assert!(r.applied[0] >= 0.0);
        saturated += usize::from(r.unrealisable);
    }
    // The test means something only where the command was out of reach.
    assert!(saturated > records.len() / 2, "{saturated} of {} steps saturated", records.len());
}

/// With lagged motors (the rotor-limits scenario, τ = 5 ms) the recorded speeds are the motors' states,
/// and what acted is again what they make.
#[test]
fn lagged_rotors_record_the_speeds_that_acted() {
    let scenario = Scenario::load(&root().join("scenarios/rotor_limits.toml"), &[]).unwrap();
    assert!(scenario.vehicle.rotors.lag());
    for r in trace(&scenario, 1.0) {
        let made = plus_wrench(&scenario.vehicle.params, r.rotor_speed.unwrap());
        assert_close(r.applied[0], made[0], 1e-11, &format!("t = {} s, u1", r.t));
        assert_close(r.applied[3], made[3], 1e-13, &format!("t = {} s, u4", r.t));
    }
}

/// An idle speed is a floor: no rotor goes below it, whatever the controller asks.
#[test]
fn no_rotor_goes_below_its_idle_speed() {
    let scenario = Scenario::load(&root().join("scenarios/pitch_step.toml"), &[]).unwrap();
    let idle = scenario.with_overrides(&["vehicle.rotors.min_speed=1200".into()]).unwrap();
    let records = trace(&idle, 2.0);
    let lowest = records.iter().flat_map(|r| r.rotor_speed.unwrap()[..4].to_vec()).fold(f64::INFINITY, f64::min);
    assert!(lowest >= 1200.0 - 1e-9, "lowest rotor speed {lowest}");
    // ... and the floor is reached: without it the step drives a rotor lower.
    let free = trace(&scenario, 2.0).iter().flat_map(|r| r.rotor_speed.unwrap()).fold(f64::INFINITY, f64::min);
    assert!(free < 1200.0, "without the floor the lowest speed is {free}");
    assert!((lowest - 1200.0).abs() < 1e-6, "the floor was never touched: {lowest}");
}

/// The paper's experiment names its idealisation: the thrust and torques act as commanded, no rotor speed
/// is recorded as if a rotor had made them, and the squared speeds its command needs (recorded beside it)
/// are eq. 3 inverted by hand — negative at the start, where the paper's own run needs a rotor to spin
/// backwards, and all positive after 0.13 s (the docs' claim, docs/src/scenarios.md).
#[test]
fn the_ideal_wrench_is_named_and_records_no_rotor_speeds() {
    let paper = Scenario::load(&root().join("scenarios/paper_spiral.toml"), &[]).unwrap();
    assert_eq!(paper.vehicle.actuation, Actuation::Wrench);
    assert!(paper.is_paper_experiment());
    let records = trace(&paper, 0.5);
    let mut reversed_until = 0.0;
    for r in &records {
        assert_eq!(r.applied, r.control.u, "t = {} s", r.t);
        assert_eq!(r.rotor_speed, None, "t = {} s", r.t);
        let needed = plus_demand(&paper.vehicle.params, r.control.u);
        for (demand, needed) in r.rotor_demand.iter().zip(needed) {
            assert_close(*demand, needed, 1e-6 * needed.abs().max(1.0), "demand");
        }
        if needed.iter().any(|s| *s < 0.0) {
            reversed_until = r.t;
        }
    }
    assert!(records[0].rotor_demand.iter().any(|s| *s < 0.0));
    assert!((0.1..0.13).contains(&reversed_until), "the command needs reversed rotors until {reversed_until} s");
}

/// Old files that said `vehicle.rotors.limits` are told what replaced it.
#[test]
fn the_retired_limits_key_names_its_replacement() {
    let error = Scenario::from_toml_str("[vehicle.rotors]\nlimits = false\n", "old.toml", &[]).unwrap_err().to_string();
    assert!(error.contains("vehicle.rotors.limits") && error.contains("vehicle.actuation = \"wrench\""), "{error}");
    let set = paper_with(&[]).with_overrides(&["vehicle.rotors.limits=true".into()]).unwrap_err().to_string();
    assert!(set.contains("no longer a key"), "{set}");
}

/// The motor lag with separate time constants: a rotor spinning up from ω0 to a command c follows
/// c + (ω0 − c) e^(−t/τ_up), spinning down e^(−t/τ_down), to RK4's accuracy.
#[test]
fn motors_spin_up_and_down_with_their_own_time_constants() {
    let rotors = RotorParams { time_constant: 0.0125, time_constant_down: Some(0.025), ..RotorParams::default() };
    let params = VehicleParams::default();
    let plant = Plant::new(params, rotors);
    let (w0, up, down) = (800.0, 1200.0, 400.0);
    let h = 1e-4;
    let mut x = State { rotor_speed: quadsim::model::frame::per_rotor(&[w0, w0, w0, w0]), ..State::default() };
    let input = PlantInput::RotorCommand(quadsim::model::frame::per_rotor(&[up, up, down, down]));
    let env = Environment::default();
    let t_end = 0.02;
    let steps = (t_end / h) as usize;
    for k in 0..steps {
        let k1 = plant.derivative(&x, &input, &env);
        x = integrate_step(&plant, &x, &k1, &input, (k as f64 * h, h), [env, env]);
    }
    let expect_up = up + (w0 - up) * (-t_end / 0.0125f64).exp();
    let expect_down = down + (w0 - down) * (-t_end / 0.025f64).exp();
    assert_close(x.rotor_speed[0], expect_up, 1e-6, "spinning up");
    assert_close(x.rotor_speed[2], expect_down, 1e-6, "spinning down");
    // The two differ, so the test would see one time constant used for both.
    assert!((expect_up - up).abs() / (w0 - up).abs() < 0.25 && (expect_down - down).abs() / (w0 - down).abs() > 0.4);
}
