//! The choices the paper leaves open and the configuration that reproduces its attitude errors: per-loop
//! switching, the three ways of obtaining the command derivatives, and the mechanism behind
//! `scenarios/paper_like.toml` (checked as a mechanism, not against Table 4's numbers).

use glam::DVec3;
use quadsim::control::ControlOutput;
use quadsim::model::State;
use quadsim::sim::StepSink;
use quadsim::sim::measurement::Measurement;
use quadsim::{Scenario, Simulation, StepRecord};

use crate::common::{paper_with, root};

/// Every step of a run.
#[derive(Default)]
struct Steps(Vec<StepRecord>);

impl StepSink for Steps {
    fn record(&mut self, r: &StepRecord) {
        self.0.push(*r);
    }
}

fn steps(s: &Scenario) -> Vec<StepRecord> {
    let mut sink = Steps::default();
    Simulation::new(s).run(&mut sink);
    sink.0
}

fn metrics_json(s: &Scenario) -> serde_json::Value {
    let mut m = serde_json::to_value(crate::common::run(s)).unwrap();
    m.as_object_mut().unwrap().remove("wall_time_s");
    m
}

#[test]
fn the_shorthand_sets_both_loops() {
    let shorthand = paper_with(&["sim.duration=5", "controller.switching=tanh", "controller.boundary_layer=0.05"]);
    let both = paper_with(&[
        "sim.duration=5",
        "controller.position.switching=tanh",
        "controller.attitude.switching=tanh",
        "controller.position.boundary_layer=0.05",
        "controller.attitude.boundary_layer=0.05",
    ]);
    assert_eq!(metrics_json(&shorthand), metrics_json(&both));
    assert_ne!(metrics_json(&shorthand), metrics_json(&paper_with(&["sim.duration=5"])), "and it changes the run");
}

/// The first command of a controller configured by `overrides`, for one state off the reference.
fn first_command(overrides: &[&str]) -> (ControlOutput, Scenario) {
    // A still reference keeps every surface small, inside the boundary layer.
    let s = paper_with(&[&["trajectory.kind=hover", "trajectory.yaw_amplitude=0"], overrides].concat());
    let model = s.model_params();
    let r = s.trajectory.reference(0.0);
    let x = State {
        position: r.position + DVec3::new(0.001, -0.002, 0.0005),
        velocity: r.velocity + DVec3::new(-0.001, 0.0005, 0.0),
        attitude: quadsim::model::quaternion::from_euler(DVec3::new(0.002, -0.001, 0.001)),
        body_rate: DVec3::new(0.004, -0.003, 0.002),
        rotor_speed: [0.0; quadsim::model::MAX_ROTORS],
    };
    let measured = Measurement::of_state(0.0, &x);
    let mut c = quadsim::control::build(&s.controller, &model, &s.vehicle.rotors, s.sim.dt, &measured);
    (c.command(&measured, &r), s)
}

#[test]
fn a_loops_own_switching_changes_that_loop_by_exactly_its_law() {
    let (base, s) = first_command(&[]);
    let phi = s.controller.boundary_layer;
    // The attitude loop alone switches with sign: the position loop's output is untouched, and each torque
    // moves by −I k_s (sign(s) − s/Φ), inside the boundary layer.
    let (att, _) = first_command(&["controller.attitude.switching=sign"]);
    assert_eq!(att.virtual_control, base.virtual_control);
    let sa = base.attitude_surface;
    assert!(sa.abs().max_element() < phi && sa.abs().min_element() > 0.0, "inside the layer: {sa:?}");
    for i in 0..3 {
        let expected = -s.vehicle.params.inertia[i] * s.controller.attitude.k_s[i] * (sa[i].signum() - sa[i] / phi);
        let moved = att.u[i + 1] - base.u[i + 1];
        assert!((moved - expected).abs() < 1e-12 * (1.0 + expected.abs()), "axis {i}: {moved} vs {expected}");
    }
    // The position loop alone: u_v moves by −k_s (sign(s) − s/Φ).
    let (pos, _) = first_command(&["controller.position.switching=sign"]);
    let sp = base.position_surface;
    for i in 0..3 {
        let expected = -s.controller.position.k_s[i] * (sp[i].signum() - sp[i] / phi);
        let moved = pos.virtual_control[i] - base.virtual_control[i];
        assert!((moved - expected).abs() < 1e-12, "axis {i}: {moved} vs {expected}");
    }
    // A loop's own boundary layer: twice as thick halves its linear reaching term.
    let (thick, _) = first_command(&["controller.attitude.boundary_layer=0.2"]);
    assert_eq!(thick.virtual_control, base.virtual_control);
    for i in 0..3 {
        let expected = s.vehicle.params.inertia[i] * s.controller.attitude.k_s[i] * (sa[i] / phi - sa[i] / (2.0 * phi));
        assert!((thick.u[i + 1] - base.u[i + 1] - expected).abs() < 1e-12, "axis {i}");
    }
}

#[test]
fn none_makes_the_command_derivatives_zero_and_leaves_yaw_alone() {
    let s = paper_with(&["sim.duration=3", "controller.command_derivatives=none"]);
    let records = steps(&s);
    for r in &records {
        let c = &r.control;
        assert_eq!([c.attitude_rate_desired.x, c.attitude_rate_desired.y], [0.0, 0.0], "t = {}", r.t);
        assert_eq!([c.attitude_accel_desired.x, c.attitude_accel_desired.y], [0.0, 0.0], "t = {}", r.t);
        assert_eq!(c.attitude_rate_desired.z, r.reference.yaw_rate, "yaw keeps the reference's derivative");
    }
    let filtered = steps(&paper_with(&["sim.duration=3"]));
    assert!(filtered.iter().any(|r| r.control.attitude_rate_desired.y.abs() > 0.01), "the filter's are not zero");
}

