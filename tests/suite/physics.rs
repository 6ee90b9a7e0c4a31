//! The plant of eqs. 1–4 against the paper's state-space form, closed-form motions, conservation laws and
//! finite differences; the quaternion attitude against the Euler angles it replaces.

use glam::{DMat3, DQuat, DVec3};
use quadsim::model::dynamics::{Environment, gyroscopic_torque, integrate_step};
use quadsim::model::euler::{EulerTrig, EulerView, euler_accelerations};
use quadsim::model::{Plant, PlantInput, RotorParams, State, VehicleParams, quaternion, rk4};

use crate::common::assert_close;

fn plant() -> Plant {
    Plant::new(VehicleParams::default(), RotorParams::default())
}

const ETA: DVec3 = DVec3::new(0.3, -0.25, 1.1);

fn some_state() -> State {
    State {
        position: DVec3::new(0.3, -1.0, 2.0),
        velocity: DVec3::new(0.4, 0.2, -0.1),
        attitude: quaternion::from_euler(ETA),
        body_rate: DVec3::new(0.7, -1.3, 0.4),
        rotor_speed: [0.0; quadsim::model::MAX_ROTORS],
    }
}

/// The plant's derivative with only the disturbances `force`, `torque` (no wind).
fn derivative(plant: &Plant, x: &State, input: &PlantInput, force: DVec3, torque: DVec3) -> State {
    plant.derivative(x, input, &Environment { force, torque, wind: DVec3::ZERO })
}

/// Integrates the plant with the simulation's own step (RK4, renormalised) for `n` steps of `h`.
fn fly(plant: &Plant, mut x: State, input: PlantInput, h: f64, n: usize) -> State {
    let env = Environment::default();
    for k in 0..n {
        let k1 = plant.derivative(&x, &input, &env);
        x = integrate_step(plant, &x, &k1, &input, (k as f64 * h, h), [env; 2]);
    }
    x
}

/// R(η) of ZYX Euler angles, Rz(ψ) Ry(θ) Rx(φ).
fn rotation(eta: DVec3) -> DMat3 {
    DMat3::from_rotation_z(eta.z) * DMat3::from_rotation_y(eta.y) * DMat3::from_rotation_x(eta.x)
}

/// R(q) as a matrix, column by column through the plant's own rotation.
fn rotation_of(q: DQuat) -> DMat3 {
    DMat3::from_cols(quaternion::rotate(q, DVec3::X), quaternion::rotate(q, DVec3::Y), quaternion::rotate(q, DVec3::Z))
}

#[test]
fn derivative_is_the_papers_state_space_form() {
    // Eq. 4, written out term by term as the paper prints it; the quaternion's rate must move the Euler
    // angles at W(η) ω (a central difference of the Euler view along q̇).
    let p = VehicleParams::default();
    let x = some_state();
    let u = [12.0, 0.03, -0.02, 0.01];
    let df = DVec3::new(0.2, -0.1, 0.3);
    let dt = DVec3::new(0.01, 0.02, -0.03);
    let d = derivative(&plant(), &x, &PlantInput::Wrench(u), df, dt);
    let (phi, theta, psi) = (ETA.x, ETA.y, ETA.z);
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
    assert!((d.body_rate - expected_w).abs().max_element() < 1e-12);
    let h = 1e-6;
    let angles = |q: DQuat| EulerView::of(q.normalize()).angles;
    let eta_rate = (angles(x.attitude + d.attitude * h) - angles(x.attitude - d.attitude * h)) / (2.0 * h);
    assert!((eta_rate - expected_eta).abs().max_element() < 1e-8, "{eta_rate} vs {expected_eta}");
    // q̇ is orthogonal to q (the exact flow keeps |q| = 1).
    assert!(d.attitude.dot(x.attitude).abs() < 1e-15);
}

