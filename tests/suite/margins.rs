//! The linear analysis of a loop as tuned (`analysis::margins`) against closed forms and against the
//! simulation: a PD loop on a double integrator, latency, the simulated frequency response on z, and a
//! PID attitude loop whose gains are scaled across the gain margin.

use quadsim::analysis::Outputs;
use quadsim::analysis::freqresp::{FreqRespStudy, freqresp};
use quadsim::analysis::margins::LoopModel;
use quadsim::analysis::spec::GridAxis;
use quadsim::control::Loop;
use quadsim::{ControllerKind, Scenario, Simulation};

use crate::common::pitch_error_after;

fn paper(overrides: &[&str]) -> Scenario {
    Scenario::paper().with_overrides(&overrides.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap()
}

/// SMC without an observer inside its boundary layer is a PD law, L(s) = (kd s + kp)/s² with kd = c + k_s/Φ,
/// kp = c k_s/Φ: its gain crossover solves ω⁴ = kp² + kd² ω², its phase margin is atan(kd ω_c/kp); held
/// over h, the discrete loop lags by ω h/2 more. A latency τ leaves |L| and takes ω_c τ of the margin.
#[test]
fn a_pd_loop_on_a_double_integrator_has_its_closed_form_margins() {
    let s = paper(&["controller.kind=smc"]);
    let model = LoopModel::new(&s, Loop::Attitude, 1).unwrap();
    let (c, ks) = (s.controller.attitude.c[1], s.controller.attitude.k_s[1] / s.controller.boundary_layer);
    let (kp, kd) = (c * ks, c + ks);
    let wc = ((kd * kd + (kd.powi(4) + 4.0 * kp * kp).sqrt()) / 2.0).sqrt();
    let pm = (kd * wc / kp).atan().to_degrees() - (wc * s.sim.dt / 2.0).to_degrees();
    let m = model.margins();
    let found = m.gain_crossover_hz.unwrap() * std::f64::consts::TAU;
    assert!((found - wc).abs() < 0.01 * wc, "crossover {found} vs {wc} rad/s");
    assert!((m.phase_margin_deg.unwrap() - pm).abs() < 0.3, "{:?} vs {pm}", m.phase_margin_deg);
    assert!((m.delay_margin_s.unwrap() - m.phase_margin_deg.unwrap().to_radians() / found).abs() < 1e-12);
    // Fed the measured rate, the held loop is L(−1) = −kd h/2 at the Nyquist frequency: its gain margin.
    let nyquist = -20.0 * (kd * s.sim.dt / 2.0).log10();
    assert!((m.gain_margin_db.unwrap() - nyquist).abs() < 1e-6, "{:?} vs {nyquist}", m.gain_margin_db);
    assert!(m.stable);
    // A boundary layer so thin that kd h > 2: unstable, and said so.
    let thin = LoopModel::new(&paper(&["controller.kind=smc", "controller.boundary_layer=0.002"]), Loop::Attitude, 1);
    let mt = thin.unwrap().margins();
    assert!(!mt.stable && mt.gain_margin_db.unwrap() < 0.0, "{mt:?}");
    // 4 ms of latency: the same crossover, ω_c τ less margin.
    let late =
        LoopModel::new(&paper(&["controller.kind=smc", "sim.control_latency=0.004"]), Loop::Attitude, 1).unwrap();
    let ml = late.margins();
    assert!((ml.gain_crossover_hz.unwrap() - m.gain_crossover_hz.unwrap()).abs() < 1e-9);
    let lost = (found * 0.004).to_degrees();
    assert!((m.phase_margin_deg.unwrap() - ml.phase_margin_deg.unwrap() - lost).abs() < 1e-6, "{ml:?}");
    assert!(ml.gain_margin_db.unwrap() < m.gain_margin_db.unwrap(), "latency costs gain margin too");
}

/// The closed loop's tracking error per newton on z, predicted by the model (observer, law, hold), against
/// `quadsim freqresp`'s simulated sinusoids, for the plain ESO and the IESO.
#[test]
fn the_disturbance_response_on_z_is_the_simulated_frequency_response() {
    let dir = tempfile::tempdir().unwrap();
    let study = FreqRespStudy {
        axis: 2,
        amplitude: 0.5,
        frequencies: GridAxis::parse("f=0.2..8:4:log").unwrap(),
        controllers: vec![ControllerKind::SmcEso, ControllerKind::SmcIeso, ControllerKind::Pid],
    };
    let (points, _) = freqresp(&Scenario::paper(), &study, &Outputs::folder(dir.path())).unwrap();
    assert_eq!(points.len(), 12);
    for p in &points {
        let kind: ControllerKind = ControllerKind::from_name(&p.controller).unwrap();
        let mut s = Scenario::paper();
        s.controller.kind = kind;
        let model = LoopModel::new(&s, Loop::Position, 2).unwrap();
        let predicted = model.disturbance_response(std::f64::consts::TAU * p.frequency_hz).norm();
        let measured = p.tracking_gain_m_per_n;
        // freqresp measures after a 3 s transient: PID's slowest closed-loop pole on z (−1/s with the default
        // gains: s³ + 8 s² + 17 s + 10 = (s + 1)(s + 2)(s + 5)) still leaves e^(−3) ≈ 5 % of its start.
        let tolerance = if kind == ControllerKind::Pid { 0.05 } else { 0.002 };
        assert!(
            (measured - predicted).abs() < tolerance * predicted,
            "{} at {} Hz: simulated {measured} vs {predicted}",
            p.controller,
            p.frequency_hz
        );
    }
}

/// Scaling every PID gain of the attitude loop by a factor scales its loop gain by it: just inside the gain
/// margin the simulated loop settles, just outside it blows up — the margin the model computes is the
/// simulated plant's (here the loop fed the measured rate: its phase crossover is at the Nyquist frequency).
#[test]
fn a_pid_attitude_loop_scaled_across_its_gain_margin_goes_unstable_there() {
    let base = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[])
        .unwrap()
        .with_overrides(&[
            "controller.kind=pid".into(),
            "trajectory.test.amplitude=0.2".into(),
            "sim.duration=2".into(),
            // The linear loop has no rotor limits: flown on the ideal wrench, as the model assumes.
            "vehicle.actuation=wrench".into(),
        ])
        .unwrap();
    let margins = LoopModel::new(&base, Loop::Attitude, 1).unwrap().margins();
    let gm = margins.gain_margin_db.unwrap();
    assert!(gm > 0.0, "the default PID attitude loop is stable ({gm} dB)");
    let factor = 10f64.powf(gm / 20.0);
    // The largest pitch error over the last half second, and whether the run diverged.
    let fly = |scale: f64| {
        let p = base.controller.pid.attitude;
        let mut s = base.clone();
        s.controller.pid.attitude.kp = p.kp * scale;
        s.controller.pid.attitude.ki = p.ki * scale;
        s.controller.pid.attitude.kd = p.kd * scale;
        pitch_error_after(&s, 1.5)
    };
    let (diverged, late) = fly(0.9 * factor);
    assert!(!diverged && late < 1e-4, "at 0.9 × the margin ({factor:.1}×) the loop settles: {late} rad");
    let (diverged, late) = fly(1.1 * factor);
    assert!(diverged || late > 0.1, "at 1.1 × the margin the loop blows up: {late} rad");
}

