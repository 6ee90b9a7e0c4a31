//! The geometric controller `se3` (Lee, Leok and McClamroch 2010) against its own mathematics: the attitude
//! error on SO(3) in closed form, the desired body rate against finite differences of the desired
//! attitude, the flown small-angle response against the linearised loop's closed form, the attitude loop's
//! convergence from a grid of attitudes up to a hair short of a half turn, the position loop's from tilts
//! under a quarter turn (the region of Lee et al.'s proof), and the 120° upset.

use glam::{DMat3, DQuat, DVec3};
use quadsim::control::geometric::{attitude_error, attitude_error_function, desired_attitude, limit_tilt};
use quadsim::{ControllerKind, Scenario, Simulation};

use crate::common::{assert_close, hover, paper_with, pitch_error_after, root, trace};

fn columns(m: DMat3) -> [DVec3; 3] {
    [m.x_axis, m.y_axis, m.z_axis]
}

/// For R = R_d exp(θ û^), e_R = sin θ û and Ψ = 1 − cos θ, whatever R_d is; e_R vanishes at a half turn,
/// where Ψ = 2 (the measure-zero set the law cannot leave by its error alone).
#[test]
fn the_attitude_error_of_a_turn_about_an_axis_is_its_sine() {
    let rd = DMat3::from_quat(DQuat::from_euler(glam::EulerRot::ZYX, 0.7, -0.4, 1.9));
    for (axis, theta) in [(DVec3::X, 0.3), (DVec3::new(1.0, -2.0, 0.5).normalize(), 2.5), (DVec3::Z, -1.2)] {
        let r = rd * DMat3::from_axis_angle(axis, theta);
        let e = attitude_error(&columns(rd), &columns(r));
        assert!((e - axis * theta.sin()).length() < 1e-14, "{axis} {theta}: {e}");
        assert_close(attitude_error_function(&columns(rd), &columns(r)), 1.0 - theta.cos(), 1e-14, "Ψ");
    }
    let half = rd * DMat3::from_axis_angle(DVec3::Y, std::f64::consts::PI);
    assert!(attitude_error(&columns(rd), &columns(half)).length() < 1e-15);
    assert_close(attitude_error_function(&columns(rd), &columns(half)), 2.0, 1e-14, "Ψ at a half turn");
}

/// Ω_d = (R_dᵀ Ṙ_d)^∨ from the derivatives of b3d, b2d, b1d, against a central difference of R_d(t) along a
/// smooth force and heading.
#[test]
fn the_desired_body_rate_is_the_derivative_of_the_desired_attitude() {
    let force = |t: f64| DVec3::new(3.0 * (1.3 * t).sin(), -2.0 + t * t, 12.0 + 4.0 * (0.7 * t).cos());
    let force_rate = |t: f64| DVec3::new(3.9 * (1.3 * t).cos(), 2.0 * t, -2.8 * (0.7 * t).sin());
    let yaw = |t: f64| 0.4 + 0.9 * (0.5 * t).sin();
    let yaw_rate = |t: f64| 0.45 * (0.5 * t).cos();
    let rd = |t: f64| desired_attitude(force(t), force_rate(t), yaw(t), yaw_rate(t), DVec3::X);
    for t in [0.0, 0.8, 2.1] {
        let (r, omega) = rd(t);
        let dt = 1e-5;
        let (after, before) = (rd(t + dt).0, rd(t - dt).0);
        let dr: [DVec3; 3] = std::array::from_fn(|j| (after[j] - before[j]) / (2.0 * dt));
        let numeric = DVec3::new(r[2].dot(dr[1]), r[0].dot(dr[2]), r[1].dot(dr[0]));
        assert!((omega - numeric).length() < 1e-7 * (1.0 + omega.length()), "t = {t}: {omega} vs {numeric}");
        // R_d is a rotation whose third axis is F's direction.
        assert!((r[2] - force(t).normalize()).length() < 1e-15);
        assert_close(r[0].cross(r[1]).dot(r[2]), 1.0, 1e-14, "det R_d");
    }
}

