//! The one table of metrics: for every JSON key, its label, unit, shape, window and getter. The JSON
//! (`Serialize for Metrics` walks it in order), the analysis tools' CSV and JSON rows, the terminal
//! tables, the app's grid, the report and the metric selectors all read this table; a new metric is a
//! field of [`Metrics`], its accumulation, and one entry here.

use serde::ser::{Serialize, SerializeMap, Serializer};

use super::Metrics;
use crate::control::observer::ObserverReport;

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
    /// Rotors 1..n (up to eight).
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
            Shape::Rotors => &["ω1", "ω2", "ω3", "ω4", "ω5", "ω6", "ω7", "ω8"],
        }
    }

    /// How many components (at most: a per-rotor metric has the vehicle's rotor count).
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
    /// Per rotor, None where it does not apply (no rotor speeds with the ideal wrench).
    PerRotor(fn(&Metrics) -> Option<&[f64]>),
    /// Per axis, None without an observer.
    Observed(fn(&Metrics) -> Option<[f64; 3]>),
    /// Per axis, None without an observer; an axis None when it never settled.
    Times(fn(&Metrics) -> Option<[Option<f64>; 3]>),
    Reports(fn(&Metrics) -> &[ObserverReport]),
    Outages(fn(&Metrics) -> &[super::OutageReport]),
    /// Derived from the others, not stored: what the run's summary warns of.
    Warnings(fn(&Metrics) -> Vec<String>),
}

/// The table's entries, one line each (see [`METRICS`]): the key is `stringify!(field)` and the getter
/// reads that field of [`Metrics`] by the kind named — `Name` a `String`, `Named` a named enum, `Text` an `Option<String>`,
/// `Reports` and `Outages` by reference, `Warnings` by calling the method of that name, every other kind
/// by value.
macro_rules! metrics {
    ($($field:ident: $get:ident, $label:literal, $unit:literal, $shape:ident, $window:ident, $table:literal;)*) => {
        &[$(MetricDef {
            key: stringify!($field),
            label: $label,
            unit: $unit,
            shape: Shape::$shape,
            window: Window::$window,
            table: $table,
            get: getter!($get, $field),
        }),*]
    };
}

