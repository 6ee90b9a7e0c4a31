//! Frame checks on a tilted vehicle. Each one would notice a frame swap (R where Rᵀ belongs, a conjugated
//! quaternion, a transposed turbulence frame): airframe drag, the specific force, the ground's contact
//! torque, and turbulence's mapping into the inertial frame and its RK4 stage times. The expected values
//! are computed here, independently: the rotation matrix is written out from the ZYX Euler angles with
//! explicit sines and cosines, the attitude quaternion comes from glam's elementary rotations (not the
//! crate's helpers), and each law is written out from the physics that the module documents. The
//! coefficients differ per axis and the attitude is far from level, so that a swapped rotation gives a
//! different number; each test also checks that the swapped computation would indeed differ.

use glam::{DMat3, DQuat, DVec3};
use quadsim::model::dynamics::{Environment, integrate_step};
use quadsim::model::ground::{Contact, GroundParams};
use quadsim::model::{DragParams, OdeState, Plant, PlantInput, RotorParams, State, VehicleParams};
use quadsim::world::disturbance::Gust;
use quadsim::world::wind::{Dryden, TurbulenceModel, TurbulenceParams, WindParams, WindSampler};

use crate::common::assert_close;

/// A clearly tilted attitude: ZYX Euler angles (φ, θ, ψ) (rad).
const TILT: DVec3 = DVec3::new(0.5, -0.35, 0.9);

/// A second one, further from level, with every angle of the other sign.
const OTHER_TILT: DVec3 = DVec3::new(-1.1, 0.6, -2.4);

/// The air's velocity (m/s, inertial), along none of the axes and not along the vehicle's velocity.
const WIND: DVec3 = DVec3::new(-1.5, 3.0, 0.6);

/// R(η) = R_z(ψ) R_y(θ) R_x(φ) (body to inertial), written out entry by entry; columns are the body axes.
fn rotation_by_hand(eta: DVec3) -> DMat3 {
    let (sf, cf) = eta.x.sin_cos();
    let (st, ct) = eta.y.sin_cos();
    let (sp, cp) = eta.z.sin_cos();
    DMat3::from_cols(
        DVec3::new(cp * ct, sp * ct, -st),
        DVec3::new(cp * st * sf - sp * cf, sp * st * sf + cp * cf, ct * sf),
        DVec3::new(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf),
    )
}

/// The attitude quaternion of η, q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ), from glam's elementary rotations.
fn attitude_of(eta: DVec3) -> DQuat {
    (DQuat::from_rotation_z(eta.z) * DQuat::from_rotation_y(eta.y) * DQuat::from_rotation_x(eta.x)).normalize()
}

/// R v: the body vector `v` in the inertial frame, as the sum of R's columns weighted by v's components.
fn body_to_inertial(r: &DMat3, v: DVec3) -> DVec3 {
    r.x_axis * v.x + r.y_axis * v.y + r.z_axis * v.z
}

/// Rᵀ v: the inertial vector `v` in the body frame, its components along R's columns (the body axes).
fn inertial_to_body(r: &DMat3, v: DVec3) -> DVec3 {
    DVec3::new(r.x_axis.dot(v), r.y_axis.dot(v), r.z_axis.dot(v))
}

/// The largest entry-wise difference of two matrices.
fn max_difference(a: &DMat3, b: &DMat3) -> f64 {
    [a.x_axis - b.x_axis, a.y_axis - b.y_axis, a.z_axis - b.z_axis]
        .iter()
        .map(|c| c.abs().max_element())
        .fold(0.0, f64::max)
}

/// Asserts |got − want| ≤ rel · max(|want|, 1), with a message.
#[track_caller]
fn assert_vec_close(got: DVec3, want: DVec3, rel: f64, what: &str) {
    let tol = rel * want.length().max(1.0);
    let err = (got - want).length();
    assert!(err <= tol, "{what}: {got} vs {want} (difference {err:e} > {tol:e})");
}

/// Drag coefficients that differ on every body axis.
fn anisotropic_drag() -> DragParams {
    DragParams { linear: DVec3::new(0.3, 0.55, 0.12), quadratic: DVec3::new(0.02, 0.045, 0.08) }
}

