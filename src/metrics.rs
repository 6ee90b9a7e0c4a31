//! What the paper's Table 4 and Section 4.2 measure, and what a control engineer adds to it, accumulated
//! step by step so that a run needs no trace to be scored.
//!
//! Every error statistic is kept for the whole run and for the window t ≥ `metrics.transient`.

use glam::DVec3;
use serde::Serialize;

use crate::control::ControllerKind;
use crate::disturbance::DisturbanceParams;
pub use crate::format::format_value;
use crate::observer::ObserverReport;
use crate::scenario::Scenario;
use crate::step::{Divergence, StepRecord};

/// Root-mean-square and largest absolute value per axis.
#[derive(Clone, Copy, Debug, Default)]
struct AxisStats {
    sum_sq: DVec3,
    max_abs: DVec3,
    n: usize,
}

impl AxisStats {
    #[inline]
    fn push(&mut self, e: DVec3) {
        self.sum_sq += e * e;
        self.max_abs = self.max_abs.max(e.abs());
        self.n += 1;
    }
    fn rmse(&self) -> [f64; 3] {
        if self.n == 0 { [f64::NAN; 3] } else { (self.sum_sq / self.n as f64).to_array().map(f64::sqrt) }
    }
    fn max(&self) -> [f64; 3] {
        if self.n == 0 { [f64::NAN; 3] } else { self.max_abs.to_array() }
    }
}

/// Whole run and after the transient.
#[derive(Clone, Copy, Debug, Default)]
struct Windowed {
    all: AxisStats,
    after: AxisStats,
}

impl Windowed {
    #[inline]
    fn push(&mut self, e: DVec3, after: bool) {
        self.all.push(e);
        if after {
            self.after.push(e);
        }
    }
}

/// The last time an error left its settling band, per axis.
#[derive(Clone, Copy, Debug)]
struct Settling {
    band: DVec3,
    last_outside: [Option<f64>; 3],
}

impl Settling {
    fn new(band: DVec3) -> Self {
        Self { band, last_outside: [None; 3] }
    }
    #[inline]
    fn push(&mut self, t: f64, e: DVec3) {
        for i in 0..3 {
            if e[i].abs() > self.band[i] {
                self.last_outside[i] = Some(t);
            }
        }
    }
    /// Per axis: when the error entered the band for good (the step after its last excursion); None for an
    /// axis without disturbance or one that was still outside at the end.
    fn times(&self, end: f64, dt: f64) -> [Option<f64>; 3] {
        std::array::from_fn(|i| {
            if self.band[i] <= 0.0 {
                return None;
            }
            match self.last_outside[i] {
                None => Some(0.0),
                Some(t) if t + dt < end - 0.5 * dt => Some(t + dt),
                Some(_) => None,
            }
        })
    }
}

/// Accumulates the metrics of a run, step by step.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    controller: ControllerKind,
    transient: f64,
    observers: Vec<ObserverReport>,
    has_observer: bool,
    position: Windowed,
    attitude: Windowed,
    force_raw: Windowed,
    force_compensated: Windowed,
    force_total_raw: Windowed,
    force_total_compensated: Windowed,
    attitude_disturbance: Windowed,
    attitude_disturbance_kinematic: Windowed,
    attitude_disturbance_compensated_kinematic: Windowed,
    settle_raw: Settling,
    settle_compensated: Settling,
    thrust_min: f64,
    thrust_max: f64,
    previous_u: Option<[f64; 4]>,
    variation: [f64; 4],
    variation_after: [f64; 4],
    steps_after: usize,
    peak_gyroscopic: DVec3,
    unrealisable: usize,
    tilt_limited: usize,
}

impl MetricsAccumulator {
    /// An empty accumulator for a run of `scenario` flown by `controller`.
    pub fn new(scenario: &Scenario, controller: ControllerKind, observers: Vec<ObserverReport>) -> Self {
        let band = peak_bound(&scenario.disturbance.force) * scenario.metrics.settle_fraction;
        Self {
            controller,
            transient: scenario.metrics.transient,
            observers,
            has_observer: controller.has_observer(),
            position: Windowed::default(),
            attitude: Windowed::default(),
            force_raw: Windowed::default(),
            force_compensated: Windowed::default(),
            force_total_raw: Windowed::default(),
            force_total_compensated: Windowed::default(),
            attitude_disturbance: Windowed::default(),
            attitude_disturbance_kinematic: Windowed::default(),
            attitude_disturbance_compensated_kinematic: Windowed::default(),
            settle_raw: Settling::new(band),
            settle_compensated: Settling::new(band),
            thrust_min: f64::INFINITY,
            thrust_max: f64::NEG_INFINITY,
            previous_u: None,
            variation: [0.0; 4],
            variation_after: [0.0; 4],
            steps_after: 0,
            peak_gyroscopic: DVec3::ZERO,
            unrealisable: 0,
            tilt_limited: 0,
        }
    }

