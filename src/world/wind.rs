//! Wind (`[wind]`): the air's velocity w(t) (m/s, inertial) that the airframe drag acts on
//! (`model::dynamics`): w = mean + gusts + Dryden turbulence.
//!
//! Turbulence follows the Dryden forms of MIL-F-8785C (also MIL-HDBK-1797, whose lateral and vertical
//! scale lengths are defined as half of these, with the same spectra). In the turbulence axes — u along
//! the mean wind's horizontal direction (x when there is none), v across it, w up — and with Taylor's
//! frozen-field hypothesis at the airspeed V, the one-sided spectra over ω (rad/s) are
//!
//!   Φ_u(ω) = σ_u² (2 L_u / (π V)) / (1 + (L_u ω / V)²),
//!   Φ_v(ω) = σ_v² (L_v / (π V)) (1 + 3 (L_v ω / V)²) / (1 + (L_v ω / V)²)²   (and w alike),
//!
//! each integrating to σ². Low altitude (h < 1000 ft, with h in feet and at least 10 ft): L_w = h,
//! L_u = L_v = h / (0.177 + 0.000823 h)^1.2, σ_w = 0.1 W₂₀, σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4,
//! with W₂₀ the wind speed at 20 ft (6 m): 15 kn (7.7 m/s) light, 30 kn (15.4 m/s) moderate, 45 kn
//! (23.1 m/s) severe. Intensities and scale lengths may also be given directly.
//!
//! Each axis is sampled exactly at the integration step h (no discretisation error in its statistics):
//! u is the first-order Gauss–Markov process x' = a x + σ √(1 − a²) ξ, a = e^{−V h / L}; v and w are the
//! second-order shaping filter (1 + √3 T s)/(1 + T s)², T = L / V, in the state space A = [0 1; −a² −2a]
//! (a = 1/T), B = (0, 1), C = (a², √3 a) driven by unit white noise, whose stationary covariance is
//! P = diag(1/(4a³), 1/(4a)) and output variance C P Cᵀ = a; each step x' = e^{Ah} x + chol(P − e^{Ah} P e^{Aᵀh}) ξ
//! and the output is σ √T C x. Both start from their stationary distribution. Between steps the RK4
//! stages see the value at t_k, the mean of t_k and t_k + h, and the value at t_k + h.

use glam::{DMat2, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::support::check::{Checker, Limit, Range};
use crate::support::rng::SplitMix64;
use crate::world::disturbance::Gust;

crate::named_enum! {
    /// Which turbulence model (`wind.turbulence.model`).
    pub enum TurbulenceModel {
        /// No turbulence.
        None => "none",
        /// Dryden spectra (MIL-F-8785C).
        Dryden => "dryden",
    }
}

/// Dryden turbulence (`[wind.turbulence]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TurbulenceParams {
    /// `none` or `dryden`.
    pub model: TurbulenceModel,
    /// W₂₀, the wind speed 6 m (20 ft) above ground (m/s), which sets the intensities.
    pub wind_speed_6m: f64,
    /// Height at which the scale lengths and intensities are evaluated (m); below 3.05 m (10 ft) the
    /// 10-ft values are used, as the standard's forms are not defined lower.
    pub height: f64,
    /// Airspeed V of the frozen-field conversion (m/s); left out, the mean wind's horizontal speed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub airspeed: Option<f64>,
    /// (σ_u, σ_v, σ_w) (m/s) instead of those from `wind_speed_6m` and `height`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub intensity: Option<DVec3>,
    /// (L_u, L_v, L_w) (m) instead of those from `height`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_length: Option<DVec3>,
}

impl Default for TurbulenceParams {
    fn default() -> Self {
        Self {
            model: TurbulenceModel::None,
            wind_speed_6m: 7.7,
            height: 10.0,
            airspeed: None,
            intensity: None,
            scale_length: None,
        }
    }
}

