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
//! input of each step) back over the longest latency; a fix is applied to the entry of its sample time
//! and the steps since are propagated again with their recorded inputs. The estimate after the fix is
//! then exactly what a filter without latency would hold (the model is linear and its inputs are known),
//! so latency adds no lag, only the prediction from t_s to now. Without compensation the fix is applied
//! as if sampled on arrival.

use std::collections::VecDeque;

use glam::DVec3;

/// The filter's tuning (`[estimator.position]`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionFilterParams {
    /// q_a per axis, the density of the white acceleration the model allows (m/s²/√Hz).
    pub acceleration_noise: DVec3,
    /// q_b per axis, the density of the random walk of the acceleration bias (m/s³/√Hz); 0 holds the
    /// bias at its start (zero).
    pub bias_noise: DVec3,
    /// σ of a position fix the filter assumes per axis (m); left out, the sensor's `noise` (at least 1 mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fix_noise: Option<DVec3>,
    /// σ of a velocity fix the filter assumes per axis (m/s); left out, the sensor's `noise` (at least 1 mm/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_noise: Option<DVec3>,
    /// Apply each fix at its sample time and propagate again (true), or on arrival (false).
    pub compensate_latency: bool,
}

impl Default for PositionFilterParams {
    fn default() -> Self {
        Self {
            acceleration_noise: DVec3::new(0.5, 0.5, 0.1),
            bias_noise: DVec3::splat(0.02),
            fix_noise: None,
            velocity_noise: None,
            compensate_latency: true,
        }
    }
}

/// A 3 × 3 matrix, row by row.
pub type M3 = [[f64; 3]; 3];

/// The state (p, v, b) of one axis and its covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisState {
    pub x: [f64; 3],
    pub cov: M3,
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

/// The running filter.
#[derive(Clone, Debug)]
pub struct PositionFilter {
    /// F and Q of one accelerometer period, per axis.
    f: M3,
    q: [M3; 3],
    g: [f64; 2],
    /// Fix variances r per axis: position, velocity.
    r: [DVec3; 2],
    compensate: bool,
    /// Entries from oldest to newest; the newest is the estimate now.
    history: VecDeque<Entry>,
    capacity: usize,
    /// The Kalman gain of the last position fix, per axis (K_p, K_v, K_b), for tests and plots.
    pub last_gain: [[f64; 3]; 3],
}

impl PositionFilter {
    /// A filter propagated every `period` seconds, keeping `max_latency` seconds of history, started at
    /// (`p0`, `v0`) and zero bias with covariance diag(σ_p0², σ_v0², σ_b0²).
    pub fn new(
        params: &PositionFilterParams,
        (fix_sigma, velocity_sigma): (DVec3, DVec3),
        period: f64,
        max_latency: f64,
        (p0, v0): (DVec3, DVec3),
        (sigma_p0, sigma_v0, sigma_b0): (DVec3, DVec3, DVec3),
    ) -> Self {
        let position_r = params.fix_noise.unwrap_or(fix_sigma.max(DVec3::splat(1e-3)));
        let velocity_r = params.velocity_noise.unwrap_or(velocity_sigma.max(DVec3::splat(1e-3)));
        let capacity = (max_latency / period).ceil() as usize + 2;
        let mut history = VecDeque::with_capacity(capacity + 1);
        let axes = std::array::from_fn(|i| AxisState {
            x: [p0[i], v0[i], 0.0],
            cov: diag([sigma_p0[i].powi(2), sigma_v0[i].powi(2), sigma_b0[i].powi(2)]),
        });
        history.push_back(Entry { time: 0.0, axes, input: DVec3::ZERO });
        let t = period;
        let (t2, t3, t4, t5) = (t * t, t * t * t, t.powi(4), t.powi(5));
        let q = std::array::from_fn(|i| {
            let (qa, qb) = (params.acceleration_noise[i].powi(2), params.bias_noise[i].powi(2));
            [
                [qa * t3 / 3.0 + qb * t5 / 20.0, qa * t2 / 2.0 + qb * t4 / 8.0, -qb * t3 / 6.0],
                [qa * t2 / 2.0 + qb * t4 / 8.0, qa * t + qb * t3 / 3.0, -qb * t2 / 2.0],
                [-qb * t3 / 6.0, -qb * t2 / 2.0, qb * t],
            ]
        });
        Self {
            f: [[1.0, t, -t2 / 2.0], [0.0, 1.0, -t], [0.0, 0.0, 1.0]],
            q,
            g: [t2 / 2.0, t],
            r: [position_r * position_r, velocity_r * velocity_r],
            compensate: params.compensate_latency,
            history,
            capacity,
            last_gain: [[0.0; 3]; 3],
        }
    }

