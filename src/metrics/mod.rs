//! What the paper's Table 4 and Section 4.2 measure, and what a control engineer adds to it, accumulated
//! step by step so that a run needs no trace to be scored.
//!
//! Every error statistic is kept for the whole run and for the window t ≥ `metrics.transient`. The
//! [`registry`] is the one table of what each metric is (JSON key, label, unit, shape, window, getter): the
//! JSON, the CSV of the analysis tools, the terminal tables, the app's grid, the report and the metric
//! selectors all read it.

mod accumulator;
pub mod registry;
pub mod step_response;

use crate::control::observer::ObserverReport;
pub use crate::support::format::format_value;
pub use accumulator::{MetricsAccumulator, peak_bound};
pub use registry::{METRICS, MetricDef, Shape};

/// The share of steps at which the rotors could not realise the command before a run says so.
pub const SATURATED_FRACTION: f64 = 0.01;

/// The metrics of one run. Field names are the JSON keys (see [`registry`]) and carry their units; `[x, y, z]` per axis,
/// `[u1, u2, u3, u4]` per control input; null where a quantity does not apply (no observer) or is undefined.
/// `Serialize` is the registry's (its keys are these field names); the derived `Deserialize` reads it
/// back (shards travel this way).
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
pub struct Metrics {
    pub controller: String,
    /// What the thrust and torques acted through: real rotors, or the paper's ideal wrench.
    pub actuation: crate::model::Actuation,
    pub steps: usize,
    /// Simulated time actually run (s).
    pub sim_time_s: f64,
    /// Wall time of the simulation loop alone (s).
    pub wall_time_s: f64,
    pub transient_s: f64,
    pub position_rmse_m: [f64; 3],
    pub position_rmse_after_transient_m: [f64; 3],
    pub position_max_error_m: [f64; 3],
    pub position_max_error_after_transient_m: [f64; 3],
    pub attitude_rmse_deg: [f64; 3],
    pub attitude_rmse_after_transient_deg: [f64; 3],
    pub attitude_max_error_deg: [f64; 3],
    pub attitude_max_error_after_transient_deg: [f64; 3],
    /// d_f − d̂ (N).
    pub force_disturbance_estimation_rmse_n: Option<[f64; 3]>,
    pub force_disturbance_estimation_rmse_after_transient_n: Option<[f64; 3]>,
    pub force_disturbance_estimation_max_error_n: Option<[f64; 3]>,
    pub force_disturbance_estimation_max_error_after_transient_n: Option<[f64; 3]>,
    /// d_f − (d̂ + k m e_o) (N): what the law actually cancels.
    pub compensated_force_disturbance_estimation_rmse_n: Option<[f64; 3]>,
    pub compensated_force_disturbance_estimation_rmse_after_transient_n: Option<[f64; 3]>,
    pub compensated_force_disturbance_estimation_max_error_n: Option<[f64; 3]>,
    /// The same against the total disturbance of the observer's model (injected + what the controller's
    /// model does not explain, see `StepRecord::force_disturbance_total`): d_total − d̂ (N).
    pub force_disturbance_estimation_total_rmse_n: Option<[f64; 3]>,
    pub force_disturbance_estimation_total_rmse_after_transient_n: Option<[f64; 3]>,
    /// d_total − (d̂ + k m e_o) (N).
    pub compensated_force_disturbance_estimation_total_rmse_n: Option<[f64; 3]>,
    pub compensated_force_disturbance_estimation_total_rmse_after_transient_n: Option<[f64; 3]>,
    /// D − D̂ with the paper's truth, eq. 46 (rad/s²).
    pub attitude_disturbance_estimation_rmse_rad_s2: Option<[f64; 3]>,
    pub attitude_disturbance_estimation_max_error_rad_s2: Option<[f64; 3]>,
    /// The same after the transient: the whole-run maxima are the disturbances at t = 0, when D̂ starts from
    /// zero.
    pub attitude_disturbance_estimation_rmse_after_transient_rad_s2: Option<[f64; 3]>,
    pub attitude_disturbance_estimation_max_error_after_transient_rad_s2: Option<[f64; 3]>,
    /// (η̈ − u/I) − D̂: the truth of the observer's own model (rad/s²).
    pub attitude_disturbance_estimation_kinematic_rmse_rad_s2: Option<[f64; 3]>,
    pub attitude_disturbance_estimation_kinematic_max_error_rad_s2: Option<[f64; 3]>,
    /// (η̈ − u/I) − (D̂ + k e_o) (rad/s²).
    pub compensated_attitude_disturbance_estimation_kinematic_rmse_rad_s2: Option<[f64; 3]>,
    /// When |d_f − d̂| entered the band `settle_fraction` × peak |d_f| for good (s).
    pub force_disturbance_settling_time_s: Option<[Option<f64>; 3]>,
    pub compensated_force_disturbance_settling_time_s: Option<[Option<f64>; 3]>,
    pub thrust_min_n: f64,
    pub thrust_max_n: f64,
    /// Σ|u[k] − u[k−1]| / T: chattering.
    pub control_total_variation_per_s: [f64; 4],
    pub control_total_variation_after_transient_per_s: [f64; 4],
    pub peak_gyroscopic_torque_nm: [f64; 3],
    /// Fraction of steps whose rotor command needed ωi² < 0 or above the maximum speed.
    pub rotor_command_unrealisable_fraction: f64,
    /// The time the rotors spent saturated, the command out of their reach (s); None with the ideal
    /// wrench, which never saturates.
    pub rotor_saturated_time_s: Option<f64>,
    /// With a battery: the energy drawn (Wh), the lowest terminal voltage (V) and the state of charge at
    /// the end; None without one.
    pub battery_energy_wh: Option<f64>,
    pub battery_lowest_voltage_v: Option<f64>,
    pub battery_charge_left_fraction: Option<f64>,
    /// Fraction of steps whose roll or pitch command hit the tilt limit.
    pub tilt_limited_fraction: f64,
    /// Belief − truth, p̂ − p (m), v̂ − v (m/s), η̂ − η (deg), over the whole run; None with the ideal
    /// estimator.
    pub belief_position_rmse_m: Option<[f64; 3]>,
    pub belief_position_max_error_m: Option<[f64; 3]>,
    pub belief_velocity_rmse_m_s: Option<[f64; 3]>,
    pub belief_velocity_max_error_m_s: Option<[f64; 3]>,
    pub belief_attitude_rmse_deg: Option<[f64; 3]>,
    pub belief_attitude_max_error_deg: Option<[f64; 3]>,
    /// Standard deviation of each rotor's speed after the transient (rad/s): with noisy sensors, the
    /// actuator activity the noise drives (beside the control's total variation).
    /// None with the ideal wrench, which has no rotors.
    pub rotor_speed_std_after_transient_rad_s: Option<Vec<f64>>,
    /// Fraction of the position fixes due that were lost (outages and drops); None without sensors.
    pub position_fixes_lost_fraction: Option<f64>,
    /// A step test's metrics on its axis (`[trajectory.test] kind = "step"`, see [`step_response`]); None
    /// without one. The axis, then rise time (10–90 %), overshoot (%), settling time (2 %), steady-state
    /// error (% of the step) and the peak commanded thrust and torques in the step's window.
    pub step_axis: Option<String>,
    pub step_rise_time_s: Option<f64>,
    pub step_overshoot_pct: Option<f64>,
    pub step_settling_time_s: Option<f64>,
    pub step_steady_state_error_pct: Option<f64>,
    pub step_peak_thrust_n: Option<f64>,
    pub step_peak_torque_nm: Option<[f64; 3]>,
    /// The largest belief position error |p̂ − p| during any scheduled outage (m); None without one.
    pub outage_max_error_m: Option<f64>,
    /// The longest recovery time of the outages (s); None without outages or when one never recovered.
    /// Only the outages the run reached are counted (and listed in `outages`).
    pub outage_recovery_time_s: Option<f64>,
    /// Each scheduled outage.
    pub outages: Vec<OutageReport>,
    pub observer_stable: bool,
    pub observers: Vec<ObserverReport>,
    pub diverged: bool,
    pub divergence_time_s: Option<f64>,
    pub divergence_cause: Option<String>,
}

