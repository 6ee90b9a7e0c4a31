//! Numbers that were wrong, each pinned by the test that found it: an audit of the estimators against a
//! complementary filter and a Kalman filter fed exact data, and a trial of the commands as a new user would
//! make it. Each test opens with what was wrong and what it measured then.

use glam::{DQuat, DVec3};
use quadsim::estimator::{
    AttitudeFilterParams, Belief, Estimator, EstimatorKind, EstimatorParams, FixKind, SensorTimes,
};
use quadsim::model::euler::wrap_angle;
use quadsim::{ControllerKind, Scenario, Simulation};

use crate::common::{paper_with, root, run};

/// ψ = atan2(R21, R11) of a unit quaternion, written out here.
fn yaw_of(q: DQuat) -> f64 {
    (2.0 * (q.x * q.y + q.w * q.z)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z))
}

/// The fusion estimator with attitude `gains` for a 1 kHz gyro, an accelerometer every `accel_period` and a
/// heading every `heading_period` seconds, started at `start`.
fn fusion_with(gains: AttitudeFilterParams, (accel_period, heading_period): (f64, f64), start: Belief) -> Estimator {
    let params = EstimatorParams { kind: EstimatorKind::Fusion, attitude: gains, ..Default::default() };
    let times = SensorTimes {
        gyro_period: 0.001,
        accel_period,
        heading_period,
        fix_sigma: (DVec3::splat(0.01), DVec3::splat(0.1)),
        max_latency: 0.0,
        velocity_source: false,
    };
    Estimator::new(&params, &times, 9.81, &start)
}

/// [`fusion_with`] the default gains and a heading at the gyro's rate.
fn fusion(accel_period: f64, start: Belief) -> Estimator {
    fusion_with(AttitudeFilterParams::default(), (accel_period, 0.001), start)
}

fn still(attitude: DQuat, body_rate: DVec3) -> Belief {
    Belief { position: DVec3::ZERO, velocity: DVec3::ZERO, attitude, body_rate }
}

/// A level vehicle yawing at 1 rad/s with an exact gyro and an exact 10 Hz heading: a complementary filter
/// fed exact data has no error at any rate. The estimator kept the last heading fix and compared it with
/// the current estimate at every gyro step, so the belief's yaw lagged by about ψ̇ T_h / 2: −3.03° on
/// average at 10 Hz (−0.275° at 100 Hz).
#[test]
fn exact_heading_fixes_leave_no_yaw_lag() {
    for (rate, every) in [(10.0, 100), (100.0, 10)] {
        let mut e = fusion_with(AttitudeFilterParams::default(), (0.001, 1.0 / rate), still(DQuat::IDENTITY, DVec3::Z));
        let (mut sum, mut n) = (0.0, 0);
        for k in 0..=20_000 {
            let t = k as f64 * 0.001;
            if k > 0 {
                e.on_accel(t, DVec3::new(0.0, 0.0, 9.81));
            }
            if k % every == 0 {
                e.on_heading(wrap_angle(t));
            }
            e.on_gyro(DVec3::Z);
            if k >= 10_000 {
                sum += wrap_angle(yaw_of(e.belief().attitude) - t);
                n += 1;
            }
        }
        let mean = (sum / n as f64).to_degrees();
        assert!(mean.abs() < 1e-6, "{rate} Hz heading: mean yaw error {mean:.4}° (exact data: 0)");
    }
}