/// A vehicle at attitude `eta` moving along none of the axes, turning.
fn tilted_state(eta: DVec3) -> State {
    State {
        position: DVec3::new(1.0, 2.0, 5.0),
        velocity: DVec3::new(2.5, -1.2, 0.8),
        attitude: attitude_of(eta),
        body_rate: DVec3::new(0.3, -0.2, 0.1),
        rotor_speed: [0.0; quadsim::model::MAX_ROTORS],
    }
}

/// The airframe drag (N, inertial) by the physics of `model::dynamics`: the air's velocity in body axes
/// v_a = Rᵀ (v − w), f_body = −D_lin ∘ v_a − D_quad ∘ |v_a| ∘ v_a per body axis, f = R f_body.
fn drag_by_hand(r: &DMat3, drag: &DragParams, velocity: DVec3, wind: DVec3) -> DVec3 {
    let air = inertial_to_body(r, velocity - wind);
    let (l, q) = (drag.linear, drag.quadratic);
    let body = DVec3::new(
        -l.x * air.x - q.x * air.x.abs() * air.x,
        -l.y * air.y - q.y * air.y.abs() * air.y,
        -l.z * air.z - q.z * air.z.abs() * air.z,
    );
    body_to_inertial(r, body)
}

/// The test's own helpers agree with each other: R(η) written out rotates as glam's quaternion of η,
/// is a rotation, and is far from symmetric at the attitudes used here (so that R and Rᵀ differ a lot).
#[test]
fn the_hand_rotation_is_the_attitude_quaternions_and_far_from_symmetric() {
    for eta in [TILT, OTHER_TILT] {
        let r = rotation_by_hand(eta);
        let q = attitude_of(eta);
        for (axis, column) in [(DVec3::X, r.x_axis), (DVec3::Y, r.y_axis), (DVec3::Z, r.z_axis)] {
            assert_vec_close(q * axis, column, 1e-14, &format!("R(η) column for {axis} at η = {eta}"));
        }
        assert!(max_difference(&(r.transpose() * r), &DMat3::IDENTITY) < 1e-14, "RᵀR = I at {eta}");
        assert!(max_difference(&r, &r.transpose()) > 0.3, "R far from Rᵀ at {eta}");
    }
}

/// Airframe drag on a tilted vehicle: the plant's drag force (`Loads::drag`, inertial) must be
/// R (−D_lin ∘ v_a − D_quad ∘ |v_a| ∘ v_a) with v_a = Rᵀ (v − w), to 1e-12 relative. The coefficients
/// differ per axis and the attitude is tilted about all three axes, so taking the air's velocity into
/// body axes with R instead of Rᵀ (or the force back with Rᵀ), or forgetting the rotation altogether (the
/// level case the existing tests cover), changes the force by more than 0.5 N.
#[test]
fn airframe_drag_on_a_tilted_vehicle_is_taken_in_body_axes() {
    let drag = anisotropic_drag();
    let plant = Plant::new(VehicleParams::default(), RotorParams::default()).with_world(drag, None);
    let input = PlantInput::Wrench([12.0, 0.01, -0.02, 0.003]);
    for eta in [TILT, OTHER_TILT] {
        for wind in [WIND, DVec3::new(4.0, 2.0, -2.0)] {
            let x = tilted_state(eta);
            let env = Environment { force: DVec3::ZERO, torque: DVec3::ZERO, wind };
            let (_, loads) = plant.derivative_and_loads(&x, &input, &env);
            let r = rotation_by_hand(eta);
            let want = drag_by_hand(&r, &drag, x.velocity, wind);
            assert_vec_close(loads.drag, want, 1e-12, &format!("drag at η = {eta}, w = {wind}"));
            // The computation with the frames swapped, or without the rotation, would not pass.
            let swapped = drag_by_hand(&r.transpose(), &drag, x.velocity, wind);
            let level = drag_by_hand(&DMat3::IDENTITY, &drag, x.velocity, wind);
            assert!((swapped - want).length() > 0.5, "a swap must show: {swapped} vs {want}");
            assert!((level - want).length() > 0.5, "the tilt must show: {level} vs {want}");
        }
    }
}

