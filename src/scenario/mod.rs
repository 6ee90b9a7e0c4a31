//! Scenarios: one TOML file describes a whole experiment: simulation settings, the vehicle, the
//! controller's model of it, the reference, the disturbances, the controller and the metric window.
//! Every key has a default, and the defaults are the paper's Section 4 experiment.

mod diff;
mod merge;
mod overrides;
pub mod preset;
pub mod shipped;
mod validate;

use std::path::Path;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::control::ControllerParams;
use crate::estimator::EstimatorParams;
use crate::model::ground::GroundParams;
use crate::model::{Actuation, DragParams, Frame, RotorParams, VehicleParams};
use crate::sensors::SensorsSection;
use crate::support::check::{BIG, Checker, Limit, Range, is_whole};
use crate::world::disturbance::DisturbanceParams;
use crate::world::fault::FaultsSection;
use crate::world::trajectory::TrajectoryParams;
use crate::world::wind::WindParams;

pub use diff::{Difference, describe, differences};
pub use merge::{defaults, keys, suggest};
pub use overrides::{Setting, current_value, lookup, parse_value, split_index};
pub use validate::{Problem, checks};

/// Integration and stopping settings (`[sim]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Simulated time (s).
    pub duration: f64,
    /// Integration step of RK4 (s).
    pub dt: f64,
    /// Controller period (s); an integer multiple of `dt`. Defaults to `dt`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_dt: Option<f64>,
    /// Seed of every random element (random disturbances, turbulence, sensor noise).
    pub seed: u64,
    /// Time from sampling the sensors to applying the command computed from them (s), a whole multiple of
    /// `dt`: the flight computer's own delay. The observers are fed the command in effect.
    pub control_latency: f64,
    /// When a run counts as diverged.
    pub divergence: DivergenceParams,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            duration: 60.0,
            dt: 0.001,
            control_dt: None,
            seed: 0,
            control_latency: 0.0,
            divergence: DivergenceParams::default(),
        }
    }
}

impl SimParams {
    pub const DURATION: Limit = Limit::new(Range::positive(86_400.0), "s");
    pub const DT: Limit = Limit::new(Range::closed(1e-6, 0.1), "s");
    pub const MAX_POSITION_ERROR: Limit = Limit::new(Range::positive(BIG), "m");
    pub const MAX_TILT_DEG: Limit = Limit::new(Range::positive(180.0), "deg");
    pub const MAX_BODY_RATE: Limit = Limit::new(Range::positive(BIG), "rad/s");

    /// Number of integration steps.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }

    /// Integration steps per control update.
    pub fn control_every(&self) -> usize {
        self.control_dt.map_or(1, |c| (c / self.dt).round().max(1.0) as usize)
    }

    /// The control period h (s) as flown: a whole number of integration steps, `sim.control_dt` rounded to
    /// one.
    pub fn control_period(&self) -> f64 {
        self.control_every() as f64 * self.dt
    }

    /// The ranges of `sim.*`: the step, the control period a whole number of steps, the latency a whole
    /// number of control periods.
    pub fn check(&self, c: &mut Checker) {
        c.limit("sim.duration", self.duration, Self::DURATION);
        c.limit("sim.dt", self.dt, Self::DT);
        if let Some(control_dt) = self.control_dt {
            c.depending_on("sim.dt", |c| {
                c.num("sim.control_dt", control_dt, Range::closed(self.dt, 1.0), "s");
                if !is_whole(control_dt / self.dt) {
                    c.fail(
                        "sim.control_dt",
                        format!("sim.control_dt = {control_dt} s must be a whole multiple of sim.dt = {} s", self.dt),
                    );
                }
            });
        }
        if self.duration.is_finite() && self.dt > 0.0 && self.duration / self.dt > 5e8 {
            c.depending_on("sim.dt", |c| {
                c.fail(
                    "sim.duration",
                    format!("sim.duration / sim.dt = {:.3e} steps: at most 5e8 allowed", self.duration / self.dt),
                )
            });
        }
        let div = &self.divergence;
        c.limit("sim.divergence.max_position_error", div.max_position_error, Self::MAX_POSITION_ERROR);
        c.limit("sim.divergence.max_tilt_deg", div.max_tilt_deg, Self::MAX_TILT_DEG);
        c.limit("sim.divergence.max_body_rate", div.max_body_rate, Self::MAX_BODY_RATE);
        c.delay("sim.control_latency", self.control_latency, self.dt, self.duration);
        // A command takes effect at a control step, where the observers expect the command in effect.
        let control_dt = self.control_period();
        if self.control_every() > 1 && !is_whole(self.control_latency / control_dt) {
            c.depending_on("sim.control_dt", |c| {
                c.fail(
                    "sim.control_latency",
                    format!(
                        "sim.control_latency = {} s must be a whole multiple of the control period sim.control_dt = \
                         {control_dt} s",
                        self.control_latency
                    ),
                )
            });
        }
    }
}

