//! `px4`, PX4's multicopter cascade, against PX4's own unit tests (`AttitudeControlTest`,
//! `PositionControlTest`, `RateControlTest`: their cases, ported to quadsim's code, in PX4's NED frames and
//! normalised units), against closed forms (the allocator's normalisation of a "+" and an "x" quadrotor,
//! the Butterworth filter's −3 dB at its cutoff), and flown with PX4's default parameters.

use glam::{DQuat, DVec2, DVec3};
use quadsim::control::px4::attitude::AttitudeControl;
use quadsim::control::px4::position::{PositionControl, PositionGains, bodyz_to_attitude};
use quadsim::control::px4::rate::{LowPass2p, RateControl, RateGains};
use quadsim::control::px4::{Normalisation, Px4Params, ned, ned_attitude};
use quadsim::{ControllerKind, Scenario, Simulation};

use crate::common::{assert_close, paper_with, pitch_error_after, quiet_hover, root};

// --- AttitudeControlTest ---

/// AllZeroCase: at the setpoint, no rate.
#[test]
fn attitude_all_zero_case() {
    let a = AttitudeControl::new(DVec3::new(6.5, 6.5, 2.8), 0.4, DVec3::splat(3.8));
    assert_eq!(a.update(DQuat::IDENTITY), DVec3::ZERO);
}

/// AttitudeControlConvergence: from each of PX4's eight attitudes to each of them, rotating the state by
/// the rate setpoint (one unit of time per step) and flipping it to its antipode every step (against
/// unwinding), the rate shrinks at every step and the state reaches the goal within 100 steps.
#[test]
fn attitude_converges_between_pxs_eight_attitudes() {
    let q = |w: f64, x: f64, y: f64, z: f64| DQuat::from_xyzw(x, y, z, w).normalize();
    let attitudes = [
        DQuat::IDENTITY,
        q(0.0, 1.0, 0.0, 0.0),
        q(0.0, 0.0, 1.0, 0.0),
        q(0.0, 0.0, 0.0, 1.0),
        q(0.698, 0.024, -0.681, -0.220),
        q(-0.820, -0.313, 0.225, -0.423),
        q(0.599, -0.172, 0.755, -0.204),
        q(0.216, -0.662, 0.290, -0.656),
    ];
    for (i, &start) in attitudes.iter().enumerate() {
        for (j, &goal) in attitudes.iter().enumerate() {
            let mut a = AttitudeControl::new(DVec3::new(0.5, 0.6, 0.3), 0.4, DVec3::splat(100.0));
            a.set_setpoint(goal, 0.0);
            let mut state = start;
            let mut last = f64::INFINITY;
            let mut steps = 0;
            // PX4's test stops where the rate stops shrinking (float precision); in f64 that is far below
            // what it compares, so the loop also ends once the rate is below 1e-12 rad/s.
            while steps < 100 {
                let rate = a.update(state);
                state = -(state * DQuat::from_scaled_axis(rate));
                if rate.length() >= last || rate.length() < 1e-12 {
                    break;
                }
                last = rate.length();
                steps += 1;
            }
            assert!(steps < 100, "{i} → {j}: no convergence in 100 steps");
            // The same rotation, q or −q (PX4 compares canonical forms in float, where a residual 1e-13
            // cannot pick the sign).
            let apart = |a: DQuat, b: DQuat| (a - b).length().min((a + b).length());
            assert!(apart(state, goal) < 1e-6, "{i} → {j}: ended at {state:?}, goal {goal:?}");
        }
    }
}

/// YawWeightScaling: a pure yaw error gets no roll or pitch and exactly MC_YAW_P times the error on yaw
/// (the weight is compensated in the gain); a zero weight, no yaw at all (and no NaN).
#[test]
fn attitude_yaw_weight_scaling() {
    let (yaw_gain, yaw_sp) = (2.8, 0.1);
    let pure_yaw = DQuat::from_rotation_z(yaw_sp);
    let mut a = AttitudeControl::new(DVec3::new(6.5, 6.5, yaw_gain), 0.4, DVec3::splat(1000.0));
    a.set_setpoint(pure_yaw, 0.0);
    let rate = a.update(DQuat::IDENTITY);
    assert_eq!((rate.x, rate.y), (0.0, 0.0));
    assert_close(rate.z, yaw_sp * yaw_gain, 1e-4, "yaw rate");
    let mut a = AttitudeControl::new(DVec3::new(6.5, 6.5, yaw_gain), 0.0, DVec3::splat(1000.0));
    a.set_setpoint(pure_yaw, 0.0);
    assert_eq!(a.update(DQuat::IDENTITY), DVec3::ZERO);
}

