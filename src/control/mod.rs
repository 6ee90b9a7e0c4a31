//! The hierarchical controllers of Section 3 and their baselines, behind one trait.
//!
//! Every controller is the same cascade (Figure 2): a position loop that produces the virtual control
//! u_v, the thrust u1 and the attitude commands φ_d, θ_d (eqs. 14, 37–38), a command filter for their
//! derivatives, and an attitude loop that produces u2..u4 (eq. 51). The kinds differ in the law of each loop
//! (sliding mode or PID) and in what the extended state observers contribute. Beside them, the geometric
//! controller on SE(3) (`geometric`), which has no Euler-angle loop at all, and PX4's cascade (`px4`).

mod cascade;
pub mod command_filter;
pub mod geometric;
pub mod law;
pub mod observer;
mod open_loop;
mod params;
pub mod plugins;
pub mod px4;
pub mod switching;

pub use cascade::{Cascade, wired_observer_gains};
pub(crate) use cascade::{attitude_observer, position_observer};
pub use command_filter::{CommandDerivatives, CommandFilter, CommandFilterParams};
pub use law::{Loop, LoopLaw, Pid, SlidingMode};
pub use open_loop::OpenLoop;
pub use params::{
    ControllerKind, ControllerParams, Law, LoopGains, ObserverFeed, Observers, PidLoopGains, PidParams, Se3Gains,
    VelocitySource, XyObserverInput,
};
pub use switching::Switching;

use glam::DVec3;

use crate::control::observer::ObserverReport;
use crate::model::VehicleParams;
use crate::sim::measurement::Measurement;
use crate::world::trajectory::Reference;

/// What an extended state observer loop contributes at one control step (three axes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    /// Estimated output ŷ: position (m) or Euler angles (rad).
    pub value: DVec3,
    /// Estimated rate: velocity (m/s) or Euler-angle rates (rad/s).
    pub rate: DVec3,
    /// Raw disturbance estimate d̂: force (N) or attitude disturbance (rad/s²).
    pub disturbance: DVec3,
    /// Innovation e_o = y − ŷ.
    pub innovation: DVec3,
    /// What the law cancels: d̂ + k m e_o (N) or D̂ + k e_o (rad/s²); d̂ itself when k = 0.
    pub compensated_disturbance: DVec3,
}

/// A control command and everything that went into it, for logging and plots.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutput {
    /// Commanded thrust u1 (N) and torques u2..u4 (N·m).
    pub u: [f64; 4],
    /// Virtual control u_v (m/s²).
    pub virtual_control: DVec3,
    /// Attitude command (φ_d, θ_d, ψ_d) after the tilt limit (rad).
    pub attitude_desired: DVec3,
    /// Its rate (rad/s): command-filter estimates for φ, θ; analytic for ψ.
    pub attitude_rate_desired: DVec3,
    /// Its acceleration (rad/s²).
    pub attitude_accel_desired: DVec3,
    /// Position sliding surface s = c e + ė (m/s); zero for PID.
    pub position_surface: DVec3,
    /// Attitude sliding surface s = c e + ė (rad/s); zero for PID.
    pub attitude_surface: DVec3,
    /// Position-loop observer (None without observer).
    pub position_estimate: Option<Estimate>,
    /// Attitude-loop observer (None without observer).
    pub attitude_estimate: Option<Estimate>,
    /// The roll or pitch command hit the tilt limit.
    pub tilt_limited: bool,
}

/// A flight controller: measurement and reference in, thrust and torques out — the door through which
/// quadsim's own laws and a user's fly the same loop ([`crate::Simulation::with_plugin`]).
///
/// What it sees: the [`Measurement`] at the control step's time (position, velocity, ZYX Euler angles and
/// body rates as the estimator believes them, or the truth through ideal sensors; SI units, radians), and the
/// [`Reference`] at that time (position, velocity, acceleration and the yaw with its rates). Never the
/// plant's state. What it returns: [`ControlOutput::u`], the thrust u1 (N, along body z) and the body
/// torques u2..u4 (N·m); the other fields are diagnostics the recording shows (zero when left default).
/// What happens to the command is the scenario's: the control latency, the rotors' allocation and limits,
/// the motors' lag.
///
/// The simulation calls [`Controller::command_into`] every control period (`sim.control_dt`) at t_k, then
/// [`Controller::observe`] with the thrust and torques in effect over the period and whether the rotors
/// could not give what was asked, so that observers, filters and integrators advance from (y_k, u_k).
pub trait Controller: Send {
    /// Which built-in controller this is, for the menus and the loop models; None for a plug-in.
    fn kind(&self) -> Option<ControllerKind> {
        None
    }

    /// The controller's name, as the metrics, tables and recordings show it.
    fn name(&self) -> String {
        self.kind().map_or_else(|| "plug-in".to_string(), |k| k.name().to_string())
    }

    /// The command for `measured` (taken at its sample time) and the reference at that time.
    fn command(&mut self, measured: &Measurement, reference: &Reference) -> ControlOutput {
        let mut out = ControlOutput::default();
        self.command_into(measured, reference, &mut out);
        out
    }

    /// [`Controller::command`] written into `out`: the loop keeps its output in the step's record, and a
    /// returned value of this size (≈ 450 B) would be copied there every step.
    fn command_into(&mut self, measured: &Measurement, reference: &Reference, out: &mut ControlOutput);

    /// Advances observers, filters and integrators over one control period `h` (s), given the measurement
    /// at the start of the period, the thrust and torques `applied` over it, and whether the rotors
    /// `clamped` the command in effect (it asked for more than they give). Nothing, for a controller
    /// without state.
    fn observe(&mut self, h: f64, measured: &Measurement, applied: [f64; 4], clamped: bool) {
        let _ = (h, measured, applied, clamped);
    }

    /// Stability of each observer as wired (empty without observers: the metrics of observers are then
    /// n/a).
    fn observer_reports(&self) -> Vec<ObserverReport> {
        Vec::new()
    }

    /// Why the controller could not command, when it could not (a plug-in's own error, say a Python
    /// exception with its traceback); the loop ends the run with this as its cause when the command is
    /// not a number.
    fn failure(&self) -> Option<String> {
        None
    }

    /// Its tunable parameters by name, as a person reads them (empty unless the controller lists them).
    fn parameters(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
}

/// The controller `params.kind` names, believing the vehicle is `model` with the rotors `rotors` (what a
/// controller in normalised units, `px4`, scales its commands by), run every `control_dt` seconds and
/// started on the `initial` measurement: the cascade with the kind's law (the one place a law is chosen).
pub fn build(
    params: &ControllerParams,
    model: &VehicleParams,
    rotors: &crate::model::RotorParams,
    control_dt: f64,
    initial: &Measurement,
) -> Box<dyn Controller> {
    match params.kind.design().0 {
        Law::SlidingMode => Box::new(Cascade::<SlidingMode>::new(params, model, control_dt, initial)),
        Law::Pid => Box::new(Cascade::<Pid>::new(params, model, control_dt, initial)),
        Law::Geometric => Box::new(geometric::Se3::new(params, model, control_dt, initial)),
        Law::Px4 => Box::new(px4::Px4::new(params, model, rotors, control_dt)),
        Law::OpenLoop => Box::new(OpenLoop::new(params, model)),
    }
}