/// The specific force of a tilted vehicle: `Plant::specific_force` must be f = Rᵀ (v̇ + g e3) with v̇ the
/// velocity rate of `Plant::derivative` for the same state, input and environment (drag, an inertial force
/// disturbance d_f and wind all non-zero), and equally the hand formula u1/m e3 + Rᵀ (d_f + f_drag)/m
/// with f_drag by the hand formula of the drag test. Rotating into the body frame with R instead of Rᵀ
/// (a conjugated quaternion) moves f by several m/s²; the paper's bare plant (no drag, where the plant
/// takes another path) is checked the same way.
#[test]
fn specific_force_of_a_tilted_vehicle_is_the_body_frame_acceleration_plus_gravity() {
    let p = VehicleParams::default();
    let drag = anisotropic_drag();
    let dragged = Plant::new(p, RotorParams::default()).with_world(drag, None);
    let bare = Plant::new(p, RotorParams::default());
    let u1 = 13.0;
    let input = PlantInput::Wrench([u1, 0.02, -0.01, 0.005]);
    let force = DVec3::new(0.7, -0.4, 1.1);
    let env = Environment { force, torque: DVec3::new(0.01, -0.02, 0.03), wind: WIND };
    for eta in [TILT, OTHER_TILT] {
        let x = tilted_state(eta);
        let r = rotation_by_hand(eta);
        for (plant, drag_force) in [(&dragged, drag_by_hand(&r, &drag, x.velocity, WIND)), (&bare, DVec3::ZERO)] {
            let what = if plant.drag.is_none() { "bare plant" } else { "plant with drag" };
            let f = plant.specific_force(&x, &input, &env);
            // Against the dynamics: the acceleration plus gravity, in the body frame.
            let d = plant.derivative(&x, &input, &env);
            let inertial = d.velocity + DVec3::Z * p.gravity;
            assert_vec_close(f, inertial_to_body(&r, inertial), 1e-12, &format!("{what}: f = Rᵀ (v̇ + g e3) at {eta}"));
            // Against the hand formula: thrust along body z, the other forces rotated into the body frame.
            let hand = DVec3::Z * (u1 / p.mass) + inertial_to_body(&r, force + drag_force) / p.mass;
            assert_vec_close(f, hand, 1e-12, &format!("{what}: f = u1/m e3 + Rᵀ (d_f + f_drag)/m at {eta}"));
            // The velocity rate itself is the hand formula's, rotated back: R f − g e3.
            assert_vec_close(d.velocity, body_to_inertial(&r, hand) - DVec3::Z * p.gravity, 1e-12, "v̇");
            // With R in place of Rᵀ the specific force would be far off.
            let swapped = body_to_inertial(&r, inertial);
            assert!((swapped - f).length() > 1.0, "{what}: a swap must show: {swapped} vs {f}");
        }
    }
}

/// One touching point of the hand computation of the ground's wrench.
struct Touch {
    /// Which of the eight points (feet 0–3, hubs 4–7).
    index: usize,
    /// Its body offset r_i (m).
    offset: DVec3,
    /// Its lever arm R r_i in the inertial frame (m).
    arm: DVec3,
    /// The normal force N_i (N).
    normal: f64,
    /// The ground's force F_i on it (N, inertial).
    force: DVec3,
}

/// The ground's wrench by hand.
struct HandContact {
    /// Σ F_i (N, inertial).
    force: DVec3,
    /// Σ r_i × Rᵀ F_i (N·m, body).
    torque: DVec3,
    touches: Vec<Touch>,
}

/// The plus frame's rotor hubs (l on the body axes) and the feet `leg` below them: the eight contact
/// points, feet first, as `model::ground` documents them.
fn contact_points(l: f64, leg: f64) -> ([DVec3; 4], [DVec3; 8]) {
    let hubs = [DVec3::new(l, 0.0, 0.0), DVec3::new(0.0, -l, 0.0), DVec3::new(-l, 0.0, 0.0), DVec3::new(0.0, l, 0.0)];
    let mut points = [DVec3::ZERO; 8];
    for (i, hub) in hubs.iter().enumerate() {
        points[i] = *hub - DVec3::new(0.0, 0.0, leg);
        points[i + 4] = *hub;
    }
    (hubs, points)
}

