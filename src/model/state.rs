//! The 12-state rigid body of eq. 4, plus the four rotor speeds when motors have lag.

use glam::DVec3;

use super::integrator::OdeState;

/// Vehicle state. Also used for its time derivative, where each field holds the rate of the same field.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// Position p = (x, y, z) in the inertial frame, z up (m).
    pub position: DVec3,
    /// Velocity v in the inertial frame (m/s).
    pub velocity: DVec3,
    /// ZYX Euler angles η = (φ, θ, ψ): roll, pitch, yaw (rad).
    pub attitude: DVec3,
    /// Body angular velocity ω = (p, q, r) (rad/s).
    pub body_rate: DVec3,
    /// Rotor speeds ωi (rad/s); a state only with motor lag, otherwise the last commanded speeds.
    pub rotor_speed: [f64; 4],
}

impl State {
    /// True when every component is a finite number.
    pub fn is_finite(&self) -> bool {
        self.position.is_finite()
            && self.velocity.is_finite()
            && self.attitude.is_finite()
            && self.body_rate.is_finite()
            && self.rotor_speed.iter().all(|w| w.is_finite())
    }
}

impl OdeState for State {
    #[inline]
    fn add_scaled(&self, rate: &Self, h: f64) -> Self {
        let mut rotor_speed = self.rotor_speed;
        for (w, dw) in rotor_speed.iter_mut().zip(rate.rotor_speed) {
            *w += h * dw;
        }
        Self {
            position: self.position + h * rate.position,
            velocity: self.velocity + h * rate.velocity,
            attitude: self.attitude + h * rate.attitude,
            body_rate: self.body_rate + h * rate.body_rate,
            rotor_speed,
        }
    }
}
