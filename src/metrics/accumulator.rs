//! The step-by-step accumulation of a run's metrics: per-axis RMSE and maximum over the whole run and
//! over t ≥ `metrics.transient`, settling times, total variation of the control, counters; with an
//! estimator, belief − truth statistics, lost fixes and what each scheduled position outage did. One
//! `push` per step; `finish` turns the sums into [`Metrics`].

use glam::DVec3;

use super::{Metrics, OutageReport};
use crate::control::observer::ObserverReport;
use crate::scenario::Scenario;
use crate::sim::step::{Divergence, StepRecord, StepSink};
use crate::world::disturbance::DisturbanceParams;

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

/// One scheduled position outage's effect on the belief's position error e = |p̂ − p|: the error before is
/// its RMS over the [`OUTAGE_WINDOW`] before the outage's start; the largest e during the outage and after
/// it (until the next outage or the end of the run); the recovery time is when, after the outage's end,
/// the first [`RECOVERY_WINDOW`] lying wholly after it has an RMS within twice the error before (at least
/// 1 mm), measured from the end to that window's first sample (a window, so that one noisy sample neither
/// ends nor prolongs a recovery).
#[derive(Clone, Copy, Debug)]
struct OutageWatch {
    start: f64,
    end: f64,
    /// End of the "after" window: the next outage's start or the end of the run.
    until: f64,
    before: Option<f64>,
    during_max: f64,
    after_max: f64,
    after_seen: bool,
    recovered: Option<f64>,
}

/// The window of the error before an outage (s).
const OUTAGE_WINDOW: f64 = 1.0;
/// The window of the error after it that judges recovery (s).
const RECOVERY_WINDOW: f64 = 0.1;

/// The RMS of the last `len` values pushed (of fewer at the start).
#[derive(Clone, Debug, Default)]
struct TrailingRms {
    len: usize,
    squares: std::collections::VecDeque<f64>,
    sum: f64,
}

impl TrailingRms {
    #[inline]
    fn push(&mut self, e: f64) -> f64 {
        self.squares.push_back(e * e);
        self.sum += e * e;
        if self.squares.len() > self.len {
            self.sum -= self.squares.pop_front().unwrap_or(0.0);
        }
        (self.sum.max(0.0) / self.squares.len() as f64).sqrt()
    }
}

impl OutageWatch {
    /// Takes the error `e` at `t` (step `dt`), with its RMS over the last [`OUTAGE_WINDOW`] and the last
    /// [`RECOVERY_WINDOW`].
    #[inline]
    fn push(&mut self, (t, dt): (f64, f64), e: f64, (before_window, recent): (f64, f64)) {
        let eps = 1e-9;
        if t < self.start - eps {
            return;
        }
        let before = *self.before.get_or_insert(before_window);
        if t < self.end - eps {
            self.during_max = self.during_max.max(e);
        } else if t < self.until - eps {
            self.after_max = self.after_max.max(e);
            self.after_seen = true;
            let window_start = t - RECOVERY_WINDOW + dt;
            if self.recovered.is_none() && window_start >= self.end - eps && recent <= (2.0 * before).max(1e-3) {
                self.recovered = Some(window_start - self.end);
            }
        }
    }

    fn report(&self) -> OutageReport {
        OutageReport {
            start_s: self.start,
            duration_s: self.end - self.start,
            error_before_m: self.before.unwrap_or(f64::NAN),
            max_error_during_m: self.during_max,
            max_error_after_m: self.after_seen.then_some(self.after_max),
            recovery_time_s: self.recovered,
        }
    }
}

/// Accumulates the metrics of a run, step by step.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    /// The controller's name.
    controller: String,
    actuation: crate::model::Actuation,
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
    /// Σ V I dt (J), the lowest V and the last charge, with a battery.
    battery_energy: f64,
    battery_lowest: f64,
    battery_charge: Option<f64>,
    tilt_limited: usize,
    /// An estimator makes the belief (not the ideal one).
    has_belief: bool,
    belief_position: AxisStats,
    belief_velocity: AxisStats,
    belief_attitude: AxisStats,
    /// Rotor speeds after the transient: the first value (a shift against cancellation), Σ(ω − ω₀) and
    /// Σ(ω − ω₀)².
    rotor_shift: Option<crate::model::PerRotor>,
    rotor_sum: crate::model::PerRotor,
    rotor_sum_sq: crate::model::PerRotor,
    /// How many rotors the vehicle has.
    rotor_count: usize,
    fixes_due: usize,
    fixes_lost: usize,
    outages: Vec<OutageWatch>,
    /// The RMS of |p̂ − p| (m) over the last second and the last tenth of a second.
    trailing: TrailingRms,
    recent: TrailingRms,
    /// A step test's metrics, when the scenario has one.
    step: Option<super::step_response::StepWatch>,
    dt: f64,
}