#[test]
fn quaternion_and_euler_views_agree() {
    // The quaternion of η rotates as R(η) does (glam's matrices, built independently), and the Euler view
    // gives η back with its sines and cosines; at θ = ±90° the view's angles still give the same rotation.
    let mut rng = 12345u64;
    let mut uniform = |lo: f64, hi: f64| {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((rng >> 11) as f64 / (1u64 << 53) as f64)
    };
    for _ in 0..2000 {
        use std::f64::consts::{FRAC_PI_2, PI};
        let eta = DVec3::new(uniform(-PI, PI), uniform(-FRAC_PI_2 + 1e-6, FRAC_PI_2 - 1e-6), uniform(-PI, PI));
        let q = quaternion::from_euler(eta);
        assert!(rotation_of(q).abs_diff_eq(rotation(eta), 1e-14), "R(q) vs R(η) at {eta}");
        let view = EulerView::of(q);
        assert!((view.angles - eta).abs().max_element() < 1e-14 / eta.y.cos(), "{} vs {eta}", view.angles);
        let t = EulerTrig::new(view.angles);
        for (a, b) in
            [(view.trig.sin_roll, t.sin_roll), (view.trig.cos_pitch, t.cos_pitch), (view.trig.cos_yaw, t.cos_yaw)]
        {
            assert_close(a, b, 1e-15 / eta.y.cos() + 1e-15, "the view's trigonometry");
        }
        // The view's sines and cosines of φ and ψ are R's entries divided by cos θ: rounding grows as 1/cos θ.
        let off = (quaternion::body_z(q) - view.trig.thrust_direction()).abs().max_element();
        assert!(off < 1e-15 / eta.y.cos() + 1e-15, "thrust direction off by {off:e} at {eta}");
    }
    for pitch in [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2] {
        let q = quaternion::from_euler(DVec3::new(0.3, pitch, 0.2));
        let view = EulerView::of(q);
        assert!(rotation(view.angles).abs_diff_eq(rotation_of(q), 1e-7), "gimbal lock at θ = {pitch}");
    }
}

#[test]
fn euler_rates_are_consistent_with_the_rotation_matrix() {
    // Ṙ = R [ω]× for body rates ω: a central difference of R along η̇ = W(η) ω must give it.
    let x = some_state();
    let trig = EulerTrig::new(ETA);
    let eta_dot = trig.euler_rates(x.body_rate);
    let h = 1e-6;
    let dr = (rotation(ETA + h * eta_dot) - rotation(ETA - h * eta_dot)) * (0.5 / h);
    let w = x.body_rate;
    let skew = DMat3::from_cols(DVec3::new(0.0, w.z, -w.y), DVec3::new(-w.z, 0.0, w.x), DVec3::new(w.y, -w.x, 0.0));
    let expected = rotation(ETA) * skew;
    assert!(dr.abs_diff_eq(expected, 1e-8), "{dr} vs {expected}");
    // And the thrust direction is R's third column.
    assert!((trig.thrust_direction() - rotation(ETA).z_axis).abs().max_element() < 1e-15);
    let cols = trig.rotation_columns();
    assert!((cols[0] - rotation(ETA).x_axis).abs().max_element() < 1e-15);
}

#[test]
fn euler_accelerations_match_finite_differences() {
    let x = some_state();
    let body_accel = DVec3::new(2.0, -0.5, 1.5);
    let rates = |t: f64| {
        let trig = EulerTrig::new(ETA + t * EulerTrig::new(ETA).euler_rates(x.body_rate));
        trig.euler_rates(x.body_rate + t * body_accel)
    };
    let h = 1e-6;
    let fd = (rates(h) - rates(-h)) / (2.0 * h);
    let analytic = euler_accelerations(&EulerTrig::new(ETA), x.body_rate, body_accel);
    assert!((fd - analytic).abs().max_element() < 1e-6, "{fd} vs {analytic}");
}