/// A PID's integrator holds only while the rotors clamp the command. It used to hold whenever the command in
/// effect differed from the one just issued — with a latency, nearly always while the loop converged, so
/// that a constant force was worked off by kp alone. With 2 ms of latency the integrator now removes a
/// constant force's offset about as fast as without.
#[test]
fn a_pid_integrates_through_a_latency() {
    let fly = |latency: &str| {
        let s = paper(&[
            "controller.kind=pid",
            "trajectory.kind=hover",
            "trajectory.yaw_amplitude=0",
            "vehicle.initial_position=[0, 0, 1]",
            "disturbance.force.amplitude=[0, 0, 0]",
            "disturbance.torque.amplitude=[0, 0, 0]",
            "disturbance.force.constant=[0, 0, 1.5]",
            "sim.duration=8",
            "metrics.transient=6",
            &format!("sim.control_latency={latency}"),
        ]);
        Simulation::new(&s).run(&mut ()).position_rmse_after_transient_m[2]
    };
    let (prompt, late) = (fly("0"), fly("0.002"));
    assert!(late < 1.5 * prompt + 1e-6, "with latency the offset lingers: {late} m vs {prompt} m");
}

/// The observers' root locus against Routh–Hurwitz: for λ³ + a2 λ² + a1 λ + a0 the boundary is
/// a2 a1 = a0, crossed by a pair at ±j √a1. With the bandwidth rule's gains (all poles at −ω0) scaling β3
/// (a0) crosses at 9 × its value, and scaling β1 or β2 (a2 or a1) at 1/9 of theirs.
#[test]
fn the_observer_locus_crosses_the_imaginary_axis_where_routh_hurwitz_says() {
    use quadsim::control::observer::{ErrorGain, EsoGains, error_polynomial, locus};
    let omega0 = 40.0;
    let cubic = error_polynomial(&EsoGains::from_bandwidth(omega0, 1.0), 1.0);
    let max_re = |poles: &[num_complex::Complex64; 3]| poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
    let at = locus(&cubic, ErrorGain::Beta3, &[1.0, 9.0 * (1.0 - 1e-6), 9.0, 9.0 * (1.0 + 1e-6)]);
    for p in &at[0] {
        assert!((p.re + omega0).abs() < 1e-3 * omega0 && p.im.abs() < 1e-3 * omega0, "{p} is not −ω0");
    }
    assert!(max_re(&at[1]) < 0.0 && max_re(&at[3]) > 0.0, "{at:?}");
    let pair = at[2].iter().map(|p| p.im.abs()).fold(0.0, f64::max);
    assert!((pair - 3f64.sqrt() * omega0).abs() < 1e-6 * omega0, "the pair crosses at {pair}, not √a1");
    let decade: Vec<f64> = (0..=100).map(|i| 10f64.powf(-1.0 + i as f64 / 50.0)).collect();
    for which in [ErrorGain::Beta1, ErrorGain::Beta2] {
        // a2 a1 becomes 9 k a0: stable exactly when k > 1/9.
        for (k, poles) in decade.iter().zip(locus(&cubic, which, &decade)) {
            assert_eq!(max_re(&poles) < 0.0, 9.0 * k > 1.0, "{} × {k}: {poles:?}", which.name());
        }
    }
}

