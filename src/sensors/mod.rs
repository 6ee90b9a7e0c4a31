//! Sensors (`[sensors]`): what the flight computer samples of the truth, each at its own rate (a whole
//! multiple of `sim.dt`, held between samples), seeded and deterministic.
//!
//! - `gyro`, `accel`: the IMU ([`imu`]). The gyroscope measures the body rate ω; the accelerometer the
//!   specific force f = Rᵀ (p̈ + g e3) in the body frame (thrust, drag, contact and the force disturbance,
//!   not gravity), taken as the left limit at the sample time (the force held over the period that ends
//!   there). Each axis: y = (1 + s) x + b + n, clipped to ±range, with n white (discrete σ = N √f_s for the
//!   noise density N and sample rate f_s) and b = b0 + a random walk (discrete step σ = K / √f_s for the
//!   bias instability density K), as datasheets and Kalibr define them.
//! - `position`: fixes of p (motion capture, GNSS, UWB) ([`fix`]): noise σ per axis, rate, latency (a
//!   fix sampled at t_s reaches the estimator at t_s + latency), scheduled outages and random drops.
//! - `velocity` (optional): fixes of ṗ (GNSS Doppler, optical flow), noise, rate, latency.
//! - `heading` (optional): a magnetometer-like yaw ψ + noise, for the yaw the accelerometer cannot see.
//!
//! Every sensor is ideal by default (no noise, every step, no latency): then a run with
//! `estimator.kind = "ideal"` is today's.

pub mod fix;
pub mod imu;

use crate::support::check::Checker;
use glam::DVec3;
use serde::{Deserialize, Serialize};

pub use fix::{Fix, FixSample, FixSource, FixSourceParams, HeadingParams, HeadingSource};
pub use imu::{Imu, ImuSensorParams};

/// Every sensor (`[sensors]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsSection {
    /// Gyroscope (rad/s).
    pub gyro: ImuSensorParams,
    /// Accelerometer (m/s², specific force).
    pub accel: ImuSensorParams,
    /// Position fixes (m).
    pub position: FixSourceParams,
    /// Velocity fixes (m/s); off unless `enabled`.
    pub velocity: FixSourceParams,
    /// Heading (yaw) fixes (rad); off unless `enabled`.
    pub heading: HeadingParams,
}

impl Default for SensorsSection {
    fn default() -> Self {
        Self {
            gyro: ImuSensorParams::default(),
            accel: ImuSensorParams::default(),
            position: FixSourceParams { enabled: true, ..FixSourceParams::default() },
            velocity: FixSourceParams::default(),
            heading: HeadingParams::default(),
        }
    }
}

impl SensorsSection {
    /// The ranges of `sensors.*`, for a run of steps `dt` and length `duration` (s).
    pub fn check(&self, c: &mut Checker, (dt, duration): (f64, f64)) {
        self.gyro.check(c, "sensors.gyro", ("rad/s", "rad/s/√Hz", "rad/s²/√Hz"), dt);
        self.accel.check(c, "sensors.accel", ("m/s²", "m/s²/√Hz", "m/s³/√Hz"), dt);
        self.position.check(c, "sensors.position", "m", (dt, duration));
        self.velocity.check(c, "sensors.velocity", "m/s", (dt, duration));
        self.heading.check(c, "sensors.heading", dt);
    }
}

impl SensorsSection {
    /// The σ of a position fix and of a velocity fix per axis, as the sources make them (1 m/s standing for
    /// an absent velocity source), from which a filter's default assumptions are taken.
    pub fn fix_sigma(&self) -> (DVec3, DVec3) {
        (self.position.noise, if self.velocity.enabled { self.velocity.noise } else { DVec3::ONE })
    }

    /// True when every sensor reports the truth at every step without delay.
    pub fn is_ideal(&self) -> bool {
        self.gyro.is_ideal()
            && self.accel.is_ideal()
            && self.position.enabled
            && self.position.is_ideal()
            && (!self.velocity.enabled || self.velocity.is_ideal())
            && (!self.heading.enabled || self.heading.is_ideal())
    }
}

/// Steps between samples of a sensor with rate `rate` (Hz; None: every step) at step `dt` (s).
pub fn every(rate: Option<f64>, dt: f64) -> usize {
    rate.map_or(1, |r| (1.0 / (r * dt)).round().max(1.0) as usize)
}

/// What the sensors delivered at one step; None where a sensor did not sample (or nothing arrived).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Samples {
    /// Gyroscope sample (rad/s, body).
    pub gyro: Option<DVec3>,
    /// Accelerometer sample (m/s², body specific force).
    pub accel: Option<DVec3>,
    /// A position fix sampled at this step (m), as measured (it reaches the estimator `latency` later).
    pub position: Option<DVec3>,
    /// A position fix was due at this step but lost (outage or drop).
    pub position_lost: bool,
    /// A velocity fix sampled at this step (m/s).
    pub velocity: Option<DVec3>,
    /// A heading fix sampled at this step (rad).
    pub heading: Option<f64>,
}