// --- PositionControlTest ---

const MAXIMUM_THRUST: f64 = 0.9;
const HORIZONTAL_THRUST_MARGIN: f64 = 0.3;

/// PositionControlBasicTest's controller: position gain 1, velocity gains 20, speed limits 1 m/s, thrust
/// in [0.1, 0.9] with a 0.3 horizontal margin, tilt limit 1 rad, hover thrust 0.5; one update of 0.1 s.
fn basic() -> PositionControl {
    PositionControl::new(PositionGains {
        position_p: DVec3::ONE,
        velocity_p: DVec3::splat(20.0),
        velocity_i: DVec3::splat(20.0),
        velocity_d: DVec3::splat(20.0),
        velocity_limits: (1.0, 1.0, 1.0),
        thrust_min: 0.1,
        thrust_max: MAXIMUM_THRUST,
        thrust_xy_margin: HORIZONTAL_THRUST_MARGIN,
        tilt_max: 1.0,
        hover_thrust: 0.5,
    })
}

/// One update at rest at the origin, towards the position `p_sp` with the feed-forwards `v_ff`, `a_ff`.
/// PX4's test leaves the setpoints it does not give at NaN; quadsim's reference always gives all three,
/// and an unset one is the value that contributes nothing (the position itself, zero speed or
/// acceleration).
fn run(
    c: &mut PositionControl,
    p_sp: DVec3,
    v_ff: DVec3,
    a_ff: DVec3,
) -> quadsim::control::px4::position::PositionOutput {
    c.update((DVec3::ZERO, DVec3::ZERO, DVec3::ZERO), (p_sp, v_ff, a_ff), 0.1)
}

/// The attitude setpoint's (roll, pitch) and body z axis for a thrust vector at yaw 0.
fn attitude_of(thrust: DVec3) -> (f64, f64, DVec3) {
    let q = bodyz_to_attitude(-thrust, 0.0);
    let (_, pitch, roll) = q.to_euler(glam::EulerRot::ZYX);
    (roll, pitch, q * DVec3::Z)
}

/// PositionDirection and VelocityDirection: a setpoint ahead, right and up gives thrust that way, the body z
/// axis leaning back and left.
#[test]
fn position_and_velocity_direction() {
    for (p_sp, v_ff) in [(DVec3::new(0.1, 0.1, -0.1), DVec3::ZERO), (DVec3::ZERO, DVec3::new(0.1, 0.1, -0.1))] {
        let o = run(&mut basic(), p_sp, v_ff, DVec3::ZERO);
        assert!(o.thrust.x > 0.0 && o.thrust.y > 0.0 && o.thrust.z < 0.0, "{:?}", o.thrust);
        let (_, _, body_z) = attitude_of(o.thrust);
        assert!(body_z.x < 0.0 && body_z.y < 0.0 && body_z.z > 0.0, "{body_z}");
    }
}

/// TiltLimit: far away, the attitude leans by the tilt limit at most (1 rad, then 0.5).
#[test]
fn position_tilt_limit() {
    for limit in [1.0, 0.5] {
        let mut c = basic();
        c.gains.tilt_max = limit;
        let o = run(&mut c, DVec3::new(10.0, 10.0, 0.0), DVec3::ZERO, DVec3::ZERO);
        let (_, _, body_z) = attitude_of(o.thrust);
        let angle = body_z.dot(DVec3::Z).acos();
        assert!(angle > 0.0 && angle <= limit + 1e-5, "{angle} past {limit}");
    }
}

/// VelocityLimit: the velocity setpoint keeps its limits.
#[test]
fn position_velocity_limit() {
    let o = run(&mut basic(), DVec3::new(10.0, 10.0, -10.0), DVec3::ZERO, DVec3::ZERO);
    assert!(o.velocity_setpoint.truncate().length() <= 1.0 + 1e-12);
    assert!(o.velocity_setpoint.z.abs() <= 1.0 + 1e-12);
}

