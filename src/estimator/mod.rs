//! Estimators (`[estimator]`): what turns the sensors' samples into the flight computer's belief — the
//! position, velocity, attitude and body rate the controller is given.
//!
//! - `ideal`: the truth (the paper's assumption; the sensors are then only recorded).
//! - `direct`: each sample as it is, no fusion: the attitude integrated from the gyro alone (it drifts
//!   with the gyro's bias), the body rate the gyro's sample, the position the last fix to arrive, the
//!   velocity the last velocity fix or, without a velocity source, the difference of the last two position
//!   fixes over their sample times.
//! - `fusion`: the attitude filter of [`attitude`] (gyro + accelerometer + heading) and the Kalman filter
//!   of [`position`] (accelerometer rotated by the attitude estimate, corrected by delayed fixes).
//!
//! Every estimator starts from the true initial state, as after an alignment on the ground.
//!
//! Between two accelerometer samples the fusion belief is carried forward to the instant it is read
//! ([`Estimator::belief_at`]): the Kalman filter's model stepped from the last sample with that sample's
//! specific force, rotated by the attitude estimate now (held, the belief would be a staircase that the
//! controller's observers differentiate).
//!
//! A fix that arrives after its source has been silent for longer than `estimator.reset_after` (an
//! outage) makes the belief jump back to the fixes. Such a jump is a reset, published as flight stacks do
//! (PX4's `xy_reset_counter` and `delta_xy`): [`Estimator::resets`] counts them and sums their deltas, the
//! change of the position and velocity estimate that the fix made, and the controller shifts its own states
//! that live in the belief's coordinates by the change since it last looked.

pub mod attitude;
pub mod position;

use crate::support::check::{Checker, Limit, Range};
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

pub use attitude::{AttitudeFilter, AttitudeFilterParams};
pub use position::{FixKind, PositionFilter, PositionFilterParams};

crate::named_enum! {
    /// Which estimator (`estimator.kind`).
    pub enum EstimatorKind {
        /// The truth.
        Ideal => "ideal",
        /// Each sample as it is.
        Direct => "direct",
        /// Attitude filter and Kalman filter.
        Fusion => "fusion",
    }
}

/// The estimator (`[estimator]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorParams {
    /// `ideal`, `direct` or `fusion`.
    pub kind: EstimatorKind,
    /// The attitude filter's gains (`fusion`).
    pub attitude: AttitudeFilterParams,
    /// The position filter's tuning (`fusion`).
    pub position: PositionFilterParams,
    /// A fix whose source was silent for longer than this (s) is a reset: the belief's jump is published
    /// for the controller (`direct` and `fusion`).
    pub reset_after: f64,
}

impl Default for EstimatorParams {
    fn default() -> Self {
        Self {
            kind: EstimatorKind::Ideal,
            attitude: AttitudeFilterParams::default(),
            position: PositionFilterParams::default(),
            reset_after: 0.5,
        }
    }
}

impl EstimatorParams {
    pub const RESET_AFTER: Limit = Limit::new(Range::positive(1e6), "s");

    /// The ranges of `estimator.*`, and a bias gain the fusion filter would ignore (the rules that tie
    /// the estimator to the sensors' rates and latencies are the scenario's).
    pub fn check(&self, c: &mut Checker) {
        self.attitude.check(c, "estimator.attitude");
        self.position.check(c, "estimator.position");
        c.limit("estimator.reset_after", self.reset_after, Self::RESET_AFTER);
        if self.kind == EstimatorKind::Fusion && self.attitude.kp == 0.0 && self.attitude.ki > 0.0 {
            c.fail(
                "estimator.attitude.ki",
                format!(
                    "estimator.attitude.ki = {} with kp = 0: the bias estimate learns from the correction kp makes, \
                     so it would be ignored; give kp > 0 or ki = 0",
                    self.attitude.ki
                ),
            );
        }
    }
}

/// The estimator's resets so far, cumulative from the start of the run: how many fixes after an outage
/// moved the belief, and the sum of what they moved it by (m, m/s, inertial). A reader keeps the last
/// value it saw and takes the difference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EstimatorReset {
    pub count: u32,
    pub position: DVec3,
    pub velocity: DVec3,
}