impl MetricsAccumulator {
    /// An empty accumulator for a run of `scenario` flown by `controller`.
    pub fn new(scenario: &Scenario, controller: String, observers: Vec<ObserverReport>) -> Self {
        let band = peak_bound(&scenario.disturbance.force) * scenario.metrics.settle_fraction;
        let mut windows: Vec<[f64; 2]> = scenario.sensors.position.outages.clone();
        windows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let outages = (0..windows.len())
            .map(|i| {
                let [start, duration] = windows[i];
                OutageWatch {
                    start,
                    end: start + duration,
                    until: windows.get(i + 1).map_or(f64::INFINITY, |w| w[0]),
                    before: None,
                    during_max: 0.0,
                    after_max: 0.0,
                    after_seen: false,
                    recovered: None,
                }
            })
            .collect();
        let has_belief = scenario.estimator.kind != crate::estimator::EstimatorKind::Ideal;
        // A controller has observers exactly when it reports on them (a plug-in's too).
        let has_observer = !observers.is_empty();
        Self {
            controller,
            actuation: scenario.vehicle.actuation,
            transient: scenario.metrics.transient,
            observers,
            has_observer,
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
            battery_energy: 0.0,
            battery_lowest: f64::INFINITY,
            battery_charge: None,
            tilt_limited: 0,
            has_belief,
            belief_position: AxisStats::default(),
            belief_velocity: AxisStats::default(),
            belief_attitude: AxisStats::default(),
            rotor_shift: None,
            rotor_sum: [0.0; crate::model::MAX_ROTORS],
            rotor_sum_sq: [0.0; crate::model::MAX_ROTORS],
            rotor_count: scenario.vehicle.params.rotor_count(),
            fixes_due: 0,
            fixes_lost: 0,
            outages: if has_belief { outages } else { Vec::new() },
            trailing: TrailingRms {
                len: ((OUTAGE_WINDOW / scenario.sim.dt).round() as usize).max(1),
                ..TrailingRms::default()
            },
            recent: TrailingRms {
                len: ((RECOVERY_WINDOW / scenario.sim.dt).round() as usize).max(1),
                ..TrailingRms::default()
            },
            step: super::step_response::StepWatch::new(&scenario.trajectory.test),
            dt: scenario.sim.dt,
        }
    }

    /// The position and attitude errors of a record.
    #[inline]
    fn push_tracking(&mut self, r: &StepRecord) {
        let after = r.t >= self.transient - 1e-12;
        self.position.push(r.position_error(), after);
        self.attitude.push(r.attitude_error() * (180.0 / std::f64::consts::PI), after);
    }