    /// Adds one step.
    #[inline]
    pub fn push(&mut self, r: &StepRecord) {
        let after = r.t >= self.transient - 1e-12;
        self.position.push(r.position_error(), after);
        self.attitude.push(r.attitude_error() * (180.0 / std::f64::consts::PI), after);
        if let Some(est) = &r.control.position_estimate {
            let raw = r.force_disturbance - est.disturbance;
            let compensated = r.force_disturbance - est.compensated_disturbance;
            self.force_raw.push(raw, after);
            self.force_compensated.push(compensated, after);
            self.settle_raw.push(r.t, raw);
            self.settle_compensated.push(r.t, compensated);
            self.force_total_raw.push(r.force_disturbance_total - est.disturbance, after);
            self.force_total_compensated.push(r.force_disturbance_total - est.compensated_disturbance, after);
        }
        if let Some(est) = &r.control.attitude_estimate {
            self.attitude_disturbance.push(r.attitude_disturbance - est.disturbance, after);
            self.attitude_disturbance_kinematic.push(r.attitude_disturbance_kinematic - est.disturbance, after);
            self.attitude_disturbance_compensated_kinematic
                .push(r.attitude_disturbance_kinematic - est.compensated_disturbance, after);
        }
        self.thrust_min = self.thrust_min.min(r.applied[0]);
        self.thrust_max = self.thrust_max.max(r.applied[0]);
        let u = r.control.u;
        if let Some(prev) = self.previous_u {
            for i in 0..4 {
                let d = (u[i] - prev[i]).abs();
                self.variation[i] += d;
                if after {
                    self.variation_after[i] += d;
                }
            }
        }
        if after {
            self.steps_after += 1;
        }
        self.previous_u = Some(u);
        self.peak_gyroscopic = self.peak_gyroscopic.max(r.gyroscopic_torque.abs());
        self.unrealisable += usize::from(r.unrealisable);
        self.tilt_limited += usize::from(r.control.tilt_limited);
    }