/// The flight computer's belief about the vehicle at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Belief {
    pub position: DVec3,
    pub velocity: DVec3,
    pub attitude: DQuat,
    pub body_rate: DVec3,
}

/// Where the position and velocity belief comes from.
#[derive(Clone, Debug)]
enum Translation {
    /// The last fixes as they are.
    Direct { position: DVec3, velocity: DVec3, last_fix: Option<(f64, DVec3)>, velocity_source: bool },
    /// The Kalman filter (boxed: its history makes it the large variant).
    Kalman(Box<PositionFilter>),
}

/// A running estimator (`direct` or `fusion`).
#[derive(Clone, Debug)]
pub struct Estimator {
    attitude: AttitudeFilter,
    translation: Translation,
    gravity: f64,
    gyro_period: f64,
    /// The latest accelerometer sample less the linear acceleration estimate, rotated into the body: the
    /// attitude filter's vertical reference.
    accel: Option<DVec3>,
    heading: Option<f64>,
    /// The linear-acceleration estimate â (m/s², inertial), its time constant τ (0: none) and the velocity
    /// estimate at the last accelerometer sample.
    linear_acceleration: DVec3,
    acceleration_tau: f64,
    last_velocity: DVec3,
    accel_period: f64,
    /// The latest accelerometer sample f (m/s², body), which carries the belief forward between samples.
    specific_force: Option<DVec3>,
    /// Gyro samples so far (the first at t = 0): the last one's time.
    gyro_samples: u64,
    /// The sample time of the latest position and velocity fix (the start counts as one: the alignment).
    last_fix: [f64; 2],
    reset_after: f64,
    resets: EstimatorReset,
}

/// What the estimator needs to know about its sensors.
pub struct SensorTimes {
    pub gyro_period: f64,
    pub accel_period: f64,
    /// The heading source's period (s; any value without one).
    pub heading_period: f64,
    /// σ of the position and velocity fixes (m, m/s), the Kalman filter's default noise.
    pub fix_sigma: (DVec3, DVec3),
    /// The longest latency of a fix (s).
    pub max_latency: f64,
    pub velocity_source: bool,
}

impl Estimator {
    /// The estimator `params.kind` (not `ideal`) for sensors `times`, with the model's gravity, started at
    /// the true initial state `start`.
    pub fn new(params: &EstimatorParams, times: &SensorTimes, gravity: f64, start: &Belief) -> Self {
        let fuse = params.kind == EstimatorKind::Fusion;
        let gains = if fuse {
            params.attitude
        } else {
            AttitudeFilterParams { kp: 0.0, ki: 0.0, heading_gain: 0.0, linear_acceleration_time_constant: 0.0 }
        };
        let translation = if fuse {
            // The start covariance is the fix σ the filter assumes (the filter knows no other).
            let sigma_p0 = params.position.assumed_sigma(times.fix_sigma).0;
            Translation::Kalman(Box::new(PositionFilter::new(
                &params.position,
                times.fix_sigma,
                times.accel_period,
                times.max_latency,
                (start.position, start.velocity),
                (sigma_p0, DVec3::splat(0.1)),
            )))
        } else {
            Translation::Direct {
                position: start.position,
                velocity: start.velocity,
                last_fix: None,
                velocity_source: times.velocity_source,
            }
        };
        Self {
            // A correction is held from one gyro step to the next at least, whatever its source's rate.
            attitude: AttitudeFilter::new(gains, start.attitude).with_sample_periods(
                times.accel_period.max(times.gyro_period),
                times.heading_period.max(times.gyro_period),
            ),
            translation,
            gravity,
            gyro_period: times.gyro_period,
            accel: None,
            heading: None,
            linear_acceleration: DVec3::ZERO,
            acceleration_tau: params.attitude.linear_acceleration_time_constant,
            last_velocity: start.velocity,
            accel_period: times.accel_period,
            specific_force: None,
            gyro_samples: 0,
            last_fix: [0.0; 2],
            reset_after: params.reset_after,
            resets: EstimatorReset::default(),
        }
    }

