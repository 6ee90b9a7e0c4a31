//! A run's control steps as an exported controller must see them: every measurement, reference and
//! command that crossed the [`Controller`] door, and what acted over each period — recorded by wrapping
//! the built-in controller in the very run (`Simulation::with_wrapped`), so that nothing is flown twice.
//!
//! `replay.csv` holds one header line and one row per control step; the first row (event 0) is the
//! measurement the controller was started on. Numbers are written in Rust's shortest round-trip form, so
//! that `strtod` reads back the same doubles.

use std::sync::{Arc, Mutex};

use crate::control::observer::ObserverReport;
use crate::control::{ControlOutput, Controller, ControllerKind};
use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::Simulation;
use crate::sim::measurement::Measurement;
use crate::world::trajectory::Reference;

/// The columns of `replay.csv`, in order (the exported `check` reads them by position).
pub const COLUMNS: [&str; 45] = [
    "event",
    "t",
    "px",
    "py",
    "pz",
    "vx",
    "vy",
    "vz",
    "roll",
    "pitch",
    "yaw",
    "p",
    "q",
    "r",
    "reset_count",
    "reset_px",
    "reset_py",
    "reset_pz",
    "reset_vx",
    "reset_vy",
    "reset_vz",
    "ref_px",
    "ref_py",
    "ref_pz",
    "ref_vx",
    "ref_vy",
    "ref_vz",
    "ref_ax",
    "ref_ay",
    "ref_az",
    "ref_yaw",
    "ref_yaw_rate",
    "ref_yaw_accel",
    "ref_has_tilt",
    "ref_tilt_roll",
    "ref_tilt_pitch",
    "u1",
    "u2",
    "u3",
    "u4",
    "applied_u1",
    "applied_u2",
    "applied_u3",
    "applied_u4",
    "clamped",
];

/// How many of the [`COLUMNS`] a measurement fills (event and time included); the reference, the command
/// and what acted follow.
const MEASUREMENT_COLUMNS: usize = 21;

/// One control step at the door.
#[derive(Clone, Copy, Debug)]
pub struct Step {
    pub measurement: Measurement,
    pub reference: Reference,
    /// The command the controller made.
    pub command: [f64; 4],
    /// What acted over the period the step began, and whether the rotors clipped it.
    pub applied: [f64; 4],
    pub clamped: bool,
}

/// The recorded run: the initial measurement and the steps.
#[derive(Clone, Debug)]
pub struct Replay {
    pub initial: Measurement,
    pub steps: Vec<Step>,
}

/// A controller that hands every call to `inner` and keeps what crossed.
struct Recorder {
    inner: Box<dyn Controller>,
    steps: Arc<Mutex<Vec<Step>>>,
    pending: Option<Step>,
}

impl Controller for Recorder {
    fn kind(&self) -> Option<ControllerKind> {
        self.inner.kind()
    }
    fn name(&self) -> String {
        self.inner.name()
    }
    fn command_into(&mut self, measured: &Measurement, reference: &Reference, out: &mut ControlOutput) {
        self.inner.command_into(measured, reference, out);
        self.pending = Some(Step {
            measurement: *measured,
            reference: *reference,
            command: out.u,
            applied: [0.0; 4],
            clamped: false,
        });
    }
    fn observe(&mut self, h: f64, measured: &Measurement, applied: [f64; 4], clamped: bool) {
        if let Some(mut step) = self.pending.take() {
            step.applied = applied;
            step.clamped = clamped;
            self.steps.lock().expect("the recorder's steps").push(step);
        }
        self.inner.observe(h, measured, applied, clamped);
    }
    fn observer_reports(&self) -> Vec<ObserverReport> {
        self.inner.observer_reports()
    }
    fn failure(&self) -> Option<String> {
        self.inner.failure()
    }
    fn parameters(&self) -> Vec<(String, f64)> {
        self.inner.parameters()
    }
}

/// Flies `scenario` with its built-in `kind` and keeps every control step, with the run's metrics.
pub fn record(scenario: &Scenario, kind: ControllerKind) -> (Replay, Metrics) {
    let steps = Arc::new(Mutex::new(Vec::new()));
    let mut initial = None;
    let metrics = Simulation::with_wrapped(scenario, kind, |start, inner| {
        initial = Some(*start);
        Box::new(Recorder { inner, steps: Arc::clone(&steps), pending: None })
    })
    .run(&mut ());
    let steps = std::mem::take(&mut *steps.lock().expect("the recorder's steps"));
    (Replay { initial: initial.expect("the run starts its controller"), steps }, metrics)
}

impl Replay {
    /// `replay.csv`'s text.
    pub fn csv(&self) -> String {
        let mut text = COLUMNS.join(",");
        text.push('\n');
        let mut row = |event: u8, m: &Measurement, rest: &[f64]| {
            let r = m.resets();
            let mut values = vec![event as f64, m.time()];
            for v in [m.position(), m.velocity(), m.attitude(), m.body_rate()] {
                values.extend(v.to_array());
            }
            values.push(r.count as f64);
            values.extend(r.position.to_array());
            values.extend(r.velocity.to_array());
            values.extend_from_slice(rest);
            debug_assert_eq!(values.len(), COLUMNS.len(), "a replay row fills every column");
            let cells: Vec<String> = values.iter().map(|v| format!("{v:?}")).collect();
            text.push_str(&cells.join(","));
            text.push('\n');
        };
        row(0, &self.initial, &[0.0; COLUMNS.len() - MEASUREMENT_COLUMNS]);
        for s in &self.steps {
            let r = &s.reference;
            let tilt = r.tilt.unwrap_or_default();
            let mut rest = Vec::with_capacity(COLUMNS.len() - MEASUREMENT_COLUMNS);
            for v in [r.position, r.velocity, r.acceleration] {
                rest.extend(v.to_array());
            }
            rest.extend([r.yaw, r.yaw_rate, r.yaw_acceleration, f64::from(u8::from(r.tilt.is_some())), tilt.x, tilt.y]);
            rest.extend(s.command);
            rest.extend(s.applied);
            rest.push(f64::from(u8::from(s.clamped)));
            row(1, &s.measurement, &rest);
        }
        text
    }
}
