//! The plant of eqs. 1–4 against the paper's state-space form, closed-form motions and finite differences.

use glam::{DMat3, DVec3};
use quadsim::model::dynamics::{EulerTrig, euler_accelerations, gyroscopic_torque, integrate_step};
use quadsim::model::{Plant, PlantInput, RotorParams, State, VehicleParams, rk4};

use crate::common::assert_close;

fn plant() -> Plant {
    Plant::new(VehicleParams::default(), RotorParams::default())
}

fn some_state() -> State {
    State {
        position: DVec3::new(0.3, -1.0, 2.0),
        velocity: DVec3::new(0.4, 0.2, -0.1),
        attitude: DVec3::new(0.3, -0.25, 1.1),
        body_rate: DVec3::new(0.7, -1.3, 0.4),
        rotor_speed: [0.0; 4],
    }
}

#[test]
fn derivative_is_the_papers_state_space_form() {
    // Eq. 4, written out term by term as the paper prints it.
    let p = VehicleParams::default();
    let x = some_state();
    let u = [12.0, 0.03, -0.02, 0.01];
    let df = DVec3::new(0.2, -0.1, 0.3);
    let dt = DVec3::new(0.01, 0.02, -0.03);
    let d = plant().derivative(&x, &PlantInput::Wrench(u), df, dt);
    let (phi, theta, psi) = (x.attitude.x, x.attitude.y, x.attitude.z);
    let (pr, q, r) = (x.body_rate.x, x.body_rate.y, x.body_rate.z);
    let (ix, iy, iz) = (p.inertia.x, p.inertia.y, p.inertia.z);
    let (c, s) = (f64::cos, f64::sin);
    let expected_v = DVec3::new(
        u[0] / p.mass * (c(phi) * s(theta) * c(psi) + s(phi) * s(psi)) + df.x / p.mass,
        u[0] / p.mass * (c(phi) * s(theta) * s(psi) - s(phi) * c(psi)) + df.y / p.mass,
        u[0] / p.mass * (c(phi) * c(theta)) - p.gravity + df.z / p.mass,
    );
    let expected_eta = DVec3::new(
        pr + q * s(phi) * theta.tan() + r * c(phi) * theta.tan(),
        q * c(phi) - r * s(phi),
        q * s(phi) / c(theta) + r * c(phi) / c(theta),
    );
    let expected_w = DVec3::new(
        (iy - iz) / ix * q * r + u[1] / ix + dt.x / ix,
        (iz - ix) / iy * pr * r + u[2] / iy + dt.y / iy,
        (ix - iy) / iz * pr * q + u[3] / iz + dt.z / iz,
    );
    assert!((d.position - x.velocity).abs().max_element() < 1e-15);
    assert!((d.velocity - expected_v).abs().max_element() < 1e-13, "{} vs {expected_v}", d.velocity);
    assert!((d.attitude - expected_eta).abs().max_element() < 1e-13);
    assert!((d.body_rate - expected_w).abs().max_element() < 1e-12);
}

/// R(η) of ZYX Euler angles, Rz(ψ) Ry(θ) Rx(φ).
fn rotation(eta: DVec3) -> DMat3 {
    DMat3::from_rotation_z(eta.z) * DMat3::from_rotation_y(eta.y) * DMat3::from_rotation_x(eta.x)
}

#[test]
fn euler_rates_are_consistent_with_the_rotation_matrix() {
    // Ṙ = R [ω]× for body rates ω: a central difference of R along η̇ = W(η) ω must give it.
    let x = some_state();
    let trig = EulerTrig::new(x.attitude);
    let eta_dot = trig.euler_rates(x.body_rate);
    let h = 1e-6;
    let dr = (rotation(x.attitude + h * eta_dot) - rotation(x.attitude - h * eta_dot)) * (0.5 / h);
    let w = x.body_rate;
    let skew = DMat3::from_cols(DVec3::new(0.0, w.z, -w.y), DVec3::new(-w.z, 0.0, w.x), DVec3::new(w.y, -w.x, 0.0));
    let expected = rotation(x.attitude) * skew;
    assert!(dr.abs_diff_eq(expected, 1e-8), "{dr} vs {expected}");
    // And the thrust direction is R's third column.
    assert!((trig.thrust_direction() - rotation(x.attitude).z_axis).abs().max_element() < 1e-15);
    let cols = trig.rotation_columns();
    assert!((cols[0] - rotation(x.attitude).x_axis).abs().max_element() < 1e-15);
}

