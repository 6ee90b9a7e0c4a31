//! Third-order extended state observers (eqs. 10, 34–35, 48), their stability (eqs. 18–19) and their
//! discretisation.
//!
//! Each channel observes y'' = a + g·d, with a the known acceleration input and d the lumped disturbance
//! (g = 1/m and d in N for the position loop, g = 1 and d in rad/s² for the attitude loop):
//!
//! ŷ' = v̂ + β1 e_o,   v̂' = a + g d̂ + β2 e_o,   d̂' = β3 e_o,   e_o = y − ŷ.
//!
//! With the observer fed the control actually applied, the estimation error obeys
//! λ³ + β1 λ² + β2 λ + g β3 = 0. Because the position d̂ is in newtons, Table 3's position gains do not
//! place a triple pole at −ω0 even though they follow the bandwidth rule; [`EsoGains::from_bandwidth`]
//! scales β3 by 1/g so that they do.

use crate::support::format::format_value;
use glam::{DMat3, DVec3};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

crate::named_enum! {
    /// How the continuous observer is turned into a per-control-step update.
    pub enum Discretization {
        /// The discrete observer whose error poles are e^{λ h} for the continuous design's poles λ, with the
        /// exact zero-order-hold model of the chain of integrators: stable exactly when the design is, at any
        /// control period.
        Exact => "exact",
        /// Forward Euler of the continuous observer, as a plain simulation loop would do it; error poles 1 + λ h.
        Euler => "euler",
    }
}

/// The three gains of one channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EsoGains {
    pub beta1: f64,
    pub beta2: f64,
    pub beta3: f64,
}

impl EsoGains {
    /// Gains from the bandwidth rule (Section 3.4): β1 = 3ω0, β2 = 3ω0², β3 = ω0³ / g, which puts all three
    /// error poles at −ω0 for a channel whose disturbance enters with gain g.
    pub fn from_bandwidth(omega0: f64, disturbance_gain: f64) -> Self {
        Self { beta1: 3.0 * omega0, beta2: 3.0 * omega0 * omega0, beta3: omega0.powi(3) / disturbance_gain }
    }
}

/// The monic cubic λ³ + a2 λ² + a1 λ + a0 of an observer's estimation error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cubic {
    pub a2: f64,
    pub a1: f64,
    pub a0: f64,
}

impl Cubic {
    /// p(λ) at a complex point.
    pub fn eval(&self, z: Complex64) -> Complex64 {
        ((z + self.a2) * z + self.a1) * z + self.a0
    }

    /// The three roots, real ones first. One real root is bracketed and bisected, then polished by Newton;
    /// the quadratic left after deflation is solved in closed form.
    pub fn roots(&self) -> [Complex64; 3] {
        let (a2, a1, a0) = (self.a2, self.a1, self.a0);
        let p = |x: f64| ((x + a2) * x + a1) * x + a0;
        let bound = 1.0 + a2.abs().max(a1.abs()).max(a0.abs());
        let (mut lo, mut hi) = (-bound, bound);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if p(mid) < 0.0 {
                lo = mid
            } else {
                hi = mid
            }
            if hi - lo <= f64::EPSILON * bound {
                break;
            }
        }
        let mut r = 0.5 * (lo + hi);
        for _ in 0..3 {
            let dp = (3.0 * r + 2.0 * a2) * r + a1;
            if dp == 0.0 {
                break;
            }
            let next = r - p(r) / dp;
            if p(next).abs() < p(r).abs() {
                r = next
            } else {
                break;
            }
        }
        // Deflate: p(λ) = (λ − r)(λ² + b λ + c).
        let b = a2 + r;
        let c = a1 + r * b;
        let disc = b * b - 4.0 * c;
        let (q1, q2) = if disc >= 0.0 {
            // Stable form: avoid cancellation in −b ± √disc.
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            if q == 0.0 {
                (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0))
            } else {
                (Complex64::new(q, 0.0), Complex64::new(c / q, 0.0))
            }
        } else {
            let im = 0.5 * (-disc).sqrt();
            (Complex64::new(-0.5 * b, im), Complex64::new(-0.5 * b, -im))
        };
        [Complex64::new(r, 0.0), q1, q2]
    }

    /// The Routh–Hurwitz conditions of eq. 19 for a cubic, with the symbols of the gains they come from.
    pub fn routh_hurwitz(&self, names: &CubicNames) -> Vec<RouthHurwitz> {
        vec![
            RouthHurwitz::new(format!("{} > 0", names.a2), self.a2, 0.0),
            RouthHurwitz::new(format!("{} > 0", names.a1), self.a1, 0.0),
            RouthHurwitz::new(format!("{} > 0", names.a0), self.a0, 0.0),
            RouthHurwitz::new(format!("{}·{} > {}", names.a2, names.a1, names.a0), self.a2 * self.a1, self.a0),
        ]
    }
}

