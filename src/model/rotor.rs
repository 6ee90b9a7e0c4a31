//! The rotor mixer (eq. 3, generalised to n rotors): squared rotor speeds s_i = ωi² to the thrust u1 and
//! the body torques u2..u4, and back.
//!
//! Rotor i sits at r_i = (x_i, y_i, 0) in the body frame ([`super::frame::Layout`]), lifts b_i s_i along
//! body z and reacts with the torque c_i d_i s_i about it (c_i = +1 for a rotor turning clockwise seen
//! from above). So u = B s with the 4 × n effectiveness matrix B of columns
//!
//! B_i = b_i (1, y_i, −x_i, 0) + (0, 0, 0, c_i d_i),
//!
//! i.e. u1 = Σ b_i s_i, u2 = Σ y_i b_i s_i, u3 = −Σ x_i b_i s_i, u4 = Σ c_i d_i s_i. The paper's "+" frame
//! (rotor 1 on +x, 2 on −y, 3 on −x, 4 on +y, c = +1, −1, +1, −1) gives eq. 3 exactly:
//! u2 = l b (s4 − s2), u3 = l b (s3 − s1), u4 = d (s1 − s2 + s3 − s4). b_i = b (1 + ε_i) η_i and
//! d_i = d (1 + δ_i) η_i carry each rotor's coefficient errors and its effectiveness η_i (a fault; 0 is a
//! stopped rotor).
//!
//! The allocation is B's pseudo-inverse, s = B⁺ u with B⁺ = Bᵀ (B Bᵀ)⁻¹: of all the speeds that make u,
//! the ones of least Σ s_i² (PX4's control allocation starts from the same pseudo-inverse). With four
//! rotors B is square and B⁺ = B⁻¹. A stopped rotor's column is zero, so B⁺ gives it nothing, and the
//! others share its work where they can (a hexacopter) or cannot (a quadrotor: B loses rank, no B⁺).
//! What does not fit the rotors' range is desaturated in priority order ([`Mixer::desaturate`]).

use glam::{DMat4, DVec4};

use super::frame::{MAX_ROTORS, PerRotor};
use super::params::VehicleParams;

/// The rotor hubs' positions r_i (m, body frame); zero past the vehicle's rotor count.
pub fn hubs(params: &VehicleParams) -> [glam::DVec3; MAX_ROTORS] {
    params.layout().hubs3()
}

/// Maps squared rotor speeds (rad²/s²) to the thrust u1 (N) and body torques u2..u4 (N·m), and back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    /// How many rotors.
    count: usize,
    /// u = B s: B's columns, one per rotor (zero past `count`).
    columns: [DVec4; MAX_ROTORS],
    /// s = B⁺ u: B⁺'s rows, one per rotor (NaN where B has no pseudo-inverse).
    rows: [DVec4; MAX_ROTORS],
}

impl Mixer {
    /// The nominal mixer of a vehicle: its layout and its lift and drag coefficients.
    pub fn new(params: &VehicleParams) -> Self {
        Self::with_rotors(params, [1.0; MAX_ROTORS], [1.0; MAX_ROTORS])
    }

