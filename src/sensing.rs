//! Sense and estimate: the stage of the loop between the plant's truth and the controller
//! (truth → sensors → estimator → controller, DESIGN.md).
//!
//! At each integration step the sensors due sample the truth at t_k (the accelerometer its left-limit
//! specific force: the force held over the period that ends at t_k, so its first sample is at the end of
//! its first period, not at t = 0 where nothing has been applied yet), fixes whose latency has passed reach
//! the estimator, and the estimator updates its belief: accelerometer first (the Kalman filter propagates
//! to t_k), then heading, then gyro (the attitude filter steps to t_k with both), then the fixes as they
//! arrive (each applied at its own sample time). Between samples everything holds.
//! At a control step the controller reads the belief as a [`Measurement`]; its roll and yaw are carried
//! continuously from step to step, as the truth's are.
//!
//! With `estimator.kind = "ideal"` the controller reads the truth and the sensors are only recorded; with
//! ideal sensors too there is no stage at all (the loop's ideal measurement).

use glam::DVec3;

use crate::estimator::{Belief, Estimator, EstimatorKind, FixKind, SensorTimes};
use crate::measurement::Measurement;
use crate::model::State;
use crate::model::euler::{EulerView, wrap_angle};
use crate::rng::SplitMix64;
use crate::scenario::Scenario;
use crate::sensors::{FixSample, FixSource, Imu, Samples, every};

/// The random streams of the sensors (the disturbances use 0–5, the wind 7).
const STREAM: u64 = 16;

/// Belief updates between fresh evaluations of its Euler view.
const ANCHOR: usize = 64;

/// A heading source's state.
#[derive(Clone, Debug)]
struct Heading {
    every: usize,
    noise: f64,
    rng: SplitMix64,
}

/// The sensors and the estimator of one run.
#[derive(Clone, Debug)]
pub struct Sensing {
    gyro: Imu,
    accel: Imu,
    /// The position source, unless `sensors.position.enabled = false`.
    position: Option<FixSource>,
    velocity: Option<FixSource>,
    heading: Option<Heading>,
    /// None with the ideal estimator (the controller reads the truth).
    estimator: Option<Estimator>,
    /// The belief's continuous Euler view, carried by [`EulerView::following`] and re-anchored every
    /// [`ANCHOR`] updates, as the truth's is.
    view: EulerView,
    updates: usize,
}

impl Sensing {
    /// The stage for `scenario` started at the truth `initial`, or None when its sensors and estimator
    /// are ideal.
    pub fn new(scenario: &Scenario, initial: &State) -> Option<Self> {
        let (sensors, kind) = (&scenario.sensors, scenario.estimator.kind);
        if sensors.is_ideal() && kind == EstimatorKind::Ideal {
            return None;
        }
        let (dt, seed) = (scenario.sim.dt, scenario.sim.seed);
        let gyro_every = every(sensors.gyro.rate, dt);
        let accel_every = every(sensors.accel.rate, dt);
        let velocity = sensors.velocity.enabled.then(|| sensors.velocity.clone());
        let max_latency = sensors.position.latency.max(velocity.as_ref().map_or(0.0, |v| v.latency));
        let times = SensorTimes {
            gyro_period: gyro_every as f64 * dt,
            accel_period: accel_every as f64 * dt,
            fix_sigma: (sensors.position.noise, velocity.as_ref().map_or(DVec3::ONE, |v| v.noise)),
            max_latency,
            velocity_source: velocity.is_some(),
        };
        let start = Belief {
            position: initial.position,
            velocity: initial.velocity,
            attitude: initial.attitude,
            body_rate: initial.body_rate,
        };
        let model_gravity = scenario.model_params().gravity;
        let estimator =
            (kind != EstimatorKind::Ideal).then(|| Estimator::new(&scenario.estimator, &times, model_gravity, &start));
        let h = &sensors.heading;
        Some(Self {
            gyro: Imu::new(&sensors.gyro, dt, gyro_every, SplitMix64::stream(seed, STREAM)),
            accel: Imu::new(&sensors.accel, dt, accel_every, SplitMix64::stream(seed, STREAM + 1)),
            position: sensors
                .position
                .enabled
                .then(|| FixSource::new(&sensors.position, dt, SplitMix64::stream(seed, STREAM + 2))),
            velocity: velocity.map(|v| FixSource::new(&v, dt, SplitMix64::stream(seed, STREAM + 3))),
            heading: h.enabled.then(|| Heading {
                every: every(h.rate, dt),
                noise: h.noise,
                rng: SplitMix64::stream(seed, STREAM + 4),
            }),
            estimator,
            view: initial.euler(),
            updates: 0,
        })
    }