/// The ground's wrench by the equations of `model::ground`: point i at body offset r_i touches when
/// z_i = p_z + (R r_i)_z < 0; with v_i = v + R (ω × r_i), N_i = max(0, (k/4) (−z_i) − (c/4) v_{i,z}),
/// F_i = N_i e3 − μ N_i v_{i,t} / √(|v_{i,t}|² + v_ε²) (v_ε = 0.02 m/s); the body feels Σ F_i and the
/// torque Σ r_i × Rᵀ F_i.
fn contact_by_hand(points: &[DVec3; 8], ground: &GroundParams, r: &DMat3, x: &State) -> HandContact {
    let (k, c, mu, v_eps) = (ground.stiffness / 4.0, ground.damping / 4.0, ground.friction, 0.02);
    let mut hand = HandContact { force: DVec3::ZERO, torque: DVec3::ZERO, touches: Vec::new() };
    for (index, offset) in points.iter().copied().enumerate() {
        let arm = body_to_inertial(r, offset);
        let height = x.position.z + arm.z;
        if height >= 0.0 {
            continue;
        }
        let velocity = x.velocity + body_to_inertial(r, x.body_rate.cross(offset));
        let normal = (k * -height - c * velocity.z).max(0.0);
        let scale = (velocity.x * velocity.x + velocity.y * velocity.y + v_eps * v_eps).sqrt();
        let force = DVec3::new(-mu * normal * velocity.x / scale, -mu * normal * velocity.y / scale, normal);
        hand.force += force;
        hand.torque += offset.cross(inertial_to_body(r, force));
        hand.touches.push(Touch { index, offset, arm, normal, force });
    }
    hand
}

/// Ground contact on a tilted vehicle: pressed into the ground at two points (two feet on one side; a
/// foot and a rotor hub of a vehicle rolled over by 83°), sliding and turning, the crate's
/// `Contact::wrench` (with the hand-built R) and `Plant::contact` (with the state's quaternion) must give
/// the force Σ F_i and the body torque Σ r_i × Rᵀ F_i of the module's spring–damper and friction law,
/// computed here point by point; the torque must also be the total moment about the centre of mass
/// taken in the inertial frame and rotated into the body frame, Rᵀ Σ (R r_i) × F_i; and the derivative
/// must apply that force and torque (I ω̇ + ω × I ω = τ_c). A swapped frame moves the torque by over 1 N·m.
#[test]
fn ground_contact_torque_on_a_tilted_vehicle_is_the_moment_of_the_point_forces() {
    let p = VehicleParams::default();
    let leg = 0.1;
    let ground = GroundParams { enabled: true, stiffness: 4000.0, damping: 60.0, friction: 0.45, crash_speed: 2.0 };
    let (hubs, points) = contact_points(p.arm_length, leg);
    let contact = Contact::new(&ground, &hubs, leg);
    let plant = Plant::new(p, RotorParams::default()).with_world(DragParams::default(), Some(contact));
    // (η, position, velocity, body rate, which points touch): by hand, at TILT foot 2 (body −y) sinks
    // 35 mm and foot 3 (body −x) 8 mm; rolled over, foot 2 sinks 19 mm and the hub above it 7 mm.
    let cases = [
        (TILT, DVec3::new(0.2, -0.1, 0.16), DVec3::new(0.4, -0.3, -0.2), DVec3::new(0.6, -0.8, 0.5), [1usize, 2]),
        (
            DVec3::new(1.45, 0.3, -0.6),
            DVec3::new(0.0, 0.0, 0.23),
            DVec3::new(-0.3, 0.5, -0.1),
            DVec3::new(-0.4, 0.9, 0.3),
            [1usize, 5],
        ),
    ];
    for (eta, position, velocity, body_rate, touching) in cases {
        let x = State {
            position,
            velocity,
            attitude: attitude_of(eta),
            body_rate,
            rotor_speed: [0.0; quadsim::model::MAX_ROTORS],
        };
        let r = rotation_by_hand(eta);
        let hand = contact_by_hand(&points, &ground, &r, &x);
        let indices: Vec<usize> = hand.touches.iter().map(|t| t.index).collect();
        assert_eq!(indices, touching, "the points touching at η = {eta}");
        assert!(hand.touches.iter().all(|t| t.normal > 1.0), "each touching point pushes at η = {eta}");

        // The crate's wrench, with the hand-built rotation and with the state's own.
        let (force, torque) = contact.wrench(x.position, &r, x.velocity, x.body_rate);
        assert_vec_close(force, hand.force, 1e-12, &format!("contact force at η = {eta}"));
        assert_vec_close(torque, hand.torque, 1e-12, &format!("contact torque at η = {eta}"));
        let (force, torque) = plant.contact(&x);
        assert_vec_close(force, hand.force, 1e-12, &format!("plant's contact force at η = {eta}"));
        assert_vec_close(torque, hand.torque, 1e-12, &format!("plant's contact torque at η = {eta}"));

        // The moment about the centre of mass in the inertial frame, Σ (R r_i) × F_i, rotated into the body.
        let moment: DVec3 = hand.touches.iter().map(|t| t.arm.cross(t.force)).sum();
        assert_vec_close(torque, inertial_to_body(&r, moment), 1e-12, &format!("Rᵀ Σ (R r_i) × F_i at η = {eta}"));

        // The dynamics apply them: m v̇ = F − m g e3 (no thrust), I ω̇ = τ_c − ω × I ω.
        let (d, loads) = plant.derivative_and_loads(&x, &PlantInput::Wrench([0.0; 4]), &Environment::default());
        assert_vec_close(loads.contact, hand.force, 1e-12, &format!("recorded contact force at η = {eta}"));
        let applied = p.inertia * d.body_rate + x.body_rate.cross(p.inertia * x.body_rate);
        assert_vec_close(applied, hand.torque, 1e-12, &format!("torque the dynamics apply at η = {eta}"));
        assert_vec_close(d.velocity * p.mass + DVec3::Z * (p.mass * p.gravity), hand.force, 1e-12, "m (v̇ + g e3)");

        // With R in place of Rᵀ on the forces, the torque would be far off.
        let swapped: DVec3 = hand.touches.iter().map(|t| t.offset.cross(body_to_inertial(&r, t.force))).sum();
        assert!((swapped - hand.torque).length() > 1.0, "a swap must show at η = {eta}: {swapped} vs {}", hand.torque);
    }
}

