//! Fix sources: position or velocity fixes (motion capture, GNSS, UWB, optical flow) and heading.
//!
//! A fix due at step k (k a multiple of the source's period) measures z = x(t_k) + σ ⊙ ξ, unless t_k lies
//! in a scheduled outage [start, start + duration) or a uniform draw falls below `drop_probability`; then
//! it is lost. A fix sampled at t_k reaches the estimator at t_k + latency, carrying its sample time, so
//! that an estimator may compensate the delay.

use std::collections::VecDeque;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::support::check::{Checker, Limit, Range};
use crate::support::rng::SplitMix64;

/// One scheduled outage: no fix from `start` for `duration` seconds, written `[start, duration]`.
pub type Outage = [f64; 2];

/// A position or velocity source (`[sensors.position]`, `[sensors.velocity]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FixSourceParams {
    /// Whether the source exists (the position source does by default, the velocity source does not).
    pub enabled: bool,
    /// Fix rate (Hz); 1/(rate · sim.dt) must be a whole number. Left out: every step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// Noise standard deviation per axis (m or m/s), white from fix to fix.
    pub noise: DVec3,
    /// Time from sampling to arrival at the estimator (s), a whole multiple of sim.dt.
    pub latency: f64,
    /// Scheduled outages, each `[start, duration]` (s).
    pub outages: Vec<Outage>,
    /// Probability that any one fix is lost, independently of the others.
    pub drop_probability: f64,
}

impl FixSourceParams {
    /// True when the source reports the truth at every step without delay or loss.
    pub fn is_ideal(&self) -> bool {
        self.rate.is_none()
            && self.noise == DVec3::ZERO
            && self.latency == 0.0
            && self.outages.is_empty()
            && self.drop_probability == 0.0
    }

    /// True when `t` lies in a scheduled outage.
    pub fn in_outage(&self, t: f64) -> bool {
        self.outages.iter().any(|&[start, duration]| t >= start - 1e-12 && t < start + duration - 1e-12)
    }
}

impl FixSourceParams {
    pub const NOISE: Limit = Limit::new(Range::closed(0.0, 1e3), "");
    /// The chance that any one fix is lost: certain loss is no source.
    pub const DROP_PROBABILITY: Limit = Limit::new(Range { lo: 0.0, hi: 1.0, lo_open: false, hi_open: true }, "");

    /// The ranges of a fix source under `key` (`sensors.position` in m, `sensors.velocity` in m/s); its
    /// rate must divide 1/`dt`, its latency be whole steps, its outages lie apart inside the run.
    pub fn check(&self, c: &mut Checker, key: &str, unit: &'static str, (dt, duration): (f64, f64)) {
        let k = |field: &str| format!("{key}.{field}");
        c.sample_rate(&k("rate"), self.rate, dt);
        c.limit3(&k("noise"), self.noise, Self::NOISE.in_unit(unit));
        c.delay(&k("latency"), self.latency, dt, duration);
        c.limit(&k("drop_probability"), self.drop_probability, Self::DROP_PROBABILITY);
        let mut windows: Vec<(usize, [f64; 2])> = self.outages.iter().copied().enumerate().collect();
        windows.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]));
        for pair in windows.windows(2) {
            let ((i, [s0, d0]), (j, [s1, _])) = (pair[0], pair[1]);
            if s1 < s0 + d0 {
                c.fail(
                    &format!("{key}.outages[{j}]"),
                    format!(
                        "{key}.outages[{j}] starts at {s1} s, inside outages[{i}] = [{s0}, {d0}]: outages may not \
                         overlap (join them into one)"
                    ),
                );
            }
        }
        for (i, &[start, length]) in self.outages.iter().enumerate() {
            let k = format!("{key}.outages[{i}]");
            c.depending_on("sim.duration", |c| {
                let during = Range { lo: 0.0, hi: duration, lo_open: false, hi_open: true };
                c.num(&format!("{k}[0]"), start, during, "s");
                let room = (duration - start).max(0.0);
                if !(length > 0.0 && length <= room + 1e-9) {
                    c.fail(
                        &format!("{k}[1]"),
                        format!(
                            "{k} = [{start}, {length}]: the duration {length} s is out of range: allowed (0, {}] s \
                             (the outage must end by the end of the run, sim.duration = {duration} s)",
                            crate::support::format::format_number(room),
                        ),
                    );
                }
            });
        }
    }
}

