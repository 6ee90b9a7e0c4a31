//! Integrator order, trajectory derivatives, the rotor mixer, the observers' algebra and an observer tracking
//! a known disturbance — each against an independent computation.

use glam::{DMat3, DVec3};
use num_complex::Complex64;
use quadsim::control::observer::{
    Cubic, Discretization, EsoGains, EsoLoop, discrete_error_matrix, discrete_polynomial, error_polynomial,
    estimation_error_response,
};
use quadsim::control::{CommandFilter, CommandFilterParams};
use quadsim::model::{Mixer, VehicleParams, rk4};
use quadsim::support::linalg::expm3;
use quadsim::world::disturbance::{Disturbance, DisturbanceParams, DisturbanceSampler, Gust};
use quadsim::world::trajectory::{TrajectoryKind, TrajectoryParams};

use crate::common::assert_close;

/// Global error of RK4 on the harmonic oscillator ẍ = −x over [0, 2π] for n steps.
fn oscillator_error(n: usize) -> f64 {
    let h = std::f64::consts::TAU / n as f64;
    let mut y = [1.0, 0.0];
    for i in 0..n {
        y = rk4(i as f64 * h, h, &y, |_, y| [y[1], -y[0]]);
    }
    ((y[0] - 1.0).powi(2) + y[1].powi(2)).sqrt()
}

#[test]
fn rk4_is_fourth_order_on_the_harmonic_oscillator() {
    let errors: Vec<f64> = [50, 100, 200, 400].map(oscillator_error).to_vec();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!((3.9..4.1).contains(&order), "observed order {order}, errors {errors:?}");
    }
}

#[test]
fn rk4_is_fourth_order_with_time_varying_input() {
    // ẋ = cos(t) x has x(t) = exp(sin t): the input must be evaluated at the stage times for order 4.
    let err = |n: usize| {
        let h = 3.0 / n as f64;
        let mut x = 1.0;
        for i in 0..n {
            x = rk4(i as f64 * h, h, &x, |t, x| t.cos() * x);
        }
        (x - 3.0f64.sin().exp()).abs()
    };
    let order = (err(100) / err(200)).log2();
    assert!((3.8..4.2).contains(&order), "observed order {order}");
}

/// Central differences of a trajectory's position, velocity and yaw against its analytic derivatives.
#[test]
fn trajectory_derivatives_match_finite_differences() {
    for kind in TrajectoryKind::ALL {
        let traj = TrajectoryParams { kind, ..TrajectoryParams::default() };
        let h = 1e-5;
        for t in [0.0, 0.7, 3.3, 12.5, 41.0] {
            let (a, b, r) = (traj.reference(t - h), traj.reference(t + h), traj.reference(t));
            let dv = (b.position - a.position) / (2.0 * h);
            let da = (b.velocity - a.velocity) / (2.0 * h);
            assert!((dv - r.velocity).abs().max_element() < 1e-7, "{kind:?} velocity at {t}: {dv} vs {}", r.velocity);
            assert!((da - r.acceleration).abs().max_element() < 1e-7, "{kind:?} acceleration at {t}");
            assert_close((b.yaw - a.yaw) / (2.0 * h), r.yaw_rate, 1e-7, "yaw rate");
            assert_close((b.yaw_rate - a.yaw_rate) / (2.0 * h), r.yaw_acceleration, 1e-7, "yaw acceleration");
        }
    }
}

#[test]
fn the_reference_sampler_agrees_with_the_reference() {
    for kind in TrajectoryKind::ALL {
        let traj = TrajectoryParams { kind, ..TrajectoryParams::default() };
        let h = 0.001;
        let mut sampler = quadsim::world::trajectory::ReferenceSampler::new(traj, h);
        let mut worst: f64 = 0.0;
        for k in (0..60_000).chain(7..50) {
            let (a, b) = (sampler.at_step(k), traj.reference(k as f64 * h));
            worst = worst
                .max((a.position - b.position).abs().max_element())
                .max((a.acceleration - b.acceleration).abs().max_element())
                .max((a.yaw - b.yaw).abs())
                .max((a.yaw_acceleration - b.yaw_acceleration).abs());
        }
        assert!(worst < 1e-12, "{kind:?}: sampler drifted by {worst:e}");
    }
}

