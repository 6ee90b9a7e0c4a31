//! The position/velocity filter: a Kalman filter per inertial axis on x = (p, v, b), propagated with the
//! accelerometer and corrected by position (and velocity) fixes, with their latency compensated.
//!
//! Model, per axis, between accelerometer samples T apart: ṗ = v, v̇ = u − b + w_a, ḃ = w_b, with
//! u = R(q̂) f − g e3 (the specific force rotated by the attitude estimate, gravity removed) held over the
//! period, b the error of u in the inertial frame (the accelerometer's bias and scale error, and the tilt
//! error δ of the attitude estimate, which enters the horizontal axes as about g δ, 0.17 m/s² per
//! degree) as a random walk, and w_a, w_b white with densities q_a (`acceleration_noise`, m/s²/√Hz) and
//! q_b (`bias_noise`, m/s³/√Hz). With A = [0 1 0; 0 0 −1; 0 0 0], exactly discretised:
//!   x⁻ = F x + G u,  F = e^{AT} = [1 T −T²/2; 0 1 −T; 0 0 1],  G = (T²/2, T, 0),
//!   P⁻ = F P Fᵀ + Q,  Q = q_a² [T³/3 T²/2 0; T²/2 T 0; 0 0 0]
//!                        + q_b² [T⁵/20 T⁴/8 −T³/6; T⁴/8 T³/3 −T²/2; −T³/6 −T²/2 T].
//! A position fix z = p + n, n ~ 𝒩(0, r) (r = σ² of `fix_noise`, else the sensor's), H = (1, 0, 0):
//!   K = P⁻Hᵀ/(H P⁻ Hᵀ + r),  x = x⁻ + K (z − H x⁻),  P = (I − K H) P⁻;
//! a velocity fix alike with H = (0, 1, 0). In steady state with fixes every T_f, P⁻ solves the discrete
//! algebraic Riccati equation of (F_f, H, Q_f, r) for the period T_f (the composition of exact steps is
//! the exact step), and K is its gain. Without fixes the bias is held and the filter dead-reckons.
//!
//! Latency: a fix sampled at t_s arrives later. The filter keeps its history (state, covariance and the
//! input of each step) back over the longest latency, and the fixes applied to it; a fix is applied to the
//! entry of its sample time (the last accelerometer sample at or before it: a fix between two samples is
//! taken as the earlier one's, an error of at most v T) and the steps since are propagated again with their
//! recorded inputs, re-applying the fixes that had been applied to them (a fast fix that arrived before a
//! slower, older one keeps its correction). The estimate is then exactly what a filter holding every
//! arrived fix at its sample time would hold (the model is linear and its inputs are known), so latency
//! adds no lag, only the prediction from t_s to now. Without compensation the fix is applied as if
//! sampled on arrival.

use std::collections::VecDeque;

use crate::support::check::{Checker, Limit, Range};
use glam::{DMat3, DVec3};

/// The filter's tuning (`[estimator.position]`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionFilterParams {
    /// q_a per axis, the density of the white acceleration the model allows (m/s²/√Hz).
    pub acceleration_noise: DVec3,
    /// q_b per axis, the density of the random walk of the acceleration bias (m/s³/√Hz); 0 makes the
    /// bias a constant (still learnt, from its start σ `bias_start`).
    pub bias_noise: DVec3,
    /// σ of the acceleration bias at the start (m/s², per axis; the bias starts at 0); with
    /// `bias_noise = 0` too the filter has no bias at all.
    pub bias_start: DVec3,
    /// σ of a position fix the filter assumes per axis (m); left out, the sensor's `noise` (at least 1 µm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fix_noise: Option<DVec3>,
    /// σ of a velocity fix the filter assumes per axis (m/s); left out, the sensor's `noise` (at least 1 µm/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_noise: Option<DVec3>,
    /// Apply each fix at its sample time and propagate again (true), or on arrival (false).
    pub compensate_latency: bool,
}

impl PositionFilterParams {
    pub const ACCELERATION_NOISE: Limit = Limit::new(Range::positive(1e3), "m/s²/√Hz");
    pub const BIAS_NOISE: Limit = Limit::new(Range::closed(0.0, 1e3), "m/s³/√Hz");
    pub const BIAS_START: Limit = Limit::new(Range::closed(0.0, 1e3), "m/s²");
    pub const FIX_NOISE: Limit = Limit::new(Range::positive(1e3), "m");
    pub const VELOCITY_NOISE: Limit = Limit::new(Range::positive(1e3), "m/s");

    /// The ranges of `estimator.position.*`.
    pub fn check(&self, c: &mut Checker, key: &str) {
        let k = |field: &str| format!("{key}.{field}");
        c.limit3(&k("acceleration_noise"), self.acceleration_noise, Self::ACCELERATION_NOISE);
        c.limit3(&k("bias_noise"), self.bias_noise, Self::BIAS_NOISE);
        c.limit3(&k("bias_start"), self.bias_start, Self::BIAS_START);
        if let Some(sigma) = self.fix_noise {
            c.limit3(&k("fix_noise"), sigma, Self::FIX_NOISE);
        }
        if let Some(sigma) = self.velocity_noise {
            c.limit3(&k("velocity_noise"), sigma, Self::VELOCITY_NOISE);
        }
    }
}

