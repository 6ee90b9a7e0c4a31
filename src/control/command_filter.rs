//! Where eq. 51 gets φ̇_d, φ̈_d, θ̇_d, θ̈_d from, which the paper does not say (`controller.command_derivatives`):
//! - `filter` (decision 3, docs/src/decisions.md): the second-order command filter ẋ1 = x2,
//!   ẋ2 = ωn² (u − x1) − 2ζωn x2, discretised exactly for an input held over the control period; its rate
//!   and acceleration are the derivatives;
//! - `none`: the derivatives taken as zero, as a paper that does not mention them may have done;
//! - `difference`: backward differences of the command over the control period h, r_k = (u_k − u_{k−1})/h
//!   and a_k = (r_k − r_{k−1})/h (zero at the first step), each passed through a first-order low-pass
//!   y_k = y_{k−1} + (1 − e^{−h/τ}) (x_k − y_{k−1}) when `controller.command_filter.difference_time_constant`
//!   τ > 0.

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::support::check::{Checker, Limit, Range};
use crate::support::linalg::expm3;

crate::named_enum! {
    /// How the command derivatives are obtained (`controller.command_derivatives`).
    pub enum CommandDerivatives {
        /// The second-order command filter.
        Filter => "filter",
        /// Zero.
        None => "none",
        /// Backward differences, optionally low-passed.
        Difference => "difference",
    }
}

/// Filter parameters (`[controller.command_filter]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandFilterParams {
    /// Natural frequency ωn (rad/s).
    pub natural_frequency: f64,
    /// Damping ratio ζ.
    pub damping: f64,
    /// Time constant τ of the low-pass on the backward differences (s); 0 leaves them raw.
    pub difference_time_constant: f64,
}

impl Default for CommandFilterParams {
    fn default() -> Self {
        Self { natural_frequency: 50.0, damping: 1.0, difference_time_constant: 0.0 }
    }
}

impl CommandFilterParams {
    pub const NATURAL_FREQUENCY: Limit = Limit::new(Range::positive(1e4), "rad/s");
    pub const DAMPING: Limit = Limit::new(Range::positive(10.0), "");
    pub const DIFFERENCE_TIME_CONSTANT: Limit = Limit::new(Range::closed(0.0, 10.0), "s");

    /// The ranges of `controller.command_filter.*`.
    pub fn check(&self, c: &mut Checker, key: &str) {
        c.limit(&format!("{key}.natural_frequency"), self.natural_frequency, Self::NATURAL_FREQUENCY);
        c.limit(&format!("{key}.damping"), self.damping, Self::DAMPING);
        let tau = self.difference_time_constant;
        c.limit(&format!("{key}.difference_time_constant"), tau, Self::DIFFERENCE_TIME_CONSTANT);
    }
}

/// A [`CommandFilter`]'s constants: its mode, period h, the difference low-pass gain 1 − e^{−h/τ}, ωn, ζ,
/// and the zero-order-hold transition x⁺ = Φ x + Γ u.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterCoefficients {
    pub mode: CommandDerivatives,
    pub h: f64,
    pub smoothing: f64,
    pub omega: f64,
    pub zeta: f64,
    pub phi: [[f64; 2]; 2],
    pub gamma: [f64; 2],
}

/// A bank of identical second-order filters, one per component of a `DVec2` input (roll and pitch).
#[derive(Clone, Debug, PartialEq)]
pub struct CommandFilter {
    mode: CommandDerivatives,
    h: f64,
    /// Gain 1 − e^{−h/τ} of the difference low-pass (1: none).
    smoothing: f64,
    /// The difference mode's last command and raw rate, and its last (low-passed) outputs.
    previous: DVec2,
    previous_rate: DVec2,
    rate_out: DVec2,
    accel_out: DVec2,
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
    /// Derivatives by `mode`, advanced in steps of `h` seconds.
    pub fn new(params: &CommandFilterParams, mode: CommandDerivatives, h: f64) -> Self {
        let (w, z) = (params.natural_frequency, params.damping);
        // exp of [[A, B], [0, 0]] h gives Φ in its top-left block and Γ in its last column.
        let m = DMat3::from_cols(
            DVec3::new(0.0, -w * w, 0.0),
            DVec3::new(1.0, -2.0 * z * w, 0.0),
            DVec3::new(0.0, w * w, 0.0),
        ) * h;
        let e = expm3(&m);
        let tau = params.difference_time_constant;
        Self {
            mode,
            h,
            smoothing: if tau > 0.0 { 1.0 - (-h / tau).exp() } else { 1.0 },
            previous: DVec2::ZERO,
            previous_rate: DVec2::ZERO,
            rate_out: DVec2::ZERO,
            accel_out: DVec2::ZERO,
            omega: w,
            zeta: z,
            phi: [[e.x_axis.x, e.y_axis.x], [e.x_axis.y, e.y_axis.y]],
            gamma: [e.z_axis.x, e.z_axis.y],
            value: DVec2::ZERO,
            rate: DVec2::ZERO,
            started: false,
        }
    }

    /// The filter's constants, for code that must run this very filter elsewhere (`codegen`).
    pub fn coefficients(&self) -> FilterCoefficients {
        FilterCoefficients {
            mode: self.mode,
            h: self.h,
            smoothing: self.smoothing,
            omega: self.omega,
            zeta: self.zeta,
            phi: self.phi,
            gamma: self.gamma,
        }
    }

    /// The derivative estimates (rate, acceleration) for the current input `u`. On the first call the filter
    /// is started at rest on `u`, so it produces no start-up transient.
    #[inline]
    pub fn derivatives(&mut self, u: DVec2) -> (DVec2, DVec2) {
        if !self.started {
            self.value = u;
            self.rate = DVec2::ZERO;
            self.previous = u;
            self.started = true;
        }
        match self.mode {
            CommandDerivatives::Filter => {
                let w = self.omega;
                let accel = w * w * (u - self.value) - 2.0 * self.zeta * w * self.rate;
                (self.rate, accel)
            }
            CommandDerivatives::None => (DVec2::ZERO, DVec2::ZERO),
            CommandDerivatives::Difference => {
                let raw_rate = (u - self.previous) / self.h;
                // The acceleration differences the rate before its low-pass, so that τ smooths each once.
                let raw_accel = (raw_rate - self.previous_rate) / self.h;
                let a = self.smoothing;
                (self.rate_out + a * (raw_rate - self.rate_out), self.accel_out + a * (raw_accel - self.accel_out))
            }
        }
    }

    /// Advances the filter over one control period with the input `u` held.
    #[inline]
    pub fn advance(&mut self, u: DVec2) {
        if self.mode == CommandDerivatives::None {
            return; // nothing to keep: the derivatives are zero
        }
        if self.mode == CommandDerivatives::Difference {
            // Keep what `derivatives` used and produced for this `u`.
            let (rate, accel) = self.derivatives(u);
            self.previous_rate = (u - self.previous) / self.h;
            self.previous = u;
            self.rate_out = rate;
            self.accel_out = accel;
            return;
        }
        let (x1, x2) = (self.value, self.rate);
        self.value = self.phi[0][0] * x1 + self.phi[0][1] * x2 + self.gamma[0] * u;
        self.rate = self.phi[1][0] * x1 + self.phi[1][1] * x2 + self.gamma[1] * u;
    }
}
