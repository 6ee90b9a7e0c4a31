//! The rigid body of eq. 4 with the attitude as a unit quaternion (13 states), plus the rotor speeds
//! when motors have lag.

use glam::{DQuat, DVec3};

use super::integrator::OdeState;

/// Vehicle state. Also used for its time derivative, where each field holds the rate of the same field.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// Position p = (x, y, z) in the inertial frame, z up (m).
    pub position: DVec3,
    /// Velocity v in the inertial frame (m/s).
    pub velocity: DVec3,
    /// Attitude q, body to inertial frame (unit; in a derivative, q̇). The Euler angles are a view of it:
    /// [`State::euler`].
    pub attitude: DQuat,
    /// Body angular velocity ω = (p, q, r) (rad/s).
    pub body_rate: DVec3,
    /// Rotor speeds ωi (rad/s); a state only with motor lag, otherwise the last commanded speeds. Zero
    /// past the vehicle's rotor count.
    pub rotor_speed: super::frame::PerRotor,
}

impl State {
    /// True when every component is a finite number. One sum suffices: NaN and infinities propagate
    /// through it (and a sum that overflows from finite parts belongs to a diverged run anyway).
    #[inline]
    pub fn is_finite(&self) -> bool {
        let rotors = self.rotor_speed.iter().sum::<f64>();
        let sum = (self.position + self.velocity + self.body_rate).element_sum() + rotors;
        sum.is_finite() && self.attitude.is_finite()
    }

    /// The ZYX Euler angles (φ, θ, ψ) of the attitude and their sines and cosines.
    #[inline]
    pub fn euler(&self) -> super::euler::EulerView {
        super::euler::EulerView::of(self.attitude)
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
            attitude: self.attitude + rate.attitude * h,
            body_rate: self.body_rate + h * rate.body_rate,
            rotor_speed,
        }
    }

    #[inline]
    fn rk4_combine(&self, k: [&Self; 4], h: f64) -> Self {
        let (a, b) = (h / 6.0, h / 3.0);
        let mix = |x: DVec3, f: fn(&Self) -> DVec3| x + a * (f(k[0]) + f(k[3])) + b * (f(k[1]) + f(k[2]));
        Self {
            position: mix(self.position, |s| s.position),
            velocity: mix(self.velocity, |s| s.velocity),
            attitude: self.attitude + (k[0].attitude + k[3].attitude) * a + (k[1].attitude + k[2].attitude) * b,
            body_rate: mix(self.body_rate, |s| s.body_rate),
            rotor_speed: std::array::from_fn(|i| {
                self.rotor_speed[i]
                    + a * (k[0].rotor_speed[i] + k[3].rotor_speed[i])
                    + b * (k[1].rotor_speed[i] + k[2].rotor_speed[i])
            }),
        }
    }
}