#[test]
fn difference_is_the_backward_difference_of_the_command_optionally_low_passed() {
    let h = 0.001;
    for tau in [0.0f64, 0.02] {
        let s = paper_with(&[
            "sim.duration=2",
            "controller.command_derivatives=difference",
            &format!("controller.command_filter.difference_time_constant={tau}"),
        ]);
        let r = steps(&s);
        let a = if tau > 0.0 { 1.0 - (-h / tau).exp() } else { 1.0 };
        // Recompute from the commands alone: raw differences, then the low-pass.
        let (mut rate, mut accel, mut raw_prev) = (0.0, 0.0, 0.0);
        for k in 1..r.len() {
            let raw = (r[k].control.attitude_desired.y - r[k - 1].control.attitude_desired.y) / h;
            let raw_accel = (raw - raw_prev) / h;
            rate += a * (raw - rate);
            accel += a * (raw_accel - accel);
            raw_prev = raw;
            let c = &r[k].control;
            assert!((c.attitude_rate_desired.y - rate).abs() <= 1e-9 * (1.0 + rate.abs()), "τ = {tau}, step {k}");
            assert!((c.attitude_accel_desired.y - accel).abs() <= 1e-6 * (1.0 + accel.abs()), "τ = {tau}, step {k}");
        }
    }
}

/// Sign changes per second of `f` over `records`.
fn switch_rate(records: &[StepRecord], f: impl Fn(&StepRecord) -> f64) -> f64 {
    let changes = records.windows(2).filter(|w| f(&w[0]).signum() != f(&w[1]).signum()).count();
    changes as f64 / (records.last().unwrap().t - records[0].t)
}

#[test]
fn paper_like_is_a_limit_cycle_between_the_sign_switched_position_loop_and_the_lagging_attitude_loop() {
    let file = root().join("scenarios/paper_like.toml");
    let whole = Scenario::load(&file, &[]).unwrap();
    assert!(whole.is_paper_experiment(), "the paper's experiment, only the controller's open choices differ");
    let s = whole.with_overrides(&["sim.duration=30".into()]).unwrap();
    let all = steps(&s);
    let after: Vec<StepRecord> = all.into_iter().filter(|r| r.t >= s.metrics.transient).collect();

    // s_x and s_y change sign a few times a second — a slow cycle, far from the 1 kHz control rate — while
    // s_z chatters at the control rate.
    let (sx, sy) =
        (switch_rate(&after, |r| r.control.position_surface.x), switch_rate(&after, |r| r.control.position_surface.y));
    let sz = switch_rate(&after, |r| r.control.position_surface.z);
    for rate in [sx, sy] {
        assert!((0.5..5.0).contains(&rate), "x/y switch {sx:.2} and {sy:.2} times a second");
    }
    assert!(sz > 500.0, "z switches {sz:.0} times a second");

    // Each x/y switch steps the tilt command by about 2 k_s m/u1 ≈ 2 k_s/g (the sign term flips by 2 k_s).
    let expected = (2.0 * s.controller.position.k_s.x / s.vehicle.params.gravity).to_degrees();
    let mut jumps: Vec<f64> = after
        .windows(2)
        .filter(|w| {
            w[0].control.position_surface.x.signum() != w[1].control.position_surface.x.signum()
                || w[0].control.position_surface.y.signum() != w[1].control.position_surface.y.signum()
        })
        .map(|w| {
            let d = w[1].control.attitude_desired - w[0].control.attitude_desired;
            d.x.hypot(d.y).to_degrees()
        })
        .collect();
    jumps.sort_by(f64::total_cmp);
    let median = jumps[jumps.len() / 2];
    assert!((median - expected).abs() < 0.25 * expected, "median jump {median:.2}° against 2 k_s/g = {expected:.2}°");

    // The error is the slow lag behind those steps, not noise at the control rate: a 51-step moving average
    // of the roll error keeps most of its power.
    let e: Vec<f64> = after.iter().map(|r| r.attitude_error().x).collect();
    let slow: Vec<f64> = (0..e.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(25), (i + 26).min(e.len()));
            e[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let power = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
    assert!(power(&slow) > 0.8 * power(&e), "slow share {:.2}", power(&slow) / power(&e));

    // The cycle is between the loops: it persists without any disturbance, and a filter that feeds the
    // command's derivatives forward shrinks the error it leaves.
    let quiet = Scenario::load(
        &file,
        &[
            "sim.duration=30".parse().unwrap(),
            "disturbance.force.amplitude=0".parse().unwrap(),
            "disturbance.torque.amplitude=0".parse().unwrap(),
        ],
    )
    .unwrap();
    let quiet_after: Vec<StepRecord> = steps(&quiet).into_iter().filter(|r| r.t >= s.metrics.transient).collect();
    assert!(switch_rate(&quiet_after, |r| r.control.position_surface.x) > 0.5, "no disturbance, same cycle");
    let rmse = |s: &Scenario| crate::common::run(s).attitude_rmse_after_transient_deg[0];
    let with_filter = s.with_overrides(&["controller.command_derivatives=filter".into()]).unwrap();
    assert!(rmse(&with_filter) < 0.8 * rmse(&s), "{} vs {}", rmse(&with_filter), rmse(&s));
}