#[test]
fn euler_accelerations_match_finite_differences() {
    let x = some_state();
    let body_accel = DVec3::new(2.0, -0.5, 1.5);
    let rates = |t: f64| {
        let trig = EulerTrig::new(x.attitude + t * EulerTrig::new(x.attitude).euler_rates(x.body_rate));
        trig.euler_rates(x.body_rate + t * body_accel)
    };
    let h = 1e-6;
    let fd = (rates(h) - rates(-h)) / (2.0 * h);
    let analytic = euler_accelerations(&EulerTrig::new(x.attitude), x.body_rate, body_accel);
    assert!((fd - analytic).abs().max_element() < 1e-6, "{fd} vs {analytic}");
}

#[test]
fn near_trigonometry_matches_the_library() {
    let base = DVec3::new(0.4, -1.2, 3.0);
    let trig = EulerTrig::new(base);
    for d in [1e-9, 1e-4, 0.003, 0.05, 0.2] {
        let angles = base + DVec3::new(d, -0.7 * d, 0.3 * d);
        let near = trig.near(base, angles);
        let exact = EulerTrig::new(angles);
        for (a, b) in [
            (near.sin_roll, exact.sin_roll),
            (near.cos_pitch, exact.cos_pitch),
            (near.sin_yaw, exact.sin_yaw),
            (near.cos_yaw, exact.cos_yaw),
        ] {
            assert_close(a, b, 4e-16, "sin/cos by the addition theorem");
        }
    }
}

#[test]
fn hover_is_an_equilibrium() {
    let p = VehicleParams::default();
    let plant = plant();
    let mut x = State { position: DVec3::new(1.0, 2.0, 3.0), ..State::default() };
    let input = PlantInput::Wrench([p.mass * p.gravity, 0.0, 0.0, 0.0]);
    for k in 0..1000 {
        x = rk4(k as f64 * 1e-3, 1e-3, &x, |_, x| plant.derivative(x, &input, DVec3::ZERO, DVec3::ZERO));
    }
    assert!((x.position - DVec3::new(1.0, 2.0, 3.0)).abs().max_element() < 1e-12, "{:?}", x.position);
    assert!(x.velocity.abs().max_element() < 1e-12);
}

#[test]
fn free_fall_and_constant_roll_torque_follow_closed_forms() {
    let p = VehicleParams::default();
    let plant = plant();
    // No thrust: z = z0 − g t²/2 (RK4 is exact for this quadratic).
    let mut x = State { position: DVec3::new(0.0, 0.0, 10.0), ..State::default() };
    let input = PlantInput::Wrench([0.0; 4]);
    for k in 0..500 {
        x = rk4(k as f64 * 2e-3, 2e-3, &x, |_, x| plant.derivative(x, &input, DVec3::ZERO, DVec3::ZERO));
    }
    assert_close(x.position.z, 10.0 - 0.5 * p.gravity * 1.0, 1e-10, "free fall");
    // A roll torque from rest: φ = τ t² / (2 Ix), with θ = ψ = 0 and p the only rate.
    let tau = 0.02;
    let mut x = State::default();
    let input = PlantInput::Wrench([0.0, tau, 0.0, 0.0]);
    for k in 0..500 {
        x = rk4(k as f64 * 1e-3, 1e-3, &x, |_, x| plant.derivative(x, &input, DVec3::ZERO, DVec3::ZERO));
    }
    assert_close(x.attitude.x, tau * 0.25 / (2.0 * p.inertia.x), 1e-12, "φ under constant torque");
    assert!(x.attitude.y.abs() < 1e-15 && x.attitude.z.abs() < 1e-15);
}