    /// The metrics after `steps` steps of `dt`, with the run's wall time and divergence.
    pub fn finish(&self, steps: usize, dt: f64, wall_time_s: f64, divergence: Option<Divergence>) -> Metrics {
        let duration = steps as f64 * dt;
        let per_second = |tv: [f64; 4], span: f64| tv.map(|v| if span > 0.0 { v / span } else { f64::NAN });
        let observed = |w: &Windowed, f: fn(&AxisStats) -> [f64; 3], after: bool| {
            self.has_observer.then(|| f(if after { &w.after } else { &w.all }))
        };
        let frac = |n: usize| {
            if steps > 0 { n as f64 / steps as f64 } else { 0.0 }
        };
        Metrics {
            controller: self.controller.name().to_string(),
            steps,
            sim_time_s: duration,
            wall_time_s,
            transient_s: self.transient,
            position_rmse_m: self.position.all.rmse(),
            position_rmse_after_transient_m: self.position.after.rmse(),
            position_max_error_m: self.position.all.max(),
            position_max_error_after_transient_m: self.position.after.max(),
            attitude_rmse_deg: self.attitude.all.rmse(),
            attitude_rmse_after_transient_deg: self.attitude.after.rmse(),
            attitude_max_error_deg: self.attitude.all.max(),
            attitude_max_error_after_transient_deg: self.attitude.after.max(),
            force_disturbance_estimation_rmse_n: observed(&self.force_raw, AxisStats::rmse, false),
            force_disturbance_estimation_rmse_after_transient_n: observed(&self.force_raw, AxisStats::rmse, true),
            force_disturbance_estimation_max_error_n: observed(&self.force_raw, AxisStats::max, false),
            force_disturbance_estimation_max_error_after_transient_n: observed(&self.force_raw, AxisStats::max, true),
            compensated_force_disturbance_estimation_rmse_n: observed(&self.force_compensated, AxisStats::rmse, false),
            compensated_force_disturbance_estimation_rmse_after_transient_n: observed(
                &self.force_compensated,
                AxisStats::rmse,
                true,
            ),
            compensated_force_disturbance_estimation_max_error_n: observed(
                &self.force_compensated,
                AxisStats::max,
                false,
            ),
            force_disturbance_estimation_total_rmse_n: observed(&self.force_total_raw, AxisStats::rmse, false),
            force_disturbance_estimation_total_rmse_after_transient_n: observed(
                &self.force_total_raw,
                AxisStats::rmse,
                true,
            ),
            compensated_force_disturbance_estimation_total_rmse_n: observed(
                &self.force_total_compensated,
                AxisStats::rmse,
                false,
            ),
            compensated_force_disturbance_estimation_total_rmse_after_transient_n: observed(
                &self.force_total_compensated,
                AxisStats::rmse,
                true,
            ),
            attitude_disturbance_estimation_rmse_rad_s2: observed(&self.attitude_disturbance, AxisStats::rmse, false),
            attitude_disturbance_estimation_max_error_rad_s2: observed(
                &self.attitude_disturbance,
                AxisStats::max,
                false,
            ),
            attitude_disturbance_estimation_rmse_after_transient_rad_s2: observed(
                &self.attitude_disturbance,
                AxisStats::rmse,
                true,
            ),
            attitude_disturbance_estimation_max_error_after_transient_rad_s2: observed(
                &self.attitude_disturbance,
                AxisStats::max,
                true,
            ),
            attitude_disturbance_estimation_kinematic_rmse_rad_s2: observed(
                &self.attitude_disturbance_kinematic,
                AxisStats::rmse,
                false,
            ),
            attitude_disturbance_estimation_kinematic_max_error_rad_s2: observed(
                &self.attitude_disturbance_kinematic,
                AxisStats::max,
                false,
            ),
            compensated_attitude_disturbance_estimation_kinematic_rmse_rad_s2: observed(
                &self.attitude_disturbance_compensated_kinematic,
                AxisStats::rmse,
                false,
            ),
            force_disturbance_settling_time_s: self.has_observer.then(|| self.settle_raw.times(duration, dt)),
            compensated_force_disturbance_settling_time_s: self
                .has_observer
                .then(|| self.settle_compensated.times(duration, dt)),
            thrust_min_n: self.thrust_min,
            thrust_max_n: self.thrust_max,
            control_total_variation_per_s: per_second(self.variation, duration),
            control_total_variation_after_transient_per_s: per_second(
                self.variation_after,
                self.steps_after as f64 * dt,
            ),
            peak_gyroscopic_torque_nm: self.peak_gyroscopic.to_array(),
            rotor_command_unrealisable_fraction: frac(self.unrealisable),
            tilt_limited_fraction: frac(self.tilt_limited),
            observer_stable: self.observers.iter().all(|o| o.stable),
            observers: self.observers.clone(),
            diverged: divergence.is_some(),
            divergence_time_s: divergence.as_ref().map(|d| d.time),
            divergence_cause: divergence.map(|d| d.cause),
        }
    }
}

/// An upper bound of |d| per axis: the sum of its sinusoid amplitudes, its constant, its largest gust and
/// three standard deviations of its random part. For the paper's disturbances it is the amplitude A.
pub fn peak_bound(d: &DisturbanceParams) -> DVec3 {
    let mut bound = d.amplitude.abs() + d.constant.abs() + 3.0 * d.random.std;
    for s in &d.sinusoids {
        bound += s.amplitude.abs();
    }
    let gust = d.gusts.iter().fold(DVec3::ZERO, |m, g| m.max(g.value.abs()));
    bound + gust
}

/// The metrics of one run. Field names are the JSON keys and carry their units; `[x, y, z]` per axis,
/// `[u1, u2, u3, u4]` per control input; null where a quantity does not apply (no observer) or is undefined.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    pub controller: String,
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
    /// Fraction of steps whose roll or pitch command hit the tilt limit.
    pub tilt_limited_fraction: f64,
    pub observer_stable: bool,
    pub observers: Vec<ObserverReport>,
    pub diverged: bool,
    pub divergence_time_s: Option<f64>,
    pub divergence_cause: Option<String>,
}

/// One line of a metrics table: a label, a unit and one value per axis or input (None: not applicable).
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub label: &'static str,
    /// The unit of every value; for a per-input row, `unit_of` gives u1's and u2..u4's apart.
    pub unit: &'static str,
    /// What each value is of: x, y, z; φ, θ, ψ; u1..u4; min, max; or one unnamed value.
    pub axes: &'static [&'static str],
    pub values: Vec<Option<f64>>,
}

