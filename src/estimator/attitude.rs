//! The attitude filter: Mahony's explicit complementary filter on SO(3) (Mahony, Hamel and Pflimlin,
//! IEEE TAC 53(5), 2008), with gyro-bias estimation and an optional heading correction.
//!
//! With q̂ the estimate (body to inertial), v̂ = R(q̂)ᵀ e3 the vertical it predicts in the body frame and
//! v_a = f/|f| the accelerometer's direction (which is the vertical when the vehicle does not accelerate),
//!   ω_c = k_P v_a × v̂ + k_h wrap(ψ_m − ψ̂) v̂      (the heading term only with a heading fix ψ_m),
//!   ω̂ = ω_gyro − b̂ + ω_c,   q̂̇ = ½ q̂ ⊗ (0, ω̂),   b̂̇ = −(k_I/k_P) ω_c
//! (without heading, Mahony's ω_mes = v_a × v̂ with ω_c = k_P ω_mes, b̂̇ = −k_I ω_mes; v̂ is the inertial
//! vertical seen in the body, so the heading term turns the estimate about the vertical).
//! For a small tilt error e with k_I = 0 the error obeys ė = −k_P e: it decays with time constant 1/k_P;
//! with k_I > 0 its characteristic polynomial is s² + k_P s + k_I. In accelerated flight v_a is not the
//! vertical (a quadrotor's accelerometer sees mostly thrust), so the estimate leans towards the specific
//! force: the error is about atan(|a_horizontal|/g) · k_P/√(k_P² + ω_a²) for an acceleration turning at
//! ω_a. Lower k_P trusts the gyro longer. With `linear_acceleration_time_constant` τ > 0 the estimator
//! removes the linear acceleration it knows of first: v_a is the direction of f − R(q̂)ᵀ â, with â the
//! derivative of the position filter's velocity estimate low-passed with τ (a velocity-aided attitude
//! reference). Fixes then make the tilt observable in accelerated flight; without fixes â is the
//! accelerometer's own rotated reading, so the correction vanishes and the filter integrates the gyro.
//!
//! Discretisation at the gyro's period Δt: q̂_k = q̂_{k−1} ⊗ exp(½ Δt ω̂), with ω̂ from the mean of the two
//! gyro samples (trapezoidal) and the correction made at t_{k−1}; exact for a rate constant over the step.
//!
//! Each sample enters once. The accelerometer's part of ω_c and the heading error wrap(ψ_m − ψ̂) are
//! computed at the gyro step at which their sample arrives, against the estimate at that instant, and held
//! until the next sample of the same source (the heading term turning about the current vertical).
//! Comparing an old sample with the estimate of a later instant would pull the estimate back to where the
//! vehicle was: with a 10 Hz heading on a vehicle yawing at ψ̇ the yaw lagged by about ψ̇ T_h / 2. A
//! correction held over a source's period T_s is applied with the gain (1 − e^{−k T_s}) / T_s in place of
//! k (k = k_P or k_h), so that an error decays by exactly e^{−k T_s} per sample, as the continuous filter's
//! does: held with k itself it would shrink by 1 − k T_s, and grow for k T_s > 2. At the gyro's rate and
//! below the gain differs from k by k² T_s / 2. Fed exact data whose samples fall on gyro steps, the
//! correction is zero at any sample rate.

use glam::{DQuat, DVec3};

use crate::model::euler::wrap_angle;
use crate::support::check::{Checker, Limit, Range};

/// The filter's gains (`[estimator.attitude]`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeFilterParams {
    /// k_P (1/s): the tilt error's decay rate; 1/k_P is the filter's time constant.
    pub kp: f64,
    /// k_I (1/s²): the gyro-bias estimator's gain (0: no bias estimate).
    pub ki: f64,
    /// k_h (1/s): the heading correction's decay rate (used with a heading source).
    pub heading_gain: f64,
    /// τ (s) of the linear-acceleration estimate removed from the accelerometer's reading before it serves
    /// as the vertical; 0 uses the reading as it is (plain Mahony).
    pub linear_acceleration_time_constant: f64,
}

impl Default for AttitudeFilterParams {
    fn default() -> Self {
        Self { kp: 1.0, ki: 0.05, heading_gain: 0.5, linear_acceleration_time_constant: 0.1 }
    }
}

impl AttitudeFilterParams {
    pub const KP: Limit = Limit::new(Range::closed(0.0, 1e3), "1/s");
    pub const KI: Limit = Limit::new(Range::closed(0.0, 1e3), "1/s²");
    pub const HEADING_GAIN: Limit = Limit::new(Range::closed(0.0, 1e3), "1/s");
    pub const LINEAR_ACCELERATION_TIME_CONSTANT: Limit = Limit::new(Range::closed(0.0, 100.0), "s");

    /// The ranges of `estimator.attitude.*` (how fast a gain may be for the gyro's period, and τ against
    /// the accelerometer's, are the scenario's rules).
    pub fn check(&self, c: &mut Checker, key: &str) {
        let k = |field: &str| format!("{key}.{field}");
        c.limit(&k("kp"), self.kp, Self::KP);
        c.limit(&k("ki"), self.ki, Self::KI);
        c.limit(&k("heading_gain"), self.heading_gain, Self::HEADING_GAIN);
        let tau = self.linear_acceleration_time_constant;
        c.limit(&k("linear_acceleration_time_constant"), tau, Self::LINEAR_ACCELERATION_TIME_CONSTANT);
    }
}

