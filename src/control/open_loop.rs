//! The open-loop controller `none`: a constant thrust and zero torques, so that a scenario can exercise
//! the plant alone (free fall, a tumble, the flight of a thrown vehicle).
//!
//! u1 = r · m̂ ĝ with r = `controller.open_loop_thrust` (1 holds the model's weight), u2 = u3 = u4 = 0.

use super::{ControlOutput, Controller, ControllerKind, ControllerParams};
use crate::control::observer::ObserverReport;
use crate::model::VehicleParams;
use crate::sim::measurement::Measurement;
use crate::world::trajectory::Reference;

/// A constant command.
pub struct OpenLoop {
    thrust: f64,
}

impl OpenLoop {
    /// The open-loop controller of `params` for the `model` vehicle.
    pub fn new(params: &ControllerParams, model: &VehicleParams) -> Self {
        Self { thrust: params.open_loop_thrust * model.mass * model.gravity }
    }
}

impl Controller for OpenLoop {
    fn kind(&self) -> Option<ControllerKind> {
        Some(ControllerKind::None)
    }

    fn command_into(&mut self, _measured: &Measurement, _reference: &Reference, out: &mut ControlOutput) {
        *out = ControlOutput { u: [self.thrust, 0.0, 0.0, 0.0], ..ControlOutput::default() };
    }

    fn observe(&mut self, _h: f64, _measured: &Measurement, _applied: [f64; 4], _clamped: bool) {}

    fn observer_reports(&self) -> Vec<ObserverReport> {
        Vec::new()
    }
}
