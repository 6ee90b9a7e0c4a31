//! The sensors and estimators on their own, against closed forms and independent computations: measured
//! noise statistics (variance, Allan deviation) against the configured densities, fix latency and loss,
//! the attitude filter's time constant and bias estimate, the Kalman filter's gain against the discrete
//! Riccati solution, latency compensation, and the Gaussian draws.

mod rng {
    use quadsim::support::rng::SplitMix64;

    /// The polar method's draws have the standard normal's mean, variance and fourth moment (3), and the
    /// two of a pair are uncorrelated, within 4 standard errors of 10⁵ pairs.
    #[test]
    fn polar_pairs_are_standard_normal() {
        let mut g = SplitMix64::new(9);
        let n = 100_000;
        let (mut m1, mut m2, mut m4, mut cross) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let (a, b) = g.polar_pair();
            m1 += a + b;
            m2 += a * a + b * b;
            m4 += a.powi(4) + b.powi(4);
            cross += a * b;
        }
        let k = 2.0 * n as f64;
        let se = |var: f64, count: f64| 4.0 * (var / count).sqrt();
        assert!((m1 / k).abs() < se(1.0, k), "mean {}", m1 / k);
        assert!((m2 / k - 1.0).abs() < se(2.0, k), "variance {}", m2 / k);
        assert!((m4 / k - 3.0).abs() < se(96.0, k), "fourth moment {}", m4 / k);
        assert!((cross / n as f64).abs() < se(1.0, n as f64), "correlation {}", cross / n as f64);
    }
}

mod imu {
    use glam::DVec3;
    use quadsim::sensors::imu::{Imu, ImuSensorParams};
    use quadsim::support::rng::SplitMix64;

    /// Non-overlapping Allan deviation of `y` (sample period `dt`) at cluster time `tau`.
    fn allan_deviation(y: &[f64], dt: f64, tau: f64) -> f64 {
        let m = (tau / dt).round() as usize;
        let means: Vec<f64> = y.chunks_exact(m).map(|c| c.iter().sum::<f64>() / m as f64).collect();
        let sum: f64 = means.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
        (0.5 * sum / (means.len() - 1) as f64).sqrt()
    }

    fn samples(params: ImuSensorParams, dt: f64, every: usize, n: usize) -> Vec<DVec3> {
        let mut imu = Imu::new(&params, dt, every, SplitMix64::stream(7, 3));
        (0..n).map(|_| imu.sample(DVec3::ZERO)).collect()
    }

    /// The measured white noise of a gyro at 200 Hz: its variance is N² f_s, and its Allan deviation at
    /// τ = 1 s is N (within the sampling error of the estimates, about 3 standard errors).
    #[test]
    fn gyro_noise_variance_and_allan_deviation_match_the_density() {
        let density = 0.005_f64.to_radians(); // MPU-6000's 0.005 °/s/√Hz
        let (dt, every, n) = (0.001, 5, 400_000); // 200 Hz, 2000 s
        let rate = 1.0 / (every as f64 * dt);
        let y = samples(ImuSensorParams { noise_density: density, ..Default::default() }, dt, every, n);
        for axis in 0..3 {
            let x: Vec<f64> = y.iter().map(|v| v[axis]).collect();
            let var = x.iter().map(|v| v * v).sum::<f64>() / n as f64;
            let expected = density * density * rate;
            // Var of a sample variance: 2σ⁴/n.
            assert!((var / expected - 1.0).abs() < 3.0 * (2.0 / n as f64).sqrt(), "axis {axis}: {var} vs {expected}");
            let adev = allan_deviation(&x, 1.0 / rate, 1.0);
            eprintln!(
                "gyro axis {axis}: variance {var:.4e} (N² f_s = {expected:.4e}), Allan deviation at 1 s {adev:.4e} (N = {density:.4e})"
            );
            // 2000 clusters: relative error of an Allan deviation ≈ 1/√(2(M − 1)).
            assert!((adev / density - 1.0).abs() < 3.0 / (2.0 * 1999.0_f64).sqrt(), "axis {axis}: {adev} vs {density}");
        }
    }