#[test]
fn hover_is_an_equilibrium() {
    let p = VehicleParams::default();
    let plant = plant();
    let mut x = State { position: DVec3::new(1.0, 2.0, 3.0), ..State::default() };
    let input = PlantInput::Wrench([p.mass * p.gravity, 0.0, 0.0, 0.0]);
    for k in 0..1000 {
        x = rk4(k as f64 * 1e-3, 1e-3, &x, |_, x| derivative(&plant, x, &input, DVec3::ZERO, DVec3::ZERO));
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
        x = rk4(k as f64 * 2e-3, 2e-3, &x, |_, x| derivative(&plant, x, &input, DVec3::ZERO, DVec3::ZERO));
    }
    assert_close(x.position.z, 10.0 - 0.5 * p.gravity * 1.0, 1e-10, "free fall");
    // A roll torque from rest: φ = τ t² / (2 Ix), with θ = ψ = 0 and p the only rate.
    let tau = 0.02;
    let mut x = State::default();
    let input = PlantInput::Wrench([0.0, tau, 0.0, 0.0]);
    for k in 0..500 {
        x = rk4(k as f64 * 1e-3, 1e-3, &x, |_, x| derivative(&plant, x, &input, DVec3::ZERO, DVec3::ZERO));
    }
    let eta = x.euler().angles;
    assert_close(eta.x, tau * 0.25 / (2.0 * p.inertia.x), 1e-12, "φ under constant torque");
    assert!(eta.y.abs() < 1e-15 && eta.z.abs() < 1e-15);
    assert!(x.attitude.x.abs() > 0.0, "and it is the quaternion that rolled");
}
/// Relative drift of the rotational energy and of the inertial angular momentum L = R(q) I ω over a
/// torque-free tumble of `t_end` seconds at step `h`, and |q| − 1 at the end.
fn tumble_drift(omega0: DVec3, h: f64, t_end: f64) -> (f64, f64, f64) {
    let p = VehicleParams::default();
    let x0 =
        State { body_rate: omega0, attitude: quaternion::from_euler(DVec3::new(0.2, -0.4, 0.7)), ..State::default() };
    let energy = |x: &State| 0.5 * (p.inertia * x.body_rate).dot(x.body_rate);
    let momentum = |x: &State| quaternion::rotate(x.attitude, p.inertia * x.body_rate);
    let x = fly(&plant(), x0, PlantInput::Wrench([0.0; 4]), h, (t_end / h).round() as usize);
    let de = (energy(&x) - energy(&x0)).abs() / energy(&x0);
    let dl = (momentum(&x) - momentum(&x0)).length() / momentum(&x0).length();
    (de, dl, (x.attitude.length() - 1.0).abs())
}

#[test]
fn torque_free_rotation_conserves_energy_and_inertial_momentum() {
    // Torque-free, the energy ½ ωᵀ I ω and the inertial angular momentum R(q) I ω are invariants; RK4 keeps
    // them to its global error, O(h⁴): halving the step must divide the drift by about 2⁴ = 16 (13–19),
    // which also says the error is the integrator's and not a modelling one. The scale of that error is
    // (h ω)⁴ · ω T for rates ω and duration T, so at the simulation's h = 1 ms, ω ≈ 3.4 rad/s, T = 10 s
    // it is (3.4e-3)⁴ · 34 ≈ 5e-9: the drift must stay below it.
    let omega0 = DVec3::new(3.0, 0.2, -1.5);
    let (e1, l1, _) = tumble_drift(omega0, 0.02, 10.0);
    let (e2, l2, _) = tumble_drift(omega0, 0.01, 10.0);
    for (what, coarse, fine) in [("energy", e1, e2), ("angular momentum", l1, l2)] {
        let ratio = coarse / fine;
        assert!(
            (13.0..19.0).contains(&ratio),
            "{what}: drift ratio {ratio} ({coarse:e} / {fine:e}), expected about 16"
        );
    }
    let (de, dl, unit) = tumble_drift(omega0, 1e-3, 10.0);
    let bound = (1e-3 * omega0.length()).powi(4) * omega0.length() * 10.0;
    assert!(de < bound && dl < bound, "drift {de:e}, {dl:e} above RK4's scale {bound:e}");
    assert!(unit < 1e-14, "the quaternion stays unit: |q| − 1 = {unit:e}");
    // The gyroscopic term is what turns ω: it is −ω × (I ω), perpendicular to I ω.
    let p = VehicleParams::default();
    let g = gyroscopic_torque(p.inertia, omega0);
    assert!(g.dot(p.inertia * omega0).abs() < 1e-12);
}