/// The delay margin flown: the PID attitude loop (no observer, so a control latency is a delay at the plant
/// input and nothing else) settles with 0.8 × its delay margin of latency and blows up with 1.2 ×.
#[test]
fn a_pid_attitude_loop_flown_across_its_delay_margin_goes_unstable_there() {
    let base = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[])
        .unwrap()
        .with_overrides(&[
            "controller.kind=pid".into(),
            "trajectory.test.amplitude=0.2".into(),
            "sim.duration=3".into(),
            // The linear loop has no rotor limits: flown on the ideal wrench, as the model assumes.
            "vehicle.actuation=wrench".into(),
        ])
        .unwrap();
    let dm = LoopModel::new(&base, Loop::Attitude, 1).unwrap().margins().delay_margin_s.unwrap();
    let dt = base.sim.dt;
    let (below, above) = ((0.8 * dm / dt).floor() * dt, (1.2 * dm / dt).ceil() * dt);
    assert!(below > 0.6 * dm && above < 1.4 * dm, "the step ({dt} s) resolves the margin ({dm} s)");
    let fly = |latency: f64| {
        let s = base.with_overrides(&[format!("sim.control_latency={latency}")]).unwrap();
        assert!(
            (LoopModel::new(&s, Loop::Attitude, 1).unwrap().margins().delay_margin_s.unwrap_or(0.0) - (dm - latency))
                .abs()
                < 1e-3 * dm
                || latency > dm,
            "the latency is counted in the model: what is left is the margin less it"
        );
        pitch_error_after(&s, 2.5)
    };
    let (diverged, late) = fly(below);
    assert!(!diverged && late < 1e-4, "{below} s of latency (margin {dm} s): the loop settles, {late} rad");
    let (diverged, late) = fly(above);
    assert!(diverged || late > 0.05, "{above} s of latency (margin {dm} s): the loop blows up, {late} rad");
    // Far past the margin the phase at the crossover is below −360°: still unstable, not a wrapped margin.
    for times in [2.5, 5.0] {
        let latency = (times * dm / dt).round() * dt;
        let s = base.with_overrides(&[format!("sim.control_latency={latency}")]).unwrap();
        let m = LoopModel::new(&s, Loop::Attitude, 1).unwrap().margins();
        assert!(!m.stable && m.phase_margin_deg.unwrap() < 0.0, "{latency} s: {m:?}");
        assert!(pitch_error_after(&s, 2.5).0 || pitch_error_after(&s, 2.5).1 > 0.05, "{latency} s flies unstable");
    }
}

