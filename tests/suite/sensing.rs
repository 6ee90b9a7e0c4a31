//! Truth and belief through the whole loop: sensors sampled by the simulation, estimators flying the
//! vehicle, latencies, the bandwidth–noise trade-off and bad input.

use glam::DVec3;
use quadsim::{Scenario, Simulation};

use crate::common::{paper_with, root, run, trace};

/// `mocap_mems` on the paper's ideal wrench: these tests are of the sensors and the estimator, and on real
/// rotors the paper's gains saturate them on these sensors until the run diverges (5.7 s for smc-ieso).
fn mocap() -> Scenario {
    Scenario::load(&root().join("scenarios/mocap_mems.toml"), &["vehicle.actuation=wrench".parse().unwrap()]).unwrap()
}

fn with(s: &Scenario, overrides: &[&str]) -> Scenario {
    let overrides: Vec<String> = overrides.iter().map(|o| o.to_string()).collect();
    s.with_overrides(&overrides).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_paper_run_has_no_sensing_stage_and_recorded_sensors_do_not_touch_it() {
    // The default sensors are ideal and the estimator is the truth: no stage at all.
    assert!(!Simulation::new(&Scenario::paper()).has_sensing());
    // Noisy sensors with the ideal estimator are sampled and recorded, but the controller still reads the
    // truth: every metric of the paper's run is the same, bit for bit.
    let base = run(&paper_with(&["sim.duration=10"]));
    let s = with(&mocap(), &["sim.duration=10", "estimator.kind=ideal"]);
    assert!(Simulation::new(&s).has_sensing());
    let sensed = run(&s);
    for d in quadsim::metrics::METRICS.iter().filter(|d| d.is_numeric() && d.key != "wall_time_s") {
        let (a, b) = (d.values(&base).unwrap(), d.values(&sensed).unwrap());
        let same = a.iter().zip(&b).all(|(x, y)| x.map(f64::to_bits) == y.map(f64::to_bits));
        let fixes = d.key == "position_fixes_lost_fraction";
        assert!(same || fixes, "{}: {a:?} vs {b:?}", d.key);
    }
    assert_eq!(sensed.position_fixes_lost_fraction, Some(0.0));
    assert!(sensed.belief_position_rmse_m.is_none(), "the ideal estimator has no belief of its own");
}

#[test]
fn the_simulated_gyro_has_the_configured_noise_density() {
    // Hover, gyro at 500 Hz with the MPU-6000's density: the recorded samples minus the true rate have
    // variance N² f_s (within 3 standard errors of a sample variance).
    let density = 8.7e-5;
    let s = paper_with(&[
        "trajectory.kind=hover",
        "sim.duration=20",
        "disturbance.force.amplitude=[0,0,0]",
        "disturbance.torque.amplitude=[0,0,0]",
        "sensors.gyro.rate=500",
        &format!("sensors.gyro.noise_density={density}"),
    ]);
    let (mut sum, mut n) = (DVec3::ZERO, 0usize);
    for r in trace(&s) {
        if let Some(w) = r.samples.gyro {
            let e = w - r.state.body_rate;
            sum += e * e;
            n += 1;
        }
    }
    assert_eq!(n, 10_000);
    let expected = density * density * 500.0;
    for axis in 0..3 {
        let var = sum[axis] / n as f64;
        eprintln!("simulated gyro axis {axis}: variance {var:.4e} (N² f_s = {expected:.4e})");
        let bound = 3.0 * (2.0 / n as f64).sqrt();
        assert!((var / expected - 1.0).abs() < bound, "axis {axis}: {var} vs {expected}");
    }
}

#[test]
fn the_accelerometer_measures_specific_force_not_gravity() {
    // Free fall: the accelerometer reads zero; resting in hover it reads +g along body z.
    let fall = paper_with(&["controller.kind=none", "controller.open_loop_thrust=0", "sim.duration=0.5"]);
    let fall = with(
        &fall,
        &["trajectory.kind=hover", "disturbance.force.amplitude=[0,0,0]", "disturbance.torque.amplitude=[0,0,0]"],
    );
    let fall = with(&fall, &["sensors.accel.rate=1000", "sensors.accel.scale_error=[0,0,0.0]"]);
    let records = trace(&fall);
    // Its first sample ends its first period: at t = 0 no force has been applied yet.
    assert!(records[0].samples.accel.is_none() && records[1].samples.accel.is_some());
    for r in records.iter().skip(1) {
        let f = r.samples.accel.expect("every step");
        assert!(f.length() < 1e-9, "free fall at t = {}: {f:?}", r.t);
    }
    let hold = with(&fall, &["controller.open_loop_thrust=1"]);
    let f = trace(&hold)[100].samples.accel.unwrap();
    assert!((f - DVec3::new(0.0, 0.0, 9.81)).length() < 1e-9, "{f:?}");
}

#[test]
fn a_fused_belief_tracks_the_truth_and_latency_compensation_matters() {
    let s = with(&mocap(), &["sim.duration=20", "controller.kind=smc-eso", "sensors.position.latency=0.05"]);
    let compensated = run(&s);
    let naive = run(&with(&s, &["estimator.position.compensate_latency=false"]));
    let c = compensated.belief_position_rmse_m.unwrap();
    let n = naive.belief_position_rmse_m.unwrap();
    // 0.5 mm fixes 50 ms late: the compensated belief is within millimetres (the prediction over the
    // latency); the naive one lags the 1 m/s spiral by up to latency × speed = 50 mm.
    eprintln!("belief position RMSE: compensated {c:?}, naive {n:?}");
    for axis in 0..2 {
        assert!(c[axis] < 3e-3, "compensated {c:?}");
        assert!(n[axis] > 3.0 * c[axis], "naive {n:?} vs compensated {c:?}");
    }
    assert!(compensated.belief_attitude_rmse_deg.unwrap().iter().all(|e| *e < 1.0), "{compensated:?}");
}

#[test]
fn a_control_latency_applies_each_command_that_many_steps_later() {
    let s = paper_with(&["sim.duration=1", "sim.control_latency=0.02"]);
    let records = trace(&s);
    for k in [20, 37, 500, 999] {
        let (now, then) = (&records[k], &records[k - 20]);
        assert_eq!(now.applied, then.control.u, "step {k}: applied {:?}, commanded 20 steps before", now.applied);
    }
    // Before the first delayed command arrives, the first command stands.
    assert_eq!(records[5].applied, records[0].control.u);
}

#[test]
fn the_observer_velocity_source_puts_the_esos_rate_in_the_surface() {
    let s = paper_with(&["sim.duration=2", "controller.kind=smc-eso", "controller.velocity_source=observer"]);
    let c = s.controller.position.c;
    for r in trace(&s).iter().skip(1).step_by(97) {
        let est = r.control.position_estimate.unwrap();
        let e = r.state.position - r.reference.position;
        let expected = c * e + (est.rate - r.reference.velocity);
        assert!((r.control.position_surface - expected).length() < 1e-12, "t = {}", r.t);
    }
}

#[test]
fn an_outage_loses_its_fixes_and_is_measured() {
    let s = with(&mocap(), &["controller.kind=smc", "sim.duration=20", "sensors.position.outages=[[8.0, 2.0]]"]);
    let m = run(&s);
    // 2 s of 20 at 100 Hz (steps 0 to 19 999): 200 of 2000 fixes due.
    assert_eq!(m.position_fixes_lost_fraction, Some(200.0 / 2000.0));
    let o = &m.outages[0];
    assert_eq!((o.start_s, o.duration_s), (8.0, 2.0));
    assert!(o.max_error_during_m > 20.0 * o.error_before_m, "{o:?}");
    let recovery = o.recovery_time_s.expect("the fixes come back");
    // The first fix after the outage arrives one latency (10 ms) after its end and snaps the belief back.
    assert!((0.0099..0.031).contains(&recovery), "recovery {recovery} s");
    assert_eq!(m.outage_max_error_m, Some(o.max_error_during_m));
}

/// The study of docs/src/robustness.md and the report: with noise the position error after the transient has an
/// interior minimum over the position observer's bandwidth, and raising the noise moves it to a lower
/// bandwidth; without noise more bandwidth always helps.
#[test]
fn the_best_observer_bandwidth_is_interior_and_falls_as_noise_rises() {
    use quadsim::analysis::bandwidth;
    let study = bandwidth::study(&bandwidth::scenario(&[]).unwrap(), &bandwidth::OMEGAS, &bandwidth::NOISES).unwrap();
    assert_eq!(study.noises, [0.0, 0.0005, 0.005]);
    let last = study.omegas.len() - 1;
    assert_eq!(study.best(0), last, "without noise the widest bandwidth wins: {:?}", study.rmse[0]);
    let (quiet, noisy) = (study.best(1), study.best(2));
    for (n, best) in [(1, quiet), (2, noisy)] {
        assert!(best > 0 && best < last, "σ = {}: minimum at the edge: {:?}", study.noises[n], study.rmse[n]);
    }
    assert!(noisy < quiet, "best ω0 {} at 5 mm, {} at 0.5 mm", study.omegas[noisy], study.omegas[quiet]);
}

#[test]
fn bad_sensor_and_estimator_values_name_the_key_and_the_range() {
    let bad = |overrides: &[&str]| {
        let overrides: Vec<String> = overrides.iter().map(|o| o.to_string()).collect();
        Scenario::paper().with_overrides(&overrides).unwrap_err().to_string()
    };
    let m = bad(&["sensors.gyro.rate=300"]);
    assert!(m.contains("sensors.gyro.rate = 300 Hz must divide") && m.contains("1000 Hz"), "{m}");
    assert!(m.contains("333.333333 Hz") && m.contains("250.000000 Hz"), "nearest rates: {m}");
    let m = bad(&["sensors.accel.noise_density=-1"]);
    assert!(m.contains("sensors.accel.noise_density = -1 m/s²/√Hz is out of range: allowed [0, 1000]"), "{m}");
    let m = bad(&["sim.duration=1", "sensors.position.latency=1.5"]);
    assert!(m.contains("sensors.position.latency = 1.5 s is not shorter than the run"), "{m}");
    let m = bad(&["sensors.position.latency=0.0105"]);
    assert!(m.contains("must be a whole multiple of sim.dt"), "{m}");
    let m = bad(&["sensors.position.outages=[[58.0, 5.0]]"]);
    assert!(m.contains("sensors.position.outages[0] = [58, 5]") && m.contains("allowed (0, 2] s"), "{m}");
    let m = bad(&["sensors.position.outages=[[70.0, 1.0]]"]);
    assert!(m.contains("sensors.position.outages[0][0] = 70 s is out of range: allowed [0, 60)"), "{m}");
    let m = bad(&["estimator.kind=kalman"]);
    assert!(m.contains("estimator.kind") && m.contains("ideal") && m.contains("fusion"), "{m}");
    let m = bad(&["controller.kind=smc", "controller.velocity_source=observer"]);
    assert!(m.contains("controller.velocity_source = observer needs an observer"), "{m}");
    let m = bad(&["sim.control_latency=-0.01"]);
    assert!(m.contains("sim.control_latency = -0.01 s is out of range"), "{m}");
    let m = bad(&["sim.control_dt=0.005", "sim.control_latency=0.002"]);
    assert!(m.contains("must be a whole multiple of the control period sim.control_dt = 0.005 s"), "{m}");
    let m = bad(&["sensors.position.outages=[[10.0, 3.0], [12.0, 1.0]]"]);
    assert!(m.contains("sensors.position.outages[1] starts at 12 s, inside outages[0] = [10, 3]"), "{m}");
    let m = bad(&["estimator.kind=fusion", "estimator.attitude.kp=0", "estimator.attitude.ki=0.1"]);
    assert!(m.contains("estimator.attitude.ki = 0.1 with kp = 0"), "{m}");
    // A key an estimator does not use is not held against it.
    assert!(Scenario::paper().with_overrides(&["sensors.accel.rate=5".into()]).is_ok());
}

#[test]
fn the_direct_estimator_uses_each_sample_as_it_is() {
    // Fixes every step without noise or delay: the believed position is the truth; the velocity is the
    // backward difference of the last two fixes; the attitude is the gyro integrated alone, so a gyro bias
    // b tilts it by b t (no accelerometer correction).
    let bias = 0.002;
    let s = paper_with(&["trajectory.kind=hover", "sim.duration=5", "controller.kind=smc", "estimator.kind=direct"]);
    let records = trace(&s);
    for w in records.windows(2).skip(1).step_by(101) {
        let (before, now) = (&w[0], &w[1]);
        let b = now.belief.unwrap();
        assert_eq!(b.position, now.state.position, "t = {}", now.t);
        let difference = (now.state.position - before.state.position) / s.sim.dt;
        assert!((b.velocity - difference).length() < 1e-12, "t = {}", now.t);
    }
    // A turn-on gyro bias b: with no accelerometer correction the belief's attitude leaves the level truth
    // at the rate b, so its error grows linearly: twice as large at 5 s as at 2.5 s.
    let biased = with(&s, &[&format!("sensors.gyro.turn_on_bias={bias}")]);
    let records = trace(&biased);
    let error = |t: f64| records[(t / s.sim.dt).round() as usize].estimation_error().2.length();
    let (half, end) = (error(2.5), error(4.999));
    assert!(half > 0.5 * bias * 2.5, "drift {half} rad after 2.5 s for σ_b = {bias} rad/s");
    assert!((end / half - 2.0).abs() < 0.05, "linear growth: {half} at 2.5 s, {end} at 5 s");
}

#[test]
fn without_a_position_source_the_filter_never_gets_a_fix() {
    let s = with(&mocap(), &["sim.duration=5", "controller.kind=smc", "sensors.position.enabled=false"]);
    let records = trace(&s);
    assert!(records.iter().all(|r| r.samples.position.is_none() && !r.samples.position_lost));
    let m = run(&s);
    assert_eq!(m.position_fixes_lost_fraction, None, "no fix was due");
    // Dead-reckoning from t = 0: the belief drifts far beyond the fixes' half millimetre.
    let drift = records.last().unwrap().estimation_error().0.length();
    assert!(drift > 0.01, "{drift}");
}