/// How the coefficients of a cubic are written in terms of the gains, for messages.
#[derive(Clone, Debug)]
pub struct CubicNames {
    pub a2: String,
    pub a1: String,
    pub a0: String,
}

/// One Routh–Hurwitz condition `lhs > rhs`, with its verdict.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RouthHurwitz {
    /// The condition in terms of the gains, e.g. "β1·(β2 − k) > β3/m".
    pub condition: String,
    pub lhs: f64,
    pub rhs: f64,
    pub holds: bool,
}

impl RouthHurwitz {
    fn new(condition: String, lhs: f64, rhs: f64) -> Self {
        Self { condition, lhs, rhs, holds: lhs > rhs }
    }
}

/// Stability of one observer loop as it is wired: its error polynomial, poles and verdicts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObserverReport {
    /// "position" or "attitude".
    pub name: String,
    /// The axis the report is about ("x", "φ", …); the first unstable axis when any is.
    pub axis: String,
    /// Error polynomial λ³ + a2 λ² + a1 λ + a0 of that axis.
    pub polynomial: Cubic,
    /// Its roots as (re, im) (1/s).
    pub poles: Vec<[f64; 2]>,
    /// Eq. 19, condition by condition.
    pub routh_hurwitz: Vec<RouthHurwitz>,
    /// Largest |z| of the discrete observer's error poles at the control period; below 1 when stable.
    pub discrete_spectral_radius: f64,
    /// Every Routh–Hurwitz condition holds and the discrete observer is stable.
    pub stable: bool,
}

impl ObserverReport {
    /// The poles as a person reads them, to 0.1 1/s: one whose imaginary part rounds to zero there is
    /// written as real (a triple pole −100 is not "−100.0+0.0j, −100.0−0.0j"), the others as a ± bj.
    pub fn poles_text(&self) -> String {
        let pole = |p: &[f64; 2]| {
            if p[1].abs() < 0.05 { format!("{:.1}", p[0]) } else { format!("{:.1}{:+.1}j", p[0], p[1]) }
        };
        self.poles.iter().map(pole).collect::<Vec<_>>().join(", ")
    }

    /// One line naming what is violated, or None when the observer is stable.
    pub fn violation(&self) -> Option<String> {
        if self.stable {
            return None;
        }
        let failed: Vec<String> = self
            .routh_hurwitz
            .iter()
            .filter(|c| !c.holds)
            .map(|c| format!("{} ({} ≤ {})", c.condition, format_value(Some(c.lhs)), format_value(Some(c.rhs))))
            .collect();
        Some(if failed.is_empty() {
            format!(
                "{} observer ({}): the continuous design is stable but its discrete update is not \
                 (spectral radius {:.6} ≥ 1 at this control period)",
                self.name, self.axis, self.discrete_spectral_radius
            )
        } else {
            format!(
                "{} observer ({}) violates the Routh–Hurwitz condition {}",
                self.name,
                self.axis,
                failed.join(" and ")
            )
        })
    }
}

/// The coefficients of an [`EsoLoop`]'s update, as [`EsoLoop::update`] applies them:
/// ŷ⁺ = ŷ + f01 v̂ + f02 â + g0 a + l[0] e_o, v̂⁺ = v̂ + f12 â + g1 a + l[1] e_o, â⁺ = â + l[2] e_o, and
/// d̂ = `disturbance_scale` â.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EsoCoefficients {
    pub f01: f64,
    pub f02: f64,
    pub f12: f64,
    pub g0: f64,
    pub g1: f64,
    /// Rows (value, rate, disturbance) of the innovation gain, per axis.
    pub l: [DVec3; 3],
    pub disturbance_scale: f64,
}

/// The discrete update z⁺ = F z + G a + L e_o shared by the three channels of one loop, the channels held
/// as columns: `value` = (ŷx, ŷy, ŷz), and so on.
#[derive(Clone, Debug, PartialEq)]
pub struct EsoLoop {
    f01: f64,
    f02: f64,
    f12: f64,
    g0: f64,
    g1: f64,
    /// Innovation gains per axis: rows of L for the value, rate and disturbance states.
    l: [DVec3; 3],
    /// d̂ = `disturbance_scale` · (disturbance state in acceleration units): m for position, 1 for attitude.
    disturbance_scale: f64,
    /// ŷ per axis.
    pub value: DVec3,
    /// Estimated rate ẏ per axis.
    pub rate: DVec3,
    /// Disturbance estimate in acceleration units (g d̂) per axis.
    pub accel: DVec3,
}