#[test]
fn spin_about_the_intermediate_axis_flips_and_the_others_do_not() {
    // Euler's equations linearised about a spin ω0 on axis j: the perturbation on the other axes i, k grows
    // as e^{λt} with λ² = ω0² (I_j − I_i)(I_k − I_j)/(I_i I_k), real only when I_j lies between them
    // (Iy = 0.045 between Ix = 0.035 and Iz = 0.055): the Dzhanibekov effect. The measured growth rate must
    // be that λ, the intermediate spin must flip, and spins about the smallest and largest axes must stay.
    let p = VehicleParams::default();
    let i = p.inertia;
    let w0 = 5.0;
    let plant = plant();
    let tiny = 1e-7;
    let lambda = w0 * ((i.y - i.x) * (i.z - i.y) / (i.x * i.z)).sqrt();
    let mut x = State { body_rate: DVec3::new(tiny, w0, tiny), ..State::default() };
    let input = PlantInput::Wrench([0.0; 4]);
    let h = 1e-3;
    let (mut at2, mut at5, mut min_wy) = (0.0, 0.0, f64::INFINITY);
    for k in 0..20_000 {
        x = fly(&plant, x, input, h, 1);
        let t = (k + 1) as f64 * h;
        let off = DVec3::new(x.body_rate.x, 0.0, x.body_rate.z).length();
        if (t - 2.0).abs() < h / 2.0 {
            at2 = off;
        }
        if (t - 5.0).abs() < h / 2.0 {
            at5 = off;
        }
        min_wy = min_wy.min(x.body_rate.y);
    }
    let measured = (at5 / at2).ln() / 3.0;
    assert!((measured - lambda).abs() < 0.01 * lambda, "growth rate {measured} vs λ = {lambda}");
    assert!(min_wy < -0.9 * w0, "the intermediate-axis spin flips: min ω_y = {min_wy}");
    for axis in [DVec3::X, DVec3::Z] {
        let mut x = State { body_rate: w0 * axis + DVec3::splat(1e-3) * (DVec3::ONE - axis), ..State::default() };
        let mut min_along = f64::INFINITY;
        for _ in 0..200 {
            x = fly(&plant, x, input, h, 100);
            min_along = min_along.min(x.body_rate.dot(axis));
        }
        assert!(min_along > 0.999 * w0, "a spin about {axis} stays: min {min_along}");
    }
}

#[test]
fn simulation_integrator_is_fourth_order_with_disturbances_at_stage_times() {
    // The step function the simulation uses, on the full nonlinear plant with a held input and sinusoidal
    // force and torque disturbances; Richardson's ratio of successive differences must be about 2⁴.
    let plant = plant();
    let input = PlantInput::Wrench([12.5, 0.004, -0.003, 0.002]);
    let env = |t: f64| Environment {
        force: DVec3::new(0.5 * (3.0 * t).sin(), 0.4 * (5.0 * t).cos(), 0.3 * (2.0 * t).sin()),
        torque: DVec3::new(0.02 * (6.0 * t).sin(), 0.01 * (4.0 * t).cos(), 0.0),
        wind: DVec3::ZERO,
    };
    let run = |n: usize| {
        let h = 1.0 / n as f64;
        let mut x = State {
            attitude: quaternion::from_euler(DVec3::new(0.1, -0.05, 0.3)),
            body_rate: DVec3::new(0.5, 0.2, -0.4),
            ..State::default()
        };
        for k in 0..n {
            let t = k as f64 * h;
            let k1 = plant.derivative(&x, &input, &env(t));
            x = integrate_step(&plant, &x, &k1, &input, (t, h), [env(t + 0.5 * h), env(t + h)]);
        }
        x
    };
    let (a, b, c) = (run(50), run(100), run(200));
    for (name, f) in [
        ("position", (|s: &State| s.position) as fn(&State) -> DVec3),
        ("attitude", |s: &State| s.euler().angles),
        ("rates", |s: &State| s.body_rate),
    ] {
        let ratio = (f(&a) - f(&b)).length() / (f(&b) - f(&c)).length();
        assert!((13.0..19.0).contains(&ratio), "{name}: Richardson ratio {ratio}, expected about 16");
    }
}