/// A correction held until its source's next sample must still decay an error as the continuous filter
/// does: a yaw error of 0.1 rad on a still vehicle with an exact 1 Hz heading and k_h = 5 /s shrinks by
/// e^{−k_h T_h} = e^{−5} per fix. Held with k_h itself it would be multiplied by 1 − k_h T_h = −4 per fix
/// and grow without bound.
#[test]
fn a_held_heading_correction_decays_at_its_gain_at_any_rate() {
    let gains = AttitudeFilterParams { ki: 0.0, heading_gain: 5.0, ..Default::default() };
    let mut e = fusion_with(gains, (0.001, 1.0), still(DQuat::from_rotation_z(0.1), DVec3::ZERO));
    let mut previous = 0.1;
    for k in 0..=4000 {
        let t = k as f64 * 0.001;
        if k > 0 {
            e.on_accel(t, DVec3::new(0.0, 0.0, 9.81));
        }
        if k % 1000 == 0 {
            e.on_heading(0.0);
        }
        e.on_gyro(DVec3::ZERO);
        // A fix's period is over once the gyro step of the next fix has integrated its last millisecond.
        if k > 0 && k % 1000 == 0 {
            let error = yaw_of(e.belief().attitude);
            let ratio = error / previous;
            assert!((ratio - (-5.0f64).exp()).abs() < 1e-9, "over the second before t = {} s: ratio {ratio}", k / 1000);
            previous = error;
        }
    }
}

/// A vehicle rolling back and forth (φ = 0.3 sin t, level otherwise, not accelerating) with an exact 1 kHz
/// gyro and an exact accelerometer sampled at 100 Hz: the accelerometer's vertical of the last sample was
/// compared with the estimate at every gyro step, so the estimate leaned towards where the vehicle had
/// been. Fed exact data, the tilt error stays at rounding level.
#[test]
fn a_slow_exact_accelerometer_leaves_no_tilt_error() {
    let roll = |t: f64| 0.3 * f64::sin(t);
    let attitude = |t: f64| DQuat::from_rotation_x(roll(t));
    let mut e = fusion(0.01, still(DQuat::IDENTITY, DVec3::new(0.3, 0.0, 0.0)));
    let mut worst: f64 = 0.0;
    for k in 0..=10_000 {
        let t = k as f64 * 0.001;
        if k > 0 && k % 10 == 0 {
            e.on_accel(t, attitude(t).inverse() * DVec3::new(0.0, 0.0, 9.81));
        }
        // The body rate of a pure roll is φ̇ about body x; the gyro's sample is exact.
        e.on_gyro(DVec3::new(0.3 * f64::cos(t), 0.0, 0.0));
        let error = (e.belief().attitude.inverse() * DVec3::Z).angle_between(attitude(t).inverse() * DVec3::Z);
        worst = worst.max(error);
    }
    // The gyro integration itself (the trapezoid on a rate that is not constant) is good to ~1e-9 rad.
    assert!(worst < 1e-6, "largest tilt error {:.3e}° with exact data", worst.to_degrees());
}

