//! The rotor mixer of eq. 3 for the "+" configuration, in both directions.
//!
//! Rotor 1 sits on +x, 2 on −y, 3 on −x, 4 on +y; rotors 1 and 3 turn the other way from 2 and 4:
//! u1 = b Σ ωi², u2 = l b (ω4² − ω2²), u3 = l b (ω3² − ω1²), u4 = d (ω1² − ω2² + ω3² − ω4²).

use super::params::VehicleParams;

/// Maps squared rotor speeds (rad²/s²) to the thrust u1 (N) and body torques u2..u4 (N·m), and back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    lift: f64,
    arm_lift: f64,
    drag: f64,
}

impl Mixer {
    /// The mixer of a vehicle with the given arm length and lift and drag coefficients.
    pub fn new(params: &VehicleParams) -> Self {
        Self {
            lift: params.lift_coefficient,
            arm_lift: params.arm_length * params.lift_coefficient,
            drag: params.drag_coefficient,
        }
    }

    /// Eq. 3: u = M ω², with ω² the squared rotor speeds.
    #[inline]
    pub fn wrench(&self, speed_sq: [f64; 4]) -> [f64; 4] {
        let [s1, s2, s3, s4] = speed_sq;
        [
            self.lift * (s1 + s2 + s3 + s4),
            self.arm_lift * (s4 - s2),
            self.arm_lift * (s3 - s1),
            self.drag * (s1 - s2 + s3 - s4),
        ]
    }

    /// The inverse of eq. 3: the squared rotor speeds that produce `u`. Entries may come out negative, which
    /// no real rotor can do; the caller decides what to do with such a command.
    #[inline]
    pub fn speed_squared(&self, u: [f64; 4]) -> [f64; 4] {
        let total = u[0] / self.lift; // S1 + S2 + S3 + S4
        let roll = u[1] / self.arm_lift; // S4 − S2
        let pitch = u[2] / self.arm_lift; // S3 − S1
        let yaw = u[3] / self.drag; // S1 − S2 + S3 − S4
        let odd = 0.5 * (total + yaw); // S1 + S3
        let even = 0.5 * (total - yaw); // S2 + S4
        [
            0.5 * (odd - pitch),
            0.5 * (even - roll),
            0.5 * (odd + pitch),
            0.5 * (even + roll),
        ]
    }
}
