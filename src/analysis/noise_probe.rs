//! The quiet hover: what the sensors' noise makes of a controller's command. The scenario's vehicle, sensors,
//! estimator and controller hover at their start for [`PROBE_SECONDS`], with no disturbance, wind, fault or
//! test signal, so that whatever moves the command is noise (and the estimator's biases settling). Over the
//! last [`PROBE_WINDOW`] seconds it measures, per loop axis:
//!
//! - the command's noise: σ of the commanded angular acceleration u_{2..4}/I (rad/s², roll, pitch, yaw) and
//!   of the commanded vertical acceleration u_1/m (m/s²), each about its trend (a centred moving average
//!   over [`TREND_SECONDS`]);
//! - the sliding variables' σ (position s_x, s_y, s_z and attitude s_φ, s_θ, s_ψ), which a boundary layer
//!   must hold inside it for the law to stay linear in noise;
//! - the share of steps whose rotor speeds were not realisable.
//!
//! A linear model of every path the noise takes (the estimator's filters, the observers, the command filter's
//! derivatives that turn noise on the x/y command into torque) would be a second copy of the controller; the
//! probe flies the one the run flies.

use glam::DVec3;

use crate::scenario::Scenario;
use crate::sim::{Simulation, Trace};
use crate::world::trajectory::TrajectoryKind;

/// How long the probe hovers (s).
pub const PROBE_SECONDS: f64 = 3.0;
/// The window measured at its end (s): the first second lets the estimator's biases settle.
pub const PROBE_WINDOW: f64 = 2.0;
/// The length of the centred moving average taken as a signal's trend (s): noise is what varies faster
/// (above about 4 Hz); the slow drift of an estimator whose biases still settle is not noise.
pub const TREND_SECONDS: f64 = 0.25;

/// What the noise made of the command in the quiet hover.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseProbe {
    /// σ of the commanded angular acceleration (rad/s², roll, pitch, yaw).
    pub attitude_command: DVec3,
    /// σ of the commanded vertical acceleration (m/s²).
    pub thrust_command: f64,
    /// σ of the position and attitude sliding variables (m/s, rad/s).
    pub position_surface: DVec3,
    pub attitude_surface: DVec3,
    /// The share of the window's steps with unrealisable rotor speeds.
    pub saturated: f64,
    /// The probe diverged.
    pub diverged: bool,
}

/// `scenario` as the quiet hover: its vehicle and start, sensors, estimator and controller; no
/// disturbance, wind, fault or test signal; hovering where it starts.
pub fn quiet(scenario: &Scenario) -> Scenario {
    let mut s = scenario.clone();
    s.sim.duration = PROBE_SECONDS;
    s.trajectory.kind = TrajectoryKind::Hover;
    s.trajectory.center = s.vehicle.initial_position;
    s.trajectory.yaw_amplitude = 0.0;
    s.trajectory.yaw_offset = s.vehicle.initial_attitude.z;
    s.trajectory.test = Default::default();
    // A channel's default is no disturbance at all (the scenario's defaults are the paper's).
    s.disturbance.force = Default::default();
    s.disturbance.torque = Default::default();
    s.wind = Default::default();
    s.faults = Default::default();
    s
}

/// Flies `scenario`'s quiet hover and measures what its noise made of the command.
pub fn probe(scenario: &Scenario) -> NoiseProbe {
    let s = quiet(scenario);
    let mut trace = Trace::new(1, s.sim.steps() + 1);
    let metrics = Simulation::new(&s).run(&mut trace);
    let from = PROBE_SECONDS - PROBE_WINDOW;
    let window: Vec<_> = trace.records.iter().filter(|r| r.t >= from - 1e-9).collect();
    let (model, n) = (s.model_params(), window.len().max(1) as f64);
    let half = ((TREND_SECONDS / s.sim.dt / 2.0).round() as usize).max(1);
    let sigma = |value: &dyn Fn(&crate::sim::StepRecord) -> DVec3| {
        let x: Vec<DVec3> = window.iter().map(|r| value(r)).collect();
        // Prefix sums for the centred moving average (the trend), taken over what the window holds.
        let mut sums = vec![DVec3::ZERO; x.len() + 1];
        for (i, v) in x.iter().enumerate() {
            sums[i + 1] = sums[i] + *v;
        }
        let var = (0..x.len())
            .map(|i| {
                let (lo, hi) = (i.saturating_sub(half), (i + half + 1).min(x.len()));
                let trend = (sums[hi] - sums[lo]) / (hi - lo) as f64;
                (x[i] - trend).powf(2.0)
            })
            .fold(DVec3::ZERO, |a, v| a + v)
            / n;
        var.powf(0.5)
    };
    let command = |r: &crate::sim::StepRecord| {
        let u = r.control.u;
        DVec3::new(u[1], u[2], u[3]) / model.inertia
    };
    NoiseProbe {
        attitude_command: sigma(&command),
        thrust_command: sigma(&|r| DVec3::splat(r.control.u[0] / model.mass)).x,
        position_surface: sigma(&|r| r.control.position_surface),
        attitude_surface: sigma(&|r| r.control.attitude_surface),
        saturated: window.iter().filter(|r| r.unrealisable).count() as f64 / n,
        diverged: metrics.diverged,
    }
}
