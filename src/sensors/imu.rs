//! One three-axis inertial sensor (gyroscope or accelerometer), in datasheet units.
//!
//! Per axis, at sample k (period Δt = 1/f_s):
//!   y_k = clip((1 + s) x_k + b_k + σ_d ξ_k, ±range),   σ_d = N √f_s,
//!   b_{k+1} = b_k + σ_b ξ'_k,                           σ_b = K √Δt = K / √f_s,
//!   b_0 ~ 𝒩(0, B0²) drawn once per run (turn-on bias),
//! with N the white-noise density (rad/s/√Hz or m/s²/√Hz; the datasheet's "rate noise density" or "noise
//! spectral density", Kalibr's `*_noise_density`), K the bias random walk (rad/s²/√Hz or m/s³/√Hz,
//! Kalibr's `*_random_walk`), s the scale-factor error and ξ unit normal draws. The Allan deviation of
//! such a signal is σ_A(τ) = N / √τ where the white noise dominates and K √(τ/3) where the random walk does.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::support::check::{Checker, Limit, Range};
use crate::support::rng::SplitMix64;

/// The settings of one IMU sensor (`[sensors.gyro]`, `[sensors.accel]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuSensorParams {
    /// Sample rate f_s (Hz); 1/(f_s sim.dt) must be a whole number. Left out: every step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// White-noise density N (gyro rad/s/√Hz, accel m/s²/√Hz); the discrete noise is σ_d = N √f_s.
    pub noise_density: f64,
    /// Bias random walk K (gyro rad/s²/√Hz, accel m/s³/√Hz); each sample the bias steps by K/√f_s · ξ.
    pub bias_random_walk: f64,
    /// Standard deviation of the bias each axis starts with (gyro rad/s, accel m/s²), drawn once per run.
    pub turn_on_bias: f64,
    /// Scale-factor error s per axis (fraction: 0.01 reads 1 % high).
    pub scale_error: DVec3,
    /// Full-scale range (± gyro rad/s, accel m/s²): samples beyond it saturate. Left out: unlimited.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<f64>,
}

impl ImuSensorParams {
    /// True when the sensor reports the truth at every step.
    pub fn is_ideal(&self) -> bool {
        *self == Self::default()
    }
}

impl ImuSensorParams {
    pub const NOISE_DENSITY: Limit = Limit::new(Range::closed(0.0, 1e3), "");
    pub const BIAS_RANDOM_WALK: Limit = Limit::new(Range::closed(0.0, 1e3), "");
    pub const TURN_ON_BIAS: Limit = Limit::new(Range::closed(0.0, 1e3), "");
    pub const SCALE_ERROR: Limit = Limit::new(Range::open(-1.0, 1.0), "");
    pub const RANGE: Limit = Limit::new(Range::positive(1e5), "");

    /// The ranges of an IMU sensor under `key` (`sensors.gyro` in rad/s, `sensors.accel` in m/s²: `unit`,
    /// its noise density in `density`, its bias walk in `walk`); its rate must divide 1/`dt`.
    pub fn check(
        &self,
        c: &mut Checker,
        key: &str,
        (unit, density, walk): (&'static str, &'static str, &'static str),
        dt: f64,
    ) {
        let k = |field: &str| format!("{key}.{field}");
        c.sample_rate(&k("rate"), self.rate, dt);
        c.limit(&k("noise_density"), self.noise_density, Self::NOISE_DENSITY.in_unit(density));
        c.limit(&k("bias_random_walk"), self.bias_random_walk, Self::BIAS_RANDOM_WALK.in_unit(walk));
        c.limit(&k("turn_on_bias"), self.turn_on_bias, Self::TURN_ON_BIAS.in_unit(unit));
        c.limit3(&k("scale_error"), self.scale_error, Self::SCALE_ERROR);
        if let Some(r) = self.range {
            c.limit(&k("range"), r, Self::RANGE.in_unit(unit));
        }
    }
}

/// One IMU sensor's state: its bias and its stream of draws.
#[derive(Clone, Debug)]
pub struct Imu {
    params: ImuSensorParams,
    /// Steps between samples.
    pub every: usize,
    sigma_noise: f64,
    sigma_walk: f64,
    bias: DVec3,
    rng: SplitMix64,
    /// The second normal of the last Box–Muller pair, not yet used.
    spare: Option<f64>,
}

impl Imu {
    /// The sensor `params` sampled every `every` steps of `dt`, with its own random stream.
    pub fn new(params: &ImuSensorParams, dt: f64, every: usize, rng: SplitMix64) -> Self {
        let rate = 1.0 / (every as f64 * dt);
        let mut imu = Self {
            params: *params,
            every,
            sigma_noise: params.noise_density * rate.sqrt(),
            sigma_walk: params.bias_random_walk / rate.sqrt(),
            bias: DVec3::ZERO,
            rng,
            spare: None,
        };
        if params.turn_on_bias > 0.0 {
            imu.bias = imu.normals() * params.turn_on_bias;
        }
        imu
    }

    /// The bias now.
    pub fn bias(&self) -> DVec3 {
        self.bias
    }

    /// Three independent standard normal draws (both of each polar pair used).
    fn normals(&mut self) -> DVec3 {
        let (a, b) = self.rng.polar_pair();
        let c = match self.spare.take() {
            Some(c) => c,
            None => {
                let (c, d) = self.rng.polar_pair();
                self.spare = Some(d);
                c
            }
        };
        DVec3::new(a, b, c)
    }

    /// A sample of the true value `x`; advances the bias.
    pub fn sample(&mut self, x: DVec3) -> DVec3 {
        let mut y = (DVec3::ONE + self.params.scale_error) * x + self.bias;
        if self.sigma_noise > 0.0 {
            y += self.normals() * self.sigma_noise;
        }
        if self.sigma_walk > 0.0 {
            let step = self.normals() * self.sigma_walk;
            self.bias += step;
        }
        match self.params.range {
            Some(r) => y.clamp(DVec3::splat(-r), DVec3::splat(r)),
            None => y,
        }
    }
}
