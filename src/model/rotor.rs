//! The rotor mixer (eq. 3, generalised): squared rotor speeds s_i = ωi² to the thrust u1 and the body
//! torques u2..u4, and back.
//!
//! Rotor i sits at r_i = l (cos α_i, sin α_i, 0) in the body frame, lifts b_i s_i along body z and reacts
//! with the torque c_i d_i s_i about it (c_i = +1 for a rotor turning clockwise seen from above). So
//!
//! u1 = Σ b_i s_i,  u2 = Σ l sin α_i b_i s_i,  u3 = −Σ l cos α_i b_i s_i,  u4 = Σ c_i d_i s_i.
//!
//! The paper's "+" frame has rotor 1 on +x, 2 on −y, 3 on −x, 4 on +y (α = 0°, −90°, 180°, 90°),
//! c = (+1, −1, +1, −1), which gives eq. 3 exactly: u2 = l b (s4 − s2), u3 = l b (s3 − s1),
//! u4 = d (s1 − s2 + s3 − s4). The "x" frame turns every arm by +45° (rotor 1 front-left of +x), with the
//! same spins. b_i = b (1 + ε_i) η_i and d_i = d (1 + δ_i) η_i carry each rotor's coefficient errors
//! and its effectiveness η_i (a fault; 0 is a stopped rotor).

use glam::{DMat4, DVec4};

use super::frame::Frame;
use super::params::VehicleParams;

/// The rotor hubs' positions r_i = l (cos α_i, sin α_i, 0) in the body frame (m).
pub fn hubs(params: &VehicleParams) -> [glam::DVec3; 4] {
    params.frame.arm_directions().map(|(cos, sin)| glam::DVec3::new(cos, sin, 0.0) * params.arm_length)
}

/// Maps squared rotor speeds (rad²/s²) to the thrust u1 (N) and body torques u2..u4 (N·m), and back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    /// u = M s.
    matrix: DMat4,
    /// s = M⁻¹ u.
    inverse: DMat4,
}

impl Mixer {
    /// The nominal mixer of a vehicle: its frame, arm length and lift and drag coefficients.
    pub fn new(params: &VehicleParams) -> Self {
        Self::with_rotors(params, [1.0; 4], [1.0; 4])
    }

    /// The mixer whose rotor i lifts `lift_scale[i]` b and reacts with `drag_scale[i]` d. Where a rotor is
    /// stopped (a scale of zero) M has no inverse, and [`Mixer::speed_squared`] returns NaN: only the
    /// plant's mixer, which never inverts, may have one.
    pub fn with_rotors(params: &VehicleParams, lift_scale: [f64; 4], drag_scale: [f64; 4]) -> Self {
        let (l, b, d) = (params.arm_length, params.lift_coefficient, params.drag_coefficient);
        let arms = params.frame.arm_directions();
        let column = |i: usize| {
            let (cos, sin) = arms[i];
            let lift = b * lift_scale[i];
            DVec4::new(lift, l * sin * lift, -l * cos * lift, Frame::SPINS[i] * d * drag_scale[i])
        };
        let matrix = DMat4::from_cols(column(0), column(1), column(2), column(3));
        let inverse = if matrix.determinant() != 0.0 { matrix.inverse() } else { DMat4::NAN };
        Self { matrix, inverse }
    }

    /// The matrix M of u = M s, row by row (u1..u4).
    pub fn matrix(&self) -> [[f64; 4]; 4] {
        self.matrix.transpose().to_cols_array_2d()
    }

    /// Eq. 3: u = M ω², with ω² the squared rotor speeds.
    #[inline]
    pub fn wrench(&self, speed_sq: [f64; 4]) -> [f64; 4] {
        (self.matrix * DVec4::from_array(speed_sq)).to_array()
    }

    /// The inverse of eq. 3: the squared rotor speeds that produce `u`. Entries may come out negative, which
    /// no real rotor can do; the caller decides what to do with such a command.
    #[inline]
    pub fn speed_squared(&self, u: [f64; 4]) -> [f64; 4] {
        (self.inverse * DVec4::from_array(u)).to_array()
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
        // The collective direction: the speeds that give thrust alone (equal on a symmetric nominal frame).
        let unit_thrust = self.speed_squared([1.0, 0.0, 0.0, 0.0]);
        let thrust = u[0];
        let at = |collective: f64, tilt: &[f64; 4]| -> [f64; 4] {
            std::array::from_fn(|i| collective * unit_thrust[i] + tilt[i])
        };
        let mut base = at(thrust, &tilt);
        if !fits(&base) {
            // Rotor i fits when (lower − t_i)/u_i ≤ c ≤ (upper − t_i)/u_i for the collective c (u_i > 0).
            // Scale roll and pitch by the largest k ≤ 1 for which some c fits every rotor: for each pair,
            // (lower − k t_i)/u_i ≤ (upper − k t_j)/u_j. Then take the c nearest the command.
            let mut k = 1.0f64;
            for i in 0..4 {
                for j in 0..4 {
                    let slope = tilt[j] / unit_thrust[j] - tilt[i] / unit_thrust[i];
                    if slope > 0.0 {
                        k = k.min(((upper / unit_thrust[j] - lower / unit_thrust[i]) / slope).max(0.0));
                    }
                }
            }
            tilt = tilt.map(|x| x * k);
            let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in 0..4 {
                low = low.max((lower - tilt[i]) / unit_thrust[i]);
                high = high.min((upper - tilt[i]) / unit_thrust[i]);
            }
            base = at(thrust.clamp(low, high.max(low)), &tilt);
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