/// The delay margin with motor lag, flown on real rotors: the motors' first-order lag (τ = 8 ms) takes
/// phase from the PID attitude loop, so its delay margin is smaller than without lag, and the lagged
/// model's margin is the one the flight finds: 0.8 × it of latency settles, 1.2 × it blows up (15.0 ms with
/// the lag, 20.6 ms without: the 19 ms flown above it is inside the unlagged margin, so a model that left
/// the lag out would have called that flight stable). The step is
/// small (0.01 rad) so that the rotors stay inside their limits after the first steps, where the model
/// holds.
#[test]
fn the_delay_margin_with_motor_lag_is_the_one_flown_on_real_rotors() {
    let lagged = |tau: f64| {
        Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[])
            .unwrap()
            .with_overrides(&[
                "controller.kind=pid".into(),
                "trajectory.test.amplitude=0.01".into(),
                "sim.duration=3".into(),
                "vehicle.actuation=rotors".into(),
                format!("vehicle.rotors.time_constant={tau}"),
            ])
            .unwrap()
    };
    let margin = |s: &Scenario| LoopModel::new(s, Loop::Attitude, 1).unwrap().margins().delay_margin_s.unwrap();
    let base = lagged(0.008);
    let dm = margin(&base);
    let without = margin(&lagged(0.0));
    assert!(dm < 0.8 * without, "the lag takes phase: {dm} s against {without} s without it");
    let dt = base.sim.dt;
    let (below, above) = ((0.8 * dm / dt).floor() * dt, (1.2 * dm / dt).ceil() * dt);
    assert!(below > 0.6 * dm && above < 1.4 * dm, "the step ({dt} s) resolves the margin ({dm} s)");
    let fly = |latency: f64| {
        let s = base.with_overrides(&[format!("sim.control_latency={latency}")]).unwrap();
        let mut trace = quadsim::Trace::new(1, s.sim.steps() + 1);
        let m = Simulation::new(&s).run(&mut trace);
        let late = trace.records.iter().filter(|r| r.t >= 2.5).map(|r| r.attitude_error().y.abs()).fold(0.0, f64::max);
        let saturated_late = trace.records.iter().filter(|r| r.t >= 1.5 && r.unrealisable).count();
        (m.diverged, late, saturated_late)
    };
    let (diverged, late, saturated) = fly(below);
    assert!(!diverged && late < 1e-5, "{below} s of latency (margin {dm} s): the loop settles, {late} rad");
    assert_eq!(saturated, 0, "and the rotors were inside their limits once the step was taken");
    let (diverged, late, _) = fly(above);
    assert!(diverged || late > 0.005, "{above} s of latency (margin {dm} s): the loop blows up, {late} rad");
}