impl EsoLoop {
    /// A loop of three channels with per-axis gains, disturbance gain `g`, control period `h`, started at
    /// the measured value and rate with a zero disturbance estimate.
    pub fn new(gains: [EsoGains; 3], g: f64, h: f64, method: Discretization, y0: DVec3, rate0: DVec3) -> Self {
        let (f02, g0) = match method {
            Discretization::Exact => (0.5 * h * h, 0.5 * h * h),
            Discretization::Euler => (0.0, 0.0),
        };
        let mut l = [DVec3::ZERO; 3];
        for (axis, gains) in gains.iter().enumerate() {
            let gain = discrete_gain(gains, g, h, method);
            for row in 0..3 {
                l[row][axis] = gain[row];
            }
        }
        Self {
            f01: h,
            f02,
            f12: h,
            g0,
            g1: h,
            l,
            disturbance_scale: 1.0 / g,
            value: y0,
            rate: rate0,
            accel: DVec3::ZERO,
        }
    }

    /// The update's coefficients, for code that must run this very update elsewhere (`codegen`).
    pub fn coefficients(&self) -> EsoCoefficients {
        EsoCoefficients {
            f01: self.f01,
            f02: self.f02,
            f12: self.f12,
            g0: self.g0,
            g1: self.g1,
            l: self.l,
            disturbance_scale: self.disturbance_scale,
        }
    }

    /// e_o = y − ŷ for the measurement `y`.
    #[inline]
    pub fn innovation(&self, y: DVec3) -> DVec3 {
        y - self.value
    }

    /// d̂ in the loop's units (N for position, rad/s² for attitude).
    #[inline]
    pub fn disturbance(&self) -> DVec3 {
        self.accel * self.disturbance_scale
    }

    /// Advances one control period from the measurement `y` and the applied acceleration input `a`.
    #[inline]
    pub fn update(&mut self, y: DVec3, a: DVec3) {
        let e = y - self.value;
        let value = self.value + self.f01 * self.rate + self.f02 * self.accel + self.g0 * a + self.l[0] * e;
        let rate = self.rate + self.f12 * self.accel + self.g1 * a + self.l[1] * e;
        let accel = self.accel + self.l[2] * e;
        self.value = value;
        self.rate = rate;
        self.accel = accel;
    }
}

/// The continuous error polynomial of a channel with gains `gains` and disturbance gain `g`.
pub fn error_polynomial(gains: &EsoGains, g: f64) -> Cubic {
    Cubic { a2: gains.beta1, a1: gains.beta2, a0: g * gains.beta3 }
}

/// An observer gain as the error polynomial holds it: β1 is a2, β2 is a1, β3 (times g) is a0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorGain {
    Beta1,
    Beta2,
    Beta3,
}

impl ErrorGain {
    pub const ALL: [ErrorGain; 3] = [ErrorGain::Beta1, ErrorGain::Beta2, ErrorGain::Beta3];

    pub fn name(self) -> &'static str {
        match self {
            ErrorGain::Beta1 => "β1",
            ErrorGain::Beta2 => "β2",
            ErrorGain::Beta3 => "β3",
        }
    }
}

/// The root locus of one gain: the error poles of `cubic` with `gain`'s coefficient multiplied by each of
/// `factors`. For the bandwidth rule's gains, scaling a0 by k > a2 a1 / a0 = 9 puts a pair of poles in the
/// right half-plane (Routh–Hurwitz, eq. 19).
pub fn locus(cubic: &Cubic, gain: ErrorGain, factors: &[f64]) -> Vec<[Complex64; 3]> {
    factors
        .iter()
        .map(|&k| {
            let mut c = *cubic;
            match gain {
                ErrorGain::Beta1 => c.a2 *= k,
                ErrorGain::Beta2 => c.a1 *= k,
                ErrorGain::Beta3 => c.a0 *= k,
            }
            c.roots()
        })
        .collect()
}