/// PositionControlMaxThrustLimit: saturated both ways, the thrust is the maximum, the horizontal part its
/// margin (split equally on x and y), and the roll the margin's share of it.
#[test]
fn position_max_thrust_limit() {
    let o = run(&mut basic(), DVec3::new(10.0, 10.0, -10.0), DVec3::ZERO, DVec3::ZERO);
    let t = o.thrust;
    assert_close(t.length(), MAXIMUM_THRUST, 1e-12, "|thrust|");
    let share = HORIZONTAL_THRUST_MARGIN / 2f64.sqrt();
    assert_close(t.x, share, 1e-12, "thrust x");
    assert_close(t.y, share, 1e-12, "thrust y");
    assert_close(t.z, -(MAXIMUM_THRUST.powi(2) - HORIZONTAL_THRUST_MARGIN.powi(2)).sqrt(), 1e-12, "thrust z");
    let (roll, _, _) = attitude_of(t);
    assert_close(roll, (share / MAXIMUM_THRUST).asin(), 1e-9, "roll");
}

/// PositionControlMinThrustLimit: a setpoint far below and ahead: the thrust is the minimum, leaning by the
/// tilt limit (pitch −1 rad), no roll.
#[test]
fn position_min_thrust_limit() {
    let o = run(&mut basic(), DVec3::new(10.0, 0.0, 10.0), DVec3::ZERO, DVec3::ZERO);
    assert_close(o.thrust.length(), 0.1, 1e-12, "|thrust|");
    let (roll, pitch, _) = attitude_of(o.thrust);
    assert_close(roll, 0.0, 1e-12, "roll");
    assert_close(pitch, -1.0, 1e-9, "pitch");
}

/// IdleThrustInput: a large downward acceleration gives the minimum thrust, straight up.
#[test]
fn position_idle_thrust_input() {
    let o = run(&mut basic(), DVec3::ZERO, DVec3::ZERO, DVec3::new(0.0, 0.0, 100.0));
    assert_close(o.thrust.x, 0.0, 1e-15, "thrust x");
    assert_close(o.thrust.y, 0.0, 1e-15, "thrust y");
    assert_close(o.thrust.z, -0.1, 1e-12, "thrust z");
}

/// `constrainXY`: the sum when it fits; else as much of the first vector (the priority) as fits, the rest
/// along the second, on the circle.
/// A tilt too small for single precision to resolve keeps its direction: the corner case of parallel vectors
/// is for those alone (at f32's threshold a tilt of −1e-4 rad came out as +1e-4).
#[test]
fn a_small_tilt_keeps_its_sign() {
    use quadsim::control::px4::position::limit_tilt;
    for tilt in [-1e-4, 1e-4, -1e-6, 3e-4] {
        let body = DVec3::new(tilt, -0.5 * tilt, 1.0).normalize();
        let (out, limited) = limit_tilt(body, DVec3::Z, 0.5);
        assert!(!limited);
        // acos near 1 resolves a tilt θ to about 1e-16/θ.
        assert_close(out.x, body.x, 1e-3 * tilt.abs(), "x");
        assert_close(out.y, body.y, 1e-3 * tilt.abs(), "y");
    }
}

#[test]
fn constrain_xy_keeps_the_priority() {
    use quadsim::control::px4::position::constrain_xy;
    let (v0, v1) = (DVec2::new(0.6, 0.0), DVec2::new(0.0, 2.0));
    let v = constrain_xy(v0, v1, 1.0);
    assert_close(v.length(), 1.0, 1e-12, "on the circle");
    assert_close(v.x, 0.6, 1e-12, "the priority kept");
    assert_eq!(constrain_xy(DVec2::new(0.1, 0.2), DVec2::new(0.3, 0.1), 1.0), DVec2::new(0.4, 0.30000000000000004));
    assert_close(constrain_xy(DVec2::new(3.0, 4.0), v1, 1.0).x, 0.6, 1e-12, "the priority cut");
}

// --- RateControlTest ---

fn rate_control() -> RateControl {
    RateControl::new(RateGains {
        p: DVec3::splat(0.15),
        i: DVec3::splat(0.2),
        d: DVec3::splat(0.003),
        ff: DVec3::ZERO,
        integrator_limit: DVec3::splat(0.3),
    })
}