/// `report` carries each controller's loop margins, the loop model's own numbers.
#[test]
fn the_report_carries_the_loop_margins() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .current_dir(crate::common::root())
        .args(["report", "pitch_step", "--no-svg", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    let mut scenario = quadsim::Scenario::load(&crate::common::root().join("scenarios/pitch_step.toml"), &[]).unwrap();
    scenario.controller.kind = quadsim::ControllerKind::Pid;
    let theta = quadsim::analysis::margins::report(&scenario).remove(1);
    let m = theta.margins.unwrap();
    let row = format!(
        "| pid | attitude θ | {:.1} dB | {:.1}° | {:.2} Hz | {:.1} ms |",
        m.gain_margin_db.unwrap(),
        m.phase_margin_deg.unwrap(),
        m.gain_crossover_hz.unwrap(),
        1e3 * m.delay_margin_s.unwrap()
    );
    assert!(md.contains(&row), "{row} not in:\n{md}");
}

/// The delay margin with an estimator, flown. The controller reads the belief, not the truth: a gyro
/// sampled at 100 Hz by a 1 kHz loop (the `direct` estimator's attitude and rate, 4.5 ms old on average),
/// position fixes at 50 Hz arriving 20 ms late with the velocity differenced from them (`direct` on z), and
/// the fusion estimator's attitude filter on a 250 Hz IMU. Each takes delay margin from the loop reading the
/// truth, and the model's margin is the one the flight finds: 0.8 × it of latency settles, 1.2 × it grows
/// (for the first two, below the truth's margin, so a model without the estimator would call that flight
/// stable). PID on the ideal wrench, small steps, no noise: the linear loop.
#[test]
fn the_delay_margin_with_an_estimator_is_the_one_flown() {
    let cases: [(Loop, usize, &[&str], bool); 3] = [
        (Loop::Attitude, 1, &["estimator.kind=direct", "sensors.gyro.rate=100"], true),
        (
            Loop::Position,
            2,
            &["estimator.kind=direct", "sensors.position.rate=50", "sensors.position.latency=0.02"],
            true,
        ),
        (
            Loop::Attitude,
            1,
            &["estimator.kind=fusion", "sensors.gyro.rate=250", "sensors.accel.rate=250", "sensors.position.rate=100"],
            false,
        ),
    ];
    for (which, axis, sensing, below_truth) in cases {
        let (file, amplitude) = match which {
            Loop::Attitude => ("scenarios/pitch_step.toml", "trajectory.test.amplitude=0.2"),
            Loop::Position => ("scenarios/altitude_step.toml", "trajectory.test.amplitude=0.02"),
        };
        let mut settings: Vec<String> =
            ["controller.kind=pid", "sim.duration=6", "vehicle.actuation=wrench", amplitude].map(String::from).into();
        settings.extend(sensing.iter().map(|s| s.to_string()));
        let base = Scenario::load(std::path::Path::new(file), &[]).unwrap().with_overrides(&settings).unwrap();
        let mut truth = base.clone();
        truth.estimator.kind = quadsim::estimator::EstimatorKind::Ideal;
        let margin = |s: &Scenario| LoopModel::new(s, which, axis).unwrap().margins().delay_margin_s.unwrap();
        let (dm, without) = (margin(&base), margin(&truth));
        assert!(dm < without, "{sensing:?}: the estimator takes margin, {dm} s against {without} s");
        let dt = base.sim.dt;
        let (below, above) = ((0.8 * dm / dt).floor() * dt, (1.2 * dm / dt).ceil() * dt);
        assert_eq!(above < without, below_truth, "{sensing:?}: {above} s against the truth's margin {without} s");
        // The error's peak in a window: growing from one second to the last where the loop is unstable. (The
        // direct estimator keeps the small offset its integration made during the step: a constant floor.)
        let grows = |latency: f64| {
            let s = base.with_overrides(&[format!("sim.control_latency={latency}")]).unwrap();
            let mut trace = quadsim::Trace::new(1, s.sim.steps() + 1);
            let m = Simulation::new(&s).run(&mut trace);
            let error = |r: &quadsim::StepRecord| match which {
                Loop::Attitude => r.attitude_error()[axis].abs(),
                Loop::Position => r.position_error()[axis].abs(),
            };
            let peak = |from: f64, to: f64| {
                trace.records.iter().filter(|r| r.t >= from && r.t < to).map(error).fold(0.0, f64::max)
            };
            let (middle, late) = (peak(3.0, 4.0), peak(5.0, 6.0));
            (m.diverged || late > 1.5 * middle + 1e-5, middle, late)
        };
        let (unstable, middle, late) = grows(below);
        assert!(!unstable, "{sensing:?}: {below} s of latency (margin {dm} s) settles: {middle} then {late}");
        let (unstable, middle, late) = grows(above);
        assert!(unstable, "{sensing:?}: {above} s of latency (margin {dm} s) grows: {middle} then {late}");
    }
}

/// A held sample's mean age at the loop's reads, counted by hand: a 100 Hz gyro read at 1 kHz is
/// 0, 1, …, 9 ms old (4.5 ms on average); a 250 Hz one read every 3 ms is 0, 3, 2, 1 ms old (1.5 ms); a
/// source as fast as the loop, on its steps, is always fresh.
#[test]
fn a_held_samples_mean_age_is_counted_over_the_reads() {
    use quadsim::analysis::belief::mean_age;
    assert!((mean_age(0.01, 0.001, 0.001) - 0.0045).abs() < 1e-15);
    assert!((mean_age(0.004, 0.003, 0.001) - 0.0015).abs() < 1e-15);
    assert_eq!(mean_age(0.001, 0.001, 0.001), 0.0);
    assert_eq!(mean_age(0.002, 0.004, 0.001), 0.0);
}

/// An attitude test read through an accelerometer taken as the vertical drifts: the vehicle accelerates
/// sideways by g θ, which a quadrotor's accelerometer sees as level, so the filter pulls its estimate
/// back to level and the controller tilts further. No margin describes that: the model refuses the loop,
/// and the flight shows the drift (the error a second after the step is many times the step's settled one).
#[test]
fn an_attitude_test_on_an_accelerometer_vertical_drifts_and_the_model_says_so() {
    let s = Scenario::load(std::path::Path::new("scenarios/pitch_step.toml"), &[])
        .unwrap()
        .with_overrides(&[
            "controller.kind=pid".into(),
            "vehicle.actuation=wrench".into(),
            "trajectory.test.amplitude=0.2".into(),
            "estimator.kind=fusion".into(),
            "estimator.attitude.linear_acceleration_time_constant=0".into(),
        ])
        .unwrap();
    let refused = LoopModel::new(&s, Loop::Attitude, 1).unwrap_err().to_string();
    assert!(refused.contains("linear_acceleration_time_constant"), "{refused}");
    assert!(LoopModel::new(&s, Loop::Attitude, 2).is_ok(), "yaw reads the gyro and the heading");
    let (_, late) = pitch_error_after(&s, 3.5);
    let (_, settled) = pitch_error_after(&s.with_overrides(&["estimator.kind=ideal".into()]).unwrap(), 3.5);
    assert!(late > 10.0 * settled.max(1e-6), "the tilt drifts: {late} rad against {settled} rad on the truth");
}

/// The x loop: the position law on the tilt loop closed inside it (pitch, through the command filter).
/// Its gain margin flown: every PID gain of x scaled by k scales the x loop's L by k, so 0.8 × the margin's
/// gain settles an x step and 1.2 × it grows, where y, untouched, stays put. With motor lag (8 ms) too: the
/// lag inside the tilt loop moves the x margin, and the lagged model's is the one flown.
#[test]
fn the_x_loop_through_the_tilt_loop_goes_unstable_at_its_gain_margin() {
    for lag in [0.0, 0.008] {
        let base = x_step(&[
            "controller.kind=pid".into(),
            "sim.duration=8".into(),
            // Motor lag needs the rotors; without it the ideal wrench, as the linear model assumes.
            format!("vehicle.actuation={}", if lag > 0.0 { "rotors" } else { "wrench" }),
            format!("vehicle.rotors.time_constant={lag}"),
        ]);
        let m = LoopModel::new(&base, Loop::Position, 0).unwrap().margins();
        let gm = 10f64.powf(m.gain_margin_db.unwrap() / 20.0);
        let scaled = |k: f64| {
            let mut s = base.clone();
            let p = &mut s.controller.pid.position;
            (p.kp[0], p.kd[0], p.ki[0]) = (k * p.kp[0], k * p.kd[0], k * p.ki[0]);
            s
        };
        let model_at = |k: f64| LoopModel::new(&scaled(k), Loop::Position, 0).unwrap().margins();
        assert!(model_at(0.8 * gm).stable && !model_at(1.2 * gm).stable, "lag {lag}: the model's own margin");
        let grows = |k: f64| {
            let (diverged, middle, late) =
                x_error_peaks(&scaled(k), [(4.0, 5.0), (7.0, 8.0)], &format!("lag {lag}, × {k}"));
            (diverged || late > 1.5 * middle + 1e-6, middle, late)
        };
        let (unstable, middle, late) = grows(0.8 * gm);
        assert!(!unstable, "lag {lag}: 0.8 × the gain margin {gm:.2} settles: {middle} then {late}");
        let (unstable, middle, late) = grows(1.2 * gm);
        assert!(unstable, "lag {lag}: 1.2 × the gain margin {gm:.2} grows: {middle} then {late}");
    }
}

/// The x loops with observers fed the realised acceleration (g times the tilt they read), `pid-eso` and
/// `smc-ieso`: a vehicle lighter than the controller's model by k realises k times the acceleration asked,
/// which scales the x loop's gain by k and nothing the observer is fed. With 0.8 × the x gain margin an x
/// step decays to nothing; with 1.2 × it does not: PID-ESO diverges, and SMC-IESO, whose switching bounds
/// its command, is left in a limit cycle that holds its amplitude (z's margin is far larger and holds).
#[test]
fn the_x_loop_with_its_observer_goes_unstable_at_its_gain_margin() {
    for kind in ["pid-eso", "smc-ieso"] {
        let base = x_step(&[
            format!("controller.kind={kind}"),
            "sim.duration=30".into(),
            "vehicle.actuation=wrench".into(),
            "model.mass=1.2".into(),
        ]);
        let m = LoopModel::new(&base, Loop::Position, 0).unwrap().margins();
        let gm = 10f64.powf(m.gain_margin_db.unwrap() / 20.0);
        let lighter = |k: f64| base.with_overrides(&[format!("vehicle.mass={}", 1.2 / k)]).unwrap();
        assert!(LoopModel::new(&lighter(1.2 * gm), Loop::Position, 2).unwrap().margins().stable, "{kind}: z holds");
        // The x error's peak from 10 to 15 s and from 25 to 30 s.
        let fly = |k: f64| x_error_peaks(&lighter(k), [(10.0, 15.0), (25.0, 30.0)], &format!("{kind} × {k}"));
        let (diverged, middle, late) = fly(0.8 * gm);
        assert!(!diverged && late < 1e-9, "{kind}: 0.8 × the gain margin {gm:.2} decays: {middle} then {late} m");
        let (diverged, middle, late) = fly(1.2 * gm);
        assert!(
            diverged || (late > 1e-6 && late > 0.5 * middle),
            "{kind}: 1.2 × {gm:.2} does not: {middle} then {late} m"
        );
    }
}

/// The least k in [1, 1000] at which `stable(k)` fails, by bisection on a log scale (it holds at 1).
fn threshold(stable: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (1.0f64, 1000.0f64);
    assert!(stable(lo) && !stable(hi), "a threshold inside [1, 1000]");
    for _ in 0..40 {
        let mid = (lo * hi).sqrt();
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo * hi).sqrt()
}

/// `altitude_step` turned into an x step of 2 mm, with `overrides`.
fn x_step(overrides: &[String]) -> Scenario {
    let step = ["trajectory.test.axis=x".to_string(), "trajectory.test.amplitude=0.002".to_string()];
    Scenario::load(std::path::Path::new("scenarios/altitude_step.toml"), &[])
        .unwrap()
        .with_overrides(&[&step[..], overrides].concat())
        .unwrap()
}

/// An x step flown on `s`: whether the run diverged and the x error's peak over each of `windows` (s). y,
/// never stepped, must stay put (within 1 mm, more where x's error grows).
fn x_error_peaks(s: &Scenario, windows: [(f64, f64); 2], what: &str) -> (bool, f64, f64) {
    let mut trace = quadsim::Trace::new(1, s.sim.steps() + 1);
    let run = Simulation::new(s).run(&mut trace);
    let peak = |(from, to): (f64, f64), axis: usize| {
        trace
            .records
            .iter()
            .filter(|r| r.t >= from && r.t < to)
            .map(|r| r.position_error()[axis].abs())
            .fold(0.0, f64::max)
    };
    let (middle, late) = (peak(windows[0], 0), peak(windows[1], 0));
    let y = peak((0.0, f64::INFINITY), 1);
    assert!(run.diverged || y < 1e-3 * (1.0 + late / 0.002), "{what}: y stays put: {y} m");
    (run.diverged, middle, late)
}

/// The x loops of the laws that tilt through their own cascades, flown across the model's threshold.
/// PX4: its velocity PID's P, I and D on x and y scaled by k scale x's L by k (no thrust or mass enters:
/// the tilt is a_sp/g), so the threshold is the gain margin. `se3` and `se3-eso`: x's bandwidth scaled by k
/// (k_x by k², k_v by k, on x alone) also scales the desired-rate path Ω_d = Ḟ/|F| inside the tilt's
/// response, so the model's own threshold is bisected. At 0.8 × it an x step decays; at 1.2 × it does not
/// (PX4's grows to a limit cycle of 28 mm, se3's holds one of 2.7 mm). On the ideal wrench and on rotors
/// with 8 ms of lag, which the tilt loop inside holds.
#[test]
fn the_x_loops_through_their_own_cascades_go_unstable_where_the_model_says() {
    for (kind, lag) in [("px4", 0.0), ("se3", 0.0), ("se3-eso", 0.0), ("px4", 0.008), ("se3", 0.008)] {
        let base = x_step(&[
            format!("controller.kind={kind}"),
            "trajectory.test.duration=29".into(),
            "sim.duration=30".into(),
            // Motor lag needs the rotors; without it the ideal wrench.
            format!("vehicle.actuation={}", if lag > 0.0 { "rotors" } else { "wrench" }),
            format!("vehicle.rotors.time_constant={lag}"),
        ]);
        let scaled = |k: f64| {
            let mut s = base.clone();
            if kind == "px4" {
                let p = &mut s.controller.px4;
                (p.mpc_xy_vel_p_acc, p.mpc_xy_vel_i_acc, p.mpc_xy_vel_d_acc) =
                    (k * p.mpc_xy_vel_p_acc, k * p.mpc_xy_vel_i_acc, k * p.mpc_xy_vel_d_acc);
            } else {
                let g = &mut s.controller.se3;
                (g.k_x[0], g.k_v[0]) = (k * k * g.k_x[0], k * g.k_v[0]);
            }
            s
        };
        let model_at = |k: f64| LoopModel::new(&scaled(k), Loop::Position, 0).unwrap().margins();
        let k_star = threshold(|k| model_at(k).stable);
        if kind == "px4" {
            let gm = 10f64.powf(model_at(1.0).gain_margin_db.unwrap() / 20.0);
            assert!(
                (k_star / gm - 1.0).abs() < 1e-3,
                "px4: L scales by k, so the threshold {k_star} is the margin {gm}"
            );
        }
        let what = |k: f64| format!("{kind}, lag {lag} s, × {k:.3} (the model's threshold {k_star:.3})");
        let windows = [(10.0, 15.0), (25.0, 30.0)];
        let (diverged, middle, late) = x_error_peaks(&scaled(0.8 * k_star), windows, &what(0.8 * k_star));
        assert!(!diverged && late < 0.5 * middle.max(2e-9), "{}: decays: {middle} then {late} m", what(0.8 * k_star));
        let (diverged, middle, late) = x_error_peaks(&scaled(1.2 * k_star), windows, &what(1.2 * k_star));
        assert!(
            diverged || (late > 1e-6 && late > 0.5 * middle),
            "{}: does not decay: {middle} then {late} m",
            what(1.2 * k_star)
        );
        eprintln!("{}: {middle:.3e} then {late:.3e}", what(1.2 * k_star));
    }
}

/// Keys the geometric law does not read leave its model alone: `se3-eso` feeds its observer the acceleration
/// that acted and reads the measured velocity, whatever `xy_observer_input` and `velocity_source` say.
#[test]
fn keys_se3_eso_ignores_leave_its_loop_model_alone() {
    let base = x_step(&["controller.kind=se3-eso".into()]);
    let ignored = base
        .with_overrides(&[
            "controller.xy_observer_input=commanded".into(),
            "controller.velocity_source=observer".into(),
        ])
        .unwrap();
    for (which, axis) in [(Loop::Position, 0), (Loop::Position, 2)] {
        let margins = |s: &Scenario| LoopModel::new(s, which, axis).unwrap().margins();
        assert_eq!(margins(&base), margins(&ignored), "{which:?} {axis}");
    }
}