#[test]
fn spiral_is_the_papers() {
    let r = TrajectoryParams::default().reference(10.0);
    assert_close(r.position.x, 2.5 * (0.4f64 * 10.0).cos(), 1e-12, "x_d");
    assert_close(r.position.y, 2.5 * (0.4f64 * 10.0).sin(), 1e-12, "y_d");
    assert_close(r.position.z, 1.0 + 0.3 * 10.0, 1e-12, "z_d");
    assert_close(r.yaw, 0.6 * (std::f64::consts::TAU * 0.3 * 10.0).sin(), 1e-12, "ψ_d");
}

#[test]
fn mixer_round_trips_and_matches_eq3() {
    let params = VehicleParams::default();
    let mixer = Mixer::new(&params);
    let speed_sq = [2.1e6, 2.6e6, 2.3e6, 2.9e6];
    let u = mixer.wrench(quadsim::model::frame::per_rotor(&speed_sq));
    let (b, l, d) = (params.lift_coefficient, params.arm_length, params.drag_coefficient);
    let [s1, s2, s3, s4] = speed_sq;
    assert_close(u[0], b * (s1 + s2 + s3 + s4), 1e-12, "u1");
    assert_close(u[1], l * b * (s4 - s2), 1e-12, "u2");
    assert_close(u[2], l * b * (s3 - s1), 1e-12, "u3");
    assert_close(u[3], d * (s1 - s2 + s3 - s4), 1e-14, "u4");
    let back = mixer.speed_squared(u);
    for i in 0..4 {
        assert_close(back[i], speed_sq[i], 1e-6, "ω² round trip");
    }
    let hover = mixer.speed_squared([params.mass * params.gravity, 0.0, 0.0, 0.0]);
    for s in &hover[..4] {
        assert_close(*s, 1.2 * 9.81 / (4.0 * 1.2e-6), 1e-6, "hover ω²");
        assert_close(s.sqrt(), 1566.0, 1.0, "hover speed (the paper's Table 2: about 1566 rad/s)");
    }
}

#[test]
fn cubic_roots_match_closed_forms() {
    // (λ + a)(λ² + 2ζωλ + ω²), with complex and with real quadratic roots.
    for (a, zeta, w) in [(7.0, 0.3, 40.0), (250.0, 1.5, 12.0), (0.5, 0.05, 300.0)] {
        let cubic = Cubic { a2: a + 2.0 * zeta * w, a1: 2.0 * zeta * w * a + w * w, a0: a * w * w };
        let mut expected = vec![Complex64::new(-a, 0.0)];
        let disc = zeta * zeta - 1.0;
        if disc < 0.0 {
            expected.push(Complex64::new(-zeta * w, w * (-disc).sqrt()));
            expected.push(Complex64::new(-zeta * w, -w * (-disc).sqrt()));
        } else {
            expected.push(Complex64::new(-zeta * w + w * disc.sqrt(), 0.0));
            expected.push(Complex64::new(-zeta * w - w * disc.sqrt(), 0.0));
        }
        for e in &expected {
            let nearest = cubic.roots().iter().map(|r| (r - e).norm()).fold(f64::INFINITY, f64::min);
            assert!(nearest < 1e-9 * e.norm().max(1.0), "root {e} of {cubic:?} missing: {:?}", cubic.roots());
        }
    }
}