/// `scenarios/mocap_mems.toml` with only the accelerometer slowed: the belief stayed at the last Kalman
/// entry between accelerometer samples, a staircase the controller's observers differentiated. With a
/// 100 Hz accelerometer SMC-ESO's belief had 4.7 times the position error it has with 1 kHz (3.7 mm RMS
/// against 0.78 mm on x), and smc-ieso diverged at 3.3 s with a 500 Hz one. Carried forward between
/// samples, the belief is as good at 100 Hz as at 1 kHz, and smc-ieso flies at 500 Hz.
#[test]
fn a_slower_accelerometer_does_not_make_a_staircase_belief() {
    let mocap = |rate: f64, controller: &str| {
        let settings = [
            format!("sensors.accel.rate={rate}").parse().unwrap(),
            format!("controller.kind={controller}").parse().unwrap(),
            "sim.duration=20".parse().unwrap(),
            // The estimator's regression, on the ideal wrench: on real rotors these gains saturate and diverge.
            "vehicle.actuation=wrench".parse().unwrap(),
        ];
        run(&Scenario::load(&root().join("scenarios/mocap_mems.toml"), &settings).unwrap())
    };
    let m = mocap(500.0, "smc-ieso");
    assert!(!m.diverged, "accelerometer at 500 Hz: {}", m.status_line());
    let norm = |m: &quadsim::Metrics| {
        let p = m.belief_position_rmse_m.expect("an estimator");
        (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
    };
    let (fast, slow) = (norm(&mocap(1000.0, "smc-eso")), norm(&mocap(100.0, "smc-eso")));
    assert!(slow < 1.1 * fast, "belief position RMSE {slow} m at 100 Hz against {fast} m at 1 kHz");
}

/// Between two accelerometer samples the belief is the Kalman filter's estimate carried forward with the
/// last specific force: on a level vehicle accelerating at a constant 2 m/s² along x (exact gyro, exact
/// accelerometer at 100 Hz, no fixes; the attitude from the gyro alone, kp = 0, since an accelerating
/// vehicle's accelerometer is not the vertical), the belief at every 1 kHz control instant is the truth
/// ½ a t², not the value of the last sample (a staircase up to a t T = 0.2 m behind at t = 10 s).
#[test]
fn the_belief_is_carried_forward_between_accelerometer_samples() {
    let a = 2.0;
    let gains = AttitudeFilterParams { kp: 0.0, ki: 0.0, ..Default::default() };
    let mut e = fusion_with(gains, (0.01, 0.001), still(DQuat::IDENTITY, DVec3::ZERO));
    let mut worst: f64 = 0.0;
    for k in 0..=10_000 {
        let t = k as f64 * 0.001;
        if k > 0 && k % 10 == 0 {
            e.on_accel(t, DVec3::new(a, 0.0, 9.81));
        }
        e.on_gyro(DVec3::ZERO);
        if k >= 10 {
            let b = e.belief_at(t);
            worst = worst.max((b.position.x - 0.5 * a * t * t).abs()).max((b.velocity.x - a * t).abs());
        }
    }
    assert!(worst < 1e-9, "largest belief error between samples {worst:e}");
}

/// `scenarios/position_outage.toml`: when the fixes came back after the 3 s outage, the belief snapped
/// back, the step went into the IESO's innovation e_o and k·m·e_o made tens of newtons; smc-ieso diverged
/// at 33.3 s while the other four controllers finished. The estimator now publishes its reset and the
/// observers shift by it, so every controller flies the whole run.
#[test]
fn every_controller_flies_through_the_position_outage() {
    // The estimator's regression, on the ideal wrench: on real rotors the paper's gains saturate on these
    // sensors and diverge before the outage (issue of gains, not of the reset).
    let wrench = ["vehicle.actuation=wrench".parse().unwrap()];
    let scenario = Scenario::load(&root().join("scenarios/position_outage.toml"), &wrench).unwrap();
    for kind in ControllerKind::ALL.into_iter().filter(|k| k.is_feedback()) {
        let m = Simulation::with_controller(&scenario, kind).run(&mut ());
        assert!(!m.diverged, "{}", m.status_line());
    }
}

/// An estimator reset carries the belief's jump: a fix after an outage longer than
/// `estimator.reset_after` moves the belief, and the reset's delta is exactly that move, counted
/// once.
#[test]
fn a_fix_after_an_outage_is_a_reset_with_its_delta() {
    let mut e = fusion(0.001, still(DQuat::IDENTITY, DVec3::ZERO));
    let level = DVec3::new(0.0, 0.0, 9.81);
    // Fixes every 10 ms to t = 1 s, then none for 2 s, then one 0.3 m away.
    let mut before_gap = None;
    for k in 1..=3_000 {
        let t = k as f64 * 0.001;
        e.on_accel(t, level);
        e.on_gyro(DVec3::ZERO);
        if k % 10 == 0 && k <= 1_000 {
            e.on_fix(FixKind::Position, t, DVec3::ZERO);
            before_gap = Some(e.resets());
        }
    }
    let quiet = before_gap.unwrap();
    assert_eq!(quiet.count, 0, "fixes at their rate are no reset");
    let before = e.belief_at(3.0);
    e.on_fix(FixKind::Position, 3.0, DVec3::new(0.3, 0.0, 0.0));
    let after = e.belief_at(3.0);
    let reset = e.resets();
    assert_eq!(reset.count, 1);
    assert!((reset.position - (after.position - before.position)).length() < 1e-15, "{reset:?}");
    assert!((reset.velocity - (after.velocity - before.velocity)).length() < 1e-15, "{reset:?}");
    assert!(reset.position.x > 0.2, "the belief jumped {:?}", reset.position);
}

/// `--set vehicle.gravity=0` was accepted and then "DIVERGED at t = 0.000 s: the controller's command
/// became non-finite" (thrust min inf, max −inf): the cascade divides by g + u_vz. It is refused, with
/// the reason.
#[test]
fn zero_gravity_is_refused_with_the_reason() {
    for key in ["vehicle.gravity", "model.gravity"] {
        let err = Scenario::paper().with_overrides(&[format!("{key}=0")]).unwrap_err().to_string();
        assert!(err.contains(key) && err.contains("(0, 100]"), "{err}");
        assert!(err.contains("hover"), "the reason is missing: {err}");
    }
}

/// `--set sim.dt=0.05`: the cause said "position error reached 2617.8 m" (`altitude_step.toml`) while the
/// metrics' position max error was 53.84 m, because the step that diverged was never counted. It is now the
/// run's last record: the largest error in the metrics is the one the cause names.
#[test]
fn the_step_that_diverged_is_in_the_metrics() {
    // On the ideal wrench, where nothing bounds the thrust (on real rotors this step does not diverge).
    let settings = ["sim.dt=0.05".parse().unwrap(), "vehicle.actuation=wrench".parse().unwrap()];
    let m = run(&Scenario::load(&root().join("scenarios/altitude_step.toml"), &settings).unwrap());
    let cause = m.divergence_cause.clone().expect("it diverges");
    let reached: f64 = cause
        .split("position error reached ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no position error in the cause: {cause}"));
    let e = m.position_max_error_m;
    let largest = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
    // The per-axis maxima bound the last error's norm from above; the cause rounds to 0.1 m.
    assert!(largest >= reached - 0.05, "max error {e:?} (norm {largest}) against the cause's {reached} m");
    assert!(e.iter().any(|x| *x >= reached / 3f64.sqrt() - 0.05), "{e:?} vs {reached}");
}

