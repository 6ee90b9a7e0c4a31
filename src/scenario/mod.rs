//! Scenarios: one TOML file describes a whole experiment: simulation settings, the vehicle, the
//! controller's model of it, the reference, the disturbances, the controller and the metric window.
//! Every key has a default, and the defaults are the paper's Section 4 experiment.

mod overrides;
mod validate;

use std::path::Path;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::control::ControllerParams;
use crate::disturbance::DisturbanceParams;
use crate::model::{RotorParams, VehicleParams};
use crate::trajectory::TrajectoryParams;

pub use overrides::{apply_override, lookup};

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
    /// Seed of every random element (the random disturbances).
    pub seed: u64,
    /// When a run counts as diverged.
    pub divergence: DivergenceParams,
}

impl Default for SimParams {
    fn default() -> Self {
        Self { duration: 60.0, dt: 0.001, control_dt: None, seed: 0, divergence: DivergenceParams::default() }
    }
}

impl SimParams {
    /// Number of integration steps.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }

    /// Integration steps per control update.
    pub fn control_every(&self) -> usize {
        self.control_dt.map_or(1, |c| (c / self.dt).round().max(1.0) as usize)
    }
}

/// Thresholds past which a run is stopped as diverged (`[sim.divergence]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DivergenceParams {
    /// Largest tolerated distance from the reference (m).
    pub max_position_error: f64,
    /// Largest tolerated |roll| or |pitch| (deg); Euler angles are singular at 90°.
    pub max_tilt_deg: f64,
    /// Largest tolerated body rate component (rad/s).
    pub max_body_rate: f64,
}

impl Default for DivergenceParams {
    fn default() -> Self {
        Self { max_position_error: 100.0, max_tilt_deg: 89.0, max_body_rate: 100.0 }
    }
}

/// The plant (`[vehicle]`): Table 2, the initial state and the rotor options.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleSection {
    /// Mass m (kg).
    pub mass: f64,
    /// Moments of inertia (Ix, Iy, Iz) (kg·m²).
    pub inertia: DVec3,
    /// Arm length l (m).
    pub arm_length: f64,
    /// Lift coefficient b (N·s²/rad²).
    pub lift_coefficient: f64,
    /// Drag coefficient d (N·m·s²/rad²).
    pub drag_coefficient: f64,
    /// Gravity g (m/s²).
    pub gravity: f64,
    /// Initial position (m).
    pub initial_position: DVec3,
    /// Initial velocity (m/s).
    pub initial_velocity: DVec3,
    /// Initial Euler angles (φ, θ, ψ) (rad).
    pub initial_attitude: DVec3,
    /// Initial body rates (p, q, r) (rad/s).
    pub initial_body_rate: DVec3,
    /// Rotor limits and motor lag.
    pub rotors: RotorParams,
}

impl Default for VehicleSection {
    fn default() -> Self {
        let p = VehicleParams::default();
        Self {
            mass: p.mass,
            inertia: p.inertia,
            arm_length: p.arm_length,
            lift_coefficient: p.lift_coefficient,
            drag_coefficient: p.drag_coefficient,
            gravity: p.gravity,
            initial_position: DVec3::new(0.0, 0.0, 0.5),
            initial_velocity: DVec3::ZERO,
            initial_attitude: DVec3::ZERO,
            initial_body_rate: DVec3::ZERO,
            rotors: RotorParams::default(),
        }
    }
}

impl VehicleSection {
    /// The physical parameters.
    pub fn params(&self) -> VehicleParams {
        VehicleParams {
            mass: self.mass,
            inertia: self.inertia,
            arm_length: self.arm_length,
            lift_coefficient: self.lift_coefficient,
            drag_coefficient: self.drag_coefficient,
            gravity: self.gravity,
        }
    }
}

/// The controller's model of the vehicle (`[model]`); every key left out equals the vehicle's.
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
    /// Start of the "after transient" window (s).
    pub transient: f64,
    /// Settling band of the force-disturbance estimate, as a fraction of the disturbance's peak.
    pub settle_fraction: f64,
}

impl Default for MetricsParams {
    fn default() -> Self {
        Self { transient: 5.0, settle_fraction: 0.2 }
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
    /// One or more values are out of range.
    #[error("{source_name}: {}", problems.join("; "))]
    Invalid { source_name: String, problems: Vec<String> },
}

impl Scenario {
    /// The paper's experiment (Section 4.1, Tables 2–3).
    pub fn paper() -> Self {
        Self::default()
    }

    /// Reads a scenario file and applies `KEY=VALUE` overrides, then validates it.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, ScenarioError> {
        let source_name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::Read { source_name: source_name.clone(), message: e.to_string() })?;
        Self::from_toml_str(&text, &source_name, overrides)
    }

    /// Parses scenario text (named `source_name` in errors), applies overrides and validates.
    pub fn from_toml_str(text: &str, source_name: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| ScenarioError::Syntax {
            source_name: source_name.to_string(),
            message: e.to_string().trim_end().replace('\n', " "),
        })?;
        for assignment in overrides {
            apply_override(&mut table, assignment)?;
        }
        Self::from_table(table, source_name)
    }

    /// Builds a validated scenario from a parsed TOML table.
    pub fn from_table(table: toml::Table, source_name: &str) -> Result<Self, ScenarioError> {
        let scenario: Scenario = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let key = e.path().to_string();
            ScenarioError::Schema {
                source_name: source_name.to_string(),
                key: if key == "." { "(top level)".into() } else { key },
                message: e.into_inner().to_string().trim_end().replace('\n', " "),
            }
        })?;
        scenario.validate(source_name)?;
        Ok(scenario)
    }

    /// Checks every value against its allowed range.
    pub fn validate(&self, source_name: &str) -> Result<(), ScenarioError> {
        let problems = validate::problems(self);
        if problems.is_empty() {
            Ok(())
        } else {
            Err(ScenarioError::Invalid { source_name: source_name.to_string(), problems })
        }
    }

    /// The scenario with `overrides` applied, validated; `self` is left as it is.
    pub fn with_overrides(&self, overrides: &[String]) -> Result<Self, ScenarioError> {
        let mut table = self.to_table();
        for assignment in overrides {
            apply_override(&mut table, assignment)?;
        }
        Self::from_table(table, "(scenario)")
    }

    /// The effective scenario as a TOML table, every key explicit.
    pub fn to_table(&self) -> toml::Table {
        toml::Table::try_from(self).expect("a scenario always serialises")
    }

    /// The effective scenario as TOML text, loadable by `quadsim run`.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// The controller's model of the vehicle.
    pub fn model_params(&self) -> VehicleParams {
        self.model.resolve(&self.vehicle.params())
    }

    /// True when the experiment (vehicle, model, reference, disturbances, duration and step) is the
    /// paper's, whatever the controller: then the paper's Table 4 is a fair reference.
    pub fn is_paper_experiment(&self) -> bool {
        let paper = Self::paper();
        self.vehicle == paper.vehicle
            && self.model_params() == paper.model_params()
            && self.trajectory == paper.trajectory
            && self.disturbance == paper.disturbance
            && self.sim.duration == paper.sim.duration
            && self.sim.dt == paper.sim.dt
            && self.sim.control_every() == 1
    }
}