/// AllZeroCase, and the PID's terms: P on the error, D on the measured acceleration (not on the error), the
/// integral limited, fading to nothing at a 400°/s error, and winding no further into a saturation.
#[test]
fn rate_control_terms() {
    let mut r = rate_control();
    assert_eq!(r.update(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 0.0, false), DVec3::ZERO);
    let torque = r.update(DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 10.0, 0.0), 0.01, false);
    assert_eq!(torque, DVec3::new(0.15, -0.03, 0.0));
    assert_close(r.integral().x, 0.2 * 0.01 * (1.0 - (1.0 / 400f64.to_radians()).powi(2)), 1e-15, "integral");
    for _ in 0..10_000 {
        r.update(DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0), DVec3::ZERO, 0.01, false);
    }
    assert_eq!(r.integral().x, 0.3, "the integrator limit");
    let mut r = rate_control();
    r.update(DVec3::ZERO, DVec3::new(400f64.to_radians(), 0.0, 0.0), DVec3::ZERO, 0.01, false);
    assert_eq!(r.integral().x, 0.0, "no integration at a 400°/s error");
    let mut r = rate_control();
    r.set_saturation([true, false, false], [false, true, false]);
    r.update(DVec3::ZERO, DVec3::new(1.0, -1.0, 0.0), DVec3::ZERO, 0.01, false);
    assert_eq!(r.integral(), DVec3::ZERO, "no wind-up into a saturation");
    r.update(DVec3::ZERO, DVec3::new(-1.0, 1.0, 0.0), DVec3::ZERO, 0.01, false);
    assert!(r.integral().x < 0.0 && r.integral().y > 0.0, "out of it, it integrates");
}

/// PX4's LowPassFilter2p is a bilinear Butterworth, prewarped: unit gain at zero frequency and |H| = 1/√2
/// at its cutoff, checked on the steady response to a sinusoid.
#[test]
fn the_gyro_filter_is_a_butterworth_with_its_cutoff() {
    let (fs, fc) = (1000.0, 40.0);
    let gain_at = |f: f64| {
        let mut lp = LowPass2p::new(fs, fc);
        let (mut peak, n) = (0.0f64, 20_000);
        for k in 0..n {
            let y = lp.apply(DVec3::splat((std::f64::consts::TAU * f * k as f64 / fs).sin()));
            if k > n / 2 {
                peak = peak.max(y.x.abs());
            }
        }
        peak
    };
    assert_close(gain_at(0.5), 1.0, 1e-4, "low-frequency gain");
    assert_close(gain_at(fc), std::f64::consts::FRAC_1_SQRT_2, 2e-3, "gain at the cutoff");
    // At or above the Nyquist frequency the filter is off, as PX4's is.
    let mut off = LowPass2p::new(fs, 600.0);
    assert_eq!(off.apply(DVec3::splat(0.3)), DVec3::splat(0.3));
}

// --- The allocator's normalisation and the frames ---

/// A quadrotor with arms l, rotors of T_max and reaction κ = d/b per newton: a unit of PX4's thrust is all
/// four at full, n T_max; a unit of roll or pitch 2 l T_max (the "+" frame's two rotors on the axis at
/// ±T_max, or the "x" frame's four at ±T_max/√2, either way); a unit of yaw n κ T_max.
#[test]
fn the_normalisation_is_pxs_allocator_scaling() {
    for frame in ["plus", "x"] {
        let s = paper_with(&[&format!("vehicle.frame={frame}")]);
        let p = s.vehicle.params;
        let t_max = p.lift_coefficient * s.vehicle.rotors.max_speed.powi(2);
        let n = Normalisation::of(&p, t_max);
        assert_close(n.thrust, 4.0 * t_max, 1e-9 * t_max, "thrust");
        assert_close(n.torque.x, 2.0 * p.arm_length * t_max, 1e-9, "roll");
        assert_close(n.torque.y, 2.0 * p.arm_length * t_max, 1e-9, "pitch");
        assert_close(n.torque.z, 4.0 * p.drag_coefficient / p.lift_coefficient * t_max, 1e-12, "yaw");
    }
}