/// `quadsim freqresp` on a hover in a 5 m/s mean wind with drag measured a relative d̂ error of 0.50 where
/// 0.014 was predicted, up to 1 Hz: it compared d̂ with the swept force alone, and the static drag load the
/// observer rightly estimates counted as error. Compared with all the observer must explain, the error is
/// the predicted one again (within 10 %, or the half-step floor of the sampled comparison).
#[test]
fn the_frequency_response_in_a_mean_wind_leaves_out_the_steady_drag() {
    use quadsim::analysis::Outputs;
    use quadsim::analysis::freqresp::{FreqRespStudy, freqresp};
    use quadsim::analysis::spec::GridAxis;
    let dir = tempfile::tempdir().unwrap();
    let base = paper_with(&[
        "wind.mean=[5, 0, 0]",
        "vehicle.drag.linear=[0.3, 0.3, 0.1]",
        "vehicle.drag.quadratic=[0.02, 0.02, 0.05]",
    ]);
    let study = FreqRespStudy {
        axis: 0,
        amplitude: 0.5,
        frequencies: GridAxis::parse("f=[0.2, 1.0]").unwrap(),
        controllers: vec![ControllerKind::SmcEso, ControllerKind::SmcIeso],
    };
    let (points, _) = freqresp(&base, &study, &Outputs::folder(dir.path().join("f"))).unwrap();
    for p in &points {
        let floor = std::f64::consts::TAU * p.frequency_hz * base.sim.dt / 2.0;
        let (a, b) = (p.estimation_gain.unwrap(), p.estimation_gain_predicted.unwrap());
        assert!(
            (a - b).abs() < 0.1 * b + floor,
            "{} at {} Hz: simulated {a} vs predicted {b}",
            p.controller,
            p.frequency_hz
        );
        if let (Some(a), Some(b)) = (p.compensated_estimation_gain, p.compensated_estimation_gain_predicted) {
            assert!(
                (a - b).abs() < 0.1 * b + floor,
                "compensated at {} Hz: simulated {a} vs predicted {b}",
                p.frequency_hz
            );
        }
    }
}

