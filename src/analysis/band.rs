//! Whole-run predictions and the robustness band: the run of the current settings (the app's preview),
//! and beside it N runs of vehicles the gains were not tuned for.
//!
//! Member 0 of a band is the nominal run, the settings as they are. Member i ≥ 1 flies the same settings
//! on a perturbed vehicle and world: each perturbed quantity x becomes x (1 + s u) with its spread s and
//! u uniform in [−1, 1], drawn from the stream (seed, i) alone, in a fixed order, whatever the spreads
//! and the settings (common random numbers): moving a gain moves every member only through the gain, and
//! a spread of zero leaves its quantity nominal without shifting the other draws. The perturbed
//! quantities are the plant's mass and each principal inertia (the controller keeps the nominal model,
//! as `montecarlo` pins it), the force and torque disturbance channels as a whole, and every white-noise
//! level of the sensors (the position filter keeps assuming the nominal fix noise); each perturbed member
//! also has its own `sim.seed` (random disturbances, sensor noise). Members run in parallel on rayon's
//! pool, each stopping at its next checkpoint once `cancelled` says the request was superseded.

use glam::DVec3;
use rayon::prelude::*;

use crate::analysis::montecarlo::pin_model;
use crate::estimator::EstimatorKind;
use crate::metrics::Metrics;
use crate::scenario::{Scenario, ScenarioError};
use crate::sim::{Simulation, Trace};
use crate::support::rng::SplitMix64;
use crate::world::disturbance::DisturbanceParams;

/// Steps between two checks for a newer request.
const CHECKPOINT_STEPS: usize = 4000;
/// Sampling period of a prediction's trace (s): enough for a path and for plots.
pub const PREDICTION_PERIOD: f64 = 0.02;
/// The largest spread of any quantity: a mass or an inertia must stay positive.
pub const MAX_SPREAD: f64 = 0.9;

/// One predicted run: its metrics and its trace at [`PREDICTION_PERIOD`].
#[derive(Clone, Debug)]
pub struct Prediction {
    pub metrics: Metrics,
    pub trace: Trace,
}

/// The whole run of `scenario`, kept at [`PREDICTION_PERIOD`]; None once `cancelled()` turns true at a
/// checkpoint.
pub fn predict(scenario: &Scenario, cancelled: &(dyn Fn() -> bool + Sync)) -> Option<Prediction> {
    let mut sim = Simulation::new(scenario);
    let decimation = ((PREDICTION_PERIOD / scenario.sim.dt).round() as usize).max(1);
    let mut trace = Trace::new(decimation, sim.total_steps());
    loop {
        let until = (sim.steps_done() + CHECKPOINT_STEPS) as f64 * sim.dt();
        let running = sim.run_until(until, &mut trace);
        if cancelled() {
            return None;
        }
        if !running {
            break;
        }
    }
    Some(Prediction { metrics: sim.metrics(), trace })
}

/// The relative spread of each perturbed quantity (0.1: ±10 %, uniform).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spreads {
    pub mass: f64,
    pub inertia: f64,
    pub force_disturbance: f64,
    pub torque_disturbance: f64,
    pub sensor_noise: f64,
}

impl Default for Spreads {
    fn default() -> Self {
        Self { mass: 0.1, inertia: 0.2, force_disturbance: 0.5, torque_disturbance: 0.5, sensor_noise: 0.5 }
    }
}

/// What a band is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandSpec {
    /// Perturbed members beside the nominal run (0: the nominal run alone).
    pub members: usize,
    pub seed: u64,
    pub spreads: Spreads,
}

impl Default for BandSpec {
    fn default() -> Self {
        Self { members: 8, seed: 1, spreads: Spreads::default() }
    }
}

/// The largest band the app offers.
pub const MAX_MEMBERS: usize = 32;

/// `d` with every term scaled by `k`: sinusoids, constant, gusts and the random part's deviation.
fn scaled(d: &DisturbanceParams, k: f64) -> DisturbanceParams {
    let mut d = d.clone();
    d.amplitude *= k;
    d.constant *= k;
    d.random.std *= k;
    d.sinusoids.iter_mut().for_each(|s| s.amplitude *= k);
    d.gusts.iter_mut().for_each(|g| g.value *= k);
    d
}