/// quadsim's z-up FLU and PX4's NED FRD differ by a half turn about x: the vector map is its own inverse,
/// and the attitude map is C R C on the rotation matrix.
#[test]
fn the_frames_differ_by_a_half_turn_about_x() {
    let v = DVec3::new(0.3, -1.2, 2.5);
    assert_eq!(ned(ned(v)), v);
    let q = DQuat::from_euler(glam::EulerRot::ZYX, 0.7, -0.3, 1.1);
    let c = glam::DMat3::from_diagonal(DVec3::new(1.0, -1.0, -1.0));
    let expected = c * glam::DMat3::from_quat(q) * c;
    let got = glam::DMat3::from_quat(ned_attitude(q));
    assert!((expected - got).to_cols_array().iter().all(|e| e.abs() < 1e-15), "{got} vs {expected}");
}

// --- The parameters and the flown cascade ---

/// Every parameter in the table reads back under its PX4 name and its default is within PX4's range; a
/// value outside the range is refused naming the key and PX4's range.
#[test]
fn pxs_parameters_carry_its_names_defaults_and_ranges() {
    let p = Px4Params::default();
    for &(name, default, range, _) in Px4Params::TABLE {
        assert_eq!(p.get(name), Some(default), "{name}");
        assert!(range.contains(default), "{name} = {default} outside {}", range.text());
    }
    assert_eq!(p.get("MC_ROLL_P"), Some(6.5));
    assert_eq!(p.get("MPC_XY_VEL_P_ACC"), Some(1.8));
    let err =
        Scenario::load(&root().join("scenarios/hover_gust.toml"), &["controller.px4.MC_ROLL_P=20".parse().unwrap()])
            .unwrap_err()
            .to_string();
    assert!(err.contains("controller.px4.MC_ROLL_P") && err.contains("[0, 12]"), "{err}");
    let s = Scenario::load(&root().join("scenarios/hover_gust.toml"), &["controller.px4.MC_ROLL_P=7".parse().unwrap()])
        .unwrap();
    assert_eq!(s.controller.px4.mc_roll_p, 7.0);
}

/// At PX4's defaults, px4 flies the shipped scenarios where the docs' survival tables say so (`docs/src/robustness.md`) (see
/// `experiment`), rights the 120° upset and ends on its setpoint, and a hover holds its altitude
/// with the hover thrust the estimator would have found.
#[test]
fn px4_at_its_defaults_recovers_from_the_upset_and_hovers() {
    let s = Scenario::load(&root().join("scenarios/tilt_recovery.toml"), &[]).unwrap();
    let m = Simulation::with_controller(&s, ControllerKind::Px4).run(&mut ());
    assert!(!m.diverged, "{}", m.status_line());
    let hover = quiet_hover(&["controller.kind=px4", "sim.duration=5"]);
    let m = Simulation::new(&hover).run(&mut ());
    let worst = m.position_max_error_m.iter().copied().fold(0.0, f64::max);
    assert!(worst < 1e-6, "a hover at the setpoint moves by {worst} m");
}

/// PX4's keys act only on px4, and the keys px4 does not read (the sliding-mode gains, the command filter,
/// max_tilt_deg: its tilt limit is MPC_TILTMAX_AIR) are named as such.
#[test]
fn keys_that_cannot_act_on_px4_are_named() {
    let px4 = ControllerKind::Px4;
    assert!(px4.ignores("controller.px4.MC_ROLL_P").is_none());
    assert!(px4.ignores("controller.max_tilt_deg").is_some());
    assert!(px4.ignores("controller.attitude.c[0]").is_some());
    assert!(px4.ignores("controller.se3.k_x[0]").is_some());
    assert!(ControllerKind::Pid.ignores("controller.px4.MPC_XY_P").is_some());
}

// --- QGroundControl's parameter files ---

/// Written and read back, every parameter keeps its value exactly (the shortest text that reads back to
/// the same number), PX4's integer as an integer.
#[test]
fn a_params_file_round_trips_every_value() {
    use quadsim::control::px4::qgc;
    let mut p = Px4Params::default();
    for (k, &(name, default, range, _)) in Px4Params::TABLE.iter().enumerate() {
        // A value inside the range that is no default and has no short decimal form.
        let top = if range.hi.is_finite() { range.hi } else { default + 1.0 };
        let value = range.lo + (top - range.lo) * (0.1 + 0.8 * ((k as f64 * 0.618_033_988_75) % 1.0));
        let value = if name == "MPC_USE_HTE" { 0.0 } else { value };
        assert!(p.set(name, value), "{name}");
    }
    let text = qgc::write(&p, 1, "a test");
    assert!(text.lines().any(|l| l == "1\t1\tMPC_USE_HTE\t0\t6"), "the integer written as one");
    let back = qgc::read(&text, "x.params", &Px4Params::default()).unwrap();
    assert_eq!(back.params, p);
    assert_eq!(back.taken, Px4Params::TABLE.len());
    assert!(back.ignored.is_empty());
}