    /// An accelerometer sample at time `t`: the linear-acceleration estimate takes in the velocity
    /// estimate's change since the last sample (fixes included), and the Kalman filter propagates with it,
    /// rotated by the attitude at `t` (the estimate carried from the last gyro sample: the gyro's sample at
    /// `t`, if any, comes after this one).
    pub fn on_accel(&mut self, t: f64, f: DVec3) {
        // Before the first gyro sample the filter has no rate to carry its estimate with.
        let q = self.attitude.predict(t - self.gyro_samples.saturating_sub(1) as f64 * self.gyro_period);
        let mut reference = f;
        if let Translation::Kalman(filter) = &mut self.translation {
            if self.acceleration_tau > 0.0 && t > 0.0 {
                let v = filter.estimate().1;
                let a = &mut self.linear_acceleration;
                *a += (v - self.last_velocity - *a * self.accel_period) / self.acceleration_tau;
                self.last_velocity = v;
                reference = f - q.inverse() * *a;
            }
            filter.propagate(t, q * f - DVec3::Z * self.gravity);
        }
        self.accel = Some(reference);
        self.specific_force = Some(f);
    }

    /// A gyro sample: the attitude filter steps with it and, when it fuses (with the Kalman filter), with
    /// the accelerometer and heading samples that arrived since the last gyro sample, each used once.
    pub fn on_gyro(&mut self, gyro: DVec3) {
        self.gyro_samples += 1;
        let fuse = matches!(self.translation, Translation::Kalman(_));
        let taken = (self.accel.take(), self.heading.take());
        let (accel, heading) = if fuse { taken } else { (None, None) };
        self.attitude.update(self.gyro_period, gyro, accel, heading);
    }

    /// A heading fix (rad).
    pub fn on_heading(&mut self, psi: f64) {
        self.heading = Some(psi);
    }

    /// A position or velocity fix sampled at `time`; after an outage of its source, a reset.
    pub fn on_fix(&mut self, kind: FixKind, time: f64, z: DVec3) {
        let last = &mut self.last_fix[usize::from(kind == FixKind::Velocity)];
        let reset = time - *last > self.reset_after;
        *last = last.max(time);
        let before = self.estimate();
        self.apply_fix(kind, time, z);
        if reset {
            let after = self.estimate();
            self.resets.count += 1;
            self.resets.position += after.0 - before.0;
            self.resets.velocity += after.1 - before.1;
            // The linear-acceleration estimate differences the velocity estimate: a reset is no
            // acceleration.
            self.last_velocity += after.1 - before.1;
        }
    }

    /// The resets so far.
    #[inline]
    pub fn resets(&self) -> EstimatorReset {
        self.resets
    }

    fn apply_fix(&mut self, kind: FixKind, time: f64, z: DVec3) {
        match &mut self.translation {
            Translation::Kalman(filter) => filter.correct(kind, time, z),
            Translation::Direct { position, velocity, last_fix, velocity_source } => match kind {
                FixKind::Position => {
                    *position = z;
                    if !*velocity_source
                        && let Some((t0, p0)) = *last_fix
                        && time > t0
                    {
                        *velocity = (z - p0) / (time - t0);
                    }
                    *last_fix = Some((time, z));
                }
                FixKind::Velocity => *velocity = z,
            },
        }
    }

    /// The position and velocity estimate at the latest sample.
    fn estimate(&self) -> (DVec3, DVec3) {
        match &self.translation {
            Translation::Kalman(filter) => filter.estimate(),
            Translation::Direct { position, velocity, .. } => (*position, *velocity),
        }
    }

    /// The belief at the latest samples (the attitude at the last gyro sample, position and velocity at the
    /// last accelerometer sample).
    pub fn belief(&self) -> Belief {
        let (position, velocity) = self.estimate();
        Belief { position, velocity, attitude: self.attitude.attitude(), body_rate: self.attitude.body_rate() }
    }

    /// The belief at time `t`, at or after the latest samples: [`Estimator::belief`] with the fusion's
    /// position and velocity carried forward from the last accelerometer sample with its specific force
    /// (the module's documentation); `direct` holds its samples as they are.
    #[inline]
    pub fn belief_at(&self, t: f64) -> Belief {
        let mut belief = self.belief();
        if let (Translation::Kalman(filter), Some(f)) = (&self.translation, self.specific_force) {
            let q = belief.attitude;
            (belief.position, belief.velocity) = filter.predict(t, || q * f - DVec3::Z * self.gravity);
        }
        belief
    }
}