#[test]
fn bandwidth_gains_put_a_triple_pole_at_minus_omega0() {
    for (omega0, g) in [(100.0, 1.0), (100.0, 1.0 / 1.2), (35.0, 1.0 / 3.0)] {
        let gains = EsoGains::from_bandwidth(omega0, g);
        let p = error_polynomial(&gains, g);
        assert_close(p.a2, 3.0 * omega0, 1e-9, "β1");
        assert_close(p.a1, 3.0 * omega0 * omega0, 1e-6, "β2");
        assert_close(p.a0, omega0.powi(3), 1e-3, "g β3");
        // A triple root is ill-conditioned: its computed roots scatter by about ε^(1/3) of ω0.
        for r in p.roots() {
            assert!((r - Complex64::new(-omega0, 0.0)).norm() < 1e-4 * omega0, "root {r}");
        }
    }
}

#[test]
fn table3_position_gains_are_not_a_triple_pole() {
    // docs/src/decisions.md: with d̂ in newtons the position ESO's constant term is β3/m, not ω0³.
    let gains = EsoGains { beta1: 300.0, beta2: 3.0e4, beta3: 1.0e6 };
    let p = error_polynomial(&gains, 1.0 / 1.2);
    assert_close(p.a0, 1.0e6 / 1.2, 1e-6, "β3/m");
    let roots = p.roots();
    for r in roots {
        assert!(p.eval(r).norm() < 1e-6 * 1.0e6, "p({r}) = {}", p.eval(r));
        assert!(r.re < 0.0, "stable root {r}");
    }
    // Vieta: the roots sum to −β1 and multiply to −β3/m.
    let sum: Complex64 = roots.iter().sum();
    let product: Complex64 = roots.iter().product();
    assert_close(sum.re, -300.0, 1e-6, "Σλ");
    assert_close(product.re, -1.0e6 / 1.2, 1e-3, "Πλ");
    assert!(roots.iter().any(|r| (r.re + 100.0).abs() > 5.0), "not all at −100: {roots:?}");
}

#[test]
fn routh_hurwitz_flags_the_eq16_loop() {
    // Eq. 18 with k = β2: λ³ + 300 λ² + 0 λ + β3/m.
    let names =
        quadsim::control::observer::CubicNames { a2: "β1".into(), a1: "(β2 − k)".into(), a0: "β3/m".into() };
    let p = Cubic { a2: 300.0, a1: 0.0, a0: 1.0e6 / 1.2 };
    let conditions = p.routh_hurwitz(&names);
    let failed: Vec<&str> = conditions.iter().filter(|c| !c.holds).map(|c| c.condition.as_str()).collect();
    assert_eq!(failed, ["(β2 − k) > 0", "β1·(β2 − k) > β3/m"]);
    assert!(p.roots().iter().any(|r| r.re > 0.0), "an unstable root: {:?}", p.roots());
}

/// The characteristic polynomial z³ + c2 z² + c1 z + c0 of a 3×3 matrix.
fn charpoly(m: &DMat3) -> [f64; 3] {
    let a = m.transpose().to_cols_array_2d(); // rows
    let trace = a[0][0] + a[1][1] + a[2][2];
    let minors = a[0][0] * a[1][1] - a[0][1] * a[1][0] + a[0][0] * a[2][2] - a[0][2] * a[2][0] + a[1][1] * a[2][2]
        - a[1][2] * a[2][1];
    [-trace, minors, -m.determinant()]
}

#[test]
fn discrete_observers_have_the_intended_error_poles() {
    let gains = EsoGains { beta1: 300.0, beta2: 3.0e4, beta3: 1.0e6 };
    let g = 1.0 / 1.2;
    for h in [0.001, 0.004, 0.01] {
        // Exact: the poles e^{λh} of the continuous design.
        let exact = charpoly(&discrete_error_matrix(&gains, g, h, Discretization::Exact));
        let wanted = discrete_polynomial(&error_polynomial(&gains, g), h);
        for i in 0..3 {
            assert_close(exact[i], wanted[i], 1e-9, "exact discrete polynomial");
        }
        // Euler: (z − 1)³ + hβ1 (z − 1)² + h²β2 (z − 1) + h³ g β3, expanded.
        let euler = charpoly(&discrete_error_matrix(&gains, g, h, Discretization::Euler));
        let (b1, b2, b3) = (h * gains.beta1, h * h * gains.beta2, h.powi(3) * g * gains.beta3);
        let expected = [-3.0 + b1, 3.0 - 2.0 * b1 + b2, -1.0 + b1 - b2 + b3];
        for i in 0..3 {
            assert_close(euler[i], expected[i], 1e-9, "Euler discrete polynomial");
        }
    }
}

