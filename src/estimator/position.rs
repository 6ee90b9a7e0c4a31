//! The position/velocity filter: a Kalman filter per inertial axis on x = (p, v), propagated with the
//! accelerometer and corrected by position (and velocity) fixes, with their latency compensated.
//!
//! Model, per axis, between accelerometer samples T apart: ṗ = v, v̇ = u + w with u = R(q̂) f − g e3 (the
//! specific force rotated by the attitude estimate, gravity removed) held over the period and w white
//! acceleration noise of density q_a per axis (`acceleration_noise`, m/s²/√Hz). It must cover the
//! accelerometer's noise and bias and also the attitude estimate's tilt error δ, which enters the
//! horizontal axes as about g δ (0.17 m/s² per degree), hence the larger horizontal default. Exactly discretised:
//!   x⁻ = F x + G u,  F = [1 T; 0 1],  G = (T²/2, T),
//!   P⁻ = F P Fᵀ + Q,  Q = q_a² [T³/3 T²/2; T²/2 T].
//! A position fix z = p + n, n ~ 𝒩(0, r) (r = σ² of `fix_noise`, else the sensor's), H = (1, 0):
//!   K = P⁻Hᵀ/(H P⁻ Hᵀ + r),  x = x⁻ + K (z − H x⁻),  P = (I − K H) P⁻;
//! a velocity fix alike with H = (0, 1). In steady state with fixes every T_f, P⁻ solves the discrete
//! algebraic Riccati equation of (F_f, H, Q_f, r) for the period T_f (the composition of exact steps is
//! the exact step), and K is its gain.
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
            fix_noise: None,
            velocity_noise: None,
            compensate_latency: true,
        }
    }
}

/// The covariance of (p, v) for the three axes at once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Covariance {
    pub pp: DVec3,
    pub pv: DVec3,
    pub vv: DVec3,
}

#[derive(Clone, Copy, Debug)]
struct Entry {
    time: f64,
    position: DVec3,
    velocity: DVec3,
    cov: Covariance,
    /// The input u that propagated the previous entry to this one.
    input: DVec3,
}

/// What a fix measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FixKind {
    Position,
    Velocity,
}

/// The running filter.
#[derive(Clone, Debug)]
pub struct PositionFilter {
    period: f64,
    /// q_a² per axis.
    q: DVec3,
    position_r: DVec3,
    velocity_r: DVec3,
    compensate: bool,
    /// Entries from oldest to newest; the newest is the estimate now.
    history: VecDeque<Entry>,
    capacity: usize,
    /// The Kalman gain of the last position fix (K_p, K_v per axis), for tests and plots.
    pub last_gain: (DVec3, DVec3),
}

impl PositionFilter {
    /// A filter propagated every `period` seconds, keeping `max_latency` seconds of history, started at
    /// (`p0`, `v0`) with covariance diag(σ_p0², σ_v0²).
    pub fn new(
        params: &PositionFilterParams,
        (fix_sigma, velocity_sigma): (DVec3, DVec3),
        period: f64,
        max_latency: f64,
        (p0, v0): (DVec3, DVec3),
        (sigma_p0, sigma_v0): (DVec3, DVec3),
    ) -> Self {
        let position_r = params.fix_noise.unwrap_or(fix_sigma.max(DVec3::splat(1e-3)));
        let velocity_r = params.velocity_noise.unwrap_or(velocity_sigma.max(DVec3::splat(1e-3)));
        let capacity = (max_latency / period).ceil() as usize + 2;
        let mut history = VecDeque::with_capacity(capacity + 1);
        let cov = Covariance { pp: sigma_p0 * sigma_p0, pv: DVec3::ZERO, vv: sigma_v0 * sigma_v0 };
        history.push_back(Entry { time: 0.0, position: p0, velocity: v0, cov, input: DVec3::ZERO });
        Self {
            period,
            q: params.acceleration_noise * params.acceleration_noise,
            position_r: position_r * position_r,
            velocity_r: velocity_r * velocity_r,
            compensate: params.compensate_latency,
            history,
            capacity,
            last_gain: (DVec3::ZERO, DVec3::ZERO),
        }
    }

    /// The estimate now: (p̂, v̂).
    #[inline]
    pub fn estimate(&self) -> (DVec3, DVec3) {
        let e = self.history.back().expect("the history is never empty");
        (e.position, e.velocity)
    }

    /// The covariance now.
    pub fn covariance(&self) -> Covariance {
        self.history.back().expect("the history is never empty").cov
    }

