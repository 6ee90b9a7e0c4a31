//! PX4's quaternion attitude controller (`AttitudeControl`, after Brescianini, Hehn and D'Andrea 2013), in
//! PX4's frames (NED world, FRD body): the rate setpoint is a P on the attitude error, with roll and pitch
//! (the thrust direction) given priority over yaw by the yaw weight w (`MC_YAW_WEIGHT`).
//!
//! - q_red turns the body z axis onto the desired one by the shortest arc, then q_red · q is the desired
//!   attitude "without its yaw"; the yaw left, q_mix = q_red⁻¹ q_d = (cos(α/2), 0, 0, sin(α/2)), is scaled
//!   to w α: q_d' = q_red · (cos(w acos(q_mix,w)), 0, 0, sin(w asin(q_mix,z))).
//! - The error q_e = q⁻¹ q_d' in its canonical form (w ≥ 0, the shorter way round), e = 2 Im(q_e), and
//!   ω_sp = K ∘ e, with the yaw gain divided by w so that a pure yaw error still gets `MC_YAW_P`.
//! - The yaw rate setpoint (world frame) is fed forward in body axes, ω_sp += ψ̇_sp q⁻¹ e3, and each axis
//!   is limited to its `MC_*RATE_MAX`.

use glam::{DQuat, DVec3};

/// q with w ≥ 0 (the first non-zero component positive): the same rotation, the shorter way round.
pub fn canonical(q: DQuat) -> DQuat {
    for c in [q.w, q.x, q.y, q.z] {
        if c.abs() > f64::EPSILON {
            return if c < 0.0 { -q } else { q };
        }
    }
    q
}

/// The attitude controller.
#[derive(Clone, Copy, Debug)]
pub struct AttitudeControl {
    gain: DVec3,
    yaw_weight: f64,
    rate_limit: DVec3,
    setpoint: DQuat,
    yaw_rate_setpoint: f64,
}

impl AttitudeControl {
    /// Gains (roll, pitch, yaw) (1/s), the yaw weight in [0, 1] and the rate limits (rad/s).
    pub fn new(gain: DVec3, yaw_weight: f64, rate_limit: DVec3) -> Self {
        let yaw_weight = yaw_weight.clamp(0.0, 1.0);
        let mut gain = gain;
        // The weight scales the yaw error below: undo it on the gain.
        if yaw_weight > 1e-4 {
            gain.z /= yaw_weight;
        }
        Self { gain, yaw_weight, rate_limit, setpoint: DQuat::IDENTITY, yaw_rate_setpoint: 0.0 }
    }

    /// The attitude to track (normalised here) and the yaw rate to feed forward (rad/s, world frame).
    pub fn set_setpoint(&mut self, q_d: DQuat, yaw_rate: f64) {
        self.setpoint = q_d.normalize();
        self.yaw_rate_setpoint = yaw_rate;
    }

    /// The body rate setpoint (rad/s) for the attitude `q`.
    pub fn update(&self, q: DQuat) -> DVec3 {
        let q_d = self.setpoint;
        let (e_z, e_z_d) = (q * DVec3::Z, q_d * DVec3::Z);
        let arc = DQuat::from_rotation_arc(e_z, e_z_d);
        // The body z axis opposite the desired one: the full attitude already gives no yaw input.
        let reduced = if arc.x.abs() > 1.0 - 1e-5 || arc.y.abs() > 1.0 - 1e-5 { q_d } else { arc * q };
        let mut mix = canonical(reduced.inverse() * q_d);
        mix.w = mix.w.clamp(-1.0, 1.0);
        mix.z = mix.z.clamp(-1.0, 1.0);
        let w = self.yaw_weight;
        let weighted = reduced * DQuat::from_xyzw(0.0, 0.0, (w * mix.z.asin()).sin(), (w * mix.w.acos()).cos());
        let error = canonical(q.inverse() * weighted);
        let mut rate = 2.0 * DVec3::new(error.x, error.y, error.z) * self.gain;
        if self.yaw_rate_setpoint.is_finite() {
            rate += q.inverse() * DVec3::Z * self.yaw_rate_setpoint;
        }
        rate.clamp(-self.rate_limit, self.rate_limit)
    }
}