    fn newest(&self) -> &Entry {
        self.history.back().expect("the history is never empty")
    }

    /// The estimate now: (p̂, v̂).
    #[inline]
    pub fn estimate(&self) -> (DVec3, DVec3) {
        let a = &self.newest().axes;
        (DVec3::new(a[0].x[0], a[1].x[0], a[2].x[0]), DVec3::new(a[0].x[1], a[1].x[1], a[2].x[1]))
    }

    /// The acceleration-bias estimate b̂ (m/s², inertial).
    pub fn bias(&self) -> DVec3 {
        let a = &self.newest().axes;
        DVec3::new(a[0].x[2], a[1].x[2], a[2].x[2])
    }

    /// Each axis's state and covariance now.
    pub fn axes(&self) -> [AxisState; 3] {
        self.newest().axes
    }

    /// One propagation step to time `t` with the input `u` (m/s², inertial) held over the period; a sample
    /// at or before the newest entry's time (the one at t = 0) has no period to propagate over.
    pub fn propagate(&mut self, t: f64, u: DVec3) {
        let last = *self.newest();
        if t <= last.time + 1e-12 {
            return;
        }
        let next = self.step(&last, t, u);
        self.history.push_back(next);
        if self.history.len() > self.capacity {
            self.history.pop_front();
        }
    }

    fn step(&self, e: &Entry, time: f64, input: DVec3) -> Entry {
        let f = &self.f;
        let axes = std::array::from_fn(|i| {
            let AxisState { x, cov } = &e.axes[i];
            let fx = mul_vec(f, x);
            let x = [fx[0] + self.g[0] * input[i], fx[1] + self.g[1] * input[i], fx[2]];
            let fp = mul(f, cov);
            let mut cov = mul_transposed(&fp, f);
            for (row, q) in cov.iter_mut().zip(&self.q[i]) {
                for (c, q) in row.iter_mut().zip(q) {
                    *c += q;
                }
            }
            AxisState { x, cov }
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
        let h = kind.index();
        let r = self.r[h];
        let e = &mut self.history[at];
        for (i, axis) in e.axes.iter_mut().enumerate() {
            let p = axis.cov;
            let s = p[h][h] + r[i];
            let k = [p[0][h] / s, p[1][h] / s, p[2][h] / s];
            let y = z[i] - axis.x[h];
            for j in 0..3 {
                axis.x[j] += k[j] * y;
                for l in 0..3 {
                    axis.cov[j][l] = p[j][l] - k[j] * p[h][l];
                }
            }
            if kind == FixKind::Position {
                self.last_gain[i] = k;
            }
        }
        for i in at + 1..=newest {
            let previous = self.history[i - 1];
            let e = self.history[i];
            self.history[i] = self.step(&previous, e.time, e.input);
        }
    }
}

fn diag(d: [f64; 3]) -> M3 {
    [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]]
}

fn mul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j]))
}

/// a bᵀ.
fn mul_transposed(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[j][0] + a[i][1] * b[j][1] + a[i][2] * b[j][2]))
}