    /// One propagation step to time `t` with the input `u` (m/s², inertial) held over the period; a sample
    /// at or before the newest entry's time (the one at t = 0) has no period to propagate over.
    pub fn propagate(&mut self, t: f64, u: DVec3) {
        let last = *self.history.back().expect("the history is never empty");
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
        let t = self.period;
        let c = &e.cov;
        let q = self.q;
        Entry {
            time,
            position: e.position + e.velocity * t + input * (0.5 * t * t),
            velocity: e.velocity + input * t,
            cov: Covariance {
                pp: c.pp + 2.0 * t * c.pv + t * t * c.vv + q * (t * t * t / 3.0),
                pv: c.pv + t * c.vv + q * (t * t / 2.0),
                vv: c.vv + q * t,
            },
            input,
        }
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
        let (r_p, r_v) = (self.position_r, self.velocity_r);
        let e = &mut self.history[at];
        let c = e.cov;
        match kind {
            FixKind::Position => {
                let s = c.pp + r_p;
                let (kp, kv) = (c.pp / s, c.pv / s);
                let y = z - e.position;
                e.position += kp * y;
                e.velocity += kv * y;
                e.cov = Covariance { pp: (DVec3::ONE - kp) * c.pp, pv: (DVec3::ONE - kp) * c.pv, vv: c.vv - kv * c.pv };
                self.last_gain = (kp, kv);
            }
            FixKind::Velocity => {
                let s = c.vv + r_v;
                let (kp, kv) = (c.pv / s, c.vv / s);
                let y = z - e.velocity;
                e.position += kp * y;
                e.velocity += kv * y;
                e.cov = Covariance { pp: c.pp - kp * c.pv, pv: (DVec3::ONE - kv) * c.pv, vv: (DVec3::ONE - kv) * c.vv };
            }
        }
        for i in at + 1..=newest {
            let previous = self.history[i - 1];
            let e = self.history[i];
            self.history[i] = self.step(&previous, e.time, e.input);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type M2 = [[f64; 2]; 2];

    fn mul(a: M2, b: M2) -> M2 {
        std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j]))
    }
    fn add(a: M2, b: M2) -> M2 {
        std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] + b[i][j]))
    }
    fn transpose(a: M2) -> M2 {
        [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
    }
    fn inverse(a: M2) -> M2 {
        let d = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        [[a[1][1] / d, -a[0][1] / d], [-a[1][0] / d, a[0][0] / d]]
    }
    const I: M2 = [[1.0, 0.0], [0.0, 1.0]];

    /// The a-priori covariance of the discrete algebraic Riccati equation
    /// P = F P Fᵀ − F P Hᵀ (H P Hᵀ + r)⁻¹ H P Fᵀ + Q with H = (1, 0), by the structure-preserving doubling
    /// algorithm (Chu, Fan, Lin and Wang 2004) applied to the dual (control) form A = Fᵀ, G = Hᵀ r⁻¹ H,
    /// H₀ = Q: A' = A (I + G H)⁻¹ A, G' = G + A (I + G H)⁻¹ G Aᵀ, H' = H + Aᵀ H (I + G H)⁻¹ A → P.
    /// Independent of the filter's sequential updates.
    fn riccati(f: M2, q: M2, r: f64) -> M2 {
        let (mut a, mut g, mut h) = (transpose(f), [[1.0 / r, 0.0], [0.0, 0.0]], q);
        for _ in 0..60 {
            let w = inverse(add(I, mul(g, h)));
            let a_next = mul(mul(a, w), a);
            let g_next = add(g, mul(mul(mul(a, w), g), transpose(a)));
            let h_next = add(h, mul(mul(mul(transpose(a), h), w), a));
            (a, g, h) = (a_next, g_next, h_next);
        }
        h
    }

    /// With fixes every T_f = 10 accelerometer periods the filter's gain settles to the Riccati gain of the
    /// model sampled at T_f.
    #[test]
    fn the_steady_state_gain_is_the_discrete_riccati_gain() {
        let (qa, sigma, period, every) = (0.7, 0.05, 0.002, 10);
        let params = PositionFilterParams { acceleration_noise: DVec3::splat(qa), ..Default::default() };
        let start = (DVec3::ZERO, DVec3::ZERO);
        let mut filter = PositionFilter::new(
            &params,
            (DVec3::splat(sigma), DVec3::ONE),
            period,
            0.0,
            start,
            (DVec3::ONE, DVec3::ONE),
        );
        let mut t = 0.0;
        for k in 1..=20_000 {
            t += period;
            filter.propagate(t, DVec3::ZERO);
            if k % every == 0 {
                filter.correct(FixKind::Position, t, DVec3::ZERO);
            }
        }
        let tf = period * every as f64;
        let f = [[1.0, tf], [0.0, 1.0]];
        let q2 = qa * qa;
        let q = [[q2 * tf.powi(3) / 3.0, q2 * tf * tf / 2.0], [q2 * tf * tf / 2.0, q2 * tf]];
        let p = riccati(f, q, sigma * sigma);
        let s = p[0][0] + sigma * sigma;
        let (kp, kv) = (p[0][0] / s, p[1][0] / s);
        let (got_p, got_v) = filter.last_gain;
        assert!((got_p.x / kp - 1.0).abs() < 1e-9, "K_p {} vs {kp}", got_p.x);
        assert!((got_v.x / kv - 1.0).abs() < 1e-9, "K_v {} vs {kv}", got_v.x);
        // And the Riccati solution is one: its residual vanishes.
        let fp = mul(f, p);
        let ppred = add(mul(fp, transpose(f)), q);
        let correction =
            [[fp[0][0] * fp[0][0] / s, fp[0][0] * fp[1][0] / s], [fp[1][0] * fp[0][0] / s, fp[1][0] * fp[1][0] / s]];
        for i in 0..2 {
            for j in 0..2 {
                let residual = ppred[i][j] - correction[i][j] - p[i][j];
                assert!(residual.abs() < 1e-12 * p[i][j].abs().max(1e-9), "residual {residual}");
            }
        }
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
                (DVec3::splat(0.1), DVec3::splat(0.1)),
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