/// One attitude filter's state.
#[derive(Clone, Debug)]
pub struct AttitudeFilter {
    gains: AttitudeFilterParams,
    q: DQuat,
    bias: DVec3,
    /// The last gyro sample and the correction rate ω_c made with it.
    last_gyro: Option<DVec3>,
    correction: DVec3,
    /// The accelerometer's part of ω_c made with its latest sample, and the heading error at the latest
    /// fix (rad): each held until its source's next sample.
    accel_correction: DVec3,
    heading_error: f64,
    /// The gains applied to a held correction (1/s): (1 − e^{−k T_s}) / T_s for k_P and k_h over their
    /// sources' periods, k itself until the periods are given.
    held_kp: f64,
    held_heading_gain: f64,
}

/// The gain that makes a correction held for `period` seconds decay an error by e^{−k·period}.
fn held_gain(k: f64, period: f64) -> f64 {
    if k * period > 1e-12 { (1.0 - (-k * period).exp()) / period } else { k }
}

impl AttitudeFilter {
    /// A filter with `gains`, started at `q0` with no bias estimate. Zero gains integrate the gyro alone.
    pub fn new(gains: AttitudeFilterParams, q0: DQuat) -> Self {
        Self {
            gains,
            q: q0,
            bias: DVec3::ZERO,
            last_gyro: None,
            correction: DVec3::ZERO,
            accel_correction: DVec3::ZERO,
            heading_error: 0.0,
            held_kp: gains.kp,
            held_heading_gain: gains.heading_gain,
        }
    }

    /// This filter for an accelerometer sampled every `accel` seconds and a heading every `heading` (the
    /// held corrections' gains, see the module's documentation).
    pub fn with_sample_periods(mut self, accel: f64, heading: f64) -> Self {
        self.held_kp = held_gain(self.gains.kp, accel);
        self.held_heading_gain = held_gain(self.gains.heading_gain, heading);
        self
    }

    /// The attitude estimate q̂.
    #[inline]
    pub fn attitude(&self) -> DQuat {
        self.q
    }

    /// The estimate carried `tau` seconds past the last gyro sample at the rate it turns with now (that
    /// sample less the bias, plus the correction): the attitude at an instant between gyro samples, exact
    /// for a constant rate.
    pub fn predict(&self, tau: f64) -> DQuat {
        match self.last_gyro {
            Some(w) if tau > 0.0 => (self.q * exp_rotation((w - self.bias + self.correction) * tau)).normalize(),
            _ => self.q,
        }
    }

    /// The gyro-bias estimate b̂ (rad/s).
    pub fn bias(&self) -> DVec3 {
        self.bias
    }

    /// The body rate estimate ω_gyro − b̂ (rad/s) at the last sample.
    pub fn body_rate(&self) -> DVec3 {
        self.last_gyro.map_or(DVec3::ZERO, |w| w - self.bias)
    }

    /// One gyro sample `gyro` taken Δt = `dt` after the previous one, with the accelerometer sample `accel`
    /// and the heading fix `heading` that arrived since the last gyro sample (None where none did: the
    /// correction made with the source's last sample holds).
    pub fn update(&mut self, dt: f64, gyro: DVec3, accel: Option<DVec3>, heading: Option<f64>) {
        if let Some(previous) = self.last_gyro {
            let rate = 0.5 * (previous + gyro) - self.bias + self.correction;
            self.q = (self.q * exp_rotation(rate * dt)).normalize();
            if self.gains.kp > 0.0 {
                self.bias -= self.gains.ki / self.gains.kp * self.correction * dt;
            }
        }
        self.last_gyro = Some(gyro);
        let vertical = self.q.inverse() * DVec3::Z;
        if let Some(f) = accel {
            let n = f.length();
            self.accel_correction = if n > 1e-9 { self.held_kp * (f / n).cross(vertical) } else { DVec3::ZERO };
        }
        if let Some(psi) = heading {
            // ψ = atan2(R21, R11) of the ZYX angles.
            let q = self.q;
            let yaw = (2.0 * (q.x * q.y + q.w * q.z)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
            self.heading_error = wrap_angle(psi - yaw);
        }
        self.correction = self.accel_correction + self.held_heading_gain * self.heading_error * vertical;
    }
}

/// exp(½ θ) as a unit quaternion: the rotation by the vector `theta` (rad). Below 0.05 rad (a step of
/// 50 rad/s at 1 kHz) by the series cos(a/2) = 1 − a²/8 + a⁴/384, sin(a/2)/a = ½ − a²/48 + a⁴/3840, whose
/// next terms (a⁶/46080, a⁶/645120) are below 4·10⁻¹³; the step renormalises anyway.
fn exp_rotation(theta: DVec3) -> DQuat {
    let a2 = theta.length_squared();
    if a2 < 0.05 * 0.05 {
        let c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0;
        let s = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0;
        DQuat::from_xyzw(s * theta.x, s * theta.y, s * theta.z, c)
    } else {
        let angle = a2.sqrt();
        DQuat::from_axis_angle(theta / angle, angle)
    }
}
