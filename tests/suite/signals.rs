//! Test signals (`[trajectory.test]`) and step metrics: the signals' derivatives against finite
//! differences, the step metrics against the closed forms of first- and second-order responses, and a
//! pitch step flown on the attitude loop inside its boundary layer against that loop's closed form.

use quadsim::metrics::step_response::StepWatch;
use quadsim::world::signal::{SignalAxis, SignalKind, TestSignal};
use quadsim::{Scenario, Simulation};

fn signal(kind: SignalKind, axis: SignalAxis) -> TestSignal {
    TestSignal { kind, axis, amplitude: 0.4, start: 1.0, duration: 2.0, start_frequency: 0.5, stop_frequency: 6.0 }
}

/// Central differences of `f` at `t`: (first, second) derivative.
fn differences(f: impl Fn(f64) -> f64, t: f64, h: f64) -> (f64, f64) {
    ((f(t + h) - f(t - h)) / (2.0 * h), (f(t + h) - 2.0 * f(t) + f(t - h)) / (h * h))
}

#[test]
fn a_chirps_derivatives_are_the_finite_differences_of_its_value() {
    let s = signal(SignalKind::Chirp, SignalAxis::Y);
    for &t in &[1.05, 1.4, 2.0, 2.7, 2.95] {
        let v = s.at(t);
        let (d1, d2) = differences(|t| s.at(t).value, t, 1e-4);
        assert!((v.rate - d1).abs() < 1e-5 * (1.0 + v.rate.abs()), "t = {t}: {} vs {d1}", v.rate);
        let (dd1, _) = differences(|t| s.at(t).rate, t, 1e-4);
        assert!((v.acceleration - dd1).abs() < 1e-4 * (1.0 + v.acceleration.abs()), "t = {t}");
        assert!((v.acceleration - d2).abs() < 1e-2 * (1.0 + v.acceleration.abs()), "t = {t}");
    }
    // Between the tapers the amplitude is A at the sweep's instantaneous frequency f0 + (f1 − f0) τ/T.
    let a = s.amplitude;
    for t in [1.3, 2.0, 2.7] {
        let v = s.at(t);
        let w = std::f64::consts::TAU * (0.5 + 5.5 * (t - 1.0) / 2.0);
        assert!((v.value.hypot(v.rate / w) - a).abs() < 1e-12, "t = {t}");
    }
    // The tapers take the value and the rate to zero at both ends: no jump into or out of the sweep.
    for t in [1.0, 3.0] {
        let (v, near) = (s.at(t), s.at(t + if t < 2.0 { 1e-4 } else { -1e-4 }));
        assert!(v.value.abs() < 1e-12 && v.rate.abs() < 1e-9, "t = {t}: {v:?}");
        assert!(near.value.abs() < 1e-6 && near.rate.abs() < 1e-2, "t = {t}: {near:?}");
    }
    assert_eq!(s.at(0.99).value, 0.0);
    assert_eq!(s.at(3.01).value, 0.0);
}

#[test]
fn a_step_and_a_doublet_have_their_shapes_and_no_feed_forward() {
    let step = signal(SignalKind::Step, SignalAxis::Z);
    assert_eq!(step.at(0.999).value, 0.0);
    assert_eq!((step.at(1.0).value, step.at(50.0).value), (0.4, 0.4));
    let doublet = signal(SignalKind::Doublet, SignalAxis::Pitch);
    let a = 0.4f64.to_radians();
    let values: Vec<f64> = [0.9, 1.0, 1.99, 2.0, 2.99, 3.0].iter().map(|&t| doublet.at(t).value).collect();
    assert_eq!(values, vec![0.0, a, a, -a, -a, 0.0]);
    for t in [1.0, 2.5] {
        assert_eq!((doublet.at(t).rate, doublet.at(t).acceleration, step.at(t).rate), (0.0, 0.0, 0.0));
    }
}