/// Thresholds past which a run is stopped as diverged (`[sim.divergence]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DivergenceParams {
    /// Largest tolerated distance from the reference (m).
    pub max_position_error: f64,
    /// Largest tolerated tilt, the angle of the body z axis from the vertical (deg); 180, the default, never
    /// stops a run (the plant's quaternion has no singularity; the Euler-angle controllers' own singularity
    /// at ±90° pitch is named when a run fails near it).
    pub max_tilt_deg: f64,
    /// Largest tolerated body rate component (rad/s).
    pub max_body_rate: f64,
}

impl Default for DivergenceParams {
    fn default() -> Self {
        Self { max_position_error: 100.0, max_tilt_deg: 180.0, max_body_rate: 100.0 }
    }
}

/// The plant (`[vehicle]`): its physical parameters (Table 2, the keys of [`VehicleParams`] written in
/// the table itself), the initial state and the rotor options. Unknown keys are rejected by
/// `merge::unknown_key` (serde cannot deny them beside a flattened struct).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct VehicleSection {
    #[serde(flatten)]
    pub params: VehicleParams,
    /// Initial position (m).
    pub initial_position: DVec3,
    /// Initial velocity (m/s).
    pub initial_velocity: DVec3,
    /// Initial Euler angles (φ, θ, ψ) (rad).
    pub initial_attitude: DVec3,
    /// Initial body rates (p, q, r) (rad/s).
    pub initial_body_rate: DVec3,
    /// The preset of `vehicles/` these values started from (None: quadsim's defaults, the paper's vehicle).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<preset::Preset>,
    /// What the thrust and torques act through: real rotors (the default) or the paper's ideal wrench.
    pub actuation: Actuation,
    /// Rotor speed range, motor lag and coefficient errors.
    pub rotors: RotorParams,
    /// The battery, whose voltage sags with the current drawn and lowers the motors' top speed (off by default).
    pub battery: crate::model::battery::BatteryParams,
    /// Airframe drag on the velocity relative to the air (none by default: then wind moves nothing).
    pub drag: DragParams,
    /// How far the feet of the landing gear reach below the centre of mass (m), for the ground.
    pub leg_length: f64,
}

impl Default for VehicleSection {
    fn default() -> Self {
        Self {
            params: VehicleParams::default(),
            initial_position: DVec3::new(0.0, 0.0, 0.5),
            initial_velocity: DVec3::ZERO,
            initial_attitude: DVec3::ZERO,
            initial_body_rate: DVec3::ZERO,
            preset: None,
            actuation: Actuation::Rotors,
            rotors: RotorParams::default(),
            battery: Default::default(),
            drag: DragParams::default(),
            leg_length: 0.1,
        }
    }
}

impl VehicleSection {
    pub const INITIAL_POSITION: Limit = Limit::new(Range::closed(-BIG, BIG), "m");
    pub const INITIAL_VELOCITY: Limit = Limit::new(Range::closed(-1000.0, 1000.0), "m/s");
    /// The initial roll (the short way round), pitch (clear of the Euler angles' singularity) and yaw.
    pub const INITIAL_ROLL: Limit = Limit::new(Range::closed(-std::f64::consts::PI, std::f64::consts::PI), "rad");
    pub const INITIAL_PITCH: Limit =
        Limit::new(Range::closed(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2), "rad");
    pub const INITIAL_YAW: Limit = Limit::new(Range::closed(-100.0, 100.0), "rad");
    pub const INITIAL_BODY_RATE: Limit = Limit::new(Range::closed(-1000.0, 1000.0), "rad/s");
    pub const LEG_LENGTH: Limit = Limit::new(Range::closed(0.0, 10.0), "m");
    /// A custom rotor hub's x or y (m).
    pub const HUB: Limit = Limit::new(Range::closed(-10.0, 10.0), "m");

