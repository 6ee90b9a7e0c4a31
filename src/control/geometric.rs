//! The geometric tracking controller on SE(3) of Lee, Leok and McClamroch (CDC 2010), `se3`: the
//! attitude error is taken on the rotation matrix itself, so the law has no Euler-angle singularity and
//! converges from every attitude but a set of measure zero (a half turn exactly).
//!
//! With z up, e_x = p − p_d, e_v = ṗ − ṗ_d, and the gains in acceleration units (per unit of the model's
//! mass and inertia, as quadsim's other laws are):
//!
//! - F = m (p̈_d − k_x e_x − k_v e_v + g e3), the force the vehicle should make (eq. 15 of the paper, whose z
//!   points down); the thrust is its projection on the body z axis, f = F · R e3 (eq. 15 again);
//! - b3d = F/|F|, b2d = b3d × b1c / |b3d × b1c| with b1c = (cos ψ_d, sin ψ_d, 0), b1d = b2d × b3d, and
//!   R_d = [b1d b2d b3d] (its eqs. 21–23);
//! - e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨ and e_Ω = Ω − Rᵀ R_d Ω_d (eqs. 10–11);
//! - M = J (−k_R e_R − k_Ω e_Ω) + Ω × J Ω − J (Ω̂ Rᵀ R_d Ω_d − Rᵀ R_d Ω̇_d) (eq. 16).
//!
//! The desired body rate Ω_d = (R_dᵀ Ṙ_d)^∨ is the derivative of eqs. 21–23 for Ḟ = m (p⃛_d − k_x e_v −
//! k_v ė_v) and ψ̇_d, with ė_v and the reference's jerk p⃛_d by backward differences over one control period
//! (quadsim's reference carries no jerk). ė_v from the model (thrust along R e3 less gravity) would be
//! biased by every force the model does not know: under a steady 1 N push it asked a constant desired
//! rate and left 0.134 m of error where the PD's own is F/(m k_x) = 0.052 m; the measured difference has
//! no such bias. Without Ω_d the paper's example gains lose the spiral: their slower attitude pole
//! (−3.9 rad/s) sits below the position loop. Ω̇_d, which needs the snap and the thrust's rate, is left
//! out: the attitude lags a command that turns faster and faster by about Ω̇_d/k_R.
//!
//! Remark 3's tilt limit holds here too: where F leans more than `controller.max_tilt_deg` from the
//! vertical (a demand to push downwards leans past 90°), b3d is turned back to the limit about the same
//! horizontal axis, and Ω_d follows the heading alone while it is held there. Lee et al.'s law has no such
//! limit, and asks a vehicle that climbs too fast to fly upside down to brake: on rotors that cannot
//! reverse, the paper's vehicle lost the 120° upset that way. The thrust stays f = F · R e3.
//!
//! In an attitude test (the position loop off) R_d is the test's roll and pitch at the reference yaw and
//! the thrust holds the model's weight, f = m g / (R e3)_z as the cascade does, with (R e3)_z taken at
//! least cos(max_tilt) so that a vehicle on its side is not asked an infinite thrust, and none when the
//! body z axis points down. se3 keeps no integrator, observer or command filter: its only state is the
//! last reference acceleration and velocity error, for Ḟ.
//!
//! `se3-eso` adds disturbance observers and cancels what they estimate: the position loop's ESO, as the
//! cascade wires it (`controller.position.beta` or `omega0`; fed the realised acceleration), whose d̂ (N)
//! is taken off F; and a body-rate observer ([`RateObserver`], both poles at the attitude loop's ω0, or
//! β1/3) whose D̂ (rad/s²) is taken off the torque as J D̂. No Euler angle enters either.
//!
//! The defaults are the gains of Lee et al.'s own example (m = 4.34 kg, J = diag(0.0820, 0.0845,
//! 0.1377) kg·m²; k_x = 16 m, k_v = 5.6 m, k_R = 8.81, k_Ω = 2.54) per unit of that vehicle's mass and
//! inertia: position poles at ω_n = 4 rad/s (ζ = 0.7), attitude about 10 rad/s (ζ ≈ 1.5).

