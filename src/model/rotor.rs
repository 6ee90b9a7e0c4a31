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
        [0.5 * (odd - pitch), 0.5 * (even - roll), 0.5 * (odd + pitch), 0.5 * (even + roll)]
    }

    /// The squared rotor speeds within [lower, upper] closest in priority to the command `u`: the yaw
    /// torque is given up first, then the thrust is shifted to make room for roll and pitch, and roll and
    /// pitch are scaled down last, as flight stacks' mixers keep the vehicle upright before anything else.
    /// A realisable command is returned unchanged.
    pub fn desaturate(&self, u: [f64; 4], lower: f64, upper: f64) -> [f64; 4] {
        let fits = |s: &[f64; 4]| s.iter().all(|x| (lower..=upper).contains(x));
        let wanted = self.speed_squared(u);
        if fits(&wanted) {
            return wanted;
        }
        let yaw = self.speed_squared([0.0, 0.0, 0.0, u[3]]);
        let mut tilt = self.speed_squared([0.0, u[1], u[2], 0.0]);
        let thrust = u[0] / (4.0 * self.lift);
        let mut base: [f64; 4] = std::array::from_fn(|i| thrust + tilt[i]);
        if !fits(&base) {
            let (lo, hi) = tilt.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            if hi - lo > upper - lower {
                let scale = (upper - lower) / (hi - lo);
                tilt = tilt.map(|x| x * scale);
            }
            let (lo, hi) = tilt.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            let collective = thrust.clamp(lower - lo, (upper - hi).max(lower - lo));
            base = std::array::from_fn(|i| collective + tilt[i]);
        }
        // The largest fraction of the yaw torque that still fits.
        let alpha = (0..4).fold(1.0f64, |alpha, i| {
            let limit = if yaw[i] > 0.0 {
                (upper - base[i]) / yaw[i]
            } else if yaw[i] < 0.0 {
                (lower - base[i]) / yaw[i]
            } else {
                f64::INFINITY
            };
            alpha.min(limit.max(0.0))
        });
        std::array::from_fn(|i| (base[i] + alpha * yaw[i]).clamp(lower, upper))
    }
}