/// A heading source (`[sensors.heading]`): yaw ψ + noise, like a magnetometer's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeadingParams {
    /// Whether the source exists.
    pub enabled: bool,
    /// Fix rate (Hz); left out: every step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// Noise standard deviation (rad).
    pub noise: f64,
}

impl HeadingParams {
    pub fn is_ideal(&self) -> bool {
        self.rate.is_none() && self.noise == 0.0
    }
}

impl HeadingParams {
    pub const NOISE: Limit = Limit::new(Range::closed(0.0, std::f64::consts::PI), "rad");

    /// The ranges of `sensors.heading.*`; its rate must divide 1/`dt`.
    pub fn check(&self, c: &mut Checker, key: &str, dt: f64) {
        c.sample_rate(&format!("{key}.rate"), self.rate, dt);
        c.limit(&format!("{key}.noise"), self.noise, Self::NOISE);
    }
}

/// A running heading source: yaw fixes at its rate.
#[derive(Clone, Debug)]
pub struct HeadingSource {
    every: usize,
    noise: f64,
    rng: SplitMix64,
}

impl HeadingSource {
    pub fn new(params: &HeadingParams, dt: f64, rng: SplitMix64) -> Self {
        Self { every: super::every(params.rate, dt), noise: params.noise, rng }
    }

    /// At step `step`, with the true yaw `yaw` (rad): the fix sampled now, wrapped to [−π, π], if one is due.
    pub fn sample(&mut self, step: usize, yaw: f64) -> Option<f64> {
        step.is_multiple_of(self.every).then(|| crate::model::euler::wrap_angle(yaw + self.noise * self.rng.normal()))
    }
}

/// A fix as it reaches the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    /// When it was sampled (s).
    pub time: f64,
    pub value: DVec3,
}

/// What a fix source did at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FixSample {
    /// No fix was due.
    NotDue,
    /// A fix was sampled with this value (it arrives `latency` later).
    Sampled(DVec3),
    /// A fix was due and lost (an outage or a drop).
    Lost,
}

/// A running fix source: what is due, what is lost, what is in flight.
#[derive(Clone, Debug)]
pub struct FixSource {
    params: FixSourceParams,
    pub every: usize,
    latency_steps: usize,
    in_flight: VecDeque<(usize, Fix)>,
    rng: SplitMix64,
}

impl FixSource {
    pub fn new(params: &FixSourceParams, dt: f64, rng: SplitMix64) -> Self {
        Self {
            params: params.clone(),
            every: super::every(params.rate, dt),
            latency_steps: (params.latency / dt).round() as usize,
            in_flight: VecDeque::new(),
            rng,
        }
    }

    /// At step `step` (time `t`), with the true value `x`: what the source did. A sampled fix is queued
    /// for arrival.
    pub fn sample(&mut self, step: usize, t: f64, x: DVec3) -> FixSample {
        if !step.is_multiple_of(self.every) {
            return FixSample::NotDue;
        }
        // Draw every random number whether or not the fix is lost, so that an outage changes no other fix.
        let (a, b) = self.rng.polar_pair();
        let c = self.rng.polar_pair().0;
        let dropped = self.params.drop_probability > 0.0 && self.rng.uniform() < self.params.drop_probability;
        if dropped || self.params.in_outage(t) {
            return FixSample::Lost;
        }
        let value = x + self.params.noise * DVec3::new(a, b, c);
        self.in_flight.push_back((step + self.latency_steps, Fix { time: t, value }));
        FixSample::Sampled(value)
    }

    /// The next fix that has arrived by step `step`, if any (in order of sampling).
    pub fn arrived(&mut self, step: usize) -> Option<Fix> {
        match self.in_flight.front() {
            Some(&(due, fix)) if due <= step => {
                self.in_flight.pop_front();
                Some(fix)
            }
            _ => None,
        }
    }

    /// Begins an outage of `duration` seconds at `t` (the app's "lose position now").
    pub fn add_outage(&mut self, t: f64, duration: f64) {
        self.params.outages.push([t, duration]);
    }
}
