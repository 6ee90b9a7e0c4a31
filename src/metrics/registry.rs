//! The one table of metrics: for every JSON key, its label, unit, shape, window and getter. The JSON
//! (`Serialize for Metrics` walks it in order), the analysis tools' CSV and JSON rows, the terminal
//! tables, the app's grid, the report and the metric selectors all read this table; a new metric is a
//! field of [`Metrics`], its accumulation, and one entry here.

use serde::ser::{Serialize, SerializeMap, Serializer};

use super::Metrics;
use crate::observer::ObserverReport;

/// What a metric's components are of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// One value.
    One,
    /// Inertial x, y, z.
    Position,
    /// Euler angles φ, θ, ψ.
    Euler,
    /// Body axes x, y, z.
    Body,
    /// Control inputs u1..u4.
    Inputs,
    /// Rotors 1..4.
    Rotors,
}

impl Shape {
    /// The component names (one empty name for a single value).
    pub fn axes(self) -> &'static [&'static str] {
        match self {
            Shape::One => &[""],
            Shape::Position | Shape::Body => &["x", "y", "z"],
            Shape::Euler => &["φ", "θ", "ψ"],
            Shape::Inputs => &["u1", "u2", "u3", "u4"],
            Shape::Rotors => &["ω1", "ω2", "ω3", "ω4"],
        }
    }

    /// How many components.
    pub fn components(self) -> usize {
        self.axes().len()
    }
}

/// Which part of the run a statistic covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Window {
    /// Not a statistic over time (a setting, a count, a verdict).
    None,
    /// The whole run.
    Whole,
    /// t ≥ `metrics.transient`.
    After,
    /// A step test's window, [t0, t0 + T] (`[trajectory.test]`).
    Step,
}

/// How to read a metric from [`Metrics`], by its type.
#[derive(Clone, Copy)]
pub enum Get {
    Text(fn(&Metrics) -> Option<&str>),
    Count(fn(&Metrics) -> usize),
    Flag(fn(&Metrics) -> bool),
    Real(fn(&Metrics) -> f64),
    OptReal(fn(&Metrics) -> Option<f64>),
    Axes(fn(&Metrics) -> [f64; 3]),
    Inputs(fn(&Metrics) -> [f64; 4]),
    /// Per axis, None without an observer.
    Observed(fn(&Metrics) -> Option<[f64; 3]>),
    /// Per axis, None without an observer; an axis None when it never settled.
    Times(fn(&Metrics) -> Option<[Option<f64>; 3]>),
    Reports(fn(&Metrics) -> &[ObserverReport]),
    Outages(fn(&Metrics) -> &[super::OutageReport]),
}

/// One metric.
#[derive(Clone, Copy)]
pub struct MetricDef {
    /// The JSON key; its suffix is the unit (`_m`, `_deg`, `_n`, `_rad_s2`, `_s`, `_nm`, `_per_s`).
    pub key: &'static str,
    /// A short label for tables.
    pub label: &'static str,
    /// The unit of every component (`N/s | N·m/s`: u1's, then u2..u4's).
    pub unit: &'static str,
    pub shape: Shape,
    pub window: Window,
    /// Shown in the run's metric table (`quadsim run`, `compare`, the recordings' Markdown).
    pub table: bool,
    pub get: Get,
}

impl std::fmt::Debug for MetricDef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key)
    }
}

impl PartialEq for MetricDef {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}

impl MetricDef {
    /// The metric called `key`.
    pub fn find(key: &str) -> Option<&'static MetricDef> {
        METRICS.iter().find(|d| d.key == key)
    }

    /// True for a number or numbers (what a selector can reduce); false for text and observer reports.
    pub fn is_numeric(&self) -> bool {
        !matches!(self.get, Get::Text(_) | Get::Reports(_) | Get::Outages(_))
    }

    /// The components of `m` (None: not applicable or undefined; a flag counts 0 or 1), or None for a
    /// metric that is not numeric.
    pub fn values(&self, m: &Metrics) -> Option<Vec<Option<f64>>> {
        let finite = |x: f64| (!x.is_nan()).then_some(x);
        Some(match self.get {
            Get::Text(_) | Get::Reports(_) | Get::Outages(_) => return None,
            Get::Count(f) => vec![Some(f(m) as f64)],
            Get::Flag(f) => vec![Some(f64::from(u8::from(f(m))))],
            Get::Real(f) => vec![finite(f(m))],
            Get::OptReal(f) => vec![f(m)],
            Get::Axes(f) => f(m).map(finite).to_vec(),
            Get::Inputs(f) => f(m).map(finite).to_vec(),
            Get::Observed(f) => f(m).map_or(vec![None; 3], |v| v.map(finite).to_vec()),
            Get::Times(f) => f(m).map_or(vec![None; 3], |v| v.to_vec()),
        })
    }

    /// The unit of component `i`.
    pub fn unit_of(&self, i: usize) -> &'static str {
        match (self.unit, i) {
            ("N/s | N·m/s", 0) => "N/s",
            ("N/s | N·m/s", _) => "N·m/s",
            (unit, _) => unit,
        }
    }

    /// "label (unit)", for a column or row heading.
    pub fn heading(&self) -> String {
        if self.unit.is_empty() { self.label.to_string() } else { format!("{} ({})", self.label, self.unit) }
    }
}