impl PositionFilterParams {
    /// The σ of a position and of a velocity fix the filter assumes: its own keys, else the sources'
    /// `fix_sigma` (with a floor only against a zero variance, an ideal source).
    pub fn assumed_sigma(&self, (fix_sigma, velocity_sigma): (DVec3, DVec3)) -> (DVec3, DVec3) {
        let floor = DVec3::splat(1e-6);
        (self.fix_noise.unwrap_or(fix_sigma.max(floor)), self.velocity_noise.unwrap_or(velocity_sigma.max(floor)))
    }
}

impl Default for PositionFilterParams {
    fn default() -> Self {
        Self {
            acceleration_noise: DVec3::new(0.5, 0.5, 0.1),
            bias_noise: DVec3::splat(0.02),
            bias_start: DVec3::splat(0.2),
            fix_noise: None,
            velocity_noise: None,
            compensate_latency: true,
        }
    }
}

/// The state x = (p, v, b) of one axis and its covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AxisState {
    x: DVec3,
    cov: DMat3,
}

#[derive(Clone, Copy, Debug)]
struct Entry {
    time: f64,
    axes: [AxisState; 3],
    /// The input u that propagated the previous entry to this one.
    input: DVec3,
}

/// What a fix measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FixKind {
    Position,
    Velocity,
}

impl FixKind {
    /// The index of the state it measures.
    fn index(self) -> usize {
        match self {
            FixKind::Position => 0,
            FixKind::Velocity => 1,
        }
    }
}

/// A fix as the filter applied it, kept to be applied again when an older fix re-propagates the history.
#[derive(Clone, Copy, Debug)]
struct StoredFix {
    /// The time of the entry it was applied to.
    entry_time: f64,
    kind: FixKind,
    z: DVec3,
}

/// The running filter.
#[derive(Clone, Debug)]
pub struct PositionFilter {
    /// F, G and Q of one accelerometer period (Q per axis).
    f: DMat3,
    q: [DMat3; 3],
    g: DVec3,
    /// Fix variances r per axis: position, velocity.
    r: [DVec3; 2],
    compensate: bool,
    /// Entries from oldest to newest; the newest is the estimate now.
    history: VecDeque<Entry>,
    capacity: usize,
    /// The fixes applied to the entries of the history, in the order of their entries.
    fixes: VecDeque<StoredFix>,
    /// The Kalman gain of the last position fix, per axis (K_p, K_v, K_b), for tests and plots.
    pub last_gain: [DVec3; 3],
}

impl PositionFilter {
    /// A filter propagated every `period` seconds, keeping `max_latency` seconds of history, started at
    /// (`p0`, `v0`) and zero bias with covariance diag(σ_p0², σ_v0², `bias_start`²).
    pub fn new(
        params: &PositionFilterParams,
        fix_sigma: (DVec3, DVec3),
        period: f64,
        max_latency: f64,
        (p0, v0): (DVec3, DVec3),
        (sigma_p0, sigma_v0): (DVec3, DVec3),
    ) -> Self {
        let (position_r, velocity_r) = params.assumed_sigma(fix_sigma);
        let sigma_b0 = params.bias_start;
        let capacity = (max_latency / period).ceil() as usize + 2;
        let mut history = VecDeque::with_capacity(capacity + 1);
        let axes = std::array::from_fn(|i| AxisState {
            x: DVec3::new(p0[i], v0[i], 0.0),
            cov: DMat3::from_diagonal(DVec3::new(sigma_p0[i].powi(2), sigma_v0[i].powi(2), sigma_b0[i].powi(2))),
        });
        history.push_back(Entry { time: 0.0, axes, input: DVec3::ZERO });
        let t = period;
        let (t2, t3, t4, t5) = (t * t, t * t * t, t.powi(4), t.powi(5));
        // Q is symmetric: its rows are its columns.
        let q = std::array::from_fn(|i| {
            let (qa, qb) = (params.acceleration_noise[i].powi(2), params.bias_noise[i].powi(2));
            DMat3::from_cols(
                DVec3::new(qa * t3 / 3.0 + qb * t5 / 20.0, qa * t2 / 2.0 + qb * t4 / 8.0, -qb * t3 / 6.0),
                DVec3::new(qa * t2 / 2.0 + qb * t4 / 8.0, qa * t + qb * t3 / 3.0, -qb * t2 / 2.0),
                DVec3::new(-qb * t3 / 6.0, -qb * t2 / 2.0, qb * t),
            )
        });
        Self {
            // F = [1 T −T²/2; 0 1 −T; 0 0 1], by columns.
            f: DMat3::from_cols(DVec3::X, DVec3::new(t, 1.0, 0.0), DVec3::new(-t2 / 2.0, -t, 1.0)),
            q,
            g: DVec3::new(t2 / 2.0, t, 0.0),
            r: [position_r * position_r, velocity_r * velocity_r],
            compensate: params.compensate_latency,
            history,
            capacity,
            fixes: VecDeque::new(),
            last_gain: [DVec3::ZERO; 3],
        }
    }