fn mul_vec(a: &M3, x: &[f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn add(a: M3, b: M3) -> M3 {
        std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] + b[i][j]))
    }
    fn transpose(a: M3) -> M3 {
        std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
    }
    /// The inverse by the adjugate.
    fn inverse(a: M3) -> M3 {
        let c = |i: usize, j: usize| {
            let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
            let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
            a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]
        };
        let det = a[0][0] * c(0, 0) + a[0][1] * c(0, 1) + a[0][2] * c(0, 2);
        std::array::from_fn(|i| std::array::from_fn(|j| c(j, i) / det))
    }
    const I: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    /// The a-priori covariance of the discrete algebraic Riccati equation
    /// P = F P Fᵀ − F P Hᵀ (H P Hᵀ + r)⁻¹ H P Fᵀ + Q with H = (1, 0, 0), by the structure-preserving
    /// doubling algorithm (Chu, Fan, Lin and Wang 2004) applied to the dual (control) form A = Fᵀ,
    /// G = Hᵀ r⁻¹ H, H₀ = Q: A' = A (I + G H)⁻¹ A, G' = G + A (I + G H)⁻¹ G Aᵀ, H' = H + Aᵀ H (I + G H)⁻¹ A
    /// → P. Independent of the filter's sequential updates.
    fn riccati(f: M3, q: M3, r: f64) -> M3 {
        let mut g = [[0.0; 3]; 3];
        g[0][0] = 1.0 / r;
        let (mut a, mut h) = (transpose(f), q);
        for _ in 0..60 {
            let w = inverse(add(I, mul(&g, &h)));
            let a_next = mul(&mul(&a, &w), &a);
            let g_next = add(g, mul(&mul(&mul(&a, &w), &g), &transpose(a)));
            let h_next = add(h, mul(&mul(&mul(&transpose(a), &h), &w), &a));
            (a, g, h) = (a_next, g_next, h_next);
        }
        h
    }

    /// With fixes every T_f = 10 accelerometer periods the filter's gain settles to the Riccati gain of the
    /// model sampled at T_f, whose F and Q are written here for T_f directly (so the test also checks that
    /// ten of the filter's steps compose into one of T_f).
    #[test]
    fn the_steady_state_gain_is_the_discrete_riccati_gain() {
        let (qa, qb, sigma, period, every) = (0.7, 0.05, 0.05, 0.002, 10);
        let params = PositionFilterParams {
            acceleration_noise: DVec3::splat(qa),
            bias_noise: DVec3::splat(qb),
            ..Default::default()
        };
        let start = (DVec3::ZERO, DVec3::ZERO);
        let mut filter = PositionFilter::new(
            &params,
            (DVec3::splat(sigma), DVec3::ONE),
            period,
            0.0,
            start,
            (DVec3::ONE, DVec3::ONE, DVec3::ONE),
        );
        let mut t = 0.0;
        for k in 1..=100_000 {
            t += period;
            filter.propagate(t, DVec3::ZERO);
            if k % every == 0 {
                filter.correct(FixKind::Position, t, DVec3::ZERO);
            }
        }
        let tf = period * every as f64;
        let f = [[1.0, tf, -tf * tf / 2.0], [0.0, 1.0, -tf], [0.0, 0.0, 1.0]];
        let (a2, b2) = (qa * qa, qb * qb);
        let q = [
            [
                a2 * tf.powi(3) / 3.0 + b2 * tf.powi(5) / 20.0,
                a2 * tf * tf / 2.0 + b2 * tf.powi(4) / 8.0,
                -b2 * tf.powi(3) / 6.0,
            ],
            [a2 * tf * tf / 2.0 + b2 * tf.powi(4) / 8.0, a2 * tf + b2 * tf.powi(3) / 3.0, -b2 * tf * tf / 2.0],
            [-b2 * tf.powi(3) / 6.0, -b2 * tf * tf / 2.0, b2 * tf],
        ];
        let p = riccati(f, q, sigma * sigma);
        let s = p[0][0] + sigma * sigma;
        let k = [p[0][0] / s, p[1][0] / s, p[2][0] / s];
        let got = filter.last_gain[0];
        for i in 0..3 {
            assert!((got[i] / k[i] - 1.0).abs() < 1e-8, "K[{i}] {} vs {}", got[i], k[i]);
        }
        // And the Riccati solution is one: its residual vanishes.
        let fp = mul(&f, &p);
        let predicted = add(mul_transposed(&fp, &f), q);
        for i in 0..3 {
            for j in 0..3 {
                let residual = predicted[i][j] - fp[i][0] * fp[j][0] / s - p[i][j];
                assert!(residual.abs() < 1e-10 * p[i][j].abs().max(1e-12), "residual {residual} at ({i}, {j})");
            }
        }
    }

    /// A constant accelerometer error is learnt as the bias: after a while the estimate holds b̂ = the error
    /// and, dead-reckoning through a fix outage, drifts far less than a filter allowed no bias.
    #[test]
    fn a_constant_acceleration_error_is_estimated_and_removed() {
        let error = 0.1;
        let run = |qb: f64, sigma_b0: f64| {
            let params = PositionFilterParams {
                acceleration_noise: DVec3::splat(0.05),
                bias_noise: DVec3::splat(qb),
                ..Default::default()
            };
            let mut f = PositionFilter::new(
                &params,
                (DVec3::splat(1e-3), DVec3::ONE),
                0.001,
                0.0,
                (DVec3::ZERO, DVec3::ZERO),
                (DVec3::splat(1e-3), DVec3::splat(0.1), DVec3::splat(sigma_b0)),
            );
            // The vehicle hovers at the origin; the rotated accelerometer says +0.1 m/s² on z.
            for k in 1..=30_000 {
                let t = k as f64 * 0.001;
                f.propagate(t, DVec3::new(0.0, 0.0, error));
                if k % 10 == 0 && k <= 20_000 {
                    f.correct(FixKind::Position, t, DVec3::ZERO);
                }
            }
            (f.bias().z, f.estimate().0.z)
        };
        let (bias, drift) = run(0.02, 0.2);
        assert!((bias - error).abs() < 1e-3, "b̂ = {bias}");
        assert!(drift.abs() < 0.01, "drift over 10 s of outage: {drift}");
        let (_, drift_without) = run(0.0, 0.0);
        // Without a bias (none to start with, none to walk): ½ · 0.1 · 10² = 5 m less what the velocity
        // absorbed.
        assert!(drift_without.abs() > 1.0, "{drift_without}");
    }

    /// A filter whose fixes arrive 60 ms late but are applied at their sample time holds, once a fix has
    /// arrived, exactly the estimate of a filter that had each of those fixes at its sample time (the only
    /// difference latency may make is the fixes not yet arrived); applied on arrival instead, they leave the
    /// estimate lagging.
    #[test]
    fn latency_compensation_removes_the_lag_of_delayed_fixes() {
        let (period, every, delay) = (0.001, 20, 60);
        let truth = |k: usize| {
            let t = k as f64 * period;
            DVec3::new((2.0 * t).sin(), 0.5 * t * t, 0.0)
        };
        // A slightly wrong accelerometer, so that the fixes matter.
        let input = |k: usize| {
            let t = k as f64 * period;
            DVec3::new(-4.0 * (2.0 * t).sin() + 0.05, 0.98, 0.0)
        };
        let make = |compensate| {
            let params = PositionFilterParams {
                acceleration_noise: DVec3::splat(0.3),
                compensate_latency: compensate,
                ..Default::default()
            };
            PositionFilter::new(
                &params,
                (DVec3::splat(0.01), DVec3::ONE),
                period,
                0.1,
                (DVec3::new(0.1, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0)),
                (DVec3::splat(0.1), DVec3::splat(0.1), DVec3::splat(0.1)),
            )
        };
        // The filter that had every fix sampled up to `last_fix` at its sample time, at step `k`.
        let reference = |k: usize, last_fix: usize| {
            let mut f = make(true);
            for j in 1..=k {
                f.propagate(j as f64 * period, input(j));
                if j % every == 0 && j <= last_fix {
                    f.correct(FixKind::Position, j as f64 * period, truth(j));
                }
            }
            f.estimate().0
        };
        let (mut late, mut naive) = (make(true), make(false));
        let mut queue = VecDeque::new();
        for k in 1..=3500 {
            let t = k as f64 * period;
            late.propagate(t, input(k));
            naive.propagate(t, input(k));
            if k % every == 0 {
                queue.push_back((k + delay, t, truth(k)));
            }
            while let Some(&(due, ts, z)) = queue.front() {
                if due > k {
                    break;
                }
                queue.pop_front();
                late.correct(FixKind::Position, ts, z);
                naive.correct(FixKind::Position, ts, z);
            }
            if [1500, 2500, 3500].contains(&k) {
                let expected = reference(k, k - delay);
                let compensated = (late.estimate().0 - expected).length();
                let uncompensated = (naive.estimate().0 - expected).length();
                assert!(compensated < 1e-12, "t = {t}: compensated {compensated}");
                assert!(uncompensated > 1e-3, "t = {t}: uncompensated {uncompensated}");
            }
        }
    }
}