/// A [`Get`] reading `field` of [`Metrics`], by the kind of the field.
macro_rules! getter {
    (Name, $field:ident) => {
        Get::Text(|m| Some(m.$field.as_str()))
    };
    (Named, $field:ident) => {
        Get::Text(|m| Some(m.$field.name()))
    };
    (Text, $field:ident) => {
        Get::Text(|m| m.$field.as_deref())
    };
    (Reports, $field:ident) => {
        Get::Reports(|m| &m.$field)
    };
    (Outages, $field:ident) => {
        Get::Outages(|m| &m.$field)
    };
    (PerRotor, $field:ident) => {
        Get::PerRotor(|m| m.$field.as_deref())
    };
    (Warnings, $method:ident) => {
        Get::Warnings(|m| m.$method())
    };
    ($kind:ident, $field:ident) => {
        Get::$kind(|m| m.$field)
    };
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
        !matches!(self.get, Get::Text(_) | Get::Reports(_) | Get::Outages(_) | Get::Warnings(_))
    }

    /// The components of `m` (None: not applicable or undefined; a flag counts 0 or 1), or None for a
    /// metric that is not numeric.
    pub fn values(&self, m: &Metrics) -> Option<Vec<Option<f64>>> {
        let finite = |x: f64| (!x.is_nan()).then_some(x);
        Some(match self.get {
            Get::Text(_) | Get::Reports(_) | Get::Outages(_) | Get::Warnings(_) => return None,
            Get::Count(f) => vec![Some(f(m) as f64)],
            Get::Flag(f) => vec![Some(f64::from(u8::from(f(m))))],
            Get::Real(f) => vec![finite(f(m))],
            Get::OptReal(f) => vec![f(m)],
            Get::Axes(f) => f(m).map(finite).to_vec(),
            Get::Inputs(f) => f(m).map(finite).to_vec(),
            Get::PerRotor(f) => f(m).map_or(vec![None; 4], |v| v.iter().copied().map(finite).collect()),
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
                Get::PerRotor(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Observed(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Times(f) => map.serialize_entry(d.key, &f(self))?,
                Get::Reports(f) => map.serialize_entry(d.key, f(self))?,
                Get::Outages(f) => map.serialize_entry(d.key, f(self))?,
                Get::Warnings(f) => map.serialize_entry(d.key, &f(self))?,
            }
        }
        map.end()
    }
}

/// Every metric, in the JSON's order, one per line:
/// `field: getter, label, unit, shape, window, in the run's table;` the JSON key is the field's name.
pub const METRICS: &[MetricDef] = metrics! {
    controller: Name, "controller", "", One, None, false;
    actuation: Named, "actuation", "", One, None, false;
    steps: Count, "steps", "", One, None, false;
    sim_time_s: Real, "simulated time", "s", One, None, false;
    wall_time_s: Real, "wall time of the loop", "s", One, None, false;
    transient_s: Real, "transient", "s", One, None, false;
    position_rmse_m: Axes, "position RMSE", "m", Position, Whole, true;
    position_rmse_after_transient_m: Axes, "position RMSE after transient", "m", Position, After, true;
    position_max_error_m: Axes, "position max error", "m", Position, Whole, true;
    position_max_error_after_transient_m: Axes, "position max error after transient", "m", Position, After, true;
    attitude_rmse_deg: Axes, "attitude RMSE", "deg", Euler, Whole, true;
    attitude_rmse_after_transient_deg: Axes, "attitude RMSE after transient", "deg", Euler, After, true;
    attitude_max_error_deg: Axes, "attitude max error", "deg", Euler, Whole, true;
    attitude_max_error_after_transient_deg: Axes, "attitude max error after transient", "deg", Euler, After, false;
    force_disturbance_estimation_rmse_n: Observed, "force dist. est. RMSE (d̂)", "N", Position, Whole, true;
    force_disturbance_estimation_rmse_after_transient_n: Observed, "force dist. est. RMSE after transient (d̂)", "N", Position, After, false;
    force_disturbance_estimation_max_error_n: Observed, "force dist. est. max error (d̂)", "N", Position, Whole, true;
    force_disturbance_estimation_max_error_after_transient_n: Observed, "force dist. est. max error after transient (d̂)", "N", Position, After, false;
    compensated_force_disturbance_estimation_rmse_n: Observed, "force dist. est. RMSE (d̂ + k m e_o)", "N", Position, Whole, true;
    compensated_force_disturbance_estimation_rmse_after_transient_n: Observed, "force dist. est. RMSE after transient (d̂ + k m e_o)", "N", Position, After, false;
    compensated_force_disturbance_estimation_max_error_n: Observed, "force dist. est. max error (d̂ + k m e_o)", "N", Position, Whole, false;
    force_disturbance_estimation_total_rmse_n: Observed, "force dist. est. RMSE vs total (d̂)", "N", Position, Whole, false;
    force_disturbance_estimation_total_rmse_after_transient_n: Observed, "force dist. est. RMSE vs total after transient (d̂)", "N", Position, After, false;
    compensated_force_disturbance_estimation_total_rmse_n: Observed, "force dist. est. RMSE vs total (d̂ + k m e_o)", "N", Position, Whole, true;
    compensated_force_disturbance_estimation_total_rmse_after_transient_n: Observed, "force dist. est. RMSE vs total after transient (d̂ + k m e_o)", "N", Position, After, false;
    attitude_disturbance_estimation_rmse_rad_s2: Observed, "att. dist. est. RMSE (eq. 46 truth)", "rad/s²", Euler, Whole, true;
    attitude_disturbance_estimation_max_error_rad_s2: Observed, "att. dist. est. max error (eq. 46 truth)", "rad/s²", Euler, Whole, true;
    attitude_disturbance_estimation_rmse_after_transient_rad_s2: Observed, "att. dist. est. RMSE after transient (eq. 46)", "rad/s²", Euler, After, false;
    attitude_disturbance_estimation_max_error_after_transient_rad_s2: Observed, "att. dist. est. max error after transient (eq. 46)", "rad/s²", Euler, After, true;
    attitude_disturbance_estimation_kinematic_rmse_rad_s2: Observed, "att. dist. est. RMSE (kinematic truth)", "rad/s²", Euler, Whole, true;
    attitude_disturbance_estimation_kinematic_max_error_rad_s2: Observed, "att. dist. est. max error (kinematic truth)", "rad/s²", Euler, Whole, false;
    compensated_attitude_disturbance_estimation_kinematic_rmse_rad_s2: Observed, "att. dist. est. RMSE (kinematic, D̂ + k e_o)", "rad/s²", Euler, Whole, false;
    force_disturbance_settling_time_s: Times, "force dist. est. settling (d̂)", "s", Position, Whole, true;
    compensated_force_disturbance_settling_time_s: Times, "force dist. est. settling (d̂ + k m e_o)", "s", Position, Whole, false;
    thrust_min_n: Real, "thrust min", "N", One, Whole, true;
    thrust_max_n: Real, "thrust max", "N", One, Whole, true;
    control_total_variation_per_s: Inputs, "control total variation", "N/s | N·m/s", Inputs, Whole, true;
    control_total_variation_after_transient_per_s: Inputs, "control total variation after transient", "N/s | N·m/s", Inputs, After, true;
    peak_gyroscopic_torque_nm: Axes, "peak gyroscopic torque", "N·m", Body, Whole, true;
    rotor_command_unrealisable_fraction: Real, "unrealisable rotor commands", "fraction", One, Whole, true;
    rotor_saturated_time_s: OptReal, "time at rotor saturation", "s", One, Whole, false;
    battery_energy_wh: OptReal, "battery energy drawn", "Wh", One, Whole, true;
    battery_lowest_voltage_v: OptReal, "battery lowest voltage", "V", One, Whole, true;
    battery_charge_left_fraction: OptReal, "battery charge at the end", "fraction", One, Whole, true;
    tilt_limited_fraction: Real, "tilt-limited steps", "fraction", One, Whole, true;
    belief_position_rmse_m: Observed, "belief position RMSE", "m", Position, Whole, true;
    belief_position_max_error_m: Observed, "belief position max error", "m", Position, Whole, true;
    belief_velocity_rmse_m_s: Observed, "belief velocity RMSE", "m/s", Position, Whole, true;
    belief_velocity_max_error_m_s: Observed, "belief velocity max error", "m/s", Position, Whole, false;
    belief_attitude_rmse_deg: Observed, "belief attitude RMSE", "deg", Euler, Whole, true;
    belief_attitude_max_error_deg: Observed, "belief attitude max error", "deg", Euler, Whole, false;
    rotor_speed_std_after_transient_rad_s: PerRotor, "rotor speed std after transient", "rad/s", Rotors, After, true;
    position_fixes_lost_fraction: OptReal, "position fixes lost", "fraction", One, Whole, true;
    step_axis: Text, "step test axis", "", One, Step, false;
    step_rise_time_s: OptReal, "step rise time (10-90 %)", "s", One, Step, true;
    step_overshoot_pct: OptReal, "step overshoot", "%", One, Step, true;
    step_settling_time_s: OptReal, "step settling time (2 %)", "s", One, Step, true;
    step_steady_state_error_pct: OptReal, "step steady-state error", "%", One, Step, true;
    step_peak_thrust_n: OptReal, "step peak thrust", "N", One, Step, true;
    step_peak_torque_nm: Observed, "step peak torque", "N·m", Body, Step, true;
    outage_max_error_m: OptReal, "largest belief error in an outage", "m", One, Whole, true;
    outage_recovery_time_s: OptReal, "longest recovery after an outage", "s", One, Whole, true;
    outages: Outages, "position outages", "", One, None, false;
    observer_stable: Flag, "observers stable", "", One, None, false;
    observers: Reports, "observer reports", "", One, None, false;
    diverged: Flag, "diverged", "", One, None, false;
    divergence_time_s: OptReal, "divergence time", "s", One, None, false;
    divergence_cause: Text, "divergence cause", "", One, None, false;
    warnings: Warnings, "warnings", "", One, None, false;
};