    /// True when the accelerometer samples at `step` (its truth, the specific force, then costs a
    /// derivative of the plant).
    #[inline]
    pub fn accel_due(&self, step: usize) -> bool {
        step > 0 && step.is_multiple_of(self.accel.every)
    }

    /// Samples the truth `x` at step `step` (time `t`), `specific_force` being the truth's (body frame)
    /// when the accelerometer is due, and updates the belief. Returns what the sensors delivered.
    pub fn sense(&mut self, step: usize, t: f64, x: &State, specific_force: Option<DVec3>) -> Samples {
        let mut samples = Samples::default();
        if let Some(specific_force) = specific_force {
            let f = self.accel.sample(specific_force);
            samples.accel = Some(f);
            if let Some(e) = &mut self.estimator {
                e.on_accel(t, f);
            }
        }
        if let Some(h) = &mut self.heading
            && step.is_multiple_of(h.every)
        {
            let yaw = wrap_angle(EulerView::of(x.attitude).angles.z + h.noise * h.rng.normal());
            samples.heading = Some(yaw);
            if let Some(e) = &mut self.estimator {
                e.on_heading(yaw);
            }
        }
        if step.is_multiple_of(self.gyro.every) {
            let w = self.gyro.sample(x.body_rate);
            samples.gyro = Some(w);
            if let Some(e) = &mut self.estimator {
                e.on_gyro(w);
            }
        }
        if let Some(position) = &mut self.position {
            match position.sample(step, t, x.position) {
                FixSample::Sampled(fix) => samples.position = Some(fix),
                FixSample::Lost => samples.position_lost = true,
                FixSample::NotDue => {}
            }
        }
        if let Some(v) = &mut self.velocity
            && let FixSample::Sampled(fix) = v.sample(step, t, x.velocity)
        {
            samples.velocity = Some(fix);
        }
        if let Some(e) = &mut self.estimator {
            if let Some(p) = &mut self.position {
                while let Some(fix) = p.arrived(step) {
                    e.on_fix(FixKind::Position, fix.time, fix.value);
                }
            }
            if let Some(v) = &mut self.velocity {
                while let Some(fix) = v.arrived(step) {
                    e.on_fix(FixKind::Velocity, fix.time, fix.value);
                }
            }
            let q = e.belief().attitude;
            self.updates += 1;
            self.view =
                if self.updates.is_multiple_of(ANCHOR) { self.view.anchored(q) } else { self.view.following(q) };
        } else {
            // Fixes the ideal estimator ignores must not pile up.
            for source in [&mut self.position, &mut self.velocity].into_iter().flatten() {
                while source.arrived(step).is_some() {}
            }
        }
        samples
    }

    /// What the controller is given at time `t`: the belief, or None when the estimator is ideal.
    #[inline]
    pub fn measurement(&self, t: f64) -> Option<Measurement> {
        let b = self.estimator.as_ref()?.belief();
        Some(Measurement::from_view(t, b.position, b.velocity, &self.view, b.body_rate))
    }

    /// The belief as the record keeps it (position, velocity, continuous Euler angles, body rate), or
    /// None when the estimator is ideal.
    pub fn belief(&self) -> Option<(DVec3, DVec3, DVec3, DVec3)> {
        let b = self.estimator.as_ref()?.belief();
        Some((b.position, b.velocity, self.view.angles, b.body_rate))
    }

    /// Starts a position outage of `duration` seconds at `t` (the app's "lose position now").
    pub fn lose_position(&mut self, t: f64, duration: f64) {
        if let Some(p) = &mut self.position {
            p.add_outage(t, duration);
        }
    }
}