/// The wind (`[wind]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindParams {
    /// Mean wind: the air's velocity (m/s, inertial; +x is air moving towards +x).
    pub mean: DVec3,
    /// Gusts added to it (`value` in m/s).
    pub gusts: Vec<Gust>,
    /// Turbulence added to both.
    pub turbulence: TurbulenceParams,
}

impl WindParams {
    pub const MEAN: Limit = Limit::new(Range::closed(-100.0, 100.0), "m/s");
    pub const WIND_SPEED_6M: Limit = Limit::new(Range::closed(0.0, 50.0), "m/s");
    pub const HEIGHT: Limit = Limit::new(Range::positive(304.8), "m");
    pub const AIRSPEED: Limit = Limit::new(Range::positive(100.0), "m/s");
    pub const INTENSITY: Limit = Limit::new(Range::closed(0.0, 20.0), "m/s");
    pub const SCALE_LENGTH: Limit = Limit::new(Range::positive(1e4), "m");

    /// The ranges of `wind.*`, and the airspeed Dryden turbulence needs.
    pub fn check(&self, c: &mut Checker, key: &str) {
        c.limit3(&format!("{key}.mean"), self.mean, Self::MEAN);
        Gust::check_all(c, key, &self.gusts, Range::closed(-100.0, 100.0), "m/s");
        let t = &self.turbulence;
        let k = |field: &str| format!("{key}.turbulence.{field}");
        c.limit(&k("wind_speed_6m"), t.wind_speed_6m, Self::WIND_SPEED_6M);
        c.limit(&k("height"), t.height, Self::HEIGHT);
        if let Some(v) = t.airspeed {
            c.limit(&k("airspeed"), v, Self::AIRSPEED);
        }
        if let Some(sigma) = t.intensity {
            c.limit3(&k("intensity"), sigma, Self::INTENSITY);
        }
        if let Some(l) = t.scale_length {
            c.limit3(&k("scale_length"), l, Self::SCALE_LENGTH);
        }
        if t.model == TurbulenceModel::Dryden && t.airspeed.is_none() && t.airspeed_for(self.mean) <= 0.0 {
            c.depending_on("wind.mean", |c| {
                c.fail(
                    &k("airspeed"),
                    format!(
                        "{key}.turbulence.model = dryden needs an airspeed V to turn the spatial spectra into time: \
                         give {key}.mean a horizontal component or {key}.turbulence.airspeed in (0, 100] m/s"
                    ),
                )
            });
        }
    }
}

impl WindParams {
    /// True when the air never moves: no mean wind, no gust with a value, no turbulence.
    pub fn is_calm(&self) -> bool {
        self.mean == DVec3::ZERO
            && self.gusts.iter().all(|g| g.value == DVec3::ZERO)
            && self.turbulence.model == TurbulenceModel::None
    }
}

const FEET: f64 = 0.3048;

impl TurbulenceParams {
    /// The airspeed of the frozen-field conversion for mean wind `mean` (m/s).
    pub fn airspeed_for(&self, mean: DVec3) -> f64 {
        self.airspeed.unwrap_or_else(|| mean.truncate().length())
    }

    /// (σ_u, σ_v, σ_w) (m/s): given, or MIL-F-8785C's low-altitude values.
    pub fn intensities(&self) -> DVec3 {
        self.intensity.unwrap_or_else(|| {
            let h = (self.height / FEET).max(10.0);
            let sigma_w = 0.1 * self.wind_speed_6m;
            let sigma_uv = sigma_w / (0.177 + 0.000823 * h).powf(0.4);
            DVec3::new(sigma_uv, sigma_uv, sigma_w)
        })
    }

    /// (L_u, L_v, L_w) (m): given, or MIL-F-8785C's low-altitude values.
    pub fn scale_lengths(&self) -> DVec3 {
        self.scale_length.unwrap_or_else(|| {
            let h = (self.height / FEET).max(10.0);
            let l_uv = h / (0.177 + 0.000823 * h).powf(1.2);
            DVec3::new(l_uv, l_uv, h) * FEET
        })
    }
}

