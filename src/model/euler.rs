//! The ZYX Euler-angle view of the attitude (φ, θ, ψ) the paper's controllers, metrics and plots use,
//! derived from the plant's quaternion; singular at θ = ±90°, where W(η) is not defined.
//!
//! R(η) = R_z(ψ) R_y(θ) R_x(φ); η̇ = W(η) ω (eq. 2). From R(q)'s entries:
//! sin θ = −R31, cos θ = √(R11² + R21²) ≥ 0, (sin φ, cos φ) = (R32, R33)/cos θ, (sin ψ, cos ψ) = (R21, R11)/cos θ,
//! so the sines and cosines need no trigonometric function, and the angles are atan2's of the same entries.

use glam::{DQuat, DVec3};

/// Sines and cosines of the Euler angles, computed once and shared by R(η) and W(η).
#[derive(Clone, Copy, Debug)]
pub struct EulerTrig {
    pub sin_roll: f64,
    pub cos_roll: f64,
    pub sin_pitch: f64,
    pub cos_pitch: f64,
    pub sin_yaw: f64,
    pub cos_yaw: f64,
}

impl EulerTrig {
    /// Evaluates the sines and cosines of (φ, θ, ψ).
    #[inline]
    pub fn new(attitude: DVec3) -> Self {
        let (sin_roll, cos_roll) = attitude.x.sin_cos();
        let (sin_pitch, cos_pitch) = attitude.y.sin_cos();
        let (sin_yaw, cos_yaw) = attitude.z.sin_cos();
        Self { sin_roll, cos_roll, sin_pitch, cos_pitch, sin_yaw, cos_yaw }
    }

    /// R(η) e3: the body z axis in the inertial frame, the direction of the thrust.
    #[inline]
    pub fn thrust_direction(&self) -> DVec3 {
        let (sf, cf, st, ct, sp, cp) = self.unpack();
        DVec3::new(cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct)
    }

    /// η̇ = W(η) ω (eq. 2).
    #[inline]
    pub fn euler_rates(&self, body_rate: DVec3) -> DVec3 {
        let (sf, cf) = (self.sin_roll, self.cos_roll);
        // One division for both tan θ and sec θ.
        let sec = 1.0 / self.cos_pitch;
        let (p, q, r) = (body_rate.x, body_rate.y, body_rate.z);
        let a = (q * sf + r * cf) * sec;
        DVec3::new(p + a * self.sin_pitch, q * cf - r * sf, a)
    }

    /// The full rotation matrix R(η) from body to inertial frame, as columns (body x, y, z axes).
    pub fn rotation_columns(&self) -> [DVec3; 3] {
        let (sf, cf, st, ct, sp, cp) = self.unpack();
        [
            DVec3::new(ct * cp, ct * sp, -st),
            DVec3::new(sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct),
            self.thrust_direction(),
        ]
    }

    #[inline]
    fn unpack(&self) -> (f64, f64, f64, f64, f64, f64) {
        (self.sin_roll, self.cos_roll, self.sin_pitch, self.cos_pitch, self.sin_yaw, self.cos_yaw)
    }
}

/// The Euler angles of an attitude and their sines and cosines, consistent with each other to rounding.
#[derive(Clone, Copy, Debug)]
pub struct EulerView {
    /// (φ, θ, ψ) (rad): θ in [−π/2, π/2]; φ, ψ in [−π, π] from [`EulerView::of`], continuous (any
    /// number of turns) when carried by [`EulerView::following`].
    pub angles: DVec3,
    pub trig: EulerTrig,
}

impl EulerView {
    /// The view of the unit quaternion `q`. At θ = ±90° exactly (cos θ = 0) φ is taken as 0 and the
    /// rotation about the vertical is all ψ.
    #[inline]
    pub fn of(q: DQuat) -> Self {
        let trig = Self::trig_of(q);
        let angles = DVec3::new(
            trig.sin_roll.atan2(trig.cos_roll),
            trig.sin_pitch.atan2(trig.cos_pitch),
            trig.sin_yaw.atan2(trig.cos_yaw),
        );
        Self { angles, trig }
    }

