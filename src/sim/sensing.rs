//! Sense and estimate: the stage of the loop between the plant's truth and the controller
//! (truth → sensors → estimator → controller; docs/src/robustness.md).
//!
//! At each integration step the sensors due sample the truth at t_k (the accelerometer its left-limit
//! specific force: the force held over the period that ends at t_k, so its first sample is at the end of
//! its first period, not at t = 0 where nothing has been applied yet), fixes whose latency has passed reach
//! the estimator, and the estimator updates its belief: accelerometer first (the Kalman filter propagates
//! to t_k), then heading, then gyro (the attitude filter steps to t_k with both), then the fixes as they
//! arrive (each applied at its own sample time). Between samples the sensors' values hold; the fusion
//! belief is carried forward to the instant it is read.
//! At a control step the controller reads the belief at that instant as a [`Measurement`] (carried forward
//! from the last accelerometer sample, see `estimator`), with the estimator's resets so far; its roll and
//! yaw are carried continuously from step to step, as the truth's are.
//!
//! With `estimator.kind = "ideal"` the controller reads the truth and the sensors are only recorded; with
//! ideal sensors too there is no stage at all (the loop's ideal measurement).

use glam::DVec3;

use crate::estimator::{Belief, Estimator, EstimatorKind, FixKind, SensorTimes};
use crate::model::State;
use crate::model::euler::EulerView;
use crate::scenario::Scenario;
use crate::sensors::{FixSample, FixSource, HeadingSource, Imu, Samples, every};
use crate::sim::measurement::Measurement;
use crate::sim::step::BeliefRecord;
use crate::support::rng::SplitMix64;

/// The random streams of the sensors (the disturbances use 0–5, the wind 7).
const STREAM: u64 = 16;

/// Belief updates between fresh evaluations of its Euler view.
const ANCHOR: usize = 64;

/// The sensors and the estimator of one run.
#[derive(Clone, Debug)]
pub struct Sensing {
    gyro: Imu,
    accel: Imu,
    /// The position source, unless `sensors.position.enabled = false`.
    position: Option<FixSource>,
    velocity: Option<FixSource>,
    heading: Option<HeadingSource>,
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
            heading_period: every(sensors.heading.rate, dt) as f64 * dt,
            fix_sigma: sensors.fix_sigma(),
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
            heading: h.enabled.then(|| HeadingSource::new(h, dt, SplitMix64::stream(seed, STREAM + 4))),
            estimator,
            view: initial.euler(),
            updates: 0,
        })
    }

    /// True when the accelerometer samples at `step` (the caller then computes its truth, the specific
    /// force).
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
            && let Some(yaw) = h.sample(step, EulerView::of(x.attitude).angles.z)
        {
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
        // The fixes that have arrived (the ideal estimator ignores them; they must not pile up).
        let sources = [(&mut self.position, FixKind::Position), (&mut self.velocity, FixKind::Velocity)];
        for (source, kind) in sources {
            while let Some(fix) = source.as_mut().and_then(|s| s.arrived(step)) {
                if let Some(e) = &mut self.estimator {
                    e.on_fix(kind, fix.time, fix.value);
                }
            }
        }
        if let Some(e) = &self.estimator {
            let q = e.belief().attitude;
            self.updates += 1;
            self.view =
                if self.updates.is_multiple_of(ANCHOR) { self.view.anchored(q) } else { self.view.following(q) };
        }
        samples
    }

    /// What the controller is given at time `t`: the belief then, or None when the estimator is ideal.
    #[inline]
    pub fn measurement(&self, t: f64) -> Option<Measurement> {
        let e = self.estimator.as_ref()?;
        let b = e.belief_at(t);
        Some(Measurement::from_view(t, b.position, b.velocity, &self.view, b.body_rate).with_resets(e.resets()))
    }

    /// The belief at time `t` as the record keeps it (its attitude the continuous Euler view), or None when
    /// the estimator is ideal.
    pub fn belief(&self, t: f64) -> Option<BeliefRecord> {
        let b = self.estimator.as_ref()?.belief_at(t);
        Some(BeliefRecord {
            position: b.position,
            velocity: b.velocity,
            attitude: self.view.angles,
            body_rate: b.body_rate,
        })
    }

    /// Starts a position outage of `duration` seconds at `t` (the app's "lose position now").
    pub fn lose_position(&mut self, t: f64, duration: f64) {
        if let Some(p) = &mut self.position {
            p.add_outage(t, duration);
        }
    }
}