/// What one scheduled position outage did to the belief's position error |p̂ − p|.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OutageReport {
    pub start_s: f64,
    pub duration_s: f64,
    /// The RMS of |p̂ − p| over the second before the outage (m).
    pub error_before_m: f64,
    /// Largest |p̂ − p| during it (m).
    pub max_error_during_m: f64,
    /// Largest |p̂ − p| after it, up to the next outage or the end (m); None if the run ended first.
    pub max_error_after_m: Option<f64>,
    /// From the outage's end to the first 0.1 s window after it whose RMS of |p̂ − p| is within
    /// max(2 × error_before_m, 1 mm) (s, to the window's first sample); None if none was before the next
    /// outage or the end.
    pub recovery_time_s: Option<f64>,
}

/// One line of a metrics table: a metric of the run (its label, unit and axes are the registry's) and its
/// values per component (None: not applicable).
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub metric: &'static MetricDef,
    pub values: Vec<Option<f64>>,
}

impl Metrics {
    /// The run's metric table: the registry's metrics marked for it, per axis or per input (a step test's
    /// only when the run had one).
    pub fn rows(&self) -> Vec<Row> {
        METRICS
            .iter()
            .filter(|d| d.table && (d.window != registry::Window::Step || self.step_axis.is_some()))
            .map(|d| Row { metric: d, values: d.values(self).expect("table metrics are numeric") })
            .collect()
    }