mod keys {
    use quadsim::Scenario;
    use quadsim::analysis::montecarlo::draws;
    use quadsim::analysis::spec::{Value, Variation, value_of};

    use crate::common::root;

    fn rotor_fault() -> Scenario {
        Scenario::load(&root().join("scenarios/rotor_fault.toml"), &[]).unwrap()
    }

    /// `--vary "faults.rotors[0].effectiveness=uniform(0.3,0.9)"` answered "did you mean
    /// `faults.rotors[i].effectiveness`?", which was then "not a scenario key": a list of tables' entries are
    /// addressed by index in `--set`, `--vary`, `--grid` and `--params`.
    #[test]
    fn entries_of_lists_of_tables_are_addressed_by_index() {
        let s = rotor_fault();
        assert_eq!(value_of(&s, "faults.rotors[0].effectiveness").unwrap(), Value::Scalar(0.7));
        let edited = s.with_overrides(&["faults.rotors[0].effectiveness=0.4".into()]).unwrap();
        assert_eq!(edited.faults.rotors[0].effectiveness, 0.4);
        assert_eq!(edited.faults.rotors.len(), 1);
        let v = Variation::parse("faults.rotors[0].effectiveness=uniform(0.3,0.9)").unwrap();
        for index in 0..20 {
            let d = draws(&s, std::slice::from_ref(&v), 7, index).unwrap();
            let x = d.keys[0].1.scalar();
            assert!((0.3..=0.9).contains(&x), "{x}");
        }
        // A component of a vector inside an entry, and an entry that does not exist.
        let paper = Scenario::paper()
            .with_overrides(&[
                "disturbance.force.gusts=[{start = 1.0, duration = 1.0, value = [1.0, 0.0, 0.0]}]".into(),
                "disturbance.force.gusts[0].value[1]=2.5".into(),
            ])
            .unwrap();
        assert_eq!(paper.disturbance.force.gusts[0].value.y, 2.5);
        let err = s.with_overrides(&["faults.rotors[3].effectiveness=0.5".into()]).unwrap_err().to_string();
        assert!(err.contains("faults.rotors") && err.contains("1 entr") && err.contains("[3]"), "{err}");
        // Two indices at the end select nothing (they gave the template's value).
        let err = value_of(&s, "controller.position.k_s[0][1]").unwrap_err().to_string();
        assert!(err.contains("two indices"), "{err}");
        let err = s.with_overrides(&["controller.position.k_s[0][1]=1".into()]).unwrap_err().to_string();
        assert!(err.contains("two indices"), "{err}");
        let err = s.with_overrides(&["faults.rotors[0].efectiveness=0.5".into()]).unwrap_err().to_string();
        assert!(err.contains("did you mean `faults.rotors[0].effectiveness`"), "{err}");
    }