impl Serialize for Metrics {
    /// The JSON: every metric of [`METRICS`] under its key, in the table's order.
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(METRICS.len()))?;
        for d in METRICS {
            match d.get {
                Get::Text(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Count(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Flag(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Real(f) => map.serialize_entry(d.key, &f(self))?,
                Get::OptReal(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Axes(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Inputs(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Observed(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Times(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Reports(f) => map.serialize_entry(d.key, f(self))?,
                Get::Outages(f) => map.serialize_entry(d.key, f(self))?,
            }
        }
        map.end()
    }
}

/// Every metric, in the JSON's order.
pub const METRICS: &[MetricDef] = &[
    MetricDef {
        key: "controller",
        label: "controller",
        unit: "",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Text(|m| Some(&m.controller)),
    },
    MetricDef {
        key: "steps",
        label: "steps",
        unit: "",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Count(|m| m.steps),
    },
    MetricDef {
        key: "sim_time_s",
        label: "simulated time",
        unit: "s",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Real(|m| m.sim_time_s),
    },
    MetricDef {
        key: "wall_time_s",
        label: "wall time of the loop",
        unit: "s",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Real(|m| m.wall_time_s),
    },
    MetricDef {
        key: "transient_s",
        label: "transient",
        unit: "s",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Real(|m| m.transient_s),
    },
    MetricDef {
        key: "position_rmse_m",
        label: "position RMSE",
        unit: "m",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Axes(|m| m.position_rmse_m),
    },
    MetricDef {
        key: "position_rmse_after_transient_m",
        label: "position RMSE after transient",
        unit: "m",
        shape: Shape::Position,
        window: Window::After,
        table: true,
        get: Get::Axes(|m| m.position_rmse_after_transient_m),
    },
    MetricDef {
        key: "position_max_error_m",
        label: "position max error",
        unit: "m",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Axes(|m| m.position_max_error_m),
    },
    MetricDef {
        key: "position_max_error_after_transient_m",
        label: "position max error after transient",
        unit: "m",
        shape: Shape::Position,
        window: Window::After,
        table: true,
        get: Get::Axes(|m| m.position_max_error_after_transient_m),
    },
    MetricDef {
        key: "attitude_rmse_deg",
        label: "attitude RMSE",
        unit: "deg",
        shape: Shape::Euler,
        window: Window::Whole,
        table: true,
        get: Get::Axes(|m| m.attitude_rmse_deg),
    },
    MetricDef {
        key: "attitude_rmse_after_transient_deg",
        label: "attitude RMSE after transient",
        unit: "deg",
        shape: Shape::Euler,
        window: Window::After,
        table: true,
        get: Get::Axes(|m| m.attitude_rmse_after_transient_deg),
    },
    MetricDef {
        key: "attitude_max_error_deg",
        label: "attitude max error",
        unit: "deg",
        shape: Shape::Euler,
        window: Window::Whole,
        table: true,
        get: Get::Axes(|m| m.attitude_max_error_deg),
    },
    MetricDef {
        key: "attitude_max_error_after_transient_deg",
        label: "attitude max error after transient",
        unit: "deg",
        shape: Shape::Euler,
        window: Window::After,
        table: false,
        get: Get::Axes(|m| m.attitude_max_error_after_transient_deg),
    },
    MetricDef {
        key: "force_disturbance_estimation_rmse_n",
        label: "force dist. est. RMSE (d̂)",
        unit: "N",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.force_disturbance_estimation_rmse_n),
    },
    MetricDef {
        key: "force_disturbance_estimation_rmse_after_transient_n",
        label: "force dist. est. RMSE after transient (d̂)",
        unit: "N",
        shape: Shape::Position,
        window: Window::After,
        table: false,
        get: Get::Observed(|m| m.force_disturbance_estimation_rmse_after_transient_n),
    },
    MetricDef {
        key: "force_disturbance_estimation_max_error_n",
        label: "force dist. est. max error (d̂)",
        unit: "N",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.force_disturbance_estimation_max_error_n),
    },
    MetricDef {
        key: "force_disturbance_estimation_max_error_after_transient_n",
        label: "force dist. est. max error after transient (d̂)",
        unit: "N",
        shape: Shape::Position,
        window: Window::After,
        table: false,
        get: Get::Observed(|m| m.force_disturbance_estimation_max_error_after_transient_n),
    },
    MetricDef {
        key: "compensated_force_disturbance_estimation_rmse_n",
        label: "force dist. est. RMSE (d̂ + k m e_o)",
        unit: "N",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.compensated_force_disturbance_estimation_rmse_n),
    },
    MetricDef {
        key: "compensated_force_disturbance_estimation_rmse_after_transient_n",
        label: "force dist. est. RMSE after transient (d̂ + k m e_o)",
        unit: "N",
        shape: Shape::Position,
        window: Window::After,
        table: false,
        get: Get::Observed(|m| m.compensated_force_disturbance_estimation_rmse_after_transient_n),
    },
    MetricDef {
        key: "compensated_force_disturbance_estimation_max_error_n",
        label: "force dist. est. max error (d̂ + k m e_o)",
        unit: "N",
        shape: Shape::Position,
        window: Window::Whole,
        table: false,
        get: Get::Observed(|m| m.compensated_force_disturbance_estimation_max_error_n),
    },
    MetricDef {
        key: "force_disturbance_estimation_total_rmse_n",
        label: "force dist. est. RMSE vs total (d̂)",
        unit: "N",
        shape: Shape::Position,
        window: Window::Whole,
        table: false,
        get: Get::Observed(|m| m.force_disturbance_estimation_total_rmse_n),
    },
    MetricDef {
        key: "force_disturbance_estimation_total_rmse_after_transient_n",
        label: "force dist. est. RMSE vs total after transient (d̂)",
        unit: "N",
        shape: Shape::Position,
        window: Window::After,
        table: false,
        get: Get::Observed(|m| m.force_disturbance_estimation_total_rmse_after_transient_n),
    },
    MetricDef {
        key: "compensated_force_disturbance_estimation_total_rmse_n",
        label: "force dist. est. RMSE vs total (d̂ + k m e_o)",
        unit: "N",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.compensated_force_disturbance_estimation_total_rmse_n),
    },
    MetricDef {
        key: "compensated_force_disturbance_estimation_total_rmse_after_transient_n",
        label: "force dist. est. RMSE vs total after transient (d̂ + k m e_o)",
        unit: "N",
        shape: Shape::Position,
        window: Window::After,
        table: false,
        get: Get::Observed(|m| m.compensated_force_disturbance_estimation_total_rmse_after_transient_n),
    },
    MetricDef {
        key: "attitude_disturbance_estimation_rmse_rad_s2",
        label: "att. dist. est. RMSE (eq. 46 truth)",
        unit: "rad/s²",
        shape: Shape::Euler,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.attitude_disturbance_estimation_rmse_rad_s2),
    },
    MetricDef {
        key: "attitude_disturbance_estimation_max_error_rad_s2",
        label: "att. dist. est. max error (eq. 46 truth)",
        unit: "rad/s²",
        shape: Shape::Euler,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.attitude_disturbance_estimation_max_error_rad_s2),
    },
    MetricDef {
        key: "attitude_disturbance_estimation_rmse_after_transient_rad_s2",
        label: "att. dist. est. RMSE after transient (eq. 46)",
        unit: "rad/s²",
        shape: Shape::Euler,
        window: Window::After,
        table: false,
        get: Get::Observed(|m| m.attitude_disturbance_estimation_rmse_after_transient_rad_s2),
    },
    MetricDef {
        key: "attitude_disturbance_estimation_max_error_after_transient_rad_s2",
        label: "att. dist. est. max error after transient (eq. 46)",
        unit: "rad/s²",
        shape: Shape::Euler,
        window: Window::After,
        table: true,
        get: Get::Observed(|m| m.attitude_disturbance_estimation_max_error_after_transient_rad_s2),
    },
    MetricDef {
        key: "attitude_disturbance_estimation_kinematic_rmse_rad_s2",
        label: "att. dist. est. RMSE (kinematic truth)",
        unit: "rad/s²",
        shape: Shape::Euler,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.attitude_disturbance_estimation_kinematic_rmse_rad_s2),
    },
    MetricDef {
        key: "attitude_disturbance_estimation_kinematic_max_error_rad_s2",
        label: "att. dist. est. max error (kinematic truth)",
        unit: "rad/s²",
        shape: Shape::Euler,
        window: Window::Whole,
        table: false,
        get: Get::Observed(|m| m.attitude_disturbance_estimation_kinematic_max_error_rad_s2),
    },
    MetricDef {
        key: "compensated_attitude_disturbance_estimation_kinematic_rmse_rad_s2",
        label: "att. dist. est. RMSE (kinematic, D̂ + k e_o)",
        unit: "rad/s²",
        shape: Shape::Euler,
        window: Window::Whole,
        table: false,
        get: Get::Observed(|m| m.compensated_attitude_disturbance_estimation_kinematic_rmse_rad_s2),
    },
    MetricDef {
        key: "force_disturbance_settling_time_s",
        label: "force dist. est. settling (d̂)",
        unit: "s",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Times(|m| m.force_disturbance_settling_time_s),
    },
    MetricDef {
        key: "compensated_force_disturbance_settling_time_s",
        label: "force dist. est. settling (d̂ + k m e_o)",
        unit: "s",
        shape: Shape::Position,
        window: Window::Whole,
        table: false,
        get: Get::Times(|m| m.compensated_force_disturbance_settling_time_s),
    },
    MetricDef {
        key: "thrust_min_n",
        label: "thrust min",
        unit: "N",
        shape: Shape::One,
        window: Window::Whole,
        table: true,
        get: Get::Real(|m| m.thrust_min_n),
    },
    MetricDef {
        key: "thrust_max_n",
        label: "thrust max",
        unit: "N",
        shape: Shape::One,
        window: Window::Whole,
        table: true,
        get: Get::Real(|m| m.thrust_max_n),
    },
    MetricDef {
        key: "control_total_variation_per_s",
        label: "control total variation",
        unit: "N/s | N·m/s",
        shape: Shape::Inputs,
        window: Window::Whole,
        table: true,
        get: Get::Inputs(|m| m.control_total_variation_per_s),
    },
    MetricDef {
        key: "control_total_variation_after_transient_per_s",
        label: "control total variation after transient",
        unit: "N/s | N·m/s",
        shape: Shape::Inputs,
        window: Window::After,
        table: true,
        get: Get::Inputs(|m| m.control_total_variation_after_transient_per_s),
    },
    MetricDef {
        key: "peak_gyroscopic_torque_nm",
        label: "peak gyroscopic torque",
        unit: "N·m",
        shape: Shape::Body,
        window: Window::Whole,
        table: true,
        get: Get::Axes(|m| m.peak_gyroscopic_torque_nm),
    },
    MetricDef {
        key: "rotor_command_unrealisable_fraction",
        label: "unrealisable rotor commands",
        unit: "fraction",
        shape: Shape::One,
        window: Window::Whole,
        table: true,
        get: Get::Real(|m| m.rotor_command_unrealisable_fraction),
    },
    MetricDef {
        key: "tilt_limited_fraction",
        label: "tilt-limited steps",
        unit: "fraction",
        shape: Shape::One,
        window: Window::Whole,
        table: true,
        get: Get::Real(|m| m.tilt_limited_fraction),
    },
    MetricDef {
        key: "belief_position_rmse_m",
        label: "belief position RMSE",
        unit: "m",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.belief_position_rmse_m),
    },
    MetricDef {
        key: "belief_position_max_error_m",
        label: "belief position max error",
        unit: "m",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.belief_position_max_error_m),
    },
    MetricDef {
        key: "belief_velocity_rmse_m_s",
        label: "belief velocity RMSE",
        unit: "m/s",
        shape: Shape::Position,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.belief_velocity_rmse_m_s),
    },
    MetricDef {
        key: "belief_velocity_max_error_m_s",
        label: "belief velocity max error",
        unit: "m/s",
        shape: Shape::Position,
        window: Window::Whole,
        table: false,
        get: Get::Observed(|m| m.belief_velocity_max_error_m_s),
    },
    MetricDef {
        key: "belief_attitude_rmse_deg",
        label: "belief attitude RMSE",
        unit: "deg",
        shape: Shape::Euler,
        window: Window::Whole,
        table: true,
        get: Get::Observed(|m| m.belief_attitude_rmse_deg),
    },
    MetricDef {
        key: "belief_attitude_max_error_deg",
        label: "belief attitude max error",
        unit: "deg",
        shape: Shape::Euler,
        window: Window::Whole,
        table: false,
        get: Get::Observed(|m| m.belief_attitude_max_error_deg),
    },
    MetricDef {
        key: "rotor_speed_std_after_transient_rad_s",
        label: "rotor speed std after transient",
        unit: "rad/s",
        shape: Shape::Rotors,
        window: Window::After,
        table: true,
        get: Get::Inputs(|m| m.rotor_speed_std_after_transient_rad_s),
    },
    MetricDef {
        key: "position_fixes_lost_fraction",
        label: "position fixes lost",
        unit: "fraction",
        shape: Shape::One,
        window: Window::Whole,
        table: true,
        get: Get::OptReal(|m| m.position_fixes_lost_fraction),
    },
    MetricDef {
        key: "step_axis",
        label: "step test axis",
        unit: "",
        shape: Shape::One,
        window: Window::Step,
        table: false,
        get: Get::Text(|m| m.step_axis.as_deref()),
    },
    MetricDef {
        key: "step_rise_time_s",
        label: "step rise time (10-90 %)",
        unit: "s",
        shape: Shape::One,
        window: Window::Step,
        table: true,
        get: Get::OptReal(|m| m.step_rise_time_s),
    },
    MetricDef {
        key: "step_overshoot_pct",
        label: "step overshoot",
        unit: "%",
        shape: Shape::One,
        window: Window::Step,
        table: true,
        get: Get::OptReal(|m| m.step_overshoot_pct),
    },
    MetricDef {
        key: "step_settling_time_s",
        label: "step settling time (2 %)",
        unit: "s",
        shape: Shape::One,
        window: Window::Step,
        table: true,
        get: Get::OptReal(|m| m.step_settling_time_s),
    },
    MetricDef {
        key: "step_steady_state_error_pct",
        label: "step steady-state error",
        unit: "%",
        shape: Shape::One,
        window: Window::Step,
        table: true,
        get: Get::OptReal(|m| m.step_steady_state_error_pct),
    },
    MetricDef {
        key: "step_peak_thrust_n",
        label: "step peak thrust",
        unit: "N",
        shape: Shape::One,
        window: Window::Step,
        table: true,
        get: Get::OptReal(|m| m.step_peak_thrust_n),
    },
    MetricDef {
        key: "step_peak_torque_nm",
        label: "step peak torque",
        unit: "N·m",
        shape: Shape::Body,
        window: Window::Step,
        table: true,
        get: Get::Observed(|m| m.step_peak_torque_nm),
    },
    MetricDef {
        key: "outage_max_error_m",
        label: "largest belief error in an outage",
        unit: "m",
        shape: Shape::One,
        window: Window::Whole,
        table: true,
        get: Get::OptReal(|m| m.outage_max_error_m),
    },
    MetricDef {
        key: "outage_recovery_time_s",
        label: "longest recovery after an outage",
        unit: "s",
        shape: Shape::One,
        window: Window::Whole,
        table: true,
        get: Get::OptReal(|m| m.outage_recovery_time_s),
    },
    MetricDef {
        key: "outages",
        label: "position outages",
        unit: "",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Outages(|m| &m.outages),
    },
    MetricDef {
        key: "observer_stable",
        label: "observers stable",
        unit: "",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Flag(|m| m.observer_stable),
    },
    MetricDef {
        key: "observers",
        label: "observer reports",
        unit: "",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Reports(|m| &m.observers),
    },
    MetricDef {
        key: "diverged",
        label: "diverged",
        unit: "",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Flag(|m| m.diverged),
    },
    MetricDef {
        key: "divergence_time_s",
        label: "divergence time",
        unit: "s",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::OptReal(|m| m.divergence_time_s),
    },
    MetricDef {
        key: "divergence_cause",
        label: "divergence cause",
        unit: "",
        shape: Shape::One,
        window: Window::None,
        table: false,
        get: Get::Text(|m| m.divergence_cause.as_deref()),
    },
];