/// Samples of y(t) for y'' = (A/m) sin(ωt), y(0) = 0, ẏ(0) = 0: y = (A/(mω)) t − (A/(mω²)) sin ωt.
fn forced_double_integrator(amplitude: f64, omega: f64, mass: f64, t: f64) -> f64 {
    amplitude / (mass * omega) * t - amplitude / (mass * omega * omega) * (omega * t).sin()
}

#[test]
fn eso_tracks_a_sinusoidal_force_as_its_transfer_function_predicts() {
    let (mass, amplitude, omega, h) = (1.2, 0.5, std::f64::consts::TAU * 0.6, 0.001);
    let gains = EsoGains { beta1: 300.0, beta2: 3.0e4, beta3: 1.0e6 };
    let g = 1.0 / mass;
    for method in [Discretization::Exact, Discretization::Euler] {
        let mut eso = EsoLoop::new([gains; 3], g, h, method, DVec3::ZERO, DVec3::ZERO);
        let (mut raw, mut compensated, mut n) = (0.0, 0.0, 0usize);
        for k in 0..20_000 {
            let t = k as f64 * h;
            let y = forced_double_integrator(amplitude, omega, mass, t);
            let d = amplitude * (omega * t).sin();
            let e_o = y - eso.value.x;
            if t >= 5.0 {
                raw += (d - eso.disturbance().x).powi(2);
                compensated += (d - eso.disturbance().x - gains.beta2 * mass * e_o).powi(2);
                n += 1;
            }
            eso.update(DVec3::splat(y), DVec3::ZERO);
        }
        let rms = |s: f64| (s / n as f64).sqrt();
        let prediction = |k: f64| estimation_error_response(&gains, g, k, omega).norm() * amplitude / 2f64.sqrt();
        let rel = |measured: f64, predicted: f64| (measured - predicted).abs() / predicted;
        let (raw, compensated) = (rms(raw), rms(compensated));
        assert!(rel(raw, prediction(0.0)) < 0.05, "{method:?}: d̂ error {raw:.5} vs {:.5}", prediction(0.0));
        match method {
            // Euler's velocity gain is h β2, so k = β2 cancels as in continuous time; what is left is of the
            // order ω0 h = 0.1 of a small error, against a continuous prediction.
            Discretization::Euler => assert!(
                rel(compensated, prediction(gains.beta2)) < 0.25,
                "d̂ + k m e_o error {compensated:.5} vs {:.5}",
                prediction(gains.beta2)
            ),
            // The pole-mapped gain differs from h β2 at O(h): the cancellation is partial.
            Discretization::Exact => assert!(compensated < raw / 3.0, "{compensated} vs {raw}"),
        }
    }
}

#[test]
fn eso_converges_to_a_constant_disturbance() {
    let (mass, force, h) = (1.2, 0.7, 0.001);
    let gains = EsoGains::from_bandwidth(60.0, 1.0 / mass);
    let mut eso = EsoLoop::new([gains; 3], 1.0 / mass, h, Discretization::Exact, DVec3::ZERO, DVec3::ZERO);
    for k in 0..3000 {
        let t = k as f64 * h;
        let y = 0.5 * force / mass * t * t;
        eso.update(DVec3::splat(y), DVec3::ZERO);
    }
    assert_close(eso.disturbance().x, force, 1e-6, "d̂ of a constant force");
}