    /// A bias random walk alone: after time T the bias has variance K² T per axis (checked over many
    /// independent axes), and the Allan deviation at τ grows as K √(τ/3).
    #[test]
    fn bias_random_walk_grows_as_its_density_says() {
        let k = 1e-4;
        let (dt, n) = (0.01, 100_000); // 100 Hz, 1000 s
        let y = samples(ImuSensorParams { bias_random_walk: k, ..Default::default() }, dt, 1, n);
        let x: Vec<f64> = y.iter().map(|v| v.x).collect();
        let tau = 20.0;
        let adev = allan_deviation(&x, dt, tau);
        let expected = k * (tau / 3.0).sqrt();
        eprintln!("bias walk: Allan deviation at {tau} s {adev:.4e} (K √(τ/3) = {expected:.4e})");
        // 50 clusters of a random walk: the estimate's spread is wide (≈ 20 % per standard error).
        assert!((adev / expected - 1.0).abs() < 0.5, "{adev} vs {expected}");
        // Across independent streams, the end bias's variance is K² T.
        let mut sum_sq = 0.0;
        let streams = 400;
        for s in 0..streams {
            let params = ImuSensorParams { bias_random_walk: k, ..Default::default() };
            let mut imu = Imu::new(&params, dt, 1, SplitMix64::stream(11, s));
            for _ in 0..1000 {
                imu.sample(DVec3::ZERO);
            }
            sum_sq += imu.bias().length_squared();
        }
        let var = sum_sq / (3.0 * streams as f64);
        let expected = k * k * 10.0;
        eprintln!("bias walk: variance after 10 s {var:.4e} (K² T = {expected:.4e})");
        assert!((var / expected - 1.0).abs() < 3.0 * (2.0 / (3.0 * streams as f64)).sqrt(), "{var} vs {expected}");
    }

    #[test]
    fn scale_error_turn_on_bias_and_range_act_as_written() {
        let params =
            ImuSensorParams { scale_error: DVec3::new(0.01, 0.0, -0.02), range: Some(2.0), ..Default::default() };
        let mut imu = Imu::new(&params, 0.001, 1, SplitMix64::new(1));
        let y = imu.sample(DVec3::new(1.0, -3.0, 1.0));
        assert_eq!(y, DVec3::new(1.01, -2.0, 0.98));
        let params = ImuSensorParams { turn_on_bias: 0.1, ..Default::default() };
        let biases: Vec<f64> =
            (0..2000).map(|s| Imu::new(&params, 0.001, 1, SplitMix64::stream(3, s)).sample(DVec3::ZERO).y).collect();
        let sd = (biases.iter().map(|b| b * b).sum::<f64>() / biases.len() as f64).sqrt();
        assert!((sd / 0.1 - 1.0).abs() < 3.0 * (0.5 / 2000.0_f64).sqrt(), "{sd}");
    }
}

mod fix {
    use glam::DVec3;
    use quadsim::sensors::fix::{FixSample, FixSource, FixSourceParams};
    use quadsim::support::rng::SplitMix64;

    #[test]
    fn fixes_arrive_after_their_latency_and_outages_lose_them() {
        let params = FixSourceParams {
            enabled: true,
            rate: Some(100.0),
            latency: 0.02,
            outages: vec![[0.5, 0.1]],
            ..Default::default()
        };
        let dt = 0.001;
        let mut source = FixSource::new(&params, dt, SplitMix64::new(2));
        let (mut sampled, mut lost, mut arrivals) = (0, 0, Vec::new());
        for step in 0..1000 {
            let t = step as f64 * dt;
            match source.sample(step, t, DVec3::splat(t)) {
                FixSample::Sampled(_) => sampled += 1,
                FixSample::Lost => lost += 1,
                FixSample::NotDue => {}
            }
            while let Some(fix) = source.arrived(step) {
                arrivals.push((step, fix));
            }
        }
        assert_eq!((sampled, lost), (90, 10));
        for (step, fix) in &arrivals {
            assert_eq!(*step, (fix.time / dt).round() as usize + 20);
            assert_eq!(fix.value, DVec3::splat(fix.time));
        }
    }

