//! Step metrics of a `step` test signal (`[trajectory.test]`), over the window [t0, t0 + T] on the tested
//! axis. With r the reference of the axis (the position reference, the test's tilt or the yaw reference)
//! and r0 = r − v(t) the reference without the signal v, the normalised response is ỹ = (y − r0)/A (y the true position, m, or Euler angle,
//! rad), and:
//!
//! - rise time (10–90 %): t(ỹ first ≥ 0.9) − t(ỹ first ≥ 0.1); None if ỹ never reaches 0.9 in the window;
//! - overshoot (%): 100 · max(0, max ỹ − 1);
//! - settling time (2 %): from t0 to the sample after the last one with |ỹ − 1| > 0.02; None when the
//!   window's last sample is still outside the band, or the run ended before the window;
//! - steady-state error (%): 100 · (1 − mean ỹ over the window's last 10 %); None when the run ended first;
//! - peak control: the largest commanded thrust u1 (N) and |u2|, |u3|, |u4| (N·m) in the window.
//!
//! A step on a moving path measures the path too: step tests are meant for `hover`.

use crate::sim::step::StepRecord;
use crate::world::signal::{SignalAxis, TestSignal};

/// The band of the settling time, as a fraction of the step.
pub const SETTLING_BAND: f64 = 0.02;
/// The share of the window, at its end, whose mean response gives the steady-state error.
pub const STEADY_SHARE: f64 = 0.1;

/// The setpoint and the response of `axis` in one step (m, or rad): the reference (the position, the test's
/// tilt, the yaw) — not the controller's last command, which a slower control rate holds — and the truth.
#[inline]
pub fn on_axis(axis: SignalAxis, r: &StepRecord) -> (f64, f64) {
    let i = axis.index();
    match axis {
        SignalAxis::Roll | SignalAxis::Pitch => {
            (r.reference.tilt.map_or(r.control.attitude_desired[i], |t| t[i]), r.attitude[i])
        }
        SignalAxis::Yaw => (r.reference.yaw, r.attitude[i]),
        _ => (r.reference.position[i], r.state.position[i]),
    }
}

/// What a step test measured; see the module's definitions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepMetrics {
    pub axis: SignalAxis,
    pub rise_time_s: Option<f64>,
    pub overshoot_pct: f64,
    pub settling_time_s: Option<f64>,
    /// None when the run ended before the window did (diverged, or a window past the run's end).
    pub steady_state_error_pct: Option<f64>,
    pub peak_thrust_n: f64,
    pub peak_torque_nm: [f64; 3],
}

/// The step metrics of one run, accumulated sample by sample.
#[derive(Clone, Debug)]
pub struct StepWatch {
    signal: TestSignal,
    /// The window [start, end].
    start: f64,
    end: f64,
    t10: Option<f64>,
    t90: Option<f64>,
    peak: f64,
    last_outside: Option<f64>,
    last_seen: Option<(f64, bool)>,
    steady_sum: f64,
    steady_n: usize,
    peak_thrust: f64,
    peak_torque: [f64; 3],
}

impl StepWatch {
    /// A watch of `signal`'s step; None when it is no step.
    pub fn new(signal: &TestSignal) -> Option<Self> {
        let (start, end) = signal.step_window()?;
        Some(Self {
            signal: *signal,
            start,
            end,
            t10: None,
            t90: None,
            peak: f64::NEG_INFINITY,
            last_outside: None,
            last_seen: None,
            steady_sum: 0.0,
            steady_n: 0,
            peak_thrust: f64::NEG_INFINITY,
            peak_torque: [0.0; 3],
        })
    }

    /// Adds one step of the run.
    #[inline]
    pub fn push(&mut self, r: &StepRecord) {
        if r.t < self.start - 1e-12 || r.t > self.end + 1e-12 {
            return;
        }
        let (reference, y) = on_axis(self.signal.axis, r);
        self.sample(r.t, reference, y, r.control.u);
    }

    /// Adds one sample at `t`: the axis's reference and response, and the commanded control. The reference
    /// before the step is the reference less the signal at that instant (exact at any sample).
    pub fn sample(&mut self, t: f64, reference: f64, y: f64, u: [f64; 4]) {
        // Every sample: a path that moves under the step (a yaw reference's own sinusoid) moves r0 with it.
        let r0 = reference - self.signal.at(t).value;
        let n = (y - r0) / self.signal.amplitude_si();
        if self.t10.is_none() && n >= 0.1 {
            self.t10 = Some(t);
        }
        if self.t90.is_none() && n >= 0.9 {
            self.t90 = Some(t);
        }
        self.peak = self.peak.max(n);
        let outside = (n - 1.0).abs() > SETTLING_BAND;
        if outside {
            self.last_outside = Some(t);
        }
        self.last_seen = Some((t, outside));
        if t >= self.end - STEADY_SHARE * (self.end - self.start) - 1e-12 {
            self.steady_sum += n;
            self.steady_n += 1;
        }
        self.peak_thrust = self.peak_thrust.max(u[0]);
        for (peak, torque) in self.peak_torque.iter_mut().zip(&u[1..]) {
            *peak = peak.max(torque.abs());
        }
    }

    /// The metrics, with `dt` the time between samples; None when the run never reached the step.
    pub fn finish(&self, dt: f64) -> Option<StepMetrics> {
        let (last, still_outside) = self.last_seen?;
        // A window the run did not fly to its end has no steady state, nor a settling time (a run of
        // duration T records t = 0 to T − dt: a window ending at T is whole).
        let whole = last >= self.end - 1.5 * dt;
        let settled = match (still_outside || !whole, self.last_outside) {
            (true, _) => None,
            (false, None) => Some(0.0),
            (false, Some(t)) => Some((t + dt).min(last) - self.start),
        };
        let steady = (whole && self.steady_n > 0).then(|| 100.0 * (1.0 - self.steady_sum / self.steady_n as f64));
        Some(StepMetrics {
            axis: self.signal.axis,
            rise_time_s: self.t10.zip(self.t90).map(|(a, b)| b - a),
            overshoot_pct: 100.0 * (self.peak - 1.0).max(0.0),
            settling_time_s: settled,
            steady_state_error_pct: steady,
            peak_thrust_n: self.peak_thrust,
            peak_torque_nm: self.peak_torque,
        })
    }
}