/// The chain-of-integrators model matrix F of the discrete observer.
fn model_matrix(h: f64, method: Discretization) -> DMat3 {
    let f02 = if method == Discretization::Exact { 0.5 * h * h } else { 0.0 };
    // glam is column-major: columns are listed here.
    DMat3::from_cols(DVec3::new(1.0, 0.0, 0.0), DVec3::new(h, 1.0, 0.0), DVec3::new(f02, h, 1.0))
}

/// Innovation gain L of the discrete observer (value, rate and acceleration-unit disturbance rows).
fn discrete_gain(gains: &EsoGains, g: f64, h: f64, method: Discretization) -> [f64; 3] {
    match method {
        Discretization::Euler => [h * gains.beta1, h * gains.beta2, h * g * gains.beta3],
        Discretization::Exact => {
            // Ackermann's formula for an observer: L = p(F) O⁻¹ e3, O = [C; C F; C F²], C = [1 0 0], where
            // p has the roots e^{λ h} of the continuous poles λ.
            let f = model_matrix(h, method);
            let poly = discrete_polynomial(&error_polynomial(gains, g), h);
            let f2 = f * f;
            let pf = f2 * f + f2 * poly[0] + f * poly[1] + DMat3::IDENTITY * poly[2];
            let c = DVec3::X;
            let ft = f.transpose();
            let obs = DMat3::from_cols(c, ft * c, ft * ft * c).transpose();
            let l = pf * (obs.inverse() * DVec3::Z);
            [l.x, l.y, l.z]
        }
    }
}

/// Coefficients (c2, c1, c0) of z³ + c2 z² + c1 z + c0 whose roots are e^{λ h} for the roots λ of `cubic`.
pub fn discrete_polynomial(cubic: &Cubic, h: f64) -> [f64; 3] {
    let z = cubic.roots().map(|l| (l * h).exp());
    let c2 = -(z[0] + z[1] + z[2]);
    let c1 = z[0] * z[1] + z[0] * z[2] + z[1] * z[2];
    let c0 = -(z[0] * z[1] * z[2]);
    [c2.re, c1.re, c0.re]
}

/// Spectral radius of the discrete error dynamics F − L C of one channel.
pub fn discrete_spectral_radius(gains: &EsoGains, g: f64, h: f64, method: Discretization) -> f64 {
    match method {
        Discretization::Exact => {
            error_polynomial(gains, g).roots().iter().map(|l| (l * h).exp().norm()).fold(0.0, f64::max)
        }
        Discretization::Euler => {
            // F − L C for F = I + h A0 has characteristic polynomial (z − 1)³ + hβ1 (z − 1)² + h²β2 (z − 1)
            // + h³ g β3, i.e. z = 1 + h λ for the continuous poles λ.
            error_polynomial(gains, g).roots().iter().map(|l| (l * h + 1.0).norm()).fold(0.0, f64::max)
        }
    }
}

/// The discrete observer of one channel as [`EsoLoop`] runs it: ẑ⁺ = F ẑ + G a + L (y − ẑ1), the state
/// (value, rate, disturbance in acceleration units).
pub fn discrete_observer(gains: &EsoGains, g: f64, h: f64, method: Discretization) -> (DMat3, DVec3, DVec3) {
    let l = discrete_gain(gains, g, h, method);
    let g0 = if method == Discretization::Exact { 0.5 * h * h } else { 0.0 };
    (model_matrix(h, method), DVec3::new(g0, h, 0.0), DVec3::new(l[0], l[1], l[2]))
}

/// The 3×3 error matrix F − L C of one discrete channel, for tests and analysis.
pub fn discrete_error_matrix(gains: &EsoGains, g: f64, h: f64, method: Discretization) -> DMat3 {
    let l = discrete_gain(gains, g, h, method);
    let lc = DMat3::from_cols(DVec3::new(l[0], l[1], l[2]), DVec3::ZERO, DVec3::ZERO);
    model_matrix(h, method) - lc
}

/// The linear prediction of the disturbance-estimation error at angular frequency `omega` (rad/s):
/// (d − d̂ − (k/g) e_o)/d = s (s² + β1 s + β2 − k) / (s³ + β1 s² + β2 s + g β3) at s = jω, for an observer fed
/// the applied control. k = 0 gives the raw estimate d̂; k = β2 the paper's compensated d̂ + k m e_o.
pub fn estimation_error_response(gains: &EsoGains, g: f64, k: f64, omega: f64) -> Complex64 {
    let s = Complex64::new(0.0, omega);
    let numerator = s * (s * s + s * gains.beta1 + (gains.beta2 - k));
    numerator / error_polynomial(gains, g).eval(s)
}