/// A force within the limit is left alone; one that leans further, or points down, is turned back to the
/// limit about its own horizontal direction.
#[test]
fn the_tilt_limit_turns_the_force_back_to_the_cone() {
    let limit = 80f64.to_radians();
    let (kept, limited) = limit_tilt(DVec3::new(1.0, 2.0, 3.0), limit);
    assert!(!limited && kept == DVec3::new(1.0, 2.0, 3.0));
    let (down, limited) = limit_tilt(DVec3::new(0.0, -1.0, -5.0), limit);
    assert!(limited);
    assert_close(down.z.acos(), limit, 1e-14, "tilt on the limit");
    assert!(down.y < 0.0 && down.x == 0.0, "{down}");
}

/// A 2° pitch step of the attitude loop alone on the ideal wrench: about hover e_R is the small rotation and
/// the law cancels Ω × J Ω, so θ obeys θ̈ = −k_R (θ − θ_d) − k_Ω θ̇, whose step response is
/// θ_d (1 + (r2 e^(r1 t) − r1 e^(r2 t))/(r1 − r2)) with r1, r2 the roots of s² + k_Ω s + k_R.
#[test]
fn a_small_step_follows_the_linearised_loop() {
    let s = Scenario::load(
        &root().join("scenarios/pitch_step.toml"),
        &["controller.kind=se3", "vehicle.actuation=wrench", "trajectory.test.amplitude=2"].map(|x| x.parse().unwrap()),
    )
    .unwrap();
    let (kr, kw) = (s.controller.se3.k_r.y, s.controller.se3.k_omega.y);
    let disc = (kw * kw - 4.0 * kr).sqrt();
    let (r1, r2) = ((-kw + disc) / 2.0, (-kw - disc) / 2.0);
    let target = 2f64.to_radians();
    let start = s.trajectory.test.start;
    let mut worst: f64 = 0.0;
    for rec in trace(&s).iter().filter(|r| r.t > start) {
        let t = rec.t - start;
        let expected = target * (1.0 + (r2 * (r1 * t).exp() - r1 * (r2 * t).exp()) / (r1 - r2));
        worst = worst.max((rec.attitude.y - expected).abs());
    }
    // The hold and the step's first sample cost about h of time: 1 % of the step bounds it.
    assert!(worst < 0.01 * target, "largest departure {worst} rad from the closed form");
}

/// The hover with no disturbance, started at rest tilted by `degrees` about `axis`, with `extra`.
fn tilted_start(axis: DVec3, degrees: f64, extra: &[&str]) -> Scenario {
    let q = DQuat::from_axis_angle(axis.normalize(), degrees.to_radians());
    let (psi, theta, phi) = q.to_euler(glam::EulerRot::ZYX);
    let start = format!("vehicle.initial_attitude=[{phi}, {theta}, {psi}]");
    hover(&[&["controller.kind=se3", &start, "sim.duration=15"][..], extra].concat())
}

const AXES: [DVec3; 5] =
    [DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0), DVec3::new(1.0, -1.0, 1.0), DVec3::new(0.3, 0.0, 1.0)];

/// The attitude loop alone (an attitude test: R_d level at a 10° heading) comes back from rest at any
/// attitude up to 179° away, about several axes: the almost-global convergence of Lee et al.'s attitude
/// controller (from every attitude but the half turns, a set of measure zero, where e_R = 0).
#[test]
fn the_attitude_loop_converges_from_a_grid_of_attitudes_up_to_a_half_turn() {
    // No position loop: the vehicle falls while it rights itself, and may end far below its start.
    let test = [
        "trajectory.test.kind=step",
        "trajectory.test.axis=yaw",
        "trajectory.test.amplitude=10",
        "trajectory.test.start=0",
        "sim.divergence.max_position_error=1e6",
    ];
    let target = DQuat::from_rotation_z(10f64.to_radians());
    for axis in AXES {
        for degrees in [45.0, 120.0, 170.0, 179.0] {
            let last = *trace(&tilted_start(axis, degrees, &test)).last().unwrap();
            // On the quaternion: the recorded roll may have gone a whole turn.
            let angle = last.state.attitude.angle_between(target);
            assert!(angle < 1e-6, "{degrees}° about {axis}: {angle} rad from R_d at the end");
        }
    }
}