#[test]
fn a_position_test_moves_the_reference_path_on_its_axis_only() {
    let mut params = Scenario::paper().trajectory;
    let base = params;
    params.test = signal(SignalKind::Chirp, SignalAxis::X);
    for t in [0.5, 1.3, 2.2, 4.0] {
        let (with, without) = (params.reference(t), base.reference(t));
        let v = params.test.at(t);
        assert!((with.position.x - without.position.x - v.value).abs() < 1e-12);
        assert!((with.velocity.x - without.velocity.x - v.rate).abs() < 1e-12);
        assert!((with.acceleration.x - without.acceleration.x - v.acceleration).abs() < 1e-12);
        assert_eq!((with.position.y, with.position.z, with.yaw), (without.position.y, without.position.z, without.yaw));
        assert_eq!(with.tilt, None);
    }
    params.test = signal(SignalKind::Step, SignalAxis::Roll);
    assert_eq!(params.reference(0.5).tilt, Some(glam::DVec2::ZERO));
    assert_eq!(params.reference(1.5).tilt, Some(glam::DVec2::new(0.4f64.to_radians(), 0.0)));
    params.test = signal(SignalKind::Step, SignalAxis::Yaw);
    assert!((params.reference(1.5).yaw - base.reference(1.5).yaw - 0.4f64.to_radians()).abs() < 1e-12);
}

/// The step metrics of the response `y(τ)` (τ from the step, normalised: 0 before, 1 the target) sampled
/// every `dt` over a window of `window` seconds after a step of `a` from `r0` at t0 = 2 s.
fn watched(y: impl Fn(f64) -> f64, dt: f64, window: f64) -> quadsim::metrics::step_response::StepMetrics {
    let (t0, a, r0) = (2.0, -0.3, 1.5);
    let s = TestSignal {
        kind: SignalKind::Step,
        axis: SignalAxis::Z,
        amplitude: a,
        start: t0,
        duration: window,
        ..TestSignal::default()
    };
    let mut watch = StepWatch::new(&s).unwrap();
    let n = (window / dt).round() as usize;
    for k in 0..=n {
        let tau = k as f64 * dt;
        watch.sample(t0 + tau, r0 + a, r0 + a * y(tau), [10.0 + tau, 0.0, -tau, 0.5]);
    }
    watch.finish(dt).unwrap()
}