use glam::{DMat3, DQuat, DVec3};

use super::cascade::{ObservedLoop, position_observer};
use super::observer::ObserverReport;
use super::{ControlOutput, Controller, ControllerKind, ControllerParams};
use crate::model::VehicleParams;
use crate::model::euler::{EulerTrig, EulerView};
use crate::sim::measurement::Measurement;
use crate::world::trajectory::Reference;

/// `se3-eso`'s body-rate disturbance observer, per body axis: Ω̂⁺ = Ω̂ + h (a + D̂ + l1 (Ω − Ω̂)),
/// D̂⁺ = D̂ + h l2 (Ω − Ω̂), with a = J⁻¹ (M − Ω × J Ω) the model's angular acceleration for the torque in
/// effect: both error poles at −ω0 (l1 = 2 ω0, l2 = ω0²), forward Euler as the other observers run by
/// default. D̂ (rad/s²) is everything the model's rigid body does not explain.
#[derive(Clone, Copy, Debug)]
pub struct RateObserver {
    pub rate: DVec3,
    pub disturbance: DVec3,
    l1: f64,
    l2: f64,
}

impl RateObserver {
    /// The observer with both poles at −`omega0` (rad/s), started at the measured rate `rate`.
    pub fn new(omega0: f64, rate: DVec3) -> Self {
        Self { rate, disturbance: DVec3::ZERO, l1: 2.0 * omega0, l2: omega0 * omega0 }
    }

    /// Advances one period `h` from the measured rate and the model's angular acceleration `a`.
    pub fn update(&mut self, h: f64, measured: DVec3, a: DVec3) {
        let e = measured - self.rate;
        self.rate += h * (a + self.disturbance + self.l1 * e);
        self.disturbance += h * self.l2 * e;
    }
}

/// What `se3-eso` adds: the position loop's ESO (the cascade's, d̂ in N) and the body-rate observer.
#[derive(Clone, Debug)]
struct Observers {
    position: ObservedLoop,
    attitude: RateObserver,
    report: ObserverReport,
    /// The body z axis when the last command was made, for the realised acceleration.
    last_thrust_direction: DVec3,
}

/// The geometric controller.
#[derive(Clone, Debug)]
pub struct Se3 {
    gains: super::Se3Gains,
    model: VehicleParams,
    /// The control period h (s).
    h: f64,
    /// The largest angle of b3d from the vertical (rad), `controller.max_tilt_deg`.
    max_tilt: f64,
    /// The reference's acceleration at the last step, for its jerk by a backward difference (none yet).
    last_reference_acceleration: Option<DVec3>,
    /// The velocity error at the last step, for ė_v.
    last_velocity_error: Option<DVec3>,
    /// The observers of `se3-eso` (none for `se3`).
    observers: Option<Observers>,
    kind: ControllerKind,
}

/// The attitude error e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨ of `r` against `rd` (each as columns: body x, y, z in
/// the inertial frame). For R = R_d exp(θ û^), e_R = sin θ û.
pub fn attitude_error(rd: &[DVec3; 3], r: &[DVec3; 3]) -> DVec3 {
    // (R_dᵀ R)_ij = d_i · r_j; the vee of the skew part S = ½ (A − Aᵀ) is (S32, S13, S21).
    let a = |i: usize, j: usize| rd[i].dot(r[j]);
    0.5 * DVec3::new(a(2, 1) - a(1, 2), a(0, 2) - a(2, 0), a(1, 0) - a(0, 1))
}

/// Ψ = ½ tr(I − R_dᵀ R) ∈ [0, 2]: the attitude error function, 1 − cos θ for a rotation θ between them.
pub fn attitude_error_function(rd: &[DVec3; 3], r: &[DVec3; 3]) -> f64 {
    0.5 * (3.0 - rd[0].dot(r[0]) - rd[1].dot(r[1]) - rd[2].dot(r[2]))
}

