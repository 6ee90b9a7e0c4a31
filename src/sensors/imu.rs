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

use crate::rng::SplitMix64;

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

    /// The discrete white-noise standard deviation σ_d = N √f_s.
    pub fn noise_sigma(&self) -> f64 {
        self.sigma_noise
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Non-overlapping Allan deviation of `y` (sample period `dt`) at cluster time `tau`.
    fn allan_deviation(y: &[f64], dt: f64, tau: f64) -> f64 {
        let m = (tau / dt).round() as usize;
        let means: Vec<f64> = y.chunks_exact(m).map(|c| c.iter().sum::<f64>() / m as f64).collect();
        let sum: f64 = means.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
        (0.5 * sum / (means.len() - 1) as f64).sqrt()
    }

    fn samples(params: ImuSensorParams, dt: f64, every: usize, n: usize) -> Vec<DVec3> {
        let mut imu = Imu::new(&params, dt, every, SplitMix64::stream(7, 3));
        (0..n).map(|_| imu.sample(DVec3::ZERO)).collect()
    }

    /// The measured white noise of a gyro at 200 Hz: its variance is N² f_s, and its Allan deviation at
    /// τ = 1 s is N (within the sampling error of the estimates, about 3 standard errors).
    #[test]
    fn gyro_noise_variance_and_allan_deviation_match_the_density() {
        let density = 0.005_f64.to_radians(); // MPU-6000's 0.005 °/s/√Hz
        let (dt, every, n) = (0.001, 5, 400_000); // 200 Hz, 2000 s
        let rate = 1.0 / (every as f64 * dt);
        let y = samples(ImuSensorParams { noise_density: density, ..Default::default() }, dt, every, n);
        for axis in 0..3 {
            let x: Vec<f64> = y.iter().map(|v| v[axis]).collect();
            let var = x.iter().map(|v| v * v).sum::<f64>() / n as f64;
            let expected = density * density * rate;
            // Var of a sample variance: 2σ⁴/n.
            assert!((var / expected - 1.0).abs() < 3.0 * (2.0 / n as f64).sqrt(), "axis {axis}: {var} vs {expected}");
            let adev = allan_deviation(&x, 1.0 / rate, 1.0);
            // 2000 clusters: relative error of an Allan deviation ≈ 1/√(2(M − 1)).
            assert!((adev / density - 1.0).abs() < 3.0 / (2.0 * 1999.0_f64).sqrt(), "axis {axis}: {adev} vs {density}");
        }
    }

    /// A bias random walk alone: after time T the bias has variance K² T per axis (checked over many
    /// independent axes), and the Allan deviation at τ grows as K √(τ/3).
    #[test]
    fn bias_random_walk_grows_as_its_density_says() {
        let k = 1e-4;
        let (dt, n) = (0.01, 100_000); // 100 Hz, 1000 s
        let y = samples(ImuSensorParams { bias_random_walk: k, ..Default::default() }, dt, 1, n);
        let x: Vec<f64> = y.iter().map(|v| v.x).collect();
        let tau = 20.0;
        let adev = allan_deviation(&x, dt, tau);
        let expected = k * (tau / 3.0).sqrt();
        // 50 clusters of a random walk: the estimate's spread is wide (≈ 20 % per standard error).
        assert!((adev / expected - 1.0).abs() < 0.5, "{adev} vs {expected}");
        // Across independent streams, the end bias's variance is K² T.
        let mut sum_sq = 0.0;
        let streams = 400;
        for s in 0..streams {
            let params = ImuSensorParams { bias_random_walk: k, ..Default::default() };
            let mut imu = Imu::new(&params, dt, 1, SplitMix64::stream(11, s));
            for _ in 0..1000 {
                imu.sample(DVec3::ZERO);
            }
            sum_sq += imu.bias().length_squared();
        }
        let var = sum_sq / (3.0 * streams as f64);
        let expected = k * k * 10.0;
        assert!((var / expected - 1.0).abs() < 3.0 * (2.0 / (3.0 * streams as f64)).sqrt(), "{var} vs {expected}");
    }

    #[test]
    fn scale_error_turn_on_bias_and_range_act_as_written() {
        let params =
            ImuSensorParams { scale_error: DVec3::new(0.01, 0.0, -0.02), range: Some(2.0), ..Default::default() };
        let mut imu = Imu::new(&params, 0.001, 1, SplitMix64::new(1));
        let y = imu.sample(DVec3::new(1.0, -3.0, 1.0));
        assert_eq!(y, DVec3::new(1.01, -2.0, 0.98));
        let params = ImuSensorParams { turn_on_bias: 0.1, ..Default::default() };
        let biases: Vec<f64> =
            (0..2000).map(|s| Imu::new(&params, 0.001, 1, SplitMix64::stream(3, s)).sample(DVec3::ZERO).y).collect();
        let sd = (biases.iter().map(|b| b * b).sum::<f64>() / biases.len() as f64).sqrt();
        assert!((sd / 0.1 - 1.0).abs() < 3.0 * (0.5 / 2000.0_f64).sqrt(), "{sd}");
    }
}