#[test]
fn lagged_motors_approach_their_command() {
    let rotors = RotorParams { max_speed: 2500.0, time_constant: 0.05, ..RotorParams::default() };
    let plant = Plant::new(VehicleParams::default(), rotors);
    let mut x = State { rotor_speed: quadsim::model::frame::per_rotor(&[1000.0; 4]), ..State::default() };
    let input = PlantInput::RotorCommand(quadsim::model::frame::per_rotor(&[1500.0, 1400.0, 1600.0, 1500.0]));
    for k in 0..100 {
        x = rk4(k as f64 * 1e-3, 1e-3, &x, |_, x| derivative(&plant, x, &input, DVec3::ZERO, DVec3::ZERO));
    }
    // First order: ω(t) = ω_c + (ω0 − ω_c) e^{−t/τ} at t = 0.1 s.
    let expected = 1500.0 + (1000.0 - 1500.0) * (-0.1f64 / 0.05).exp();
    assert_close(x.rotor_speed[0], expected, 1e-6, "motor lag");
}

#[test]
fn the_quaternion_plant_flies_the_paper_run_as_the_euler_plant_of_eq_4() {
    // The plant the paper writes (eq. 4 in ZYX Euler angles, term by term, integrated here by RK4) and the
    // quaternion plant are one ODE in two coordinates, so along the paper run they may differ only by
    // integration error. Each 1-s segment of the closed-loop run is replayed open loop from the recorded
    // truth with the recorded wrench (held per step) and the disturbances at the stage times, at h and h/2;
    // the h-to-h/2 difference is the Euler plant's own integration error ε (RK4: O(h⁴)), and the quaternion
    // plant must lie within 10 ε + 1e-12 of the h/2 solution, where a modelling difference (a sign, a
    // transposed rotation) would be of the order of the motion itself.
    use quadsim::sim::{Simulation, StepRecord, Trace};
    use quadsim::world::disturbance::Disturbance;
    let s = crate::common::paper_with(&["sim.duration=12"]);
    let mut trace = Trace::new(1, 12_000);
    Simulation::new(&s).run(&mut trace);
    let force = Disturbance::new(&s.disturbance.force, s.sim.seed, 0);
    let torque = Disturbance::new(&s.disturbance.torque, s.sim.seed, 1);
    let p = s.vehicle.params;
    let (m, i, g) = (p.mass, p.inertia, p.gravity);
    let eq4 = |t: f64, x: &[f64; 12], u: [f64; 4]| -> [f64; 12] {
        let (phi, theta, psi) = (x[6], x[7], x[8]);
        let (pr, q, r) = (x[9], x[10], x[11]);
        let (c, s) = (f64::cos, f64::sin);
        let (df, dt) = (force.at(t), torque.at(t));
        [
            x[3],
            x[4],
            x[5],
            u[0] / m * (c(phi) * s(theta) * c(psi) + s(phi) * s(psi)) + df.x / m,
            u[0] / m * (c(phi) * s(theta) * s(psi) - s(phi) * c(psi)) + df.y / m,
            u[0] / m * (c(phi) * c(theta)) - g + df.z / m,
            pr + (q * s(phi) + r * c(phi)) * theta.tan(),
            q * c(phi) - r * s(phi),
            (q * s(phi) + r * c(phi)) / c(theta),
            (i.y - i.z) / i.x * q * r + u[1] / i.x + dt.x / i.x,
            (i.z - i.x) / i.y * pr * r + u[2] / i.y + dt.y / i.y,
            (i.x - i.y) / i.z * pr * q + u[3] / i.z + dt.z / i.z,
        ]
    };
    let h = s.sim.dt;
    let flatten = |r: &StepRecord| -> [f64; 12] {
        let v = [r.state.position, r.state.velocity, r.attitude, r.state.body_rate];
        std::array::from_fn(|k| v[k / 3][k % 3])
    };
    let replay = |start: usize, steps: usize, split: usize| {
        let mut x = flatten(&trace.records[start]);
        let hs = h / split as f64;
        for k in start..start + steps {
            let u = trace.records[k].applied;
            for j in 0..split {
                let t = k as f64 * h + j as f64 * hs;
                x = rk4(t, hs, &x, |t, x| eq4(t, x, u));
            }
        }
        x
    };
    let mut worst: f64 = 0.0;
    for start in (0..11).map(|k| k * 1000) {
        let (coarse, fine) = (replay(start, 1000, 1), replay(start, 1000, 2));
        let quaternion_plant = flatten(&trace.records[start + 1000]);
        for k in 0..12 {
            let own_error = (coarse[k] - fine[k]).abs();
            let off = (quaternion_plant[k] - fine[k]).abs();
            worst = worst.max(off);
            assert!(off <= 10.0 * own_error + 1e-12, "segment at {start}, component {k}: {off:e} vs ε = {own_error:e}");
        }
    }
    assert!(worst > 0.0, "the two integrations are not the same arithmetic");
}