/// With the position loop, Lee et al. prove exponential stability for an initial attitude error under 90°
/// (Ψ < 1): from such tilts about several axes the vehicle comes back level to its setpoint.
#[test]
fn the_position_loop_converges_from_tilts_under_a_quarter_turn() {
    for axis in AXES {
        for degrees in [30.0, 60.0, 85.0] {
            let last = *trace(&tilted_start(axis, degrees, &[])).last().unwrap();
            let angle = last.state.attitude.angle_between(DQuat::IDENTITY);
            assert!(angle < 1e-6, "{degrees}° about {axis}: {angle} rad from level at the end");
            assert!(
                (last.state.position - DVec3::Z).length() < 1e-4,
                "{degrees}° about {axis}: at {}",
                last.state.position
            );
        }
    }
}

/// `tilt_recovery`: a 120° roll 20 m up on rotors that cannot reverse. The Euler-angle laws hit the ground;
/// se3 rights the vehicle and ends on its setpoint.
#[test]
fn se3_survives_the_upset_that_the_euler_laws_do_not() {
    let s = Scenario::load(&root().join("scenarios/tilt_recovery.toml"), &[]).unwrap();
    let m = Simulation::with_controller(&s, ControllerKind::Se3).run(&mut ());
    assert!(!m.diverged, "se3 diverged");
    let mut s = s;
    s.controller.kind = ControllerKind::Se3;
    let last = *trace(&s).last().unwrap();
    assert!((last.state.position - DVec3::new(0.0, 0.0, 20.0)).length() < 1e-3, "ends at {}", last.state.position);
    for kind in [ControllerKind::SmcIeso, ControllerKind::Pid] {
        assert!(Simulation::with_controller(&s, kind).run(&mut ()).diverged, "{kind} survived");
    }
}

/// About hover the law is a PD on each axis: its loop model is the PD's, crossover and phase margin by
/// closed form as for the sliding-mode loop inside its boundary layer.
#[test]
fn the_loop_model_of_se3_is_its_pd_linearisation() {
    let s = paper_with(&["controller.kind=se3"]);
    for (which, axis, kp, kd) in [
        (quadsim::control::Loop::Attitude, 0, s.controller.se3.k_r.x, s.controller.se3.k_omega.x),
        (quadsim::control::Loop::Position, 2, s.controller.se3.k_x.z, s.controller.se3.k_v.z),
    ] {
        let m = quadsim::analysis::margins::LoopModel::new(&s, which, axis).unwrap().margins();
        let wc = ((kd * kd + (kd.powi(4) + 4.0 * kp * kp).sqrt()) / 2.0).sqrt();
        let pm = (kd * wc / kp).atan().to_degrees() - (wc * s.sim.dt / 2.0).to_degrees();
        let found = m.gain_crossover_hz.unwrap() * std::f64::consts::TAU;
        assert!((found - wc).abs() < 0.01 * wc, "{which:?}: crossover {found} vs {wc}");
        assert!((m.phase_margin_deg.unwrap() - pm).abs() < 0.3, "{which:?}: {:?} vs {pm}", m.phase_margin_deg);
    }
}

/// The keys that cannot act on se3 (a sliding-mode gain, a PID gain, the command filter) and se3's own
/// keys on another controller are named as such.
#[test]
fn keys_that_cannot_act_on_se3_are_named() {
    let se3 = ControllerKind::Se3;
    assert!(se3.ignores("controller.position.c[0]").is_some());
    assert!(se3.ignores("controller.pid.attitude.kp[1]").is_some());
    assert!(se3.ignores("controller.command_filter.natural_frequency").is_some());
    assert!(se3.ignores("controller.se3.k_r[0]").is_none());
    assert!(se3.ignores("controller.max_tilt_deg").is_none());
    assert!(ControllerKind::SmcIeso.ignores("controller.se3.k_x[2]").is_some());
}

/// Hovering against a steady 1 N push on x (ideal wrench): se3, a PD about hover, settles where its position
/// gain holds the push, e_x = F/(m k_x); se3-eso cancels the observed force and settles on the setpoint.
#[test]
fn a_steady_force_leaves_the_pds_offset_and_se3_eso_cancels_it() {
    let push = [
        "disturbance.force.amplitude=[1, 0, 0]",
        "disturbance.force.frequency=[0, 0, 0]",
        "disturbance.force.phase=[1.5707963267948966, 0, 0]",
        "sim.duration=10",
    ];
    let s = hover(&[&push[..], &["controller.kind=se3"]].concat());
    let offset = 1.0 / (s.vehicle.params.mass * s.controller.se3.k_x.x);
    let last = *trace(&s).last().unwrap();
    assert_close(last.state.position.x, offset, 1e-9, "se3's offset");
    assert_close(last.state.position.z, 1.0, 1e-9, "se3's height");
    let s = hover(&[&push[..], &["controller.kind=se3-eso"]].concat());
    let last = *trace(&s).last().unwrap();
    assert!((last.state.position - DVec3::Z).length() < 1e-9, "se3-eso ends at {}", last.state.position);
}

