//! Switching functions of the sliding-mode laws: sign (eq. 9) and two boundary-layer approximations.

crate::named_enum! {
    /// The function sw(s) that replaces sign(s) in the reaching term −k_s sw(s).
    pub enum Switching {
        /// sign(s), with sign(0) = 0: the ideal law of eq. 9, which chatters at the control rate.
        Sign => "sign",
        /// sat(s/Φ): linear inside the boundary layer |s| < Φ, sign outside.
        Sat => "sat",
        /// tanh(s/Φ): a smooth boundary layer.
        Tanh => "tanh",
    }
}

impl Switching {
    /// sw(s) for the boundary layer `phi` (ignored by `Sign`).
    #[inline]
    pub fn apply(self, s: f64, phi: f64) -> f64 {
        match self {
            Self::Sign => {
                if s > 0.0 {
                    1.0
                } else if s < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Self::Sat => (s / phi).clamp(-1.0, 1.0),
            Self::Tanh => (s / phi).tanh(),
        }
    }
}
