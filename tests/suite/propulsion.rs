//! Propulsion beyond a constant b: a thrust curve fitted to thrust-stand data, and translational lift, each
//! against a hand computation or the model's own equation written out independently.

use glam::DVec3;
use quadsim::Scenario;
use quadsim::model::dynamics::Environment;
use quadsim::model::figures::Figures;
use quadsim::model::frame::per_rotor;
use quadsim::model::{DragParams, Frame, Plant, PlantInput, RotorParams, State, VehicleParams};
use quadsim::sim::{Simulation, Trace};

use crate::common::{assert_close, paper_with, quiet_hover};

/// A thrust-stand fit with an offset and a linear term (the shape such fits have), for the paper's vehicle.
const CURVE: [f64; 3] = [-0.05, 2.0e-4, 1.0e-6];

fn thrust(w: f64) -> f64 {
    CURVE[0] + CURVE[1] * w + CURVE[2] * w * w
}

/// The speed at which one rotor of the curve lifts `t`, by the quadratic formula.
fn speed_for(t: f64) -> f64 {
    let [c0, c1, c2] = CURVE;
    (-c1 + (c1 * c1 - 4.0 * c2 * (c0 - t)).sqrt()) / (2.0 * c2)
}

/// Hovering at rest on a thrust curve, every rotor makes m g / 4 and so turns at T⁻¹(m g / 4); the applied
/// thrust is the curve's, Σ T(ωi), and the reaction torques cancel. By hand for the paper's 1.2 kg:
/// T = 2.943 N at ω = (−c1 + √(c1² − 4 c2 (c0 − T)))/(2 c2) = 1632.9 rad/s (against √(m g / 4 b) = 1566 rad/s
/// for b ω²).
#[test]
fn a_thrust_curve_hovers_where_its_thrust_carries_the_weight() {
    let curve = format!("vehicle.rotors.thrust_curve={CURVE:?}");
    // Fits have an offset that makes them negative at rest: they hold from an idle speed up.
    let s = quiet_hover(&[&curve, "vehicle.rotors.min_speed=300", "sim.duration=20"]);
    let mut trace = Trace::new(1, 20_001);
    let m = Simulation::new(&s).run(&mut trace);
    assert!(!m.diverged, "{}", m.status_line());
    let r = trace.records.last().unwrap();
    let weight = 1.2 * 9.81;
    let hover = speed_for(weight / 4.0);
    assert_close(hover, 1632.9, 0.05, "by hand");
    for &w in &r.rotor_speed.unwrap()[..4] {
        assert_close(w, hover, 1e-3, "each rotor at T⁻¹(m g / 4)");
    }
    let made: f64 = r.rotor_speed.unwrap()[..4].iter().map(|&w| thrust(w)).sum();
    assert_close(r.applied[0], made, 1e-9, "the applied thrust is the curve's");
    assert_close(r.applied[0], weight, 1e-6, "and carries the weight");
    // The figures from the same curve: hover speed and T/W = 4 T(ω_max) / m g.
    let f = Figures::of(&s.vehicle.params, &s.vehicle.rotors);
    assert_close(f.hover_speed, hover, 1e-9, "figures' hover speed");
    assert_close(f.thrust_to_weight, 4.0 * thrust(2500.0) / weight, 1e-12, "figures' T/W");
}

/// The curve b ω² itself, written as a curve, flies the run b ω² flies (to rounding: T(ω)/b is not ω²
/// bit for bit), with motor lag and a battery drawing (d/b) T(ω) ω per rotor: the paper's spiral for 8 s.
#[test]
fn the_curve_b_omega_squared_is_the_constant_b() {
    let b = VehicleParams::default().lift_coefficient;
    let base = ["vehicle.rotors.time_constant=0.02", "vehicle.battery.enabled=true", "sim.duration=8"];
    let plain = paper_with(&[&base[..], &["vehicle.actuation=rotors"]].concat());
    let curve = format!("vehicle.rotors.thrust_curve=[0.0, 0.0, {b:e}]");
    let fitted = paper_with(&[&base[..], &["vehicle.actuation=rotors", &curve]].concat());
    let (mut a, mut c) = (Trace::new(100, 81), Trace::new(100, 81));
    Simulation::new(&plain).run(&mut a);
    Simulation::new(&fitted).run(&mut c);
    for (x, y) in a.records.iter().zip(&c.records) {
        let gap = (x.state.position - y.state.position).length();
        // Rounding only: T(ω)/b is not ω² to the last bit, and the runs drift apart by about 1e-9 m/s.
        assert!(gap < 1e-7, "t = {}: {gap:e} m apart", x.t);
        let (bx, by) = (x.battery.unwrap(), y.battery.unwrap());
        assert_close(bx.voltage, by.voltage, 1e-8, "battery voltage");
    }
}