    /// The ranges of `vehicle.*` (where it may start on a ground is the scenario's rule).
    pub fn check(&self, c: &mut Checker) {
        ModelSection::from(self.params).check(c, "vehicle");
        c.limit3("vehicle.initial_position", self.initial_position, Self::INITIAL_POSITION);
        c.limit3("vehicle.initial_velocity", self.initial_velocity, Self::INITIAL_VELOCITY);
        let eta = self.initial_attitude;
        c.limit("vehicle.initial_attitude[0]", eta.x, Self::INITIAL_ROLL);
        c.limit("vehicle.initial_attitude[1]", eta.y, Self::INITIAL_PITCH);
        c.limit("vehicle.initial_attitude[2]", eta.z, Self::INITIAL_YAW);
        c.limit3("vehicle.initial_body_rate", self.initial_body_rate, Self::INITIAL_BODY_RATE);
        let layout_keys = ["vehicle.frame", "vehicle.rotor_layout"];
        c.depending_on_all(&layout_keys, |c| self.rotors.check(c, "vehicle.rotors", self.params.rotor_count()));
        c.depending_on("vehicle.frame", |c| self.layout(c));
        self.battery.check(c, "vehicle.battery");
        self.drag.check(c, "vehicle.drag");
        c.limit("vehicle.leg_length", self.leg_length, Self::LEG_LENGTH);
    }

    /// A custom frame's rotors (`vehicle.rotor_layout`): 4 to 8 of them, apart from each other, able to make
    /// the thrust and all three torques. (A layout under a named frame cannot act: a warning.)
    fn layout(&self, c: &mut Checker) {
        let p = &self.params;
        let places = p.rotor_layout.as_slice();
        if p.frame != Frame::Custom {
            return;
        }
        let before = c.problems.len();
        if places.len() < 4 {
            c.fail(
                "vehicle.rotor_layout",
                format!(
                    "vehicle.frame = \"custom\" needs vehicle.rotor_layout with 4 to {} rotors (each \
                     {{ position = [x, y], spin = \"cw\" | \"ccw\" }}); it has {}",
                    crate::model::MAX_ROTORS,
                    places.len()
                ),
            );
            return;
        }
        for (i, place) in places.iter().enumerate() {
            for (k, &x) in place.position.iter().enumerate() {
                c.limit(&format!("vehicle.rotor_layout[{i}].position[{k}]"), x, Self::HUB);
            }
            for (j, other) in places.iter().enumerate().skip(i + 1) {
                let gap = (place.position[0] - other.position[0]).hypot(place.position[1] - other.position[1]);
                if gap < 1e-3 {
                    c.fail(
                        &format!("vehicle.rotor_layout[{j}].position"),
                        format!(
                            "vehicle.rotor_layout[{j}].position = {:?} coincides with vehicle.rotor_layout[{i}] \
                             ({gap:.4} m apart): two rotors cannot share a hub",
                            other.position
                        ),
                    );
                }
            }
        }
        // The layout's own problems first: a matrix of rotors out of range says nothing more.
        if c.problems.len() == before && !crate::model::Mixer::new(p).allocates() {
            c.fail(
                "vehicle.rotor_layout",
                "vehicle.rotor_layout's rotors cannot make the thrust and all three torques independently (their \
                 effectiveness matrix is singular: the hubs on one line, or every rotor turning the same way); \
                 spread them around the centre of mass with both spins"
                    .to_string(),
            );
        }
    }
}

/// The controller's model of the vehicle (`[model]`): a partial override of [`VehicleParams`], every key
/// left out equal to the vehicle's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSection {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia: Option<DVec3>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arm_length: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lift_coefficient: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drag_coefficient: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<Frame>,
}

/// A model that gives every parameter: these.
impl From<VehicleParams> for ModelSection {
    fn from(p: VehicleParams) -> Self {
        Self {
            mass: Some(p.mass),
            inertia: Some(p.inertia),
            arm_length: Some(p.arm_length),
            lift_coefficient: Some(p.lift_coefficient),
            drag_coefficient: Some(p.drag_coefficient),
            gravity: Some(p.gravity),
            frame: Some(p.frame),
        }
    }
}

impl ModelSection {
    pub const MASS: Limit = Limit::new(Range::positive(1000.0), "kg");
    pub const INERTIA: Limit = Limit::new(Range::positive(1000.0), "kg·m²");
    pub const ARM_LENGTH: Limit = Limit::new(Range::positive(10.0), "m");
    pub const LIFT_COEFFICIENT: Limit = Limit::new(Range::positive(1.0), "N·s²/rad²");
    pub const DRAG_COEFFICIENT: Limit = Limit::new(Range::positive(1.0), "N·m·s²/rad²");