/// The desired attitude R_d for the force `force` and the heading `yaw` (rad), and its body rate Ω_d (in
/// R_d's own axes) when the force changes at `force_rate` and the heading at `yaw_rate`: Ṙ_d from the
/// derivatives of eqs. 21–23 (ḃ = (ċ − b (b · ċ))/|c| for b = c/|c|), Ω_d = (R_dᵀ Ṙ_d)^∨. `fallback` (a
/// body x axis) stands in for the heading where b3d is vertical to it, so that b3d × b1c vanishes.
pub fn desired_attitude(
    force: DVec3,
    force_rate: DVec3,
    yaw: f64,
    yaw_rate: f64,
    fallback: DVec3,
) -> ([DVec3; 3], DVec3) {
    let unit_rate = |c: DVec3, dc: DVec3| {
        let n = c.length();
        let b = c / n;
        (b, (dc - b * b.dot(dc)) / n)
    };
    let (b3, db3) = if force.length_squared() > 0.0 { unit_rate(force, force_rate) } else { (DVec3::Z, DVec3::ZERO) };
    let (s, c) = yaw.sin_cos();
    let (b1c, db1c) = (DVec3::new(c, s, 0.0), yaw_rate * DVec3::new(-s, c, 0.0));
    let mut across = b3.cross(b1c);
    let mut across_rate = db3.cross(b1c) + b3.cross(db1c);
    if across.length_squared() <= 1e-12 {
        across = b3.cross(fallback);
        across_rate = db3.cross(fallback);
    }
    let (b2, db2) =
        if across.length_squared() > 0.0 { unit_rate(across, across_rate) } else { (DVec3::Y, DVec3::ZERO) };
    let b1 = b2.cross(b3);
    let db1 = db2.cross(b3) + b2.cross(db3);
    // (R_dᵀ Ṙ_d)_ij = b_i · ḃ_j; its vee is the (3,2), (1,3), (2,1) entries.
    ([b1, b2, b3], DVec3::new(b3.dot(db2), b1.dot(db3), b2.dot(db1)))
}

/// The direction of `force` turned back to at most `max_tilt` (rad) from the vertical about the same
/// horizontal axis, and whether it had to be (a force pointing down is turned up to the limit).
pub fn limit_tilt(force: DVec3, max_tilt: f64) -> (DVec3, bool) {
    let horizontal = DVec3::new(force.x, force.y, 0.0);
    let h = horizontal.length();
    if h.atan2(force.z) <= max_tilt {
        return (force, false);
    }
    let (s, c) = max_tilt.sin_cos();
    let across = if h > 0.0 { horizontal / h } else { DVec3::X };
    (across * s + DVec3::Z * c, true)
}

impl Se3 {
    /// The controller of `params.se3` for the `model` vehicle, run every `control_dt` seconds, started
    /// (its observers, for `se3-eso`) on `initial`.
    pub fn new(params: &ControllerParams, model: &VehicleParams, control_dt: f64, initial: &Measurement) -> Self {
        let observers = params.kind.has_observer().then(|| {
            let (position, report) = position_observer(params, model, control_dt, initial);
            // The attitude loop's ω0, or the bandwidth its β1 = 3 ω0 stands for.
            let omega0 = params.attitude.omega0.unwrap_or(params.attitude.beta[0] / 3.0);
            let attitude = RateObserver::new(omega0, initial.body_rate());
            Observers { position, attitude, report, last_thrust_direction: initial.trig().thrust_direction() }
        });
        Self {
            gains: params.se3,
            model: *model,
            h: control_dt,
            max_tilt: params.max_tilt_deg.to_radians(),
            last_reference_acceleration: None,
            last_velocity_error: None,
            observers,
            kind: params.kind,
        }
    }
}

impl Controller for Se3 {
    fn kind(&self) -> Option<ControllerKind> {
        Some(self.kind)
    }