    #[test]
    fn drop_probability_is_the_fraction_lost() {
        let params = FixSourceParams { enabled: true, drop_probability: 0.3, ..Default::default() };
        let mut source = FixSource::new(&params, 0.001, SplitMix64::new(5));
        let n = 20_000;
        let lost = (0..n).filter(|&k| source.sample(k, k as f64 * 0.001, DVec3::ZERO) == FixSample::Lost).count();
        let p = lost as f64 / n as f64;
        assert!((p - 0.3).abs() < 3.0 * (0.3 * 0.7 / n as f64).sqrt(), "{p}");
    }
}

mod attitude {
    use glam::{DQuat, DVec3};
    use quadsim::estimator::attitude::{AttitudeFilter, AttitudeFilterParams};
    use quadsim::model::quaternion;

    /// A stationary vehicle tilted by a small roll, the estimate starting level: the tilt error decays as
    /// e^{−k_P t}, so after one time constant 1/k_P it is e^{−1} of the start.
    #[test]
    fn a_stationary_estimate_converges_to_the_tilt_with_the_time_constant_one_over_kp() {
        let kp = 2.0;
        let truth = quaternion::from_euler(DVec3::new(0.01, -0.005, 0.3));
        let specific_force = truth.inverse() * DVec3::new(0.0, 0.0, 9.81);
        let gains = AttitudeFilterParams { kp, ki: 0.0, heading_gain: 0.0, linear_acceleration_time_constant: 0.0 };
        let mut filter = AttitudeFilter::new(gains, quaternion::from_euler(DVec3::new(0.0, 0.0, 0.3)));
        let tilt_error =
            |f: &AttitudeFilter| (f.attitude().inverse() * DVec3::Z).angle_between(truth.inverse() * DVec3::Z);
        let e0 = tilt_error(&filter);
        let dt = 0.001;
        let steps = (1.0 / kp / dt).round() as usize;
        for _ in 0..=steps {
            filter.update(dt, DVec3::ZERO, Some(specific_force), None);
        }
        let ratio = tilt_error(&filter) / e0;
        assert!((ratio - (-1.0_f64).exp()).abs() < 2e-3, "e(τ)/e(0) = {ratio}");
    }

    /// A constant gyro bias is learnt: with k_I > 0 the estimate of a stationary, level vehicle ends with
    /// b̂ = b and no tilt error.
    #[test]
    fn the_gyro_bias_is_estimated() {
        let bias = DVec3::new(0.02, -0.01, 0.0);
        let gains =
            AttitudeFilterParams { kp: 1.0, ki: 0.2, heading_gain: 0.0, linear_acceleration_time_constant: 0.0 };
        let mut filter = AttitudeFilter::new(gains, DQuat::IDENTITY);
        for _ in 0..60_000 {
            filter.update(0.001, bias, Some(DVec3::new(0.0, 0.0, 9.81)), None);
        }
        assert!((filter.bias() - bias).truncate().length() < 1e-6, "{:?}", filter.bias());
        assert!((filter.attitude().inverse() * DVec3::Z - DVec3::Z).length() < 1e-6);
    }

    /// The heading term pulls yaw to the heading fix with rate k_h.
    #[test]
    fn a_heading_fix_corrects_yaw_at_its_gain() {
        let gains =
            AttitudeFilterParams { kp: 1.0, ki: 0.0, heading_gain: 0.5, linear_acceleration_time_constant: 0.0 };
        let mut filter = AttitudeFilter::new(gains, DQuat::IDENTITY);
        let dt = 0.001;
        for _ in 0..=2000 {
            filter.update(dt, DVec3::ZERO, Some(DVec3::new(0.0, 0.0, 9.81)), Some(0.01));
        }
        let yaw = quadsim::model::euler::EulerView::of(filter.attitude()).angles.z;
        let expected = 0.01 * (1.0 - (-0.5_f64 * 2.0).exp());
        assert!((yaw - expected).abs() < 2e-5, "{yaw} vs {expected}");
    }
}