/// The time in [lo, hi] where the increasing-through-`level` function `f` crosses it (bisection).
fn crossing(f: &impl Fn(f64) -> f64, level: f64, mut lo: f64, mut hi: f64) -> f64 {
    assert!((f(lo) - level) * (f(hi) - level) <= 0.0, "no crossing of {level} in [{lo}, {hi}]");
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if (f(lo) - level) * (f(mid) - level) <= 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

#[test]
fn the_step_metrics_of_a_first_order_response_are_its_closed_forms() {
    let (tau, dt, window) = (0.4, 1e-4, 4.0);
    let m = watched(|t| 1.0 - (-t / tau).exp(), dt, window);
    // 10 % at τ ln(10/9), 90 % at τ ln 10: rise τ ln 9; within 2 % from τ ln 50.
    assert!((m.rise_time_s.unwrap() - tau * 9f64.ln()).abs() <= 2.0 * dt, "{m:?}");
    assert!((m.settling_time_s.unwrap() - tau * 50f64.ln()).abs() <= 2.0 * dt, "{m:?}");
    assert_eq!(m.overshoot_pct, 0.0);
    // The mean of e^(−t/τ) over the last 10 % of the window, in closed form.
    let (a, b) = (0.9 * window, window);
    let mean = tau * ((-a / tau).exp() - (-b / tau).exp()) / (b - a);
    let sse = m.steady_state_error_pct.unwrap();
    assert!((sse - 100.0 * mean).abs() < 1e-3 * 100.0 * mean, "{m:?} vs {}", 100.0 * mean);
    assert_eq!((m.peak_thrust_n, m.peak_torque_nm), (10.0 + window, [0.0, window, 0.5]));
}

#[test]
fn the_step_metrics_of_an_underdamped_second_order_loop_are_its_closed_forms() {
    let (zeta, wn, dt, window) = (0.3f64, 12.0f64, 1e-4, 3.0);
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let y =
        |t: f64| 1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin());
    let m = watched(y, dt, window);
    let overshoot = 100.0 * (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    assert!((m.overshoot_pct - overshoot).abs() < 1e-4, "{} vs {overshoot}", m.overshoot_pct);
    // Rise: the first crossings of 0.1 and 0.9, before the first peak at π/ωd.
    let peak = std::f64::consts::PI / wd;
    let rise = crossing(&y, 0.9, 0.0, peak) - crossing(&y, 0.1, 0.0, peak);
    assert!((m.rise_time_s.unwrap() - rise).abs() <= 2.0 * dt, "{:?} vs {rise}", m.rise_time_s);
    // Settling: the last time |y − 1| = 2 %, found from the end of the window on the closed form.
    let outside = |t: f64| (y(t) - 1.0).abs() - 0.02;
    let mut t = window;
    while outside(t) <= 0.0 {
        t -= 1e-3;
    }
    let last = crossing(&|t| -outside(t), 0.0, t, t + 1e-3);
    assert!((m.settling_time_s.unwrap() - last).abs() <= 2.0 * dt, "{:?} vs {last}", m.settling_time_s);
    assert!(m.steady_state_error_pct.unwrap().abs() < 0.01);
}

#[test]
fn a_step_that_never_settles_or_rises_says_so() {
    let m = watched(|t| 0.5 * (1.0 - (-t).exp()), 1e-3, 2.0);
    assert_eq!((m.rise_time_s, m.settling_time_s), (None, None));
    assert!((m.steady_state_error_pct.unwrap() - 100.0 * (1.0 - 0.5 * (1.0 - (-1.9f64).exp()))).abs() < 1.0);
}

/// A pitch step small enough to stay inside the boundary layer (|s| = c A < Φ), with zero command
/// derivatives and no observer: the loop is ë + (c + k_s/Φ) ė + (c k_s/Φ) e = 0 from e = −A, ė = 0, so
/// θ(τ) = A (1 − (λ2 e^(−λ1 τ) − λ1 e^(−λ2 τ))/(λ2 − λ1)) with λ1 = c, λ2 = k_s/Φ.
#[test]
fn a_pitch_step_inside_the_boundary_layer_follows_the_loops_closed_form() {
    let scenario = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[])
        .unwrap()
        .with_overrides(&[
            "controller.kind=smc".into(),
            "controller.command_derivatives=none".into(),
            "trajectory.test.amplitude=0.5".into(),
            "trajectory.test.duration=1.5".into(),
            "sim.duration=2.6".into(),
        ])
        .unwrap();
    let gains = scenario.controller.attitude;
    let (l1, l2) = (gains.c[1], gains.k_s[1] / scenario.controller.boundary_layer);
    assert!(gains.c[1] * 0.5f64.to_radians() < scenario.controller.boundary_layer, "the step leaves the layer");
    let y = |t: f64| 1.0 - (l2 * (-l1 * t).exp() - l1 * (-l2 * t).exp()) / (l2 - l1);
    let m = Simulation::new(&scenario).run(&mut ());
    let dt = scenario.sim.dt;
    let rise = crossing(&y, 0.9, 0.0, 1.5) - crossing(&y, 0.1, 0.0, 1.5);
    let settling = crossing(&y, 0.98, 0.0, 1.5);
    assert_eq!(m.step_axis.as_deref(), Some("pitch"));
    // The control holds each command for a step: the response lags the continuous loop by about dt.
    assert!((m.step_rise_time_s.unwrap() - rise).abs() <= 2.0 * dt, "{:?} vs {rise}", m.step_rise_time_s);
    assert!(
        (m.step_settling_time_s.unwrap() - settling).abs() <= 3.0 * dt,
        "{:?} vs {settling}",
        m.step_settling_time_s
    );
    assert!(m.step_overshoot_pct.unwrap() < 0.05, "an overdamped loop overshot {:?} %", m.step_overshoot_pct);
    assert!(m.step_steady_state_error_pct.unwrap().abs() < 0.05);
    // The pitch torque's peak is the first step's: I_y (k_s/Φ) c A.
    let peak = scenario.model_params().inertia.y * l2 * l1 * 0.5f64.to_radians();
    assert!((m.step_peak_torque_nm.unwrap()[1] - peak).abs() < 1e-6 * peak, "{:?} vs {peak}", m.step_peak_torque_nm);
    // The position loop is off: no roll or yaw torque, and the run's other metrics exist as ever.
    assert!(m.step_peak_torque_nm.unwrap()[0] < 1e-9 && m.step_peak_torque_nm.unwrap()[2] < 1e-9);
}