    /// The mixer whose rotor i lifts `lift_scale[i]` b and reacts with `drag_scale[i]` d. Where B has no
    /// pseudo-inverse (a quadrotor with a stopped rotor) [`Mixer::speed_squared`] returns NaN: only the
    /// plant's mixer, which never inverts, may be such.
    pub fn with_rotors(params: &VehicleParams, lift_scale: PerRotor, drag_scale: PerRotor) -> Self {
        let layout = params.layout();
        let (b, d) = (params.lift_coefficient, params.drag_coefficient);
        let mut columns = [DVec4::ZERO; MAX_ROTORS];
        for (i, column) in columns.iter_mut().enumerate().take(layout.count) {
            let (x, y) = layout.hubs[i];
            let lift = b * lift_scale[i];
            *column = DVec4::new(lift, y * lift, -x * lift, layout.spins[i] * d * drag_scale[i]);
        }
        let mut rows = [DVec4::ZERO; MAX_ROTORS];
        if layout.count == 4 {
            // Square: the inverse itself (the pseudo-inverse's formula would round differently).
            let matrix = DMat4::from_cols(columns[0], columns[1], columns[2], columns[3]);
            // Singular to rounding, relative to Hadamard's bound Π ‖row_k‖ (a ratio the rows' units, N
            // against N·m, do not change): a stopped rotor's zero column, or hubs nearly on one line.
            let t = matrix.transpose();
            let bound = t.x_axis.length() * t.y_axis.length() * t.z_axis.length() * t.w_axis.length();
            let singular = matrix.determinant().abs() <= 1e-6 * bound;
            let inverse = if singular { DMat4::NAN } else { matrix.inverse() };
            let t = inverse.transpose();
            rows[..4].copy_from_slice(&[t.x_axis, t.y_axis, t.z_axis, t.w_axis]);
        } else {
            // B⁺ = Bᵀ (B Bᵀ)⁻¹: row i of B⁺ is (B Bᵀ)⁻¹ B_i ((B Bᵀ)⁻¹ is symmetric).
            let gram = (0..layout.count).fold(DMat4::ZERO, |g, i| {
                let c = columns[i];
                g + DMat4::from_cols(c * c.x, c * c.y, c * c.z, c * c.w)
            });
            // Singular to rounding, relative to its diagonal's product Π ‖row_k‖² (the square of the bound
            // above: the same test on B).
            let bound = gram.x_axis.x * gram.y_axis.y * gram.z_axis.z * gram.w_axis.w;
            let singular = gram.determinant().abs() <= 1e-12 * bound;
            let inverse = if singular { DMat4::NAN } else { gram.inverse() };
            for i in 0..layout.count {
                rows[i] = inverse * columns[i];
            }
        }
        Self { count: layout.count, columns, rows }
    }

    /// How many rotors.
    pub fn count(&self) -> usize {
        self.count
    }

    /// True when B has a pseudo-inverse: the rotors can make any thrust and torques (unbounded).
    pub fn allocates(&self) -> bool {
        self.rows[..self.count].iter().all(|r| r.is_finite())
    }

    /// The matrix B of u = B s, row by row (u1..u4), one entry per rotor.
    pub fn matrix(&self) -> [Vec<f64>; 4] {
        std::array::from_fn(|k| self.columns[..self.count].iter().map(|c| c[k]).collect())
    }

    /// Eq. 3: u = B ω², with ω² the squared rotor speeds (entries past the rotor count are ignored).
    #[inline(always)]
    pub fn wrench(&self, speed_sq: PerRotor) -> [f64; 4] {
        // Column by column, in the order a 4 × 4 matrix product sums (so four rotors round as eq. 3 did);
        // four written out, as the plant evaluates this at every stage of every step.
        let c = &self.columns;
        let mut u = c[0] * speed_sq[0] + c[1] * speed_sq[1] + c[2] * speed_sq[2] + c[3] * speed_sq[3];
        for i in 4..self.count {
            u += c[i] * speed_sq[i];
        }
        u.to_array()
    }

    /// The allocation: the squared rotor speeds B⁺ u of least norm that produce `u`. Entries may come out
    /// negative, which no real rotor can do; the caller decides what to do with such a command.
    #[inline(always)]
    pub fn speed_squared(&self, u: [f64; 4]) -> PerRotor {
        let u = DVec4::from_array(u);
        let mut s = [0.0; MAX_ROTORS];
        for (s, row) in s.iter_mut().zip(&self.rows).take(self.count) {
            *s = row.dot(u);
        }
        s
    }

    /// The torques the rotors cannot make about a level hover of `thrust` within [lower, upper]: for each
    /// axis k (roll, pitch, yaw) and sign, a torque of `probe[k]` asked for alone, which the desaturation
    /// keeps less than half of. An alternating hexacopter that has lost a rotor holds its hover only with
    /// another rotor at zero speed, and lacks yaw of one sign: it has `(2, ±1.0)` here.
    pub fn missing_authority(&self, thrust: f64, (lower, upper): (f64, f64), probe: [f64; 3]) -> Vec<(usize, f64)> {
        let mut missing = Vec::new();
        for (k, &size) in probe.iter().enumerate() {
            for sign in [1.0, -1.0] {
                let mut u = [thrust, 0.0, 0.0, 0.0];
                u[k + 1] = sign * size;
                let made = self.wrench(self.desaturate(u, lower, upper));
                if sign * made[k + 1] < 0.5 * size {
                    missing.push((k, sign));
                }
            }
        }
        missing
    }