mod position {
    use std::collections::VecDeque;

    use glam::{DMat3, DVec3};
    use quadsim::estimator::position::{FixKind, PositionFilter, PositionFilterParams};

    /// A matrix written row by row.
    fn rows(m: [[f64; 3]; 3]) -> DMat3 {
        DMat3::from_cols_array_2d(&m).transpose()
    }

    /// The a-priori covariance of the discrete algebraic Riccati equation
    /// P = F P Fᵀ − F P Hᵀ (H P Hᵀ + r)⁻¹ H P Fᵀ + Q with H = (1, 0, 0), by the structure-preserving
    /// doubling algorithm (Chu, Fan, Lin and Wang 2004) applied to the dual (control) form A = Fᵀ,
    /// G = Hᵀ r⁻¹ H, H₀ = Q: A' = A (I + G H)⁻¹ A, G' = G + A (I + G H)⁻¹ G Aᵀ, H' = H + Aᵀ H (I + G H)⁻¹ A
    /// → P. Independent of the filter's sequential updates.
    fn riccati(f: DMat3, q: DMat3, r: f64) -> DMat3 {
        let mut g = DMat3::ZERO;
        g.x_axis.x = 1.0 / r;
        let (mut a, mut h) = (f.transpose(), q);
        for _ in 0..60 {
            let w = (DMat3::IDENTITY + g * h).inverse();
            (a, g, h) = (a * w * a, g + a * w * g * a.transpose(), h + a.transpose() * h * w * a);
        }
        h
    }

    /// With fixes every T_f = 10 accelerometer periods the filter's gain settles to the Riccati gain of the
    /// model sampled at T_f, whose F and Q are written here for T_f directly (so the test also checks that
    /// ten of the filter's steps compose into one of T_f).
    #[test]
    fn the_steady_state_gain_is_the_discrete_riccati_gain() {
        let (qa, qb, sigma, period, every) = (0.7, 0.05, 0.05, 0.002, 10);
        let params = PositionFilterParams {
            acceleration_noise: DVec3::splat(qa),
            bias_noise: DVec3::splat(qb),
            bias_start: DVec3::ONE,
            ..Default::default()
        };
        let start = (DVec3::ZERO, DVec3::ZERO);
        let mut filter = PositionFilter::new(
            &params,
            (DVec3::splat(sigma), DVec3::ONE),
            period,
            0.0,
            start,
            (DVec3::ONE, DVec3::ONE),
        );
        let mut t = 0.0;
        for k in 1..=100_000 {
            t += period;
            filter.propagate(t, DVec3::ZERO);
            if k % every == 0 {
                filter.correct(FixKind::Position, t, DVec3::ZERO);
            }
        }
        let tf = period * every as f64;
        let f = rows([[1.0, tf, -tf * tf / 2.0], [0.0, 1.0, -tf], [0.0, 0.0, 1.0]]);
        let (a2, b2) = (qa * qa, qb * qb);
        let q = rows([
            [
                a2 * tf.powi(3) / 3.0 + b2 * tf.powi(5) / 20.0,
                a2 * tf * tf / 2.0 + b2 * tf.powi(4) / 8.0,
                -b2 * tf.powi(3) / 6.0,
            ],
            [a2 * tf * tf / 2.0 + b2 * tf.powi(4) / 8.0, a2 * tf + b2 * tf.powi(3) / 3.0, -b2 * tf * tf / 2.0],
            [-b2 * tf.powi(3) / 6.0, -b2 * tf * tf / 2.0, b2 * tf],
        ]);
        let p = riccati(f, q, sigma * sigma);
        let s = p.x_axis.x + sigma * sigma;
        let k = p.x_axis / s;
        let got = filter.last_gain[0];
        for i in 0..3 {
            assert!((got[i] / k[i] - 1.0).abs() < 1e-8, "K[{i}] {} vs {}", got[i], k[i]);
        }
        // And the Riccati solution is one: its residual vanishes.
        let fp = f * p;
        let predicted = fp * f.transpose() + q;
        for i in 0..3 {
            for j in 0..3 {
                let at = |m: DMat3| m.col(j)[i];
                let residual = at(predicted) - fp.col(0)[i] * fp.col(0)[j] / s - at(p);
                assert!(residual.abs() < 1e-10 * at(p).abs().max(1e-12), "residual {residual} at ({i}, {j})");
            }
        }
    }