#[test]
fn an_altitude_step_is_flown_by_the_whole_cascade_and_a_run_without_a_step_has_no_step_metrics() {
    let scenario = Scenario::load(std::path::Path::new("scenarios/altitude_step.toml"), &[]).unwrap();
    let m = Simulation::new(&scenario).run(&mut ());
    assert_eq!(m.step_axis.as_deref(), Some("z"));
    assert!(m.step_settling_time_s.unwrap() < 8.0 && m.step_steady_state_error_pct.unwrap().abs() < 2.0, "{m:?}");
    // The thrust peaks above hover while it climbs.
    assert!(m.step_peak_thrust_n.unwrap() > scenario.vehicle.params.mass * scenario.vehicle.params.gravity);
    let plain = Simulation::new(&Scenario::paper().with_overrides(&["sim.duration=1".into()]).unwrap()).run(&mut ());
    assert_eq!((&plain.step_axis, plain.step_rise_time_s, plain.step_peak_torque_nm), (&None, None, None));
    let json = serde_json::to_value(&plain).unwrap();
    assert!(json["step_overshoot_pct"].is_null());
    assert!(plain.rows().iter().all(|r| !r.metric.key.starts_with("step_")));
    assert!(m.rows().iter().any(|r| r.metric.key == "step_overshoot_pct"));
}

#[test]
fn bad_test_signals_name_the_key_and_the_range() {
    let base = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[]).unwrap();
    let message = base.with_overrides(&["trajectory.test.amplitude=75".into()]).unwrap_err().to_string();
    assert!(
        message.contains("trajectory.test.amplitude") && message.contains("[-60, 60]") && message.contains("deg"),
        "{message}"
    );
    let message = base
        .with_overrides(&["trajectory.test.kind=chirp".into(), "trajectory.test.stop_frequency=800".into()])
        .unwrap_err()
        .to_string();
    assert!(message.contains("trajectory.test.stop_frequency") && message.contains("Hz"), "{message}");
    let message = base.with_overrides(&["trajectory.test.axis=elevator".into()]).unwrap_err().to_string();
    assert!(message.contains("roll") && message.contains("pitch"), "{message}");
    let message = base.with_overrides(&["trajectory.test.duration=0".into()]).unwrap_err().to_string();
    assert!(message.contains("trajectory.test.duration"), "{message}");
}

/// The step's reference is the test's, not the controller's last command: with a control period of two steps
/// and a step between two control instants, the metrics are those of the step a step later, not of a
/// response that seemed to start at its target.
#[test]
fn a_step_between_control_instants_is_measured_from_its_own_reference() {
    let base = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[]).unwrap();
    let fly = |start: &str| {
        let s =
            base.with_overrides(&["sim.control_dt=0.002".into(), format!("trajectory.test.start={start}")]).unwrap();
        Simulation::new(&s).run(&mut ())
    };
    let (on, between) = (fly("1.0"), fly("1.001"));
    assert!(between.step_rise_time_s.unwrap() > 0.02, "{between:?}");
    assert!((between.step_overshoot_pct.unwrap() - on.step_overshoot_pct.unwrap()).abs() < 1.0);
    assert!((between.step_rise_time_s.unwrap() - on.step_rise_time_s.unwrap()).abs() <= 0.002);
}

#[test]
fn a_window_the_run_does_not_reach_has_no_steady_state_and_says_so() {
    let s = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[])
        .unwrap()
        .with_overrides(&["sim.duration=2".into()])
        .unwrap();
    assert!(s.warnings().iter().any(|w| w.contains("after the run")), "{:?}", s.warnings());
    let m = Simulation::new(&s).run(&mut ());
    assert_eq!((m.step_steady_state_error_pct, m.step_settling_time_s), (None, None));
    assert!(m.step_rise_time_s.is_some(), "what the run saw is still measured");
    let zero =
        Scenario::paper().with_overrides(&["trajectory.test.kind=step".into(), "trajectory.test.amplitude=0".into()]);
    assert!(zero.unwrap_err().to_string().contains("needs an amplitude"));
    let clamped = Scenario::paper().with_overrides(&[
        "trajectory.test.kind=step".into(),
        "trajectory.test.axis=roll".into(),
        "trajectory.test.amplitude=30".into(),
        "controller.max_tilt_deg=20".into(),
    ]);
    assert!(clamped.unwrap_err().to_string().contains("controller.max_tilt_deg"));
}