#[test]
fn command_filter_matches_the_critically_damped_step_response() {
    let params = CommandFilterParams { natural_frequency: 50.0, damping: 1.0, ..CommandFilterParams::default() };
    let h = 0.001;
    let mut f = CommandFilter::new(&params, quadsim::control::CommandDerivatives::Filter, h);
    f.derivatives(glam::DVec2::ZERO); // start at rest on 0
    let u = glam::DVec2::new(0.3, -0.1);
    for k in 1..=200 {
        f.advance(u);
        let t = k as f64 * h;
        let w = params.natural_frequency;
        let x1 = 1.0 - (1.0 + w * t) * (-w * t).exp();
        let x2 = w * w * t * (-w * t).exp();
        assert_close(f.value.x, 0.3 * x1, 1e-12, "x1");
        assert_close(f.rate.y, -0.1 * x2, 1e-10, "x2");
    }
}

#[test]
fn expm_matches_closed_forms() {
    // A rotation generator: exp(θ K) is the rotation by θ about z.
    let theta = 2.7;
    let k = DMat3::from_cols(DVec3::new(0.0, theta, 0.0), DVec3::new(-theta, 0.0, 0.0), DVec3::ZERO);
    let r = expm3(&k);
    let expected = DMat3::from_rotation_z(theta);
    assert!(r.abs_diff_eq(expected, 1e-13), "{r} vs {expected}");
    let d = DMat3::from_diagonal(DVec3::new(-40.0, 0.5, 3.0));
    let e = expm3(&d);
    assert!(e.abs_diff_eq(DMat3::from_diagonal(DVec3::new((-40.0f64).exp(), 0.5f64.exp(), 3.0f64.exp())), 1e-12));
}

#[test]
fn disturbances_are_the_papers_and_the_sampler_agrees_with_them() {
    let params = DisturbanceParams::paper_force();
    let d = Disturbance::new(&params, 0, 0);
    let t = 2.345;
    let expected = DVec3::new(
        0.5 * (std::f64::consts::TAU * 0.6 * t).sin(),
        0.4 * (std::f64::consts::TAU * 0.8 * t + std::f64::consts::FRAC_PI_3).sin(),
        0.3 * (std::f64::consts::TAU * 0.4 * t + std::f64::consts::FRAC_PI_6).sin(),
    );
    assert!((d.at(t) - expected).abs().max_element() < 1e-15);

    let mut with_gust = params.clone();
    with_gust.gusts.push(Gust { start: 1.0, duration: 2.0, value: DVec3::new(0.0, 1.0, 0.0), rise: 0.25 });
    with_gust.random.std = DVec3::new(0.1, 0.0, 0.2);
    let d = Disturbance::new(&with_gust, 7, 0);
    let h = 0.001;
    let mut sampler = DisturbanceSampler::new(d.clone(), h);
    let mut worst: f64 = 0.0;
    for k in (0..60_000).chain(100..200) {
        let stages = sampler.stages(k);
        let t = k as f64 * h;
        for (value, time) in stages.iter().zip([t, t + 0.5 * h, (k + 1) as f64 * h]) {
            worst = worst.max((*value - d.at(time)).abs().max_element());
        }
    }
    assert!(worst < 1e-12, "sampler drifted from the exact disturbance by {worst:e}");
}

#[test]
fn random_disturbance_is_seeded_and_has_the_requested_spread() {
    let mut params = DisturbanceParams::default();
    params.random.std = DVec3::new(0.3, 0.0, 0.0);
    params.random.bandwidth = 2.0;
    let a = Disturbance::new(&params, 42, 0);
    let b = Disturbance::new(&params, 42, 0);
    let c = Disturbance::new(&params, 43, 0);
    let samples: Vec<f64> = (0..200_000).map(|i| a.at(i as f64 * 0.01).x).collect();
    assert_eq!(a.at(12.3), b.at(12.3), "same seed, same signal");
    assert_ne!(a.at(12.3), c.at(12.3), "another seed, another signal");
    let mean = samples.iter().sum::<f64>() / samples.len() as f64;
    let std = (samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / samples.len() as f64).sqrt();
    assert!((std - 0.3).abs() < 0.03, "standard deviation {std}");
    assert_eq!(a.at(5.0).y, 0.0, "an axis without random part stays zero");
}