/// A curve that is no thrust over the rotors' speeds is refused, with the values it takes there.
#[test]
fn a_thrust_curve_that_falls_or_goes_negative_is_refused() {
    let msg = |curve: &str| {
        let set = format!("vehicle.rotors.thrust_curve={curve}");
        Scenario::paper().with_overrides(&[set]).unwrap_err().to_string()
    };
    let m = msg("[0.0, -1e-3, 1e-7]");
    assert!(m.contains("vehicle.rotors.thrust_curve") && m.contains("increasing"), "{m}");
    let m = msg("[-1.0, 0.0, 1e-6]");
    assert!(m.contains("must be ≥ 0") && m.contains("-1.0000 N at 0 rad/s"), "{m}");
    let m = msg("[0.0, 0.0, -1e-6]");
    assert!(m.contains("c2 ≥ 0"), "{m}");
}

/// Translational lift is RotorPy's term: each turning rotor lifts k_h (v_x² + v_y²) more along body z, with
/// v its hub's airspeed in body axes (the vehicle's plus ω × r_i), acting at its hub. Written out here for
/// the "x" frame's four hubs, tilted, turning and in wind, against the plant's derivative.
#[test]
fn translational_lift_is_rotorpys_k_h_term() {
    let params = VehicleParams { frame: Frame::X, ..VehicleParams::default() };
    let kh = 3.39e-3;
    let rotors = RotorParams { translational_lift: kh, ..RotorParams::default() };
    let plant = Plant::new(params, rotors).with_world(DragParams::default(), None);
    let (v, w) = (DVec3::new(3.0, -2.0, 0.5), DVec3::new(0.4, -0.3, 0.8));
    let q = glam::DQuat::from_euler(glam::EulerRot::ZYX, 0.3, 0.1, -0.2);
    let speeds = per_rotor(&[1500.0, 1600.0, 1400.0, 1550.0]);
    let x = State { velocity: v, body_rate: w, attitude: q, rotor_speed: speeds, ..State::default() };
    let wind = DVec3::new(-1.0, 0.5, 0.0);
    let env = Environment { wind, ..Environment::default() };
    let rate = plant.derivative(&x, &PlantInput::Wrench([0.0; 4]), &env);
    let a = 0.25 * std::f64::consts::FRAC_1_SQRT_2;
    let hubs = [(a, a), (a, -a), (-a, -a), (-a, a)];
    let air = q.inverse() * (v - wind);
    let (mut force, mut torque) = (DVec3::ZERO, DVec3::ZERO);
    for (rx, ry) in hubs {
        let hub = DVec3::new(rx, ry, 0.0);
        let local = air + w.cross(hub);
        let lift = DVec3::Z * kh * (local.x * local.x + local.y * local.y);
        force += lift;
        torque += hub.cross(lift);
    }
    let gravity = DVec3::new(0.0, 0.0, -9.81);
    assert_close((rate.velocity - (q * force / 1.2 + gravity)).length(), 0.0, 1e-12, "acceleration");
    let gyro = -w.cross(params.inertia * w);
    assert_close((rate.body_rate - (torque + gyro) / params.inertia).length(), 0.0, 1e-12, "angular acceleration");
    // Level, not turning, at 5 m/s edgewise in still air: 4 k_h · 25 N more lift, no torque.
    let level = State { velocity: DVec3::new(3.0, 4.0, 0.0), rotor_speed: speeds, ..State::default() };
    let rate = plant.derivative(&level, &PlantInput::Wrench([0.0; 4]), &Environment::default());
    assert_close(rate.velocity.z, 4.0 * kh * 25.0 / 1.2 - 9.81, 1e-12, "4 k_h v² of lift");
    assert!(rate.body_rate.length() < 1e-15, "{:?}", rate.body_rate);
    // A stopped rotor lifts nothing.
    let stopped = State { rotor_speed: per_rotor(&[0.0; 4]), ..level };
    let rate = plant.derivative(&stopped, &PlantInput::Wrench([0.0; 4]), &Environment::default());
    assert_close(rate.velocity.z, -9.81, 1e-15, "no lift without rotation");
}