#[test]
fn torque_free_rotation_conserves_energy_and_momentum() {
    let p = VehicleParams::default();
    let plant = plant();
    let mut x = State { body_rate: DVec3::new(3.0, 0.2, -1.5), ..State::default() };
    let energy = |w: DVec3| 0.5 * (p.inertia * w).dot(w);
    let momentum = |w: DVec3| (p.inertia * w).length();
    let (e0, l0) = (energy(x.body_rate), momentum(x.body_rate));
    let input = PlantInput::Wrench([0.0; 4]);
    for k in 0..2000 {
        x = rk4(k as f64 * 1e-3, 1e-3, &x, |_, x| plant.derivative(x, &input, DVec3::ZERO, DVec3::ZERO));
    }
    assert_close(energy(x.body_rate), e0, 1e-10, "rotational energy");
    assert_close(momentum(x.body_rate), l0, 1e-10, "angular momentum magnitude");
    // The gyroscopic term is what changed ω: it is −ω × (I ω), perpendicular to I ω.
    let g = gyroscopic_torque(p.inertia, x.body_rate);
    assert!(g.dot(p.inertia * x.body_rate).abs() < 1e-12);
}

#[test]
fn simulation_integrator_is_fourth_order_with_disturbances_at_stage_times() {
    // The step function the simulation uses, on the full nonlinear plant with a held input and sinusoidal
    // force and torque disturbances; Richardson's ratio of successive differences must be about 2⁴.
    let plant = plant();
    let input = PlantInput::Wrench([12.5, 0.004, -0.003, 0.002]);
    let force = |t: f64| DVec3::new(0.5 * (3.0 * t).sin(), 0.4 * (5.0 * t).cos(), 0.3 * (2.0 * t).sin());
    let torque = |t: f64| DVec3::new(0.02 * (6.0 * t).sin(), 0.01 * (4.0 * t).cos(), 0.0);
    let run = |n: usize| {
        let h = 1.0 / n as f64;
        let mut x =
            State { attitude: DVec3::new(0.1, -0.05, 0.3), body_rate: DVec3::new(0.5, 0.2, -0.4), ..State::default() };
        for k in 0..n {
            let t = k as f64 * h;
            let trig = EulerTrig::new(x.attitude);
            let k1 = plant.derivative_with(&x, &trig, &input, force(t), torque(t));
            let stages = [(force(t + 0.5 * h), torque(t + 0.5 * h)), (force(t + h), torque(t + h))];
            x = integrate_step(&plant, &x, &k1, &trig, &input, t, h, stages);
        }
        x
    };
    let (a, b, c) = (run(50), run(100), run(200));
    for (name, f) in [
        ("position", (|s: &State| s.position) as fn(&State) -> DVec3),
        ("attitude", |s: &State| s.attitude),
        ("rates", |s: &State| s.body_rate),
    ] {
        let ratio = (f(&a) - f(&b)).length() / (f(&b) - f(&c)).length();
        assert!((13.0..19.0).contains(&ratio), "{name}: Richardson ratio {ratio}, expected about 16");
    }
}

#[test]
fn lagged_motors_approach_their_command() {
    let rotors = RotorParams { limits: true, max_speed: 2500.0, time_constant: 0.05 };
    let plant = Plant::new(VehicleParams::default(), rotors);
    let mut x = State { rotor_speed: [1000.0; 4], ..State::default() };
    let input = PlantInput::RotorCommand([1500.0, 1400.0, 1600.0, 1500.0]);
    for k in 0..100 {
        x = rk4(k as f64 * 1e-3, 1e-3, &x, |_, x| plant.derivative(x, &input, DVec3::ZERO, DVec3::ZERO));
    }
    // First order: ω(t) = ω_c + (ω0 − ω_c) e^{−t/τ} at t = 0.1 s.
    let expected = 1500.0 + (1000.0 - 1500.0) * (-0.1f64 / 0.05).exp();
    assert_close(x.rotor_speed[0], expected, 1e-6, "motor lag");
}