    /// A distribution for a vector key drew one number for every component: `wind.mean=uniform(0,8)` gave
    /// [1.88, 1.88, 1.88], an 8 m/s upward wind at worst, and `±30%` on the inertia scaled every axis alike.
    /// Each component is drawn on its own: over 400 draws each component's mean and spread are the
    /// distribution's, and two components are uncorrelated.
    #[test]
    fn vector_keys_draw_each_component_independently() {
        let base = Scenario::paper();
        for (spec, mean, var) in [
            ("wind.mean=uniform(0,8)", 4.0, 64.0 / 12.0),
            ("vehicle.inertia=±30%", f64::NAN, f64::NAN),
            ("disturbance.force.amplitude=normal(1,0.5)", 1.0, 0.25),
        ] {
            let v = Variation::parse(spec).unwrap();
            let n = 400;
            let samples: Vec<Vec<f64>> = (0..n)
                .map(|i| match &draws(&base, std::slice::from_ref(&v), 11, i).unwrap().keys[0].1 {
                    Value::Vector(x) => x.clone(),
                    other => panic!("{spec}: {other:?}"),
                })
                .collect();
            // Relative draws are about the scenario's value: compare u = x / x0 − 1, uniform in ±0.3.
            let x0 = match value_of(&base, &v.key).unwrap() {
                Value::Vector(x) => x,
                _ => unreachable!(),
            };
            let (mean, var) = if mean.is_nan() { (0.0, 0.09 / 3.0) } else { (mean, var) };
            let u = |s: &[f64], i: usize| if spec.contains('%') { s[i] / x0[i] - 1.0 } else { s[i] };
            for axis in 0..3 {
                let m = samples.iter().map(|s| u(s, axis)).sum::<f64>() / n as f64;
                let s2 = samples.iter().map(|s| (u(s, axis) - m).powi(2)).sum::<f64>() / (n - 1) as f64;
                assert!((m - mean).abs() < 4.0 * (var / n as f64).sqrt(), "{spec}[{axis}]: mean {m}");
                assert!((s2 / var - 1.0).abs() < 0.3, "{spec}[{axis}]: variance {s2} vs {var}");
            }
            let cov = samples.iter().map(|s| (u(s, 0) - mean) * (u(s, 1) - mean)).sum::<f64>() / n as f64;
            // Equal draws would correlate fully (ρ = 1); independent ones within 4/√n.
            assert!((cov / var).abs() < 4.0 / (n as f64).sqrt(), "{spec}: correlation {}", cov / var);
        }
    }
}

mod report {
    use quadsim::Scenario;
    use quadsim::analysis::Outputs;
    use quadsim::analysis::report::{ReportStudy, report};

    use crate::common::root;

    /// The cells of a Markdown table row: split on `|` that is not escaped.
    fn cells(line: &str) -> usize {
        let mut n = 0;
        let mut previous = ' ';
        for c in line.trim().trim_matches('|').chars() {
            if c == '|' && previous != '\\' {
                n += 1;
            }
            previous = c;
        }
        n + 1
    }

    /// A report on a hover printed "NaN× as much" and "after never, never, never s"; the controllers table
    /// had 7 header cells against 6 in its separator (a `|` inside a unit) and did not render; and a scenario
    /// that is not the paper's was compared with Table 4 and given the paper's bandwidth study.
    #[test]
    fn a_report_on_a_hover_reads_and_says_what_the_scenario_is() {
        let dir = tempfile::tempdir().unwrap();
        let scenario = Scenario::load(&root().join("scenarios/hover_gust.toml"), &[]).unwrap();
        let outputs = Outputs::folder(dir.path().join("r"));
        let out = report(&scenario, "scenarios/hover_gust.toml", &ReportStudy { svg: false }, &outputs).unwrap();
        let md = std::fs::read_to_string(&out.markdown).unwrap();
        for bad in ["NaN", "never, never", "inf×"] {
            assert!(!md.contains(bad), "`{bad}` in the report:\n{md}");
        }
        assert!(!md.contains("## Table 4"), "a hover compared with the paper's Table 4:\n{md}");
        assert!(!md.contains("Observer bandwidth against sensor noise"), "the paper's bandwidth study appended");
        for text in ["## The scenario", "`hover`", "12 s"] {
            assert!(md.contains(text), "the report does not say what the scenario is (`{text}`):\n{md}");
        }
        let lines: Vec<&str> = md.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            if line.starts_with("|---") {
                let header = lines[i - 1];
                assert_eq!(cells(header), cells(line), "header against separator:\n{header}\n{line}");
                for row in lines[i + 1..].iter().take_while(|l| l.starts_with('|')) {
                    assert_eq!(cells(row), cells(line), "row against separator:\n{row}\n{line}");
                }
            }
        }
    }
}

