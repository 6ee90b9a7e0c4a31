//! The second-order command filter that supplies φ̇_d, φ̈_d, θ̇_d, θ̈_d to eq. 51 (EQUATIONS.md, decision 3):
//! ẋ1 = x2, ẋ2 = ωn² (u − x1) − 2ζωn x2, discretised exactly for an input held over the control period.

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::linalg::expm3;

/// Filter parameters (`[controller.command_filter]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandFilterParams {
    /// Natural frequency ωn (rad/s).
    pub natural_frequency: f64,
    /// Damping ratio ζ.
    pub damping: f64,
}

impl Default for CommandFilterParams {
    fn default() -> Self {
        Self { natural_frequency: 50.0, damping: 1.0 }
    }
}

/// A bank of identical second-order filters, one per component of a `DVec2` input (roll and pitch).
#[derive(Clone, Debug, PartialEq)]
pub struct CommandFilter {
    omega: f64,
    zeta: f64,
    /// Zero-order-hold transition: x⁺ = Φ x + Γ u, for x = (x1, x2).
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
    /// Filtered command x1 per channel.
    pub value: DVec2,
    /// Its rate x2 per channel.
    pub rate: DVec2,
    started: bool,
}

impl CommandFilter {
    /// A filter advanced in steps of `h` seconds.
    pub fn new(params: &CommandFilterParams, h: f64) -> Self {
        let (w, z) = (params.natural_frequency, params.damping);
        // exp of [[A, B], [0, 0]] h gives Φ in its top-left block and Γ in its last column.
        let m = DMat3::from_cols(
            DVec3::new(0.0, -w * w, 0.0),
            DVec3::new(1.0, -2.0 * z * w, 0.0),
            DVec3::new(0.0, w * w, 0.0),
        ) * h;
        let e = expm3(&m);
        Self {
            omega: w,
            zeta: z,
            phi: [[e.x_axis.x, e.y_axis.x], [e.x_axis.y, e.y_axis.y]],
            gamma: [e.z_axis.x, e.z_axis.y],
            value: DVec2::ZERO,
            rate: DVec2::ZERO,
            started: false,
        }
    }

    /// The derivative estimates (rate, acceleration) for the current input `u`. On the first call the filter
    /// is started at rest on `u`, so it produces no start-up transient.
    #[inline]
    pub fn derivatives(&mut self, u: DVec2) -> (DVec2, DVec2) {
        if !self.started {
            self.value = u;
            self.rate = DVec2::ZERO;
            self.started = true;
        }
        let w = self.omega;
        let accel = w * w * (u - self.value) - 2.0 * self.zeta * w * self.rate;
        (self.rate, accel)
    }

    /// Advances the filter over one control period with the input `u` held.
    #[inline]
    pub fn advance(&mut self, u: DVec2) {
        let (x1, x2) = (self.value, self.rate);
        self.value = self.phi[0][0] * x1 + self.phi[0][1] * x2 + self.gamma[0] * u;
        self.rate = self.phi[1][0] * x1 + self.phi[1][1] * x2 + self.gamma[1] * u;
    }
}