    fn command_into(&mut self, x: &Measurement, r: &Reference, out: &mut ControlOutput) {
        let (m, g, j) = (self.model.mass, self.model.gravity, self.model.inertia);
        let k = &self.gains;
        let body = x.trig().rotation_columns();
        let b3 = body[2];

        let position_estimate = self.observers.as_ref().map(|o| o.position.estimate(x.position()));
        let mut tilt_limited = false;
        let (thrust, rd, omega_d, virtual_control) = match r.tilt {
            Some(tilt) => {
                let rd = EulerTrig::new(DVec3::new(tilt.x, tilt.y, r.yaw)).rotation_columns();
                // Bounded by the tilt limit: lying on its side the vehicle would be asked an infinite thrust.
                let thrust = if b3.z > 0.0 { m * g / b3.z.max(self.max_tilt.cos()) } else { 0.0 };
                // The test's tilt is held: only the heading turns.
                (thrust, rd, DVec3::new(rd[0].z, rd[1].z, rd[2].z) * r.yaw_rate, DVec3::ZERO)
            }
            None => {
                let e_x = x.position() - r.position;
                let e_v = x.velocity() - r.velocity;
                let a = r.acceleration - k.k_x * e_x - k.k_v * e_v;
                // se3-eso cancels the force its observer estimates.
                let cancelled = position_estimate.map_or(DVec3::ZERO, |e| e.disturbance);
                let force = m * (a + DVec3::Z * g) - cancelled;
                // Ḟ = m (p⃛_d − k_x e_v − k_v ė_v), both derivatives by backward differences.
                let jerk =
                    self.last_reference_acceleration.map_or(DVec3::ZERO, |last| (r.acceleration - last) / self.h);
                let de_v = self.last_velocity_error.map_or(DVec3::ZERO, |last| (e_v - last) / self.h);
                self.last_velocity_error = Some(e_v);
                let force_rate = m * (jerk - k.k_x * e_v - k.k_v * de_v);
                let (direction, limited) = limit_tilt(force, self.max_tilt);
                tilt_limited = limited;
                // On the limit the direction no longer follows F, nor its rate Ḟ.
                let force_rate = if limited { DVec3::ZERO } else { force_rate };
                let (rd, omega_d) = desired_attitude(direction, force_rate, r.yaw, r.yaw_rate, body[0]);
                (force.dot(b3), rd, omega_d, a)
            }
        };
        self.last_reference_acceleration = r.tilt.is_none().then_some(r.acceleration);

        let e_r = attitude_error(&rd, &body);
        // Rᵀ R_d Ω_d: the desired rate taken to the world, then to the body's axes.
        let turning = rd[0] * omega_d.x + rd[1] * omega_d.y + rd[2] * omega_d.z;
        let omega_d = DVec3::new(body[0].dot(turning), body[1].dot(turning), body[2].dot(turning));
        let omega = x.body_rate();
        let e_omega = omega - omega_d;
        let feedback = -k.k_r * e_r - k.k_omega * e_omega;
        // Ω̇_d is left out (see the header); se3-eso cancels the angular acceleration its observer estimates.
        let cancelled = self.observers.as_ref().map_or(DVec3::ZERO, |o| o.attitude.disturbance);
        let torque = j * (feedback - omega.cross(omega_d) - cancelled) + omega.cross(j * omega);
        if let Some(o) = &mut self.observers {
            o.last_thrust_direction = b3;
        }

        *out = ControlOutput {
            u: [thrust, torque.x, torque.y, torque.z],
            virtual_control,
            attitude_desired: EulerView::of(DQuat::from_mat3(&DMat3::from_cols(rd[0], rd[1], rd[2]))).angles,
            tilt_limited,
            position_estimate,
            ..ControlOutput::default()
        };
    }

    fn observe(&mut self, h: f64, measured: &Measurement, applied: [f64; 4], _clamped: bool) {
        if let Some(o) = &mut self.observers {
            let (m, g, j) = (self.model.mass, self.model.gravity, self.model.inertia);
            // The acceleration the thrust in effect gives along the body z axis, as the cascade's observer
            // is fed; the body's angular acceleration from the torques in effect.
            let a = o.last_thrust_direction * (applied[0] / m) - DVec3::Z * g;
            o.position.eso.update(measured.position(), a);
            let omega = measured.body_rate();
            let torque = DVec3::new(applied[1], applied[2], applied[3]);
            o.attitude.update(h, omega, (torque - omega.cross(j * omega)) / j);
        }
    }

    fn observer_reports(&self) -> Vec<ObserverReport> {
        self.observers.as_ref().map(|o| vec![o.report.clone()]).unwrap_or_default()
    }
}