    /// The ranges of the physical parameters under `prefix` (`vehicle` or `model`), for each one given.
    pub fn check(&self, c: &mut Checker, prefix: &str) {
        let key = |field: &str| format!("{prefix}.{field}");
        if let Some(x) = self.mass {
            c.limit(&key("mass"), x, Self::MASS);
        }
        if let Some(x) = self.inertia {
            c.limit3(&key("inertia"), x, Self::INERTIA);
        }
        if let Some(x) = self.arm_length {
            c.limit(&key("arm_length"), x, Self::ARM_LENGTH);
        }
        if let Some(x) = self.lift_coefficient {
            c.limit(&key("lift_coefficient"), x, Self::LIFT_COEFFICIENT);
        }
        if let Some(x) = self.drag_coefficient {
            c.limit(&key("drag_coefficient"), x, Self::DRAG_COEFFICIENT);
        }
        if let Some(x) = self.gravity {
            // Without gravity there is no hover: the position loop's thrust and tilt commands (eqs. 14, 38)
            // divide by g + u_vz, which a zero g makes 0/0 at the start of a hover.
            let why = "a multirotor's controller holds a hover against gravity: its thrust and tilt commands \
                       divide by g + u_z";
            c.num_because(&key("gravity"), x, Range::positive(100.0), "m/s²", why);
        }
    }
}

impl ModelSection {
    /// The model's parameters: each one given here, or the vehicle's.
    pub fn resolve(&self, vehicle: &VehicleParams) -> VehicleParams {
        VehicleParams {
            mass: self.mass.unwrap_or(vehicle.mass),
            inertia: self.inertia.unwrap_or(vehicle.inertia),
            arm_length: self.arm_length.unwrap_or(vehicle.arm_length),
            lift_coefficient: self.lift_coefficient.unwrap_or(vehicle.lift_coefficient),
            drag_coefficient: self.drag_coefficient.unwrap_or(vehicle.drag_coefficient),
            gravity: self.gravity.unwrap_or(vehicle.gravity),
            frame: self.frame.unwrap_or(vehicle.frame),
            // A custom layout is the vehicle's (a model may name another frame, not another custom one).
            rotor_layout: vehicle.rotor_layout,
        }
    }
}

/// External disturbances (`[disturbance]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceSection {
    /// Force d_f (N, inertial frame).
    pub force: DisturbanceParams,
    /// Torque d_τ (N·m, body frame).
    pub torque: DisturbanceParams,
}

impl Default for DisturbanceSection {
    fn default() -> Self {
        Self { force: DisturbanceParams::paper_force(), torque: DisturbanceParams::paper_torque() }
    }
}

/// What the metrics measure (`[metrics]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsParams {
    /// Start of the "after transient" window (s). The default, 15 s, is when the paper's vehicle has
    /// finished reaching: its x sliding surface starts at s_x(0) = c e_x(0) = −5 m/s and is driven to the
    /// boundary layer at k_s = 0.5 m/s², which takes 10 s; inside the layer the error then decays with time
    /// constants Φ/k_s = 0.2 s and 1/c = 0.5 s, and five of the slower one end by 12.5 s.
    pub transient: f64,
    /// Settling band of the force-disturbance estimate, as a fraction of the disturbance's peak.
    pub settle_fraction: f64,
}

impl Default for MetricsParams {
    fn default() -> Self {
        Self { transient: 15.0, settle_fraction: 0.2 }
    }
}

impl MetricsParams {
    pub const TRANSIENT: Limit = Limit::new(Range::closed(0.0, 86_400.0), "s");
    pub const SETTLE_FRACTION: Limit = Limit::new(Range::open(0.0, 1.0), "");

    /// The ranges of `metrics.*`.
    pub fn check(&self, c: &mut Checker) {
        c.limit("metrics.transient", self.transient, Self::TRANSIENT);
        c.limit("metrics.settle_fraction", self.settle_fraction, Self::SETTLE_FRACTION);
    }
}