/// One axis of Dryden turbulence, sampled exactly at a fixed step.
#[derive(Clone, Debug)]
enum Axis {
    /// x' = a x + b ξ.
    First { a: f64, b: f64, x: f64 },
    /// x' = Φ x + L ξ, output c · x.
    Second { phi: DMat2, chol: DMat2, c: DVec2, x: DVec2 },
}

impl Axis {
    fn first(sigma: f64, length: f64, v: f64, h: f64, rng: &mut Gaussian) -> Self {
        let a = (-v * h / length).exp();
        // 1 − a² without cancellation when V h ≪ L.
        Self::First { a, b: sigma * (-(-2.0 * v * h / length).exp_m1()).sqrt(), x: sigma * rng.normal() }
    }

    fn second(sigma: f64, length: f64, v: f64, h: f64, rng: &mut Gaussian) -> Self {
        let a = v / length;
        let e = (-a * h).exp();
        let phi = DMat2::from_cols(DVec2::new(1.0 + a * h, -a * a * h), DVec2::new(h, 1.0 - a * h)) * e;
        let p = DMat2::from_diagonal(DVec2::new(1.0 / (4.0 * a * a * a), 1.0 / (4.0 * a)));
        let chol = cholesky(shaping_noise_covariance(a, h));
        let c = DVec2::new(a * a, 3f64.sqrt() * a) * (sigma / a.sqrt());
        let x = DVec2::new(p.x_axis.x.sqrt() * rng.normal(), p.y_axis.y.sqrt() * rng.normal());
        Self::Second { phi, chol, c, x }
    }

    fn value(&self) -> f64 {
        match self {
            Self::First { x, .. } => *x,
            Self::Second { c, x, .. } => c.dot(*x),
        }
    }

    fn advance(&mut self, rng: &mut Gaussian) {
        match self {
            Self::First { a, b, x } => *x = *a * *x + *b * rng.normal(),
            Self::Second { phi, chol, x, .. } => {
                let xi = DVec2::new(rng.normal(), rng.normal());
                *x = *phi * *x + *chol * xi;
            }
        }
    }
}

/// The one-step noise covariance Q = P − Φ P Φᵀ of the second-order shaping filter (pole −a, unit white
/// noise, step h), in closed form so that nothing cancels when a h ≪ 1 (P − Φ P Φᵀ itself would subtract
/// two numbers of size 1/(4a³) to get one of size h³/3). With y = 2 a h and E = e^{−y}:
/// Q₁₁ = (1 − E (1 + y + y²/2))/(4a³) = E Σ_{k≥3} y^k/k! /(4a³), Q₂₁ = E h²/2,
/// Q₂₂ = (1 − E (1 − y + y²/2))/(4a) = (−expm1(−y) + E (y − y²/2))/(4a).
pub fn shaping_noise_covariance(a: f64, h: f64) -> DMat2 {
    let y = 2.0 * a * h;
    let e = (-y).exp();
    // The tail of e^y's series from y³/3! on: positive terms only, summed until they stop mattering.
    let (mut term, mut tail, mut k) = (y * y * y / 6.0, 0.0, 3.0);
    while y < 1.0 && (term > 1e-17 * tail || tail == 0.0) {
        tail += term;
        k += 1.0;
        term *= y / k;
        if term == 0.0 || k > 400.0 {
            break;
        }
    }
    let q11 = if y < 1.0 { e * tail } else { 1.0 - e * (1.0 + y + 0.5 * y * y) } / (4.0 * a * a * a);
    let q21 = e * h * h / 2.0;
    let q22 = (-(-y).exp_m1() + e * (y - 0.5 * y * y)) / (4.0 * a);
    DMat2::from_cols(DVec2::new(q11, q21), DVec2::new(q21, q22))
}

/// The lower Cholesky factor of a symmetric positive semi-definite 2×2 matrix.
fn cholesky(q: DMat2) -> DMat2 {
    let l11 = q.x_axis.x.max(0.0).sqrt();
    let l21 = if l11 > 0.0 { q.x_axis.y / l11 } else { 0.0 };
    let l22 = (q.y_axis.y - l21 * l21).max(0.0).sqrt();
    DMat2::from_cols(DVec2::new(l11, l21), DVec2::new(0.0, l22))
}