mod recording_size {
    use quadsim::record::estimate::{WARN_BYTES, free_space, judge, recording_size};
    use quadsim::{ControllerKind, Scenario};

    /// A 24-hour run with `--rrd` started without a word although it would write ~35 GB. The estimate, from
    /// two short probes, against the file a 60 s paper run really writes: within 25 %.
    #[test]
    fn the_estimate_is_the_size_of_the_real_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("paper.rrd");
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
            .args(["run", "scenarios/paper_spiral.toml", "--rrd"])
            .arg(&path)
            .current_dir(crate::common::root())
            .output()
            .unwrap();
        assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
        let actual = std::fs::metadata(&path).unwrap().len() as f64;
        let estimate = recording_size(&Scenario::paper(), &[ControllerKind::SmcIeso], None).unwrap().unwrap() as f64;
        assert!((estimate / actual - 1.0).abs() < 0.25, "estimated {estimate} B, wrote {actual} B");
        // Twice the length, about twice the size (the header aside).
        let long = crate::common::paper_with(&["sim.duration=120"]);
        let twice = recording_size(&long, &[ControllerKind::SmcIeso], None).unwrap().unwrap() as f64;
        assert!((twice / (2.0 * estimate) - 1.0).abs() < 0.05, "{twice} vs 2 × {estimate}");
        // A run that diverges within a probe is that probe's size, not a line through it: altitude_step at
        // sim.dt = 0.05 diverges at 1.25 s, so a day of it records 1.25 s.
        let diverging = Scenario::load(
            &crate::common::root().join("scenarios/altitude_step.toml"),
            &[
                "sim.dt=0.05".parse().unwrap(),
                "sim.duration=86400".parse().unwrap(),
                "vehicle.actuation=wrench".parse().unwrap(),
            ],
        )
        .unwrap();
        let day = recording_size(&diverging, &[ControllerKind::SmcIeso], None).unwrap().unwrap();
        assert!(day < 5_000_000, "{day} B for a run that stops at 1.25 s");
        // A short run is not estimated.
        assert_eq!(
            recording_size(&crate::common::paper_with(&["sim.duration=10"]), &[ControllerKind::Pid], None).unwrap(),
            None
        );
    }

    /// A recording that cannot fit is refused, naming the path and both sizes; a large one is a warning.
    #[test]
    fn a_recording_that_cannot_fit_is_refused_and_a_large_one_announced() {
        let err = judge("big.rrd", 35_600_000_000, Some(12_000_000_000)).unwrap_err().to_string();
        for text in ["--rrd big.rrd", "35.6 GB", "12.0 GB free", "--rrd-rate"] {
            assert!(err.contains(text), "`{text}` missing: {err}");
        }
        let warning = judge("big.rrd", 2 * WARN_BYTES, Some(10 * WARN_BYTES)).unwrap().expect("a warning");
        assert!(warning.contains("2.00 GB") && warning.contains("10.0 GB free"), "{warning}");
        assert_eq!(judge("small.rrd", WARN_BYTES / 2, None).unwrap(), None);
    }

    /// The free space read with statvfs is what `df` reports for the same folder (to 1 %, or 16 MB: other
    /// writers may run between the two looks).
    #[test]
    fn free_space_is_what_df_reports() {
        let dir = tempfile::tempdir().unwrap();
        let ours = free_space(&dir.path().join("x.rrd")).expect("statvfs") as f64;
        let df = std::process::Command::new("df").args(["-B1", "--output=avail"]).arg(dir.path()).output().unwrap();
        let text = String::from_utf8_lossy(&df.stdout);
        let theirs: f64 = text.lines().nth(1).and_then(|l| l.trim().parse().ok()).expect("df's answer");
        assert!((ours - theirs).abs() < (0.01 * theirs).max(16e6), "statvfs {ours} vs df {theirs}");
    }
}

mod no_ops {
    use quadsim::Scenario;

    use crate::common::{paper_with, root};

