//! The airframe's geometry (`vehicle.frame`): where the rotors sit and which way each turns. Its own
//! module so that the parameters (`params`) and the mixer (`rotor`) both depend on it and not on each other.

crate::named_enum! {
    /// Where the rotors sit (`vehicle.frame`).
    pub enum Frame {
        /// The paper's: rotors on the body axes.
        Plus => "plus",
        /// Rotors between the body axes (45° from them).
        X => "x",
    }
}

impl Frame {
    /// Arm angles α_i (deg), from body x towards body y.
    pub fn arm_angles_deg(self) -> [f64; 4] {
        let plus = [0.0, -90.0, 180.0, 90.0];
        match self {
            Self::Plus => plus,
            Self::X => plus.map(|a| a + 45.0),
        }
    }

    /// (cos α_i, sin α_i) of each arm, exact at multiples of 90° (so the "+" frame's zeros are zeros).
    pub fn arm_directions(self) -> [(f64, f64); 4] {
        self.arm_angles_deg().map(arm_direction)
    }

    /// Reaction-torque signs c_i: +1 for the rotors turning clockwise seen from above (1 and 3).
    pub const SPINS: [f64; 4] = [1.0, -1.0, 1.0, -1.0];
}

/// (cos α, sin α) of an angle in degrees, exact at multiples of 90°.
fn arm_direction(deg: f64) -> (f64, f64) {
    let quarter = (deg / 90.0).round();
    let (s, c) = (deg - 90.0 * quarter).to_radians().sin_cos();
    match (quarter as i64).rem_euclid(4) {
        0 => (c, s),
        1 => (-s, c),
        2 => (-c, -s),
        _ => (s, -c),
    }
}