/// The body-rate observer's error (Ω − Ω̂, D − D̂) evolves as the matrix [[1 − 2 h ω0, h], [−h ω0², 1]] per
/// step (a double eigenvalue at 1 − h ω0): checked against that matrix's powers for a body under a steady
/// disturbance, its rate measured exactly.
#[test]
fn the_rate_observers_error_is_its_double_pole() {
    use quadsim::control::geometric::RateObserver;
    let (h, omega0, disturbance) = (0.001, 60.0, DVec3::new(2.0, -1.0, 0.5));
    let mut o = RateObserver::new(omega0, DVec3::ZERO);
    let (mut rate, a) = (DVec3::ZERO, DVec3::new(0.3, 0.0, -0.2));
    // The error's propagation matrix, applied k times to (0, D).
    let step = |(e, d): (f64, f64)| ((1.0 - 2.0 * h * omega0) * e + h * d, -h * omega0 * omega0 * e + d);
    let mut expected = [(0.0, 2.0), (0.0, -1.0), (0.0, 0.5)];
    for _ in 0..200 {
        o.update(h, rate, a);
        rate += h * (a + disturbance);
        expected = expected.map(step);
        for axis in 0..3 {
            assert_close(rate[axis] - o.rate[axis], expected[axis].0, 1e-12, "rate error");
            assert_close(disturbance[axis] - o.disturbance[axis], expected[axis].1, 1e-12, "disturbance error");
        }
    }
    // 0.2 s at ω0 = 60 rad/s: the estimate has converged to a part in 10⁴.
    assert!((o.disturbance - disturbance).length() < 1e-4 * disturbance.length());
}

/// se3-eso's pitch loop in the loop model (the PD less the body-rate observer's D̂, the observer fed the
/// torque in effect) against the flight. A control latency delays what the observer is fed as well as the
/// plant, so the latency the loop tolerates is not the delay margin at the plant input: it is the latency at
/// which the model, the latency in both places, loses its margins (found by bisection, 32 ms here). The
/// margins' verdict assumes an open loop with no unstable poles but its integrators, which the observer's
/// own delayed loop breaks: it is conservative here, the flight holding to about 50 ms. On the ideal wrench
/// 0.8 × the model's latency settles, and twice it blows up.
#[test]
fn se3_esos_pitch_loop_settles_below_its_critical_latency_and_not_at_twice_it() {
    use quadsim::analysis::margins::LoopModel;
    use quadsim::control::Loop;
    let base = Scenario::load(
        &root().join("scenarios/pitch_step.toml"),
        &["controller.kind=se3-eso", "vehicle.actuation=wrench", "trajectory.test.amplitude=0.2"]
            .map(|x| x.parse().unwrap()),
    )
    .unwrap();
    let with_latency = |latency: f64| base.with_overrides(&[format!("sim.control_latency={latency}")]).unwrap();
    let stable = |latency: f64| LoopModel::new(&with_latency(latency), Loop::Attitude, 1).unwrap().margins().stable;
    let dt = base.sim.dt;
    // The model's latency counts whole simulation steps: bisect on them.
    let (mut lo, mut hi) = (0usize, 200usize);
    assert!(stable(0.0) && !stable(hi as f64 * dt), "the model loses stability within 0.2 s of latency");
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if stable(mid as f64 * dt) { lo = mid } else { hi = mid }
    }
    let critical = hi as f64 * dt;
    let (below, above) = ((0.8 * critical / dt).floor() * dt, (2.0 * critical / dt).ceil() * dt);
    let fly = |latency: f64| pitch_error_after(&with_latency(latency), 3.5);
    let (diverged, late) = fly(below);
    assert!(!diverged && late < 1e-4, "{below} s of latency (critical {critical} s): the loop settles, {late} rad");
    let (diverged, late) = fly(above);
    assert!(diverged || late > 0.01, "{above} s of latency (critical {critical} s): the loop blows up, {late} rad");
}
