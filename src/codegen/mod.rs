//! A scenario's controller as code for a flight computer (`quadsim export --lang c|rust`), with the proof
//! that it is the controller quadsim flew: a replay of the run's control steps and a check program that
//! feeds them through the exported code and prints the largest difference from quadsim's own commands.
//!
//! Contract: the exported code has one `init` (the measurement at start) and one `step` per control period
//! (the measurement, the reference, and what acted over the period that ended), allocates nothing, and
//! performs quadsim's operations in quadsim's order with quadsim's constants (taken from the built-in
//! controller's own parts, [`Wiring::of`]), so that on the replay it agrees with quadsim to rounding. The
//! cascade's kinds (smc-ieso, smc-eso, smc, pid, pid-eso) have a generator; the others are refused, by name.

mod c;
pub mod replay;
mod rust;

use anyhow::{Result, bail};
use glam::DVec3;

use crate::control::command_filter::{CommandFilter, FilterCoefficients};
use crate::control::observer::EsoCoefficients;
use crate::control::{
    ControllerKind, ControllerParams, Law, Loop, LoopLaw, Pid, SlidingMode, Switching, VelocitySource, XyObserverInput,
};
use crate::control::{attitude_observer, position_observer};
use crate::metrics::Metrics;
use crate::model::VehicleParams;
use crate::scenario::Scenario;
use crate::sim::measurement::Measurement;

crate::named_enum! {
    /// The languages `quadsim export --lang` writes.
    pub enum Language {
        /// C99, compiled by any C compiler (`cc -std=c99 -ffp-contract=off … -lm`).
        C => "c",
        /// A `no_std` Rust crate with no dependencies.
        Rust => "rust",
    }
}

/// One loop's law as the built-in controller holds it: c, k_s, sw, Φ of a sliding-mode law (zero for a
/// PID), kp, ki, kd of a PID (zero for a sliding-mode law).
#[derive(Clone, Copy, Debug)]
pub struct LawGains {
    pub c: DVec3,
    pub k_s: DVec3,
    pub switching: Switching,
    pub boundary_layer: f64,
    pub kp: DVec3,
    pub ki: DVec3,
    pub kd: DVec3,
}

/// Everything an exported cascade is made of, read off the parts the built-in controller is built from.
#[derive(Clone, Debug)]
pub struct Wiring {
    pub params: ControllerParams,
    pub model: VehicleParams,
    /// The control period (s).
    pub h: f64,
    /// The roll and pitch command limit (rad).
    pub max_tilt: f64,
    /// Sliding-mode laws (else PID).
    pub sliding: bool,
    /// The laws use the observers' rates (`controller.velocity_source = "observer"`, with observers).
    pub velocity_from_observer: bool,
    /// The x/y observers take the commanded u_v (`controller.xy_observer_input = "commanded"`).
    pub xy_input_commanded: bool,
    pub position: LawGains,
    pub attitude: LawGains,
    /// The position and attitude observers' updates with their innovation gains (k m, k).
    pub observers: Option<((EsoCoefficients, DVec3), (EsoCoefficients, DVec3))>,
    pub filter: FilterCoefficients,
}

/// A double as a C or Rust literal that reads back to the same value (Rust's shortest round-trip form).
fn literal(v: f64) -> Result<String> {
    if !v.is_finite() {
        bail!("a constant of the controller is {v}, which the exported code cannot hold");
    }
    Ok(format!("{v:?}"))
}

/// How much of the run a replay holds unless told (s): 10 000 control steps at 1 kHz, a few MB.
pub const REPLAY_SECONDS: f64 = 10.0;

/// The kinds with a code generator.
pub fn exportable(kind: ControllerKind) -> bool {
    matches!(kind.design().0, Law::SlidingMode | Law::Pid)
}

/// The names of the kinds with a code generator, for messages.
pub fn exportable_names() -> String {
    let names: Vec<&str> = ControllerKind::ALL.iter().filter(|k| exportable(**k)).map(|k| k.name()).collect();
    names.join(", ")
}

impl Wiring {
    /// The wiring of `scenario`'s controller flown as `kind`; an error for a kind without a generator.
    pub fn of(scenario: &Scenario, kind: ControllerKind) -> Result<Self> {
        if !exportable(kind) {
            bail!(
                "--controller {kind}: quadsim has no code generator for it; the kinds it exports are {}",
                exportable_names()
            );
        }
        let mut params = scenario.controller;
        params.kind = kind;
        let model = scenario.model_params();
        let h = scenario.sim.control_period();
        let sliding = kind.is_sliding_mode();
        let law = |which: Loop| {
            let zero = DVec3::ZERO;
            if sliding {
                let (c, k_s, switching, boundary_layer) = SlidingMode::new(&params, which).parts();
                LawGains { c, k_s, switching, boundary_layer, kp: zero, ki: zero, kd: zero }
            } else {
                let (kp, ki, kd) = Pid::new(&params, which).gains();
                LawGains { c: zero, k_s: zero, switching: Switching::Sign, boundary_layer: 0.0, kp, ki, kd }
            }
        };
        // The observers' constants do not depend on the state they start from.
        let start = Measurement::new(0.0, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        let observers = kind.has_observer().then(|| {
            let (p, _) = position_observer(&params, &model, h, &start);
            let (a, _) = attitude_observer(&params, h, &start);
            ((p.eso.coefficients(), p.innovation_gain), (a.eso.coefficients(), a.innovation_gain))
        });
        Ok(Self {
            params,
            model,
            h,
            max_tilt: params.max_tilt_deg.to_radians(),
            sliding,
            velocity_from_observer: params.velocity_source == VelocitySource::Observer && observers.is_some(),
            xy_input_commanded: params.xy_observer_input == XyObserverInput::Commanded,
            position: law(Loop::Position),
            attitude: law(Loop::Attitude),
            observers,
            filter: CommandFilter::new(&params.command_filter, params.command_derivatives, h).coefficients(),
        })
    }
}

/// An export: its files (name, content), and the metrics of the run its replay is of.
pub struct Export {
    pub files: Vec<(String, Vec<u8>)>,
    pub metrics: Metrics,
    pub steps: usize,
}

/// `scenario`'s controller flown as `kind`, in `language`, with the replay of the scenario's run (its
/// first `replay_seconds`, or all of it) and the check program; `origin` says where it came from.
pub fn export(
    scenario: &Scenario,
    kind: ControllerKind,
    language: Language,
    replay_seconds: Option<f64>,
    origin: &str,
) -> Result<Export> {
    let wiring = Wiring::of(scenario, kind)?;
    let sources = match language {
        Language::C => c::files(&wiring, origin)?,
        Language::Rust => rust::files(&wiring, origin)?,
    };
    let mut flown = scenario.clone();
    if let Some(s) = replay_seconds {
        flown.sim.duration = flown.sim.duration.min(s);
    }
    let (replay, metrics) = replay::record(&flown, kind);
    let mut files: Vec<(String, Vec<u8>)> = sources.into_iter().map(|(n, t)| (n, t.into_bytes())).collect();
    files.push(("replay.csv".into(), replay.csv().into_bytes()));
    Ok(Export { files, metrics, steps: replay.steps.len() })
}