/// Turbulence of intensities `sigma` (different per axis), scale lengths of 5 m at an airspeed of 10 m/s.
fn dryden_params(sigma: DVec3) -> TurbulenceParams {
    TurbulenceParams {
        model: TurbulenceModel::Dryden,
        airspeed: Some(10.0),
        intensity: Some(sigma),
        scale_length: Some(DVec3::new(5.0, 5.0, 5.0)),
        ..TurbulenceParams::default()
    }
}

/// Turbulence's mapping into the inertial frame. The module generates (u, v, w) in the turbulence axes:
/// u along the mean wind's horizontal direction, w up, v across, making a right-handed triad (v = e3 × u).
/// With a mean wind of (3, −4, 1.5) m/s, u lies along (0.6, −0.8, 0) (the vertical part of the mean wind
/// does not tilt it) and v along (0.8, 0.6, 0). The inertial value must be that combination of the
/// components exactly; and over 6·10⁵ steps (6000 s, about 12 000 correlation times; the relative
/// standard deviation of a variance estimate is ≈ 1.3 %) the variances along, across and up must be
/// σ_u² = 1, σ_v² = 0.25, σ_w² = 0.0625 within 10 %, the cross-covariances near zero, and the inertial
/// x–y covariance u_x u_y σ_u² + v_x v_y σ_v² = −0.36 (a transposed frame gives +0.36, a frame along the
/// inertial axes 0). With no mean wind the turbulence axes are the inertial axes.
#[test]
fn turbulence_lies_along_and_across_the_mean_winds_horizontal_direction() {
    let sigma = DVec3::new(1.0, 0.5, 0.25);
    let params = dryden_params(sigma);
    let h = 0.01;
    let along = DVec3::new(0.6, -0.8, 0.0);
    let across = DVec3::new(0.8, 0.6, 0.0);
    assert_vec_close(DVec3::Z.cross(along), across, 1e-15, "v = e3 × u");

    // No mean wind: u along x, v along y, w up.
    let mut calm = Dryden::new(&params, DVec3::ZERO, h, 11);
    for _ in 0..100 {
        assert_vec_close(calm.value(), calm.components(), 1e-15, "calm mean wind: the inertial axes");
        calm.advance();
    }

    let mut dryden = Dryden::new(&params, DVec3::new(3.0, -4.0, 1.5), h, 2025);
    let n = 600_000;
    let (mut uu, mut vv, mut ww, mut uv, mut uw, mut vw, mut xy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for step in 0..n {
        let c = dryden.components();
        let value = dryden.value();
        if step < 1000 {
            let want = along * c.x + across * c.y + DVec3::Z * c.z;
            assert_vec_close(value, want, 1e-14, &format!("the turbulence axes at step {step}"));
        }
        let (a, b, z) = (value.dot(along), value.dot(across), value.z);
        uu += a * a;
        vv += b * b;
        ww += z * z;
        uv += a * b;
        uw += a * z;
        vw += b * z;
        xy += value.x * value.y;
        dryden.advance();
    }
    let n = n as f64;
    let (su, sv, sw) = (sigma.x, sigma.y, sigma.z);
    assert_close(uu / n, su * su, 0.1 * su * su, "variance along the mean wind (σ_u²)");
    assert_close(vv / n, sv * sv, 0.1 * sv * sv, "variance across the mean wind (σ_v²)");
    assert_close(ww / n, sw * sw, 0.1 * sw * sw, "vertical variance (σ_w²)");
    assert_close(uv / n, 0.0, 0.1 * su * sv, "along–across covariance");
    assert_close(uw / n, 0.0, 0.1 * su * sw, "along–up covariance");
    assert_close(vw / n, 0.0, 0.1 * sv * sw, "across–up covariance");
    let expected_xy = along.x * along.y * su * su + across.x * across.y * sv * sv;
    assert_close(expected_xy, -0.36, 1e-12, "the hand value of the x–y covariance");
    assert_close(xy / n, expected_xy, 0.05, "inertial x–y covariance");
}

/// A raised-cosine gust by hand: `value` from `start` for `duration`, with ramps of `rise` at both ends
/// (½ (1 − cos(π e / rise)) at a distance e from the nearer end).
fn gust_by_hand(gust: &Gust, t: f64) -> DVec3 {
    let local = t - gust.start;
    if local < 0.0 || local >= gust.duration {
        return DVec3::ZERO;
    }
    let edge = local.min(gust.duration - local);
    let ramp = if edge < gust.rise { 0.5 * (1.0 - (std::f64::consts::PI * edge / gust.rise).cos()) } else { 1.0 };
    gust.value * ramp
}

/// The wind's RK4 stage times. For step k (t_k = k h) the sampler's three stages must be the mean wind
/// plus the gusts at t_k, t_k + h/2 and t_k + h plus the turbulence at t_k, the mean of its values at t_k
/// and t_k + h (the module's documented mid-step value), and its value at t_k + h, where the turbulence
/// values are those of a twin `Dryden` of the same parameters and seed, advanced once per step. So the
/// turbulence at the end of step k is the one at the start of step k + 1. Using the start or end value
/// in the middle, or the gusts at the wrong times, moves a stage by much more than the tolerance.
#[test]
fn the_wind_stages_are_the_wind_at_t_k_the_midpoint_and_t_k_plus_h() {
    let h = 0.01;
    let turbulence = TurbulenceParams {
        model: TurbulenceModel::Dryden,
        airspeed: Some(8.0),
        intensity: Some(DVec3::new(1.2, 0.7, 0.4)),
        scale_length: Some(DVec3::new(4.0, 6.0, 3.0)),
        ..TurbulenceParams::default()
    };
    let mean = DVec3::new(2.0, 1.0, -0.3);
    let gust = Gust { start: 0.2345, duration: 0.8, value: DVec3::new(0.8, -1.5, 0.4), rise: 0.25 };
    let params = WindParams { mean, gusts: vec![gust], turbulence };
    let seed = 99;
    let mut sampler = WindSampler::new(&params, h, seed);
    let mut twin = Dryden::new(&turbulence, mean, h, seed);
    let mut previous_end: Option<DVec3> = None;
    let mut largest_step = 0.0f64;
    for k in 0..150 {
        let t = k as f64 * h;
        let start = twin.value();
        twin.advance();
        let end = twin.value();
        let stages = sampler.stages(k);
        let want = [
            mean + gust_by_hand(&gust, t) + start,
            mean + gust_by_hand(&gust, t + 0.5 * h) + 0.5 * (start + end),
            mean + gust_by_hand(&gust, t + h) + end,
        ];
        for (i, (got, want)) in stages.iter().zip(want).enumerate() {
            assert_vec_close(*got, want, 1e-13, &format!("stage {i} of step {k}"));
        }
        // The turbulence (the stage less mean and gusts) is continuous from one step to the next.
        let turbulence_start = stages[0] - mean - gust_by_hand(&gust, t);
        if let Some(previous) = previous_end {
            assert_vec_close(turbulence_start, previous, 1e-13, &format!("end of step {} = start of step {k}", k - 1));
        }
        previous_end = Some(stages[2] - mean - gust_by_hand(&gust, t + h));
        largest_step = largest_step.max((end - start).length());
    }
    assert!(largest_step > 0.05, "the turbulence moves enough per step to tell the stages apart: {largest_step}");
}

/// The plant's step sees each stage's wind: `integrate_step`, given the world at t_k + h/2 and t_k + h,
/// must equal RK4 written out here with k1 at the sampler's first stage, k2 and k3 at its middle stage and
/// k4 at its last (and an inertial force disturbance evaluated at the same times), on a tilted vehicle
/// with anisotropic drag flying through turbulence. Holding the start's world over the step, or using the
/// end's at the middle stages, would differ by far more than the tolerance.
#[test]
fn the_plants_step_sees_the_wind_at_each_rk4_stage_time() {
    let h = 0.01;
    let drag = anisotropic_drag();
    let plant = Plant::new(VehicleParams::default(), RotorParams::default()).with_world(drag, None);
    let params = WindParams {
        mean: DVec3::new(3.0, -2.0, 0.0),
        gusts: Vec::new(),
        turbulence: TurbulenceParams {
            model: TurbulenceModel::Dryden,
            airspeed: Some(10.0),
            intensity: Some(DVec3::new(2.0, 1.5, 1.0)),
            scale_length: Some(DVec3::new(3.0, 4.0, 2.0)),
            ..TurbulenceParams::default()
        },
    };
    let mut sampler = WindSampler::new(&params, h, 5);
    let force = |t: f64| DVec3::new(0.6 * (3.0 * t).sin(), -0.4 * (5.0 * t).cos(), 0.3 + 0.2 * (7.0 * t).sin());
    let torque = |t: f64| DVec3::new(0.01 * (2.0 * t).cos(), -0.02 * (4.0 * t).sin(), 0.005);
    let input = PlantInput::Wrench([12.5, 0.01, -0.02, 0.003]);
    let rk4_by_hand = |x: &State, envs: [&Environment; 4]| {
        let k1 = plant.derivative(x, &input, envs[0]);
        let k2 = plant.derivative(&x.add_scaled(&k1, 0.5 * h), &input, envs[1]);
        let k3 = plant.derivative(&x.add_scaled(&k2, 0.5 * h), &input, envs[2]);
        let k4 = plant.derivative(&x.add_scaled(&k3, h), &input, envs[3]);
        let mut next =
            x.add_scaled(&k1, h / 6.0).add_scaled(&k2, h / 3.0).add_scaled(&k3, h / 3.0).add_scaled(&k4, h / 6.0);
        next.attitude = next.attitude.normalize();
        next
    };
    let mut x = tilted_state(TILT);
    let (mut held_off, mut late_off) = (0.0f64, 0.0f64);
    for k in 0..50 {
        let t = k as f64 * h;
        let wind = sampler.stages(k);
        let times = [t, t + 0.5 * h, t + h];
        let envs: [Environment; 3] =
            std::array::from_fn(|i| Environment { force: force(times[i]), torque: torque(times[i]), wind: wind[i] });
        let k1 = plant.derivative(&x, &input, &envs[0]);
        let got = integrate_step(&plant, &x, &k1, &input, (t, h), [envs[1], envs[2]]);
        let want = rk4_by_hand(&x, [&envs[0], &envs[1], &envs[1], &envs[2]]);
        let what = format!("step {k}");
        assert_vec_close(got.position, want.position, 1e-13, &format!("{what}: position"));
        assert_vec_close(got.velocity, want.velocity, 1e-13, &format!("{what}: velocity"));
        assert_vec_close(got.body_rate, want.body_rate, 1e-13, &format!("{what}: body rate"));
        assert!(
            (got.attitude - want.attitude).length() < 1e-14,
            "{what}: attitude {:?} vs {:?}",
            got.attitude,
            want.attitude
        );
        let held = rk4_by_hand(&x, [&envs[0]; 4]);
        let late = rk4_by_hand(&x, [&envs[0], &envs[2], &envs[2], &envs[2]]);
        held_off = held_off.max((held.velocity - got.velocity).length());
        late_off = late_off.max((late.velocity - got.velocity).length());
        x = got;
    }
    assert!(held_off > 1e-7, "holding the start's world must show: {held_off:e}");
    assert!(late_off > 1e-7, "the end's world at the middle stages must show: {late_off:e}");
}