#[test]
fn the_open_loop_controller_exercises_the_plant_from_a_scenario() {
    // `none` commands r m̂ ĝ and no torque: without disturbances, r = 0 is free fall (z0 − g t²/2, exact
    // for RK4) and r = 1 holds the vehicle where it is; a spin given as the initial rate is left alone.
    use quadsim::sim::{Simulation, Trace};
    let calm = ["disturbance.force.amplitude=0", "disturbance.torque.amplitude=0", "controller.kind=none"];
    let run = |extra: &[&str]| {
        let s = crate::common::paper_with(&[&calm[..], &["sim.duration=1"], extra].concat());
        let mut trace = Trace::new(1000, 1001);
        let m = Simulation::new(&s).run(&mut trace);
        (s, m, trace)
    };
    let (s, m, _) = run(&["controller.open_loop_thrust=0"]);
    assert!(m.divergence_cause.is_none(), "{:?}", m.divergence_cause);
    let mut sim = Simulation::new(&s);
    sim.run(&mut ());
    let z0 = s.vehicle.initial_position.z;
    assert_close(sim.state().position.z, z0 - 0.5 * s.vehicle.params.gravity, 1e-9, "free fall from a scenario");
    let (s, _, _) = run(&["controller.open_loop_thrust=1", "vehicle.initial_body_rate=[0, 0, 2]"]);
    let mut sim = Simulation::new(&s);
    sim.run(&mut ());
    assert!((sim.state().position - s.vehicle.initial_position).length() < 1e-9, "hover thrust holds");
    assert_close(sim.state().euler().angles.z, 2.0, 1e-9, "a free yaw spin turns 2 rad in 1 s");
}

#[test]
fn the_carried_euler_view_matches_the_fresh_one_and_stays_continuous() {
    // A tumble's attitude step by step: the view carried by the addition theorems and the arctangent series
    // equals the fresh atan2 view to rounding (modulo whole turns) over 64 steps, and its roll runs on
    // through ±π instead of jumping by 2π; a step too large for the series falls back to atan2 and the
    // re-anchored view keeps the carried turn count.
    let plant = plant();
    let mut x = State {
        attitude: quaternion::from_euler(DVec3::new(3.1, 0.4, -3.1)),
        body_rate: DVec3::new(2.0, -0.7, -1.5),
        ..State::default()
    };
    let mut carried = x.euler();
    let modulo_turns = |d: DVec3| DVec3::new(d.x.sin().abs(), d.y.abs(), d.z.sin().abs());
    let mut worst: f64 = 0.0;
    for _ in 0..64 {
        x = fly(&plant, x, PlantInput::Wrench([0.0; 4]), 1e-3, 1);
        let before = carried.angles;
        carried = carried.following(x.attitude);
        worst = worst.max(modulo_turns(carried.angles - x.euler().angles).max_element());
        assert!((carried.angles - before).abs().max_element() < 0.01, "no jump: {before} → {}", carried.angles);
    }
    assert!(worst < 1e-14, "carried view off by {worst:e}");
    assert!(carried.angles.x > std::f64::consts::PI, "the roll ran on through π: {}", carried.angles);
    assert!(x.euler().angles.x < 0.0, "where the fresh view wraps: {}", x.euler().angles);
    let anchored = carried.anchored(x.attitude);
    assert!((anchored.angles - carried.angles).abs().max_element() < 1e-14, "re-anchoring keeps the turn");
    // A large step (0.3 rad of roll) takes the atan2 branch and still lands on the nearest turn.
    let turned = x.attitude * DQuat::from_rotation_x(0.3);
    let jumped = carried.following(turned);
    let fresh = EulerView::of(turned);
    assert!(modulo_turns(jumped.angles - fresh.angles).max_element() < 1e-14);
    assert!((jumped.angles.x - carried.angles.x).abs() < 0.5, "{} → {}", carried.angles.x, jumped.angles.x);
}