    /// Adds one step.
    #[inline]
    pub fn push(&mut self, r: &StepRecord) {
        let after = r.t >= self.transient - 1e-12;
        self.push_tracking(r);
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
            if let Some(speed) = r.rotor_speed {
                let shift = *self.rotor_shift.get_or_insert(speed);
                for (i, (w, w0)) in speed.iter().zip(shift).enumerate().take(self.rotor_count) {
                    let d = w - w0;
                    self.rotor_sum[i] += d;
                    self.rotor_sum_sq[i] += d * d;
                }
            }
        }
        if let Some(p) = self.push_belief(r) {
            let e = p.length();
            if !self.outages.is_empty() {
                let windows = (self.trailing.push(e), self.recent.push(e));
                for o in &mut self.outages {
                    o.push((r.t, self.dt), e, windows);
                }
            }
        }
        if r.samples.position.is_some() || r.samples.position_lost {
            self.fixes_due += 1;
            self.fixes_lost += usize::from(r.samples.position_lost);
        }
        self.previous_u = Some(u);
        self.peak_gyroscopic = self.peak_gyroscopic.max(r.gyroscopic_torque.abs());
        self.unrealisable += usize::from(r.unrealisable);
        if let Some(b) = &r.battery {
            self.battery_energy += b.voltage * b.current * self.dt;
            self.battery_lowest = self.battery_lowest.min(b.voltage);
            self.battery_charge = Some(b.charge);
        }
        self.tilt_limited += usize::from(r.control.tilt_limited);
        if let Some(step) = &mut self.step {
            step.push(r);
        }
    }

    /// Adds the state found diverged at the start of a step (the run's last record): its tracking and
    /// belief errors count, as the state the run reached; nothing was commanded at it, so the counters of
    /// steps (unrealisable, tilt-limited, after the transient) and the control's variation do not.
    pub fn push_diverged(&mut self, r: &StepRecord) {
        self.push_tracking(r);
        self.push_belief(r);
    }

    /// The belief's errors of a record, if it has a belief; its position error.
    #[inline]
    fn push_belief(&mut self, r: &StepRecord) -> Option<DVec3> {
        r.belief?;
        let (p, v, a) = r.estimation_error();
        self.belief_position.push(p);
        self.belief_velocity.push(v);
        self.belief_attitude.push(a * (180.0 / std::f64::consts::PI));
        Some(p)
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
        let believed = |s: &AxisStats, f: fn(&AxisStats) -> [f64; 3]| self.has_belief.then(|| f(s));
        let n_after = self.steps_after as f64;
        // None with the ideal wrench, which has no rotor speeds.
        let rotor_std = (self.actuation == crate::model::Actuation::Rotors).then(|| {
            (0..self.rotor_count)
                .map(|i| {
                    if self.steps_after < 2 {
                        return f64::NAN;
                    }
                    let mean = self.rotor_sum[i] / n_after;
                    ((self.rotor_sum_sq[i] / n_after - mean * mean).max(0.0) * n_after / (n_after - 1.0)).sqrt()
                })
                .collect()
        });
        // The outages the run reached.
        let outages: Vec<OutageReport> =
            self.outages.iter().filter(|o| o.before.is_some()).map(OutageWatch::report).collect();
        let step = self.step.as_ref().and_then(|s| s.finish(dt));
        Metrics {
            controller: self.controller.clone(),
            actuation: self.actuation,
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
            rotor_saturated_time_s: (self.actuation == crate::model::Actuation::Rotors)
                .then_some(self.unrealisable as f64 * dt),
            battery_energy_wh: self.battery_charge.map(|_| self.battery_energy / 3600.0),
            battery_lowest_voltage_v: self.battery_charge.map(|_| self.battery_lowest),
            battery_charge_left_fraction: self.battery_charge,
            tilt_limited_fraction: frac(self.tilt_limited),
            belief_position_rmse_m: believed(&self.belief_position, AxisStats::rmse),
            belief_position_max_error_m: believed(&self.belief_position, AxisStats::max),
            belief_velocity_rmse_m_s: believed(&self.belief_velocity, AxisStats::rmse),
            belief_velocity_max_error_m_s: believed(&self.belief_velocity, AxisStats::max),
            belief_attitude_rmse_deg: believed(&self.belief_attitude, AxisStats::rmse),
            belief_attitude_max_error_deg: believed(&self.belief_attitude, AxisStats::max),
            rotor_speed_std_after_transient_rad_s: rotor_std,
            // Fixes are due only where there are sensors.
            position_fixes_lost_fraction: (self.fixes_due > 0).then(|| self.fixes_lost as f64 / self.fixes_due as f64),
            step_axis: step.map(|s| s.axis.name().to_string()),
            step_rise_time_s: step.and_then(|s| s.rise_time_s),
            step_overshoot_pct: step.map(|s| s.overshoot_pct),
            step_settling_time_s: step.and_then(|s| s.settling_time_s),
            step_steady_state_error_pct: step.and_then(|s| s.steady_state_error_pct),
            step_peak_thrust_n: step.map(|s| s.peak_thrust_n),
            step_peak_torque_nm: step.map(|s| s.peak_torque_nm),
            outage_max_error_m: outages.iter().map(|o| o.max_error_during_m).reduce(f64::max),
            outage_recovery_time_s: if outages.iter().any(|o| o.recovery_time_s.is_none()) {
                None
            } else {
                outages.iter().filter_map(|o| o.recovery_time_s).reduce(f64::max)
            },
            outages,
            observer_stable: self.observers.iter().all(|o| o.stable),
            observers: self.observers.clone(),
            diverged: divergence.is_some(),
            divergence_time_s: divergence.as_ref().map(|d| d.time),
            divergence_cause: divergence.map(|d| d.cause),
        }
    }
}

/// The accumulator is a sink like any other: the loop hands it every step, and a caller may compose a
/// second one (another transient, another run's window) with its recorder.
impl StepSink for MetricsAccumulator {
    #[inline]
    fn record(&mut self, record: &StepRecord) {
        self.push(record);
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