impl Row {
    /// The unit of value `i`: per-input rates are N/s for the thrust u1 and N·m/s for the torques.
    pub fn unit_of(&self, i: usize) -> &'static str {
        match (self.unit, i) {
            ("N/s | N·m/s", 0) => "N/s",
            ("N/s | N·m/s", _) => "N·m/s",
            (unit, _) => unit,
        }
    }
}

fn some<const N: usize>(v: [f64; N]) -> Vec<Option<f64>> {
    v.iter().map(|x| Some(*x)).collect()
}

fn maybe<const N: usize>(v: Option<[f64; N]>) -> Vec<Option<f64>> {
    v.map_or(vec![None; N], some)
}

impl Metrics {
    /// The main metrics as table rows, per axis (x, y, z / φ, θ, ψ) or per input (u1..u4).
    pub fn rows(&self) -> Vec<Row> {
        let row = |label: &'static str, unit, values: Vec<Option<f64>>| {
            let axes: &'static [&'static str] = match values.len() {
                4 => &["u1", "u2", "u3", "u4"],
                3 if label.starts_with("att") => &["φ", "θ", "ψ"],
                3 => &["x", "y", "z"],
                2 => &["min", "max"],
                _ => &[""],
            };
            Row { label, unit, axes, values }
        };
        let settle = |v: Option<[Option<f64>; 3]>| v.map_or(vec![None; 3], |a| a.to_vec());
        vec![
            row("position RMSE", "m", some(self.position_rmse_m)),
            row("position RMSE after transient", "m", some(self.position_rmse_after_transient_m)),
            row("position max error", "m", some(self.position_max_error_m)),
            row("position max error after transient", "m", some(self.position_max_error_after_transient_m)),
            row("attitude RMSE", "deg", some(self.attitude_rmse_deg)),
            row("attitude RMSE after transient", "deg", some(self.attitude_rmse_after_transient_deg)),
            row("attitude max error", "deg", some(self.attitude_max_error_deg)),
            row("force dist. est. RMSE (d̂)", "N", maybe(self.force_disturbance_estimation_rmse_n)),
            row("force dist. est. max error (d̂)", "N", maybe(self.force_disturbance_estimation_max_error_n)),
            row(
                "force dist. est. RMSE (d̂ + k m e_o)",
                "N",
                maybe(self.compensated_force_disturbance_estimation_rmse_n),
            ),
            row(
                "force dist. est. RMSE vs total (d̂ + k m e_o)",
                "N",
                maybe(self.compensated_force_disturbance_estimation_total_rmse_n),
            ),
            row("force dist. est. settling (d̂)", "s", settle(self.force_disturbance_settling_time_s)),
            row(
                "att. dist. est. RMSE (eq. 46 truth)",
                "rad/s²",
                maybe(self.attitude_disturbance_estimation_rmse_rad_s2),
            ),
            row(
                "att. dist. est. max error (eq. 46 truth)",
                "rad/s²",
                maybe(self.attitude_disturbance_estimation_max_error_rad_s2),
            ),
            row(
                "att. dist. est. max error after transient (eq. 46)",
                "rad/s²",
                maybe(self.attitude_disturbance_estimation_max_error_after_transient_rad_s2),
            ),
            row(
                "att. dist. est. RMSE (kinematic truth)",
                "rad/s²",
                maybe(self.attitude_disturbance_estimation_kinematic_rmse_rad_s2),
            ),
            row("peak gyroscopic torque", "N·m", some(self.peak_gyroscopic_torque_nm)),
            row("control total variation", "N/s | N·m/s", some(self.control_total_variation_per_s)),
            row(
                "control total variation after transient",
                "N/s | N·m/s",
                some(self.control_total_variation_after_transient_per_s),
            ),
            row("thrust", "N", vec![Some(self.thrust_min_n), Some(self.thrust_max_n)]),
            row("unrealisable rotor commands", "fraction", vec![Some(self.rotor_command_unrealisable_fraction)]),
            row("tilt-limited steps", "fraction", vec![Some(self.tilt_limited_fraction)]),
        ]
    }

    /// What in the run is probably not what was meant, each in a sentence.
    pub fn warnings(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        if self.tilt_limited_fraction > 0.5 {
            warnings.push(format!(
                "{} spent {:.0} % of the run with its roll or pitch command at controller.max_tilt_deg: the tilt \
                 limit, not the controller, shaped this run",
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
            out.push_str(&format!("| {} | {} | {} |\n", r.label, r.unit, values.join(" · ")));
        }
        out
    }
}