    /// A constant accelerometer error is learnt as the bias: after a while the estimate holds b̂ = the error
    /// and, dead-reckoning through a fix outage, drifts far less than a filter allowed no bias.
    #[test]
    fn a_constant_acceleration_error_is_estimated_and_removed() {
        let error = 0.1;
        let run = |qb: f64, sigma_b0: f64| {
            let params = PositionFilterParams {
                acceleration_noise: DVec3::splat(0.05),
                bias_noise: DVec3::splat(qb),
                bias_start: DVec3::splat(sigma_b0),
                ..Default::default()
            };
            let mut f = PositionFilter::new(
                &params,
                (DVec3::splat(1e-3), DVec3::ONE),
                0.001,
                0.0,
                (DVec3::ZERO, DVec3::ZERO),
                (DVec3::splat(1e-3), DVec3::splat(0.1)),
            );
            // The vehicle hovers at the origin; the rotated accelerometer says +0.1 m/s² on z.
            for k in 1..=30_000 {
                let t = k as f64 * 0.001;
                f.propagate(t, DVec3::new(0.0, 0.0, error));
                if k % 10 == 0 && k <= 20_000 {
                    f.correct(FixKind::Position, t, DVec3::ZERO);
                }
            }
            (f.bias().z, f.estimate().0.z)
        };
        let (bias, drift) = run(0.02, 0.2);
        assert!((bias - error).abs() < 1e-3, "b̂ = {bias}");
        assert!(drift.abs() < 0.01, "drift over 10 s of outage: {drift}");
        let (_, drift_without) = run(0.0, 0.0);
        // Without a bias (none to start with, none to walk): ½ · 0.1 · 10² = 5 m less what the velocity
        // absorbed.
        assert!(drift_without.abs() > 1.0, "{drift_without}");
    }

    /// A filter whose fixes arrive 60 ms late but are applied at their sample time holds, once a fix has
    /// arrived, exactly the estimate of a filter that had each of those fixes at its sample time (the only
    /// difference latency may make is the fixes not yet arrived); applied on arrival instead, they leave the
    /// estimate lagging.
    #[test]
    fn latency_compensation_removes_the_lag_of_delayed_fixes() {
        let (period, every, delay) = (0.001, 20, 60);
        let truth = |k: usize| {
            let t = k as f64 * period;
            DVec3::new((2.0 * t).sin(), 0.5 * t * t, 0.0)
        };
        // A slightly wrong accelerometer, so that the fixes matter.
        let input = |k: usize| {
            let t = k as f64 * period;
            DVec3::new(-4.0 * (2.0 * t).sin() + 0.05, 0.98, 0.0)
        };
        let make = |compensate| {
            let params = PositionFilterParams {
                acceleration_noise: DVec3::splat(0.3),
                compensate_latency: compensate,
                ..Default::default()
            };
            PositionFilter::new(
                &params,
                (DVec3::splat(0.01), DVec3::ONE),
                period,
                0.1,
                (DVec3::new(0.1, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0)),
                (DVec3::splat(0.1), DVec3::splat(0.1)),
            )
        };
        // The filter that had every fix sampled up to `last_fix` at its sample time, at step `k`.
        let reference = |k: usize, last_fix: usize| {
            let mut f = make(true);
            for j in 1..=k {
                f.propagate(j as f64 * period, input(j));
                if j % every == 0 && j <= last_fix {
                    f.correct(FixKind::Position, j as f64 * period, truth(j));
                }
            }
            f.estimate().0
        };
        let (mut late, mut naive) = (make(true), make(false));
        let mut queue = VecDeque::new();
        for k in 1..=3500 {
            let t = k as f64 * period;
            late.propagate(t, input(k));
            naive.propagate(t, input(k));
            if k % every == 0 {
                queue.push_back((k + delay, t, truth(k)));
            }
            while let Some(&(due, ts, z)) = queue.front() {
                if due > k {
                    break;
                }
                queue.pop_front();
                late.correct(FixKind::Position, ts, z);
                naive.correct(FixKind::Position, ts, z);
            }
            if [1500, 2500, 3500].contains(&k) {
                let expected = reference(k, k - delay);
                let compensated = (late.estimate().0 - expected).length();
                let uncompensated = (naive.estimate().0 - expected).length();
                assert!(compensated < 1e-12, "t = {t}: compensated {compensated}");
                assert!(uncompensated > 1e-3, "t = {t}: uncompensated {uncompensated}");
            }
        }
    }

