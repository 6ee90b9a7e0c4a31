//! The harsher world of issue 9 from first principles: the general mixer against eq. 3 and against r × F,
//! rotor faults against a hand-computed hover trim, and the errors of bad fault keys.

use glam::DVec3;
use quadsim::model::{Frame, Mixer, VehicleParams};
use quadsim::sim::{Simulation, Trace};

use crate::common::{assert_close, paper_with};

#[test]
fn the_plus_frame_is_eq_3_exactly() {
    let p = VehicleParams::default();
    let (b, l, d) = (p.lift_coefficient, p.arm_length, p.drag_coefficient);
    let lb = l * b;
    let eq3 = [[b, b, b, b], [0.0, -lb, 0.0, lb], [-lb, 0.0, lb, 0.0], [d, -d, d, -d]];
    assert_eq!(Mixer::new(&p).matrix(), eq3);
}

#[test]
fn every_frame_mixes_as_forces_at_the_arm_tips_and_inverts() {
    // Rotor i at r_i = l (cos α_i, sin α_i, 0) lifting b along body z: torque r_i × (0, 0, b), plus the
    // reaction c_i d about z; and M M⁻¹ = I.
    for frame in Frame::ALL {
        let p = VehicleParams { frame, ..VehicleParams::default() };
        let mixer = Mixer::new(&p);
        let m = mixer.matrix();
        for (i, alpha) in frame.arm_angles_deg().iter().enumerate() {
            let r = p.arm_length * DVec3::new(alpha.to_radians().cos(), alpha.to_radians().sin(), 0.0);
            let torque = r.cross(DVec3::Z * p.lift_coefficient) + DVec3::Z * Frame::SPINS[i] * p.drag_coefficient;
            let column = [m[0][i], m[1][i], m[2][i], m[3][i]];
            assert_close(column[0], p.lift_coefficient, 1e-20, "lift");
            for k in 0..3 {
                assert_close(column[k + 1], torque[k], 1e-20, &format!("{frame} rotor {} torque {k}", i + 1));
            }
        }
        let u = [11.0, 0.05, -0.03, 0.004];
        let back = mixer.wrench(mixer.speed_squared(u));
        for k in 0..4 {
            assert_close(back[k], u[k], 1e-12 * u[k].abs().max(1.0), "M M⁻¹ u = u");
        }
    }
    // The x frame needs √2 more roll torque per rotor-speed difference than the plus frame's arm gives.
    let x = Mixer::new(&VehicleParams { frame: Frame::X, ..VehicleParams::default() }).matrix();
    assert_close(x[1][3], 0.25 * 1.2e-6 * std::f64::consts::FRAC_1_SQRT_2, 1e-20, "x frame roll arm");
}

/// Hover at rest with the paper's controller and no disturbances, `extra` applied; the record at the end.
fn hover(extra: &[&str]) -> quadsim::StepRecord {
    let base = [
        "trajectory.kind=hover",
        "trajectory.yaw_amplitude=0",
        "disturbance.force.amplitude=0",
        "disturbance.torque.amplitude=0",
        "vehicle.initial_position=[0, 0, 1]",
        "sim.duration=25",
    ];
    let s = paper_with(&[&base[..], extra].concat());
    let mut trace = Trace::new(1, 25_001);
    let m = Simulation::new(&s).run(&mut trace);
    assert!(m.divergence_cause.is_none(), "{:?}", m.divergence_cause);
    *trace.records.last().expect("steps")
}

#[test]
fn hover_trim_with_a_weakened_rotor_matches_the_hand_computation() {
    // Rotor 1 at η = 0.7, unknown to the controller, whose observers absorb the torque it no longer makes.
    // At rest the real wrench is (m g, 0, 0, 0). With the "+" frame, roll and pitch need T4 = T2 and
    // T3 = T1, yaw needs η1 ω1² − ω2² + ω3² − ω4² = 0 in thrust units, i.e. T1 − T2 + T3 − T4 = 0 (equal
    // drag-to-lift ratios), so all four thrusts are m g/4: ωi² = m g/(4 b ηi). By hand, m g/(4 b) =
    // 1.2 · 9.81 / 4.8e-6 = 2 452 500 rad²/s²: ω = 1566.05 rad/s for the healthy rotors and
    // 1566.05/√0.7 = 1871.8 rad/s for rotor 1.
    let r = hover(&["faults.rotors=[{ rotor = 1, start = 2.0, effectiveness = 0.7 }]"]);
    assert_eq!(r.rotor_effectiveness, [0.7, 1.0, 1.0, 1.0]);
    let healthy = (2_452_500.0f64).sqrt();
    let expected = [healthy / 0.7f64.sqrt(), healthy, healthy, healthy];
    for (i, (speed, want)) in r.rotor_speed.iter().zip(expected).enumerate() {
        assert_close(*speed, want, 1e-3 * want, &format!("rotor {} trim speed", i + 1));
    }
    assert!(r.position_error().length() < 1e-3, "and the vehicle holds its place: {}", r.position_error());
    // Known to the controller, the allocation is right from the start and the result the same.
    let known = hover(&["faults.rotors=[{ rotor = 1, start = 2.0, effectiveness = 0.7, known = true }]"]);
    for (speed, want) in known.rotor_speed.iter().zip(expected) {
        assert_close(*speed, want, 1e-3 * want, "known fault trim");
    }
}

#[test]
fn a_rotor_error_is_a_fault_from_the_start() {
    // A rotor built 30 % weak (lift_error = −0.3, drag_error = −0.3) trims exactly as η = 0.7.
    let r = hover(&["vehicle.rotors.lift_error=[-0.3, 0, 0, 0]", "vehicle.rotors.drag_error=[-0.3, 0, 0, 0]"]);
    let healthy = (2_452_500.0f64).sqrt();
    assert_close(r.rotor_speed[0], healthy / 0.7f64.sqrt(), 2.0, "weak rotor's trim");
}

#[test]
fn bad_fault_keys_name_the_key_and_range() {
    let msg = |set: &str| {
        quadsim::Scenario::paper().with_overrides(&[set.to_string()]).expect_err("must be refused").to_string()
    };
    let m = msg("faults.rotors=[{ rotor = 5, start = 1.0, effectiveness = 0.5 }]");
    assert!(m.contains("faults.rotors[0].rotor = 5 is out of range: allowed [1, 4]"), "{m}");
    let m = msg("faults.rotors=[{ rotor = 2, start = 1.0, effectiveness = 1.5 }]");
    assert!(m.contains("faults.rotors[0].effectiveness = 1.5 is out of range: allowed [0, 1]"), "{m}");
    let m = msg("faults.rotors=[{ rotor = 2, start = 1.0, effectiveness = 0.0, known = true }]");
    assert!(m.contains("faults.rotors[0].known") && m.contains("stopped rotor"), "{m}");
    let m = msg("vehicle.rotors.lift_error[2]=-1");
    assert!(m.contains("vehicle.rotors.lift_error[2] = -1 is out of range: allowed (-1, 1]"), "{m}");
    let m = msg("vehicle.frame=h");
    assert!(m.contains("vehicle.frame") && m.contains("plus") && m.contains("x"), "{m}");
}