    /// The view of `q`, an attitude close to this view's: each angle is this one's plus the small
    /// difference whose sine and cosine the addition theorems give, its arctangent from the series
    /// t − t³/3 + … + t⁹/9 (exact to rounding for |t| ≤ 1/64; beyond that, atan2). Successive steps of a
    /// run differ by h ω, so this replaces three atan2 a step; the caller re-anchors with
    /// [`EulerView::anchored`] now and then so that rounding cannot accumulate.
    ///
    /// Roll and yaw stay continuous, as the paper's Euler states are: they are not wrapped to [−π, π], so
    /// an observer fed them never sees a 2π jump (a controller's roll and yaw errors are wrapped where they
    /// are formed).
    #[inline]
    pub fn following(&self, q: DQuat) -> Self {
        let trig = Self::trig_of(q);
        let (a, b) = (&self.trig, &trig);
        let step = |angle: f64, (s0, c0): (f64, f64), (s1, c1): (f64, f64)| {
            let (s, c) = (s1 * c0 - c1 * s0, c1 * c0 + s1 * s0);
            if c > 0.0 && s.abs() < c * (1.0 / 64.0) {
                let t = s / c;
                let t2 = t * t;
                let d = t * (1.0 + t2 * (-1.0 / 3.0 + t2 * (1.0 / 5.0 + t2 * (-1.0 / 7.0 + t2 * (1.0 / 9.0)))));
                angle + d
            } else {
                nearest_turn(s1.atan2(c1), angle)
            }
        };
        let angles = DVec3::new(
            step(self.angles.x, (a.sin_roll, a.cos_roll), (b.sin_roll, b.cos_roll)),
            step(self.angles.y, (a.sin_pitch, a.cos_pitch), (b.sin_pitch, b.cos_pitch)),
            step(self.angles.z, (a.sin_yaw, a.cos_yaw), (b.sin_yaw, b.cos_yaw)),
        );
        Self { angles, trig }
    }

    /// The fresh view of `q` ([`EulerView::of`]) with roll and yaw moved by whole turns to lie nearest this
    /// view's: the re-anchoring of a carried, continuous view.
    #[inline]
    pub fn anchored(&self, q: DQuat) -> Self {
        let mut fresh = Self::of(q);
        fresh.angles.x = nearest_turn(fresh.angles.x, self.angles.x);
        fresh.angles.z = nearest_turn(fresh.angles.z, self.angles.z);
        fresh
    }

    /// The sines and cosines of the Euler angles of `q`, from R(q)'s entries.
    #[inline]
    fn trig_of(q: DQuat) -> EulerTrig {
        let (w, x, y, z) = (q.w, q.x, q.y, q.z);
        let r11 = 1.0 - 2.0 * (y * y + z * z);
        let r21 = 2.0 * (x * y + w * z);
        let r31 = 2.0 * (x * z - w * y);
        let r32 = 2.0 * (y * z + w * x);
        let r33 = 1.0 - 2.0 * (x * x + y * y);
        let sin_pitch = (-r31).clamp(-1.0, 1.0);
        let cos_pitch = (r11 * r11 + r21 * r21).sqrt();
        let roll_norm = (r32 * r32 + r33 * r33).sqrt();
        let (sin_roll, cos_roll, sin_yaw, cos_yaw) = if cos_pitch > 1e-12 && roll_norm > 1e-12 {
            // Each pair by its own norm (both equal cos θ), so that each stays a unit pair near the lock.
            let (roll, yaw) = (1.0 / roll_norm, 1.0 / cos_pitch);
            (r32 * roll, r33 * roll, r21 * yaw, r11 * yaw)
        } else {
            // Gimbal lock: R = R_z(ψ) R_y(±90°), whose R12 = −sin ψ, R22 = cos ψ.
            let r12 = 2.0 * (x * y - w * z);
            let r22 = 1.0 - 2.0 * (x * x + z * z);
            let n = (r12 * r12 + r22 * r22).sqrt();
            (0.0, 1.0, -r12 / n, r22 / n)
        };
        EulerTrig { sin_roll, cos_roll, sin_pitch, cos_pitch, sin_yaw, cos_yaw }
    }
}

/// `angle` plus the whole number of turns that puts it nearest `near`.
#[inline]
fn nearest_turn(angle: f64, near: f64) -> f64 {
    use std::f64::consts::TAU;
    angle + TAU * ((near - angle) / TAU).round()
}

/// Wraps an angle to [−π, π]: angle errors (yaw especially) are measured the short way round.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if (-PI..=PI).contains(&a) { a } else { a - TAU * ((a + PI) / TAU).floor() }
}

/// η̈ = d/dt (W(η) ω) = Ẇ(η, η̇) ω + W(η) ω̇: the Euler-angle accelerations of a state whose body
/// acceleration is `body_accel`.
pub fn euler_accelerations(trig: &EulerTrig, body_rate: DVec3, body_accel: DVec3) -> DVec3 {
    let rates = trig.euler_rates(body_rate);
    let (sf, cf, st, ct) = (trig.sin_roll, trig.cos_roll, trig.sin_pitch, trig.cos_pitch);
    let (dphi, dtheta) = (rates.x, rates.y);
    let (q, r) = (body_rate.y, body_rate.z);
    let tt = st / ct;
    let sec2 = 1.0 / (ct * ct);
    // Row by row, the derivative of W(η) along η̇, applied to ω.
    let a = q * sf + r * cf; // first and third rows share this combination
    let da = (q * cf - r * sf) * dphi; // its derivative through φ
    let wdot_omega =
        DVec3::new(da * tt + a * sec2 * dtheta, (-q * sf - r * cf) * dphi, da / ct + a * st * sec2 * dtheta);
    wdot_omega + trig.euler_rates(body_accel)
}