    /// What in the run is probably not what was meant, each in a sentence.
    pub fn warnings(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        if self.rotor_command_unrealisable_fraction > SATURATED_FRACTION {
            let share = 100.0 * self.rotor_command_unrealisable_fraction;
            warnings.push(match self.actuation {
                crate::model::Actuation::Rotors => format!(
                    "{} asked the rotors for more than they can give at {share:.1} % of the steps (a speed outside \
                     [vehicle.rotors.min_speed, vehicle.rotors.max_speed]): they saturated and gave what they could, \
                     yaw first given up, then thrust, then roll and pitch",
                    self.controller
                ),
                crate::model::Actuation::Wrench => format!(
                    "{}'s command needed rotor speeds no rotor has (spinning backwards, or past \
                     vehicle.rotors.max_speed) at {share:.1} % of the steps; vehicle.actuation = \"wrench\" applied it \
                     anyway, which no vehicle can do",
                    self.controller
                ),
            });
        }
        if self.battery_charge_left_fraction == Some(0.0) {
            warnings.push(format!(
                "{}'s battery ran empty (vehicle.battery.capacity_mah): the rest of the run flew on an empty pack's \
                 voltage, which no pack holds",
                self.controller
            ));
        }
        if self.tilt_limited_fraction > 0.5 {
            // The Euler-angle laws limit roll and pitch; se3 and px4 the tilt itself, px4 under PX4's name.
            use crate::control::ControllerKind;
            let (what, key) = match ControllerKind::from_name(&self.controller) {
                Some(ControllerKind::Px4) => ("tilt command", "controller.px4.MPC_TILTMAX_AIR"),
                Some(ControllerKind::Se3) => ("tilt command", "controller.max_tilt_deg"),
                _ => ("roll or pitch command", "controller.max_tilt_deg"),
            };
            warnings.push(format!(
                "{} spent {:.0} % of the run with its {what} at {key}: the tilt limit, not the controller, shaped \
                 this run",
                self.controller,
                100.0 * self.tilt_limited_fraction
            ));
        }
        warnings
    }

    /// A one-paragraph status line: finished, or diverged when and why; and the observers' verdict.
    pub fn status_line(&self) -> String {
        let run = match (&self.divergence_time_s, &self.divergence_cause) {
            (Some(t), Some(cause)) => format!("DIVERGED at t = {t:.3} s: {cause}"),
            _ => format!("finished {:.3} s in {} steps", self.sim_time_s, self.steps),
        };
        let observers = if self.observers.is_empty() {
            "no observer".to_string()
        } else if self.observer_stable {
            "observers stable (Routh–Hurwitz)".to_string()
        } else {
            self.observers.iter().filter_map(|o| o.violation()).collect::<Vec<_>>().join("; ")
        };
        format!("{}: {run}; {observers}", self.controller)
    }

    /// The metrics as a Markdown table, for recordings and reports.
    pub fn markdown(&self) -> String {
        let mut out = format!("**{}**\n\n| metric | unit | values |\n|---|---|---|\n", self.status_line());
        for r in self.rows() {
            let values: Vec<String> = r.values.iter().map(|v| format_value(*v)).collect();
            out.push_str(&format!("| {} | {} | {} |\n", r.metric.label, r.metric.unit, values.join(" · ")));
        }
        out
    }
}