/// A vehicle's file: comments skipped, the parameters quadsim models taken over the base, the others
/// listed with their lines; a malformed line and a value outside PX4's range are errors naming the file,
/// the line and (for the range) PX4's range.
#[test]
fn a_qgc_file_gives_what_quadsim_models_and_names_the_rest() {
    use quadsim::control::px4::qgc;
    let text = "# Onboard parameters for Vehicle 1\n#\n# Vehicle-Id Component-Id Name Value Type\n\
                1\t1\tBAT1_N_CELLS\t4\t6\n1\t1\tMC_ROLLRATE_P\t0.135\t9\n1\t1\tCA_ROTOR0_PX\t0.1515\t9\n\
                1\t1\tMPC_XY_P\t1.1\t9\n";
    let got = qgc::read(text, "x500.params", &Px4Params::default()).unwrap();
    assert_eq!(got.params.mc_rollrate_p, 0.135);
    assert_eq!(got.params.mpc_xy_p, 1.1);
    assert_eq!(got.params.mc_pitchrate_p, Px4Params::default().mc_pitchrate_p, "the rest from the base");
    assert_eq!(got.ignored, vec![(4, "BAT1_N_CELLS".to_string()), (6, "CA_ROTOR0_PX".to_string())]);
    assert_eq!(got.taken, 2);
    let err = qgc::read("1\t1\tMC_ROLL_P\t13\t9\n", "v.params", &Px4Params::default()).unwrap_err().to_string();
    assert!(err.starts_with("v.params:1: MC_ROLL_P = 13") && err.contains("[0, 12]"), "{err}");
    let err = qgc::read("# c\n1\t1\tMC_ROLL_P\n", "v.params", &Px4Params::default()).unwrap_err().to_string();
    assert!(err.starts_with("v.params:2: expected 5"), "{err}");
    let err = qgc::read("1\t1\tMC_ROLL_P\tfast\t9\n", "v.params", &Px4Params::default()).unwrap_err().to_string();
    assert!(err.contains("`fast` is not a number"), "{err}");
}

/// PX4's pitch loop in the loop model (the attitude P on the rate PID with the gyro and D-term filters, in
/// PX4's normalised units) against the flight: on the ideal wrench, 0.8 × its delay margin of latency settles
/// and 1.2 × it blows up, as for the paper's PID.
#[test]
fn pxs_pitch_loop_flown_across_its_delay_margin_goes_unstable_there() {
    use quadsim::analysis::margins::LoopModel;
    use quadsim::control::Loop;
    let base = Scenario::load(&root().join("scenarios/pitch_step.toml"), &[])
        .unwrap()
        .with_overrides(&[
            "controller.kind=px4".into(),
            "trajectory.test.amplitude=0.2".into(),
            "sim.duration=4".into(),
            "vehicle.actuation=wrench".into(),
        ])
        .unwrap();
    let m = LoopModel::new(&base, Loop::Attitude, 1).unwrap().margins();
    assert!(m.stable, "{m:?}");
    let dm = m.delay_margin_s.unwrap();
    let dt = base.sim.dt;
    let (below, above) = ((0.8 * dm / dt).floor() * dt, (1.2 * dm / dt).ceil() * dt);
    let fly = |latency: f64| {
        pitch_error_after(&base.with_overrides(&[format!("sim.control_latency={latency}")]).unwrap(), 3.5)
    };
    let (diverged, late) = fly(below);
    assert!(!diverged && late < 1e-4, "{below} s of latency (margin {dm} s): the loop settles, {late} rad");
    let (diverged, late) = fly(above);
    assert!(diverged || late > 0.01, "{above} s of latency (margin {dm} s): the loop blows up, {late} rad");
}
