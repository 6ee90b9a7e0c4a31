//! Switching functions of the sliding-mode laws: sign (eq. 9) and two boundary-layer approximations.

use serde::{Deserialize, Serialize};

/// The function sw(s) that replaces sign(s) in the reaching term −k_s sw(s).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Switching {
    /// sign(s), with sign(0) = 0: the ideal law of eq. 9, which chatters at the control rate.
    Sign,
    /// sat(s/Φ): linear inside the boundary layer |s| < Φ, sign outside.
    Sat,
    /// tanh(s/Φ): a smooth boundary layer.
    Tanh,
}

impl Switching {
    /// Every switching function, in the order the user interface lists them.
    pub const ALL: [Switching; 3] = [Self::Sign, Self::Sat, Self::Tanh];

    /// The scenario-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sign => "sign",
            Self::Sat => "sat",
            Self::Tanh => "tanh",
        }
    }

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