/// A complete experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// What the scenario is for, in a sentence.
    pub description: String,
    pub sim: SimParams,
    pub vehicle: VehicleSection,
    pub model: ModelSection,
    pub trajectory: TrajectoryParams,
    pub disturbance: DisturbanceSection,
    pub wind: WindParams,
    pub ground: GroundParams,
    pub faults: FaultsSection,
    pub sensors: SensorsSection,
    pub estimator: EstimatorParams,
    pub controller: ControllerParams,
    pub metrics: MetricsParams,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            description: "The paper's Section 4 experiment: spiral with sinusoidal yaw and disturbances".into(),
            sim: SimParams::default(),
            vehicle: VehicleSection::default(),
            model: ModelSection::default(),
            trajectory: TrajectoryParams::default(),
            disturbance: DisturbanceSection::default(),
            wind: WindParams::default(),
            ground: GroundParams::default(),
            faults: FaultsSection::default(),
            sensors: SensorsSection::default(),
            estimator: EstimatorParams::default(),
            controller: ControllerParams::default(),
            metrics: MetricsParams::default(),
        }
    }
}

/// Why a scenario could not be used. Its message names the source, the key and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{source_name}: cannot read the scenario: {message}")]
    Read { source_name: String, message: String },
    /// The file is not valid TOML.
    #[error("{source_name}: not valid TOML: {message}")]
    Syntax { source_name: String, message: String },
    /// A `--set KEY=VALUE` could not be applied.
    #[error("--set {assignment}: {message}")]
    Override { assignment: String, message: String },
    /// A key is unknown or a value has the wrong type.
    #[error("{source_name}: {key}: {message}")]
    Schema { source_name: String, key: String, message: String },
    /// One or more values are out of range; each problem is named with where its value came from (the
    /// file, or the `--set` that gave it).
    #[error("{}", problem_list(problems))]
    Invalid { problems: Vec<(String, Problem)> },
}

fn problem_list(problems: &[(String, Problem)]) -> String {
    let mut text = String::new();
    let mut last: Option<&str> = None;
    for (origin, problem) in problems {
        if last == Some(origin.as_str()) {
            text += "; ";
        } else {
            if last.is_some() {
                text += "; ";
            }
            text += origin;
            text += ": ";
            last = Some(origin);
        }
        text += &problem.message;
    }
    text
}

/// Applies `settings` to `table` in order; one that sets `vehicle.preset` loads that preset there (its
/// airframe, rotor and drag keys in place of those before it, beneath the settings after it).
fn apply_settings(table: &mut toml::Table, settings: &[Setting]) -> Result<(), ScenarioError> {
    for setting in settings {
        setting.apply(table)?;
        if setting.key() == "vehicle.preset"
            && let Some(preset) = preset::named(table)
                .map_err(|message| ScenarioError::Override { assignment: setting.to_string(), message })?
        {
            preset::apply(table, preset);
        }
    }
    Ok(())
}

/// The edit among `settings` that gave the value of `key`, or of a table holding it, or of a key inside
/// it (the last one that did), if any.
fn blame<'a>(key: &str, settings: &'a [Setting]) -> Option<&'a Setting> {
    settings.iter().rev().find(|s| s.covers(key))
}

/// Where the value of `key` came from: the `--set` that gave it, else the `--set` of a key its check
/// depends on (`also`), else the file `source_name`.
fn origin(key: &str, also: &[&str], source_name: &str, settings: &[Setting]) -> String {
    blame(key, settings)
        .or_else(|| also.iter().find_map(|k| blame(k, settings)))
        .map_or_else(|| source_name.to_string(), |s| format!("--set {s}"))
}

impl Scenario {
    /// The paper's experiment (Section 4.1, Tables 2–3).
    pub fn paper() -> Self {
        let mut paper = Self::default();
        paper.vehicle.actuation = Actuation::Wrench;
        paper
    }