    fn newest(&self) -> &Entry {
        self.history.back().expect("the history is never empty")
    }

    /// The estimate now: (p̂, v̂).
    #[inline]
    pub fn estimate(&self) -> (DVec3, DVec3) {
        let a = &self.newest().axes;
        (DVec3::new(a[0].x.x, a[1].x.x, a[2].x.x), DVec3::new(a[0].x.y, a[1].x.y, a[2].x.y))
    }

    /// The estimate carried forward from its last accelerometer sample t_a to `t` ≥ t_a with the input `u`
    /// (m/s², inertial; evaluated only when t > t_a, so a read at a sample instant costs nothing): the
    /// model's exact step over τ = t − t_a without its noise, p + v τ + (u − b) τ²/2 and v + (u − b) τ; the
    /// estimate itself at t_a. What the flight computer believes between two samples.
    #[inline]
    pub fn predict(&self, t: f64, u: impl FnOnce() -> DVec3) -> (DVec3, DVec3) {
        let tau = t - self.newest().time;
        let (p, v) = self.estimate();
        if tau <= 1e-12 {
            return (p, v);
        }
        let a = u() - self.bias();
        (p + v * tau + a * (0.5 * tau * tau), v + a * tau)
    }

    /// The acceleration-bias estimate b̂ (m/s², inertial).
    pub fn bias(&self) -> DVec3 {
        let a = &self.newest().axes;
        DVec3::new(a[0].x.z, a[1].x.z, a[2].x.z)
    }

    /// One propagation step to time `t` with the input `u` (m/s², inertial) held over the period; a sample
    /// at or before the newest entry's time (the one at t = 0) has no period to propagate over.
    pub fn propagate(&mut self, t: f64, u: DVec3) {
        let last = self.newest();
        if t <= last.time + 1e-12 {
            return;
        }
        let next = self.step(last, t, u);
        self.history.push_back(next);
        if self.history.len() > self.capacity {
            self.history.pop_front();
            let oldest = self.history[0].time;
            while self.fixes.front().is_some_and(|f| f.entry_time < oldest - 1e-9) {
                self.fixes.pop_front();
            }
        }
    }

    fn step(&self, e: &Entry, time: f64, input: DVec3) -> Entry {
        let f = &self.f;
        let axes = std::array::from_fn(|i| {
            let AxisState { x, cov } = &e.axes[i];
            AxisState { x: *f * *x + self.g * input[i], cov: *f * *cov * f.transpose() + self.q[i] }
        });
        Entry { time, axes, input }
    }

    /// Applies a fix of `kind` sampled at `time` (s) with value `z`.
    pub fn correct(&mut self, kind: FixKind, time: f64, z: DVec3) {
        let newest = self.history.len() - 1;
        let at = if self.compensate {
            // The last entry at or before the sample time (the oldest one if the fix is older still).
            self.history.iter().rposition(|e| e.time <= time + 1e-9).unwrap_or(0)
        } else {
            newest
        };
        self.update(at, kind, z);
        if !self.compensate {
            return;
        }
        let entry_time = self.history[at].time;
        let same = |a: f64, b: f64| (a - b).abs() < 1e-9;
        let place = self.fixes.iter().rposition(|f| f.entry_time <= entry_time + 1e-9).map_or(0, |i| i + 1);
        self.fixes.insert(place, StoredFix { entry_time, kind, z });
        let mut next_fix = place + 1;
        for i in at + 1..=newest {
            let (time, input) = (self.history[i].time, self.history[i].input);
            self.history[i] = self.step(&self.history[i - 1], time, input);
            while let Some(f) = self.fixes.get(next_fix).copied() {
                if f.entry_time > time + 1e-9 {
                    break;
                }
                if same(f.entry_time, time) {
                    self.update(i, f.kind, f.z);
                }
                next_fix += 1;
            }
        }
    }

    /// The Kalman update of entry `at` with a fix of `kind` and value `z`.
    fn update(&mut self, at: usize, kind: FixKind, z: DVec3) {
        let h = kind.index();
        let r = self.r[h];
        let e = &mut self.history[at];
        for (i, axis) in e.axes.iter_mut().enumerate() {
            // K = P Hᵀ / (H P Hᵀ + r): column h of P; x += K y, P = P − K (H P), H P being row h of P.
            let p = axis.cov;
            let column = p.col(h);
            let k = column / (column[h] + r[i]);
            axis.x += k * (z[i] - axis.x[h]);
            let row = p.row(h);
            axis.cov = p - DMat3::from_cols(k * row.x, k * row.y, k * row.z);
            if kind == FixKind::Position {
                self.last_gain[i] = k;
            }
        }
    }
}