    /// Position fixes 10 ms late and velocity fixes 100 ms late, both at 50 Hz: a slow velocity fix arriving
    /// after faster position fixes that were sampled later must not erase their corrections. Once applied, the
    /// estimate equals (to rounding: sequential updates in another order) that of a filter given every fix
    /// that has arrived, at its sample time.
    #[test]
    fn fixes_of_different_latencies_all_keep_their_corrections() {
        let (period, every, position_delay, velocity_delay) = (0.001, 20, 10, 100);
        let truth = |k: usize| {
            let t = k as f64 * period;
            (DVec3::new((2.0 * t).sin(), 0.5 * t * t, 0.0), DVec3::new(2.0 * (2.0 * t).cos(), t, 0.0))
        };
        let input = |k: usize| {
            let t = k as f64 * period;
            DVec3::new(-4.0 * (2.0 * t).sin() + 0.05, 0.98, 0.0)
        };
        let make = || {
            let params = PositionFilterParams { acceleration_noise: DVec3::splat(0.3), ..Default::default() };
            PositionFilter::new(
                &params,
                (DVec3::splat(0.01), DVec3::splat(0.05)),
                period,
                0.15,
                (DVec3::new(0.1, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0)),
                (DVec3::splat(0.1), DVec3::splat(0.1)),
            )
        };
        // Every fix that has arrived by step k, at its sample time.
        let reference = |k: usize| {
            let mut f = make();
            for j in 1..=k {
                f.propagate(j as f64 * period, input(j));
                if j % every == 0 {
                    let t = j as f64 * period;
                    if j + position_delay <= k {
                        f.correct(FixKind::Position, t, truth(j).0);
                    }
                    if j + velocity_delay <= k {
                        f.correct(FixKind::Velocity, t, truth(j).1);
                    }
                }
            }
            f.estimate()
        };
        let mut late = make();
        let mut queue: Vec<(usize, FixKind, usize)> = Vec::new();
        for k in 1..=1500 {
            late.propagate(k as f64 * period, input(k));
            if k % every == 0 {
                queue.push((k + position_delay, FixKind::Position, k));
                queue.push((k + velocity_delay, FixKind::Velocity, k));
            }
            let (due, waiting): (Vec<_>, Vec<_>) = queue.into_iter().partition(|(arrival, ..)| *arrival <= k);
            queue = waiting;
            for (_, kind, j) in due {
                let z = if kind == FixKind::Position { truth(j).0 } else { truth(j).1 };
                late.correct(kind, j as f64 * period, z);
            }
            if [730, 1111, 1500].contains(&k) {
                let (p, v) = late.estimate();
                let (p_ref, v_ref) = reference(k);
                assert!((p - p_ref).length() < 1e-9, "t = {k} ms: position {p} vs {p_ref}");
                assert!((v - v_ref).length() < 1e-9, "t = {k} ms: velocity {v} vs {v_ref}");
            }
        }
    }
}