/// Standard normal draws, both of each Box–Muller pair used.
#[derive(Clone, Debug)]
struct Gaussian {
    rng: SplitMix64,
    spare: Option<f64>,
}

impl Gaussian {
    fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let (first, second) = self.rng.normal_pair();
        self.spare = Some(second);
        first
    }
}

/// Dryden turbulence in the inertial frame, one value per step.
#[derive(Clone, Debug)]
pub struct Dryden {
    axes: [Axis; 3],
    /// Turbulence axes (u, v, w) in the inertial frame.
    frame: [DVec3; 3],
    rng: Gaussian,
}

impl Dryden {
    /// Turbulence of `params` with mean wind `mean`, sampled every `h` seconds, seeded by `seed`.
    pub fn new(params: &TurbulenceParams, mean: DVec3, h: f64, seed: u64) -> Self {
        let (sigma, length, v) = (params.intensities(), params.scale_lengths(), params.airspeed_for(mean));
        let mut rng = Gaussian { rng: SplitMix64::stream(seed, 7), spare: None };
        let axes = [
            Axis::first(sigma.x, length.x, v, h, &mut rng),
            Axis::second(sigma.y, length.y, v, h, &mut rng),
            Axis::second(sigma.z, length.z, v, h, &mut rng),
        ];
        let horizontal = mean.truncate();
        let u = if horizontal.length() > 0.0 { horizontal.normalize().extend(0.0) } else { DVec3::X };
        let frame = [u, DVec3::Z.cross(u), DVec3::Z];
        Self { axes, frame, rng }
    }

    /// (u, v, w): the turbulence in its own axes now (m/s).
    pub fn components(&self) -> DVec3 {
        DVec3::new(self.axes[0].value(), self.axes[1].value(), self.axes[2].value())
    }

    /// The turbulence now, in the inertial frame (m/s).
    pub fn value(&self) -> DVec3 {
        let c = self.components();
        self.frame[0] * c.x + self.frame[1] * c.y + self.frame[2] * c.z
    }

    /// Moves on by one step.
    pub fn advance(&mut self) {
        for axis in &mut self.axes {
            axis.advance(&mut self.rng);
        }
    }
}

/// The wind at the three RK4 stage times of each step, in step order.
#[derive(Clone, Debug)]
pub struct WindSampler {
    mean: DVec3,
    gusts: Vec<Gust>,
    turbulence: Option<Dryden>,
    h: f64,
    /// Turbulence at the start of the next step, and at its end.
    now: DVec3,
}

impl WindSampler {
    /// The sampler of `params` for steps of `h`, seeded by `seed`.
    pub fn new(params: &WindParams, h: f64, seed: u64) -> Self {
        let turbulence = match params.turbulence.model {
            TurbulenceModel::None => None,
            TurbulenceModel::Dryden => Some(Dryden::new(&params.turbulence, params.mean, h, seed)),
        };
        let now = turbulence.as_ref().map_or(DVec3::ZERO, Dryden::value);
        Self { mean: params.mean, gusts: params.gusts.clone(), turbulence, h, now }
    }

    /// The wind at t_k = k h, t_k + h/2 and t_k + h for the next step k (steps must come in order).
    pub fn stages(&mut self, k: usize) -> [DVec3; 3] {
        let t = k as f64 * self.h;
        let start = self.now;
        let end = match &mut self.turbulence {
            Some(d) => {
                d.advance();
                d.value()
            }
            None => DVec3::ZERO,
        };
        self.now = end;
        let steady = |t: f64| self.mean + self.gusts.iter().map(|g| g.value_at(t)).sum::<DVec3>();
        [steady(t) + start, steady(t + 0.5 * self.h) + 0.5 * (start + end), steady(t + self.h) + end]
    }
}