impl BandSpec {
    /// Checks the spec's numbers, naming the key and its allowed range.
    pub fn validate(&self) -> Result<(), String> {
        if self.members > MAX_MEMBERS {
            return Err(format!("band members = {}: allowed 0 to {MAX_MEMBERS}", self.members));
        }
        let s = &self.spreads;
        for (name, v) in [
            ("mass", s.mass),
            ("inertia", s.inertia),
            ("force_disturbance", s.force_disturbance),
            ("torque_disturbance", s.torque_disturbance),
            ("sensor_noise", s.sensor_noise),
        ] {
            if !(0.0..=MAX_SPREAD).contains(&v) {
                return Err(format!("band spread {name} = {v}: allowed 0 to {MAX_SPREAD} (a fraction, 0.1 = ±10 %)"));
            }
        }
        Ok(())
    }

    /// The scenario member `index` flies: `nominal` itself for 0, else the perturbed vehicle and world of
    /// the module's contract.
    pub fn member(&self, nominal: &Scenario, index: usize) -> Result<Scenario, ScenarioError> {
        if index == 0 {
            return Ok(nominal.clone());
        }
        let mut rng = SplitMix64::stream(self.seed, index as u64);
        // Always the same draws in the same order, so that no spread shifts another key's draw.
        let mut factor = |spread: f64| 1.0 + spread * (2.0 * rng.uniform() - 1.0);
        let s = &self.spreads;
        let mut m = pin_model(nominal);
        m.vehicle.params.mass *= factor(s.mass);
        let inertia = DVec3::new(factor(s.inertia), factor(s.inertia), factor(s.inertia));
        m.vehicle.params.inertia *= inertia;
        m.disturbance.force = scaled(&nominal.disturbance.force, factor(s.force_disturbance));
        m.disturbance.torque = scaled(&nominal.disturbance.torque, factor(s.torque_disturbance));
        let noise = factor(s.sensor_noise);
        if nominal.estimator.kind == EstimatorKind::Fusion {
            // The filter keeps assuming the nominal sensors' noise, as the controller keeps the nominal
            // model: a noisier member flies a filter tuned for the nominal sensors.
            let (fix, velocity) = nominal.estimator.position.assumed_sigma(nominal.sensors.fix_sigma());
            m.estimator.position.fix_noise = Some(fix);
            m.estimator.position.velocity_noise = Some(velocity);
        }
        let sensors = &mut m.sensors;
        sensors.gyro.noise_density *= noise;
        sensors.accel.noise_density *= noise;
        sensors.position.noise *= noise;
        sensors.velocity.noise *= noise;
        sensors.heading.noise *= noise;
        m.sim.seed = rng.next_u64() >> 12;
        m.validate(&format!("robustness band member {index}"))?;
        Ok(m)
    }
}

/// A predicted band: member 0 is the nominal run.
#[derive(Clone, Debug)]
pub struct Band {
    pub members: Vec<Prediction>,
}

impl Band {
    /// How many members diverged, and the earliest divergence time.
    pub fn diverged(&self) -> (usize, Option<f64>) {
        diverged(self.members.iter().map(|m| &m.metrics))
    }
}

/// How many of `runs` diverged, and the earliest divergence time.
pub fn diverged<'a>(runs: impl IntoIterator<Item = &'a Metrics>) -> (usize, Option<f64>) {
    runs.into_iter()
        .filter_map(|m| m.divergence_time_s)
        .fold((0, None), |(n, first), t| (n + 1, Some(first.map_or(t, |f: f64| f.min(t)))))
}

/// The band of `spec` around `nominal`: the nominal run and the perturbed members all at once on rayon's
/// pool, `on_nominal` called with the nominal run as soon as it is done (the app shows it first); None
/// once superseded. An invalid spec still flies the nominal run, then is the error.
pub fn predict_band(
    nominal: &Scenario,
    spec: &BandSpec,
    cancelled: &(dyn Fn() -> bool + Sync),
    on_nominal: &(dyn Fn(&Prediction) + Sync),
) -> Option<Result<Band, String>> {
    let first = || {
        let p = predict(nominal, cancelled)?;
        on_nominal(&p);
        Some(p)
    };
    let scenarios = spec
        .validate()
        .and_then(|()| (1..=spec.members).map(|i| spec.member(nominal, i).map_err(|e| e.to_string())).collect());
    let scenarios: Vec<Scenario> = match scenarios {
        Ok(s) => s,
        Err(e) => {
            first()?;
            return Some(Err(e));
        }
    };
    let (first, rest) =
        rayon::join(first, || scenarios.par_iter().map(|s| predict(s, cancelled)).collect::<Option<Vec<_>>>());
    let mut members = vec![first?];
    members.extend(rest?);
    Some(Ok(Band { members }))
}