    const NO_OP: [&str; 5] = [
        "the wind moves nothing",
        "trajectory.test's settings cannot act",
        "the sensors do not reach the controller",
        "never acts",
        "cannot act: vehicle.actuation",
    ];

    fn no_ops(s: &Scenario) -> Vec<String> {
        s.warnings().into_iter().filter(|w| NO_OP.iter().any(|n| w.contains(n))).collect()
    }

    /// Settings that cannot act passed in silence: a 5 m/s wind without drag (position RMSE 0), sensor
    /// noise with the ideal estimator, a fault after the end of the run, a rotor speed limit on the ideal
    /// wrench, a test signal's amplitude with no test signal. Each is a warning naming what would make it matter, and goes away when it does.
    #[test]
    fn settings_that_cannot_act_are_said() {
        let cases = [
            (vec!["wind.mean=[5, 0, 0]"], vec!["vehicle.drag.linear=[0.3, 0.3, 0.1]"], "vehicle.drag"),
            (vec!["sensors.gyro.noise_density=1e-4"], vec!["estimator.kind=fusion"], "estimator.kind = \"fusion\""),
            (
                vec!["faults.rotors=[{rotor = 1, start = 70.0, effectiveness = 0.5}]"],
                vec!["sim.duration=80"],
                "faults.rotors[0] starts at 70 s",
            ),
            (vec!["vehicle.rotors.max_speed=2000"], vec!["vehicle.actuation=rotors"], "vehicle.actuation = \"rotors\""),
            (vec!["trajectory.test.amplitude=2"], vec!["trajectory.test.kind=step"], "trajectory.test.kind = \"step\""),
        ];
        for (setting, remedy, named) in cases {
            let s = paper_with(&setting);
            let said = no_ops(&s);
            assert_eq!(said.len(), 1, "{setting:?}: {said:?}");
            assert!(said[0].contains(named), "{setting:?}: {said:?}");
            let fixed = paper_with(&[setting.clone(), remedy].concat());
            assert!(no_ops(&fixed).is_empty(), "{setting:?} with its remedy: {:?}", no_ops(&fixed));
        }
        assert!(no_ops(&Scenario::paper()).is_empty());
        // No shipped scenario sets what it cannot use, nor warns at all (pitch_step and altitude_step once
        // measured "after transient" from 15 s, past their ends).
        for entry in std::fs::read_dir(root().join("scenarios")).unwrap() {
            let path = entry.unwrap().path();
            let s = Scenario::load(&path, &[]).unwrap();
            assert!(s.warnings().is_empty(), "{}: {:?}", path.display(), s.warnings());
        }
    }
}

/// A run whose rotors could not realise the command at more than 1 % of its steps says so: `mocap_mems`
/// reported attitude RMSE 54°/44° on unrealisable commands without a word. The share is counted here
/// from the trace's own flags, and the warning appears exactly when it passes 1 %.
#[test]
fn a_run_that_saturates_says_so() {
    use quadsim::metrics::SATURATED_FRACTION;
    for (file, controller) in [("mocap_mems", "smc-ieso"), ("paper_spiral", "smc-ieso"), ("paper_spiral", "pid")] {
        let settings = [format!("controller.kind={controller}").parse().unwrap(), "sim.duration=20".parse().unwrap()];
        let scenario = Scenario::load(&root().join(format!("scenarios/{file}.toml")), &settings).unwrap();
        let mut sim = Simulation::new(&scenario);
        let mut trace = quadsim::Trace::new(1, sim.total_steps());
        let m = sim.run(&mut trace);
        let share = trace.records.iter().filter(|r| r.unrealisable).count() as f64 / trace.records.len() as f64;
        let said = m.warnings().iter().any(|w| {
            w.contains("asked the rotors for more than they can give") || w.contains("needed rotor speeds no rotor has")
        });
        assert_eq!(said, share > SATURATED_FRACTION, "{file} with {controller}: {:.4} of the steps", share);
    }
}