    /// Reads a scenario file (or, where no such file exists, the shipped scenario it names: `paper_spiral`,
    /// `scenarios/paper_spiral.toml` from any folder) and applies `settings` (`--set`), then validates it.
    pub fn load(path: &Path, settings: &[Setting]) -> Result<Self, ScenarioError> {
        let source_name = path.display().to_string();
        let text = match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => match shipped::find(path) {
                Some((name, text)) => return Self::from_toml_str(text, &format!("{name} (shipped)"), settings),
                None => {
                    let message = format!("{e}; no such file, nor a shipped scenario (they are: {})", shipped::names());
                    return Err(ScenarioError::Read { source_name, message });
                }
            },
            Err(e) => return Err(ScenarioError::Read { source_name, message: e.to_string() }),
        };
        Self::from_toml_str(&text, &source_name, settings)
    }

    /// Parses scenario text (named `source_name` in errors), merges it over the defaults key by key,
    /// applies `settings` and validates.
    pub fn from_toml_str(text: &str, source_name: &str, settings: &[Setting]) -> Result<Self, ScenarioError> {
        let file: toml::Table = text.parse().map_err(|e: toml::de::Error| ScenarioError::Syntax {
            source_name: source_name.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let preset = Self::preset_of(&file, source_name)?;
        let mut table = merge::over_defaults(file, preset);
        apply_settings(&mut table, settings)?;
        Self::build(table, source_name, settings)
    }

    /// A scenario from an already parsed table (one held inside another file, such as an app session),
    /// merged over the defaults and validated as a file is.
    pub fn from_table(table: toml::Table, source_name: &str) -> Result<Self, ScenarioError> {
        let preset = Self::preset_of(&table, source_name)?;
        Self::build(merge::over_defaults(table, preset), source_name, &[])
    }

    /// The vehicle preset a file's table names, or the error of one that does not exist.
    fn preset_of(table: &toml::Table, source_name: &str) -> Result<Option<preset::Preset>, ScenarioError> {
        preset::named(table).map_err(|message| ScenarioError::Schema {
            source_name: source_name.to_string(),
            key: "vehicle.preset".into(),
            message,
        })
    }

    /// Deserialises and validates `table`; a problem with a key that one of `settings` set is blamed on
    /// that `--set`, every other on `source_name`.
    fn build(table: toml::Table, source_name: &str, settings: &[Setting]) -> Result<Self, ScenarioError> {
        let origin = |key: &str| origin(key, &[], source_name, settings);
        if let Some(unknown) = merge::unknown_key(&table) {
            let key = unknown.key();
            return Err(ScenarioError::Schema { source_name: origin(&key), message: unknown.message(), key });
        }
        let scenario: Scenario = serde_path_to_error::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
            let path = e.path().to_string();
            let mut message = e.into_inner().to_string().trim_end().replace('\n', " ");
            // serde names no key inside a flattened struct (`[vehicle]`'s physical parameters): find it.
            let key = match merge::culprit(&table, &path) {
                Some(key) => {
                    message = message.replace(&format!(" in `{path}`"), &format!(" in `{key}`"));
                    key
                }
                None => path,
            };
            ScenarioError::Schema {
                source_name: origin(&key),
                key: if key == "." { "(top level)".into() } else { key },
                message,
            }
        })?;
        scenario.check(source_name, settings)?;
        Ok(scenario)
    }

    /// Checks every value against its allowed range.
    pub fn validate(&self, source_name: &str) -> Result<(), ScenarioError> {
        self.check(source_name, &[])
    }

    /// Every value out of range, each named with where it came from (a `--set` of `settings`, or the file).
    fn check(&self, source_name: &str, settings: &[Setting]) -> Result<(), ScenarioError> {
        let problems = validate::problems(self);
        if problems.is_empty() {
            return Ok(());
        }
        let problems = problems.into_iter().map(|p| (origin(&p.key, &p.also, source_name, settings), p)).collect();
        Err(ScenarioError::Invalid { problems })
    }

    /// The scenario with `settings` applied in order, validated as a file is; `self` is left as it is.
    pub fn with_settings(&self, settings: &[Setting]) -> Result<Self, ScenarioError> {
        let mut table = self.to_table();
        apply_settings(&mut table, settings)?;
        Self::build(table, "(scenario)", settings)
    }

    /// Sets one key (`controller.position.k_s`, `vehicle.inertia[2]`) to `value` with the file's checks; on
    /// an error `self` is left as it was.
    pub fn set(&mut self, key: &str, value: impl Into<toml::Value>) -> Result<(), ScenarioError> {
        *self = self.with_settings(&[Setting::new(key, value)?])?;
        Ok(())
    }

    /// [`Scenario::with_settings`] for edits written as `KEY=VALUE` text (tests, scripts).
    pub fn with_overrides(&self, assignments: &[String]) -> Result<Self, ScenarioError> {
        let settings: Vec<Setting> = assignments.iter().map(|a| Setting::parse(a)).collect::<Result<_, _>>()?;
        self.with_settings(&settings)
    }

    /// The effective scenario as a TOML table, every key explicit.
    pub fn to_table(&self) -> toml::Table {
        toml::Table::try_from(self).expect("a scenario always serialises")
    }

    /// The effective scenario as TOML text, loadable by `quadsim run`.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// What is valid but probably not what was meant, each in a sentence.
    pub fn warnings(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        if let Some((_, end)) = self.trajectory.test.step_window()
            && end > self.sim.duration
        {
            warnings.push(format!(
                "the step's window ends at {end} s (trajectory.test.start + duration), after the run (sim.duration \
                 = {} s): its steady-state error and settling time are n/a",
                self.sim.duration
            ));
        }
        if self.metrics.transient >= self.sim.duration {
            warnings.push(format!(
                "metrics.transient = {} s is not before the end of the run (sim.duration = {} s): the \
                 \"after transient\" window is empty, so its metrics are n/a (null in JSON)",
                self.metrics.transient, self.sim.duration
            ));
        }
        // Settings that cannot act on this run: said, with what would make them matter.
        let test = &self.trajectory.test;
        if !test.is_on() && *test != crate::world::signal::TestSignal::default() {
            warnings.push(
                "trajectory.test's settings cannot act: trajectory.test.kind = \"none\" flies no test signal; set \
                 trajectory.test.kind = \"step\", \"doublet\" or \"chirp\""
                    .into(),
            );
        }
        let p = &self.vehicle.params;
        if p.frame != Frame::Custom && !p.rotor_layout.is_empty() {
            warnings.push(format!(
                "vehicle.rotor_layout cannot act: vehicle.frame = \"{}\" places its own rotors; set vehicle.frame = \
                 \"custom\" to fly the layout",
                p.frame
            ));
        }
        if self.vehicle.drag.is_none() && !self.vehicle.rotors.has_aero() && !self.wind.is_calm() {
            warnings.push(
                "the wind moves nothing: the vehicle has no drag (vehicle.drag.linear and .quadratic are 0), and \
                 the air acts through drag alone; give drag coefficients (e.g. vehicle.drag.linear = [0.3, 0.3, 0.1])"
                    .into(),
            );
        }
        if self.estimator.kind == crate::estimator::EstimatorKind::Ideal && !self.sensors.is_ideal() {
            warnings.push(
                "the sensors do not reach the controller: estimator.kind = \"ideal\" reads the truth, so their \
                 noise, biases, rates and outages are only recorded; set estimator.kind = \"fusion\" (or \"direct\")"
                    .into(),
            );
        }
        for (i, fault) in self.faults.rotors.iter().enumerate() {
            if fault.start >= self.sim.duration {
                warnings.push(format!(
                    "faults.rotors[{i}] starts at {} s, not before the end of the run (sim.duration = {} s): it never \
                     acts",
                    fault.start, self.sim.duration
                ));
            }
        }
        let figures = crate::model::figures::Figures::of(&self.vehicle.params, &self.vehicle.rotors);
        let p = &self.vehicle.params;
        let idle_units = self.vehicle.rotors.units_range(p.lift_coefficient, 1.0).0;
        let idle_thrust = p.rotor_count() as f64 * p.lift_coefficient * idle_units;
        let rotors = p.rotor_count();
        let weight = self.vehicle.params.mass * self.vehicle.params.gravity;
        if self.vehicle.actuation == Actuation::Rotors && idle_thrust > weight {
            warnings.push(format!(
                "the vehicle cannot descend: its {rotors} rotors at vehicle.rotors.min_speed = {} rad/s lift {idle_thrust:.2} N, \
                 more than its weight {weight:.2} N (hovering needs {:.0} rad/s)",
                self.vehicle.rotors.min_speed, figures.hover_speed
            ));
        }
        if self.vehicle.actuation == Actuation::Rotors && figures.thrust_to_weight < 1.0 {
            warnings.push(format!(
                "the vehicle cannot hover: its {rotors} rotors at vehicle.rotors.max_speed = {} rad/s lift {:.2} N, less than \
                 its weight m g = {:.2} N (thrust-to-weight {:.2}; hovering needs {:.0} rad/s)",
                self.vehicle.rotors.max_speed,
                figures.thrust_to_weight * self.vehicle.params.mass * self.vehicle.params.gravity,
                self.vehicle.params.mass * self.vehicle.params.gravity,
                figures.thrust_to_weight,
                figures.hover_speed
            ));
        }
        if self.vehicle.rotors.radius > 0.0 && !self.ground.enabled {
            warnings.push(format!(
                "vehicle.rotors.radius = {} m cannot act: it sets the ground effect, and there is no ground; set \
                 ground.enabled = true",
                self.vehicle.rotors.radius
            ));
        }
        if self.vehicle.actuation == Actuation::Wrench {
            let r = &self.vehicle.rotors;
            let d = RotorParams::default();
            let idle = [
                (r.max_speed != d.max_speed).then(|| format!("vehicle.rotors.max_speed = {} rad/s", r.max_speed)),
                (r.min_speed != d.min_speed).then(|| format!("vehicle.rotors.min_speed = {} rad/s", r.min_speed)),
                r.lag().then(|| format!("vehicle.rotors.time_constant = {} s", r.time_constant)),
                r.time_constant_down.map(|t| format!("vehicle.rotors.time_constant_down = {t} s")),
                (r.drag != DVec3::ZERO).then(|| format!("vehicle.rotors.drag = {:?}", r.drag.to_array())),
                (r.translational_lift != 0.0)
                    .then(|| format!("vehicle.rotors.translational_lift = {}", r.translational_lift)),
                (r.inertia != 0.0).then(|| format!("vehicle.rotors.inertia = {} kg·m²", r.inertia)),
                (r.radius != 0.0 && self.ground.enabled).then(|| format!("vehicle.rotors.radius = {} m", r.radius)),
            ];
            let idle: Vec<String> = idle.into_iter().flatten().collect();
            let idle: Vec<String> = idle
                .into_iter()
                .chain(self.vehicle.battery.enabled.then(|| "vehicle.battery.enabled = true".to_string()))
                .collect();
            if !idle.is_empty() {
                warnings.push(format!(
                    "{} cannot act: vehicle.actuation = \"wrench\" (the paper's idealisation) applies the thrust \
                     and torques as commanded, with no rotor speeds, motors or battery; set vehicle.actuation = \
                     \"rotors\"",
                    idle.join(", ")
                ));
            }
        }
        if self.controller.max_tilt_deg < 2.0 {
            warnings.push(format!(
                "controller.max_tilt_deg = {}° is a very small tilt limit; the key is in degrees (radians \
                 would be {:.1}°)",
                self.controller.max_tilt_deg,
                self.controller.max_tilt_deg.to_degrees()
            ));
        }
        warnings
    }

    /// True when the world is more than the paper's: wind, drag, rotor faults or errors, or a ground.
    pub fn has_world(&self) -> bool {
        let r = &self.vehicle.rotors;
        self.wind != WindParams::default()
            || !self.vehicle.drag.is_none()
            || !self.faults.rotors.is_empty()
            || r.has_errors()
            || r.has_aero()
            || self.ground.enabled
    }

    /// True when the flight computer does not read the truth: sensors beyond the ideal, an estimator, or
    /// a control latency.
    pub fn has_sensing(&self) -> bool {
        self.reads_estimates() || self.sim.control_latency > 0.0
    }

    /// True when the controller reads an estimator's belief: sensors beyond the ideal, or an estimator.
    pub fn reads_estimates(&self) -> bool {
        !self.sensors.is_ideal() || self.estimator.kind != crate::estimator::EstimatorKind::Ideal
    }

    /// The motors' time constant a linear loop takes (s): the slower of spinning up and down, on real
    /// rotors that lag; None on the ideal wrench or without lag.
    pub fn motor_lag(&self) -> Option<f64> {
        let rotors = &self.vehicle.rotors;
        (self.vehicle.actuation == Actuation::Rotors && rotors.lag())
            .then(|| rotors.time_constant.max(rotors.time_constant_down.unwrap_or(0.0)))
    }

    /// Integration steps between sampling and applying a command.
    pub fn latency_steps(&self) -> usize {
        (self.sim.control_latency / self.sim.dt).round() as usize
    }

    /// The vehicle's contact with the ground, when there is a ground.
    pub fn contact(&self) -> Option<crate::model::ground::Contact> {
        let v = &self.vehicle;
        self.ground.enabled.then(|| {
            let hubs = crate::model::rotor::hubs(&v.params);
            crate::model::ground::Contact::new(&self.ground, &hubs[..v.params.rotor_count()], v.leg_length)
        })
    }

    /// The controller's model of the vehicle.
    pub fn model_params(&self) -> VehicleParams {
        self.model.resolve(&self.vehicle.params)
    }

    /// True when the experiment (vehicle, model, reference, disturbances, duration and step) is the
    /// paper's, whatever the controller: then the paper's Table 4 is a fair reference.
    pub fn is_paper_experiment(&self) -> bool {
        let paper = Self::paper();
        self.vehicle == paper.vehicle
            && self.model_params() == paper.model_params()
            && self.trajectory == paper.trajectory
            && self.disturbance == paper.disturbance
            && self.faults == paper.faults
            && self.wind == paper.wind
            && self.ground == paper.ground
            && self.sim.duration == paper.sim.duration
            && self.sim.dt == paper.sim.dt
            && self.sim.control_every() == 1
            && !self.has_sensing()
    }
}