    /// The squared rotor speeds within [lower, upper] closest in priority to the command `u`: the yaw
    /// torque is given up first, then the thrust is shifted to make room for roll and pitch, and roll and
    /// pitch are scaled down last, as flight stacks' mixers keep the vehicle upright before anything else
    /// (PX4's sequential desaturation has the same order). A realisable command is returned unchanged.
    /// A rotor the allocation gives nothing to do (a stopped one it knows of) is left at `lower`.
    #[inline]
    pub fn desaturate(&self, u: [f64; 4], lower: f64, upper: f64) -> PerRotor {
        let n = self.count;
        let fits = |s: &PerRotor| s[..n].iter().all(|x| (lower..=upper).contains(x));
        let wanted = self.speed_squared(u);
        if fits(&wanted) {
            return wanted;
        }
        let yaw = self.speed_squared([0.0, 0.0, 0.0, u[3]]);
        let mut tilt = self.speed_squared([0.0, u[1], u[2], 0.0]);
        // The collective direction: the speeds that give thrust alone (equal on a symmetric nominal frame).
        let unit_thrust = self.speed_squared([1.0, 0.0, 0.0, 0.0]);
        // The rotors there are (a stopped one the allocation knows of has a zero column and no share of any
        // command), and of those the ones the collective moves: an alternating hexacopter that has lost a
        // rotor hovers with the opposite one at zero, which only the torques move.
        let active: [bool; MAX_ROTORS] = std::array::from_fn(|i| i < n && self.columns[i] != DVec4::ZERO);
        let most = unit_thrust[..n].iter().fold(0.0f64, |m, &x| m.max(x));
        let lifts: [bool; MAX_ROTORS] = std::array::from_fn(|i| active[i] && unit_thrust[i] > 1e-9 * most);
        let thrust = u[0];
        let at = |collective: f64, tilt: &PerRotor| -> PerRotor {
            std::array::from_fn(|i| if active[i] { collective * unit_thrust[i] + tilt[i] } else { lower })
        };
        let mut base = at(thrust, &tilt);
        if !fits(&base) {
            // Rotor i fits when (lower − t_i)/u_i ≤ c ≤ (upper − t_i)/u_i for the collective c (u_i > 0).
            // Scale roll and pitch by the largest k ≤ 1 for which some c fits every rotor: for each pair,
            // (lower − k t_i)/u_i ≤ (upper − k t_j)/u_j. Then take the c nearest the command.
            let mut k = 1.0f64;
            for i in (0..n).filter(|&i| lifts[i]) {
                for j in (0..n).filter(|&j| lifts[j]) {
                    let slope = tilt[j] / unit_thrust[j] - tilt[i] / unit_thrust[i];
                    if slope > 0.0 {
                        k = k.min(((upper / unit_thrust[j] - lower / unit_thrust[i]) / slope).max(0.0));
                    }
                }
            }
            // A rotor the collective does not move fits when lower ≤ k t_i ≤ upper.
            for i in (0..n).filter(|&i| active[i] && !lifts[i]) {
                if tilt[i] < lower {
                    k = k.min((lower / tilt[i]).max(0.0));
                } else if tilt[i] > upper {
                    k = k.min((upper / tilt[i]).max(0.0));
                }
            }
            tilt = tilt.map(|x| x * k);
            let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in (0..n).filter(|&i| lifts[i]) {
                low = low.max((lower - tilt[i]) / unit_thrust[i]);
                high = high.min((upper - tilt[i]) / unit_thrust[i]);
            }
            base = at(thrust.clamp(low, high.max(low)), &tilt);
        }
        // The largest fraction of the yaw torque that still fits.
        let alpha = (0..n).filter(|&i| active[i]).fold(1.0f64, |alpha, i| {
            let limit = if yaw[i] > 0.0 {
                (upper - base[i]) / yaw[i]
            } else if yaw[i] < 0.0 {
                (lower - base[i]) / yaw[i]
            } else {
                f64::INFINITY
            };
            alpha.min(limit.max(0.0))
        });
        std::array::from_fn(|i| if i < n { (base[i] + alpha * yaw[i]).clamp(lower, upper) } else { 0.0 })
    }
}
