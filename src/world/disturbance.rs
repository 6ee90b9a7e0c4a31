//! External disturbances d_f (N, inertial frame) and d_τ (N·m, body frame).
//!
//! Each is a per-axis sum of: the paper's sinusoid A sin(2π f t + φ) (Section 4.1), further sinusoids, a
//! constant, gusts (steps with optional cosine ramps, starting at a given time) and a seeded band-limited
//! random signal. The random part is a random-phase multisine, so it is smooth, exactly repeatable for a
//! seed, and can be evaluated at any instant, such as the stage times of RK4.

use std::f64::consts::TAU;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::support::check::{Checker, Limit, Range};
use crate::support::rng::SplitMix64;

/// One sinusoid per axis: A sin(2π f t + φ).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sinusoid {
    /// Amplitude A per axis (N or N·m).
    pub amplitude: DVec3,
    /// Frequency f per axis (Hz).
    pub frequency: DVec3,
    /// Phase φ per axis (rad).
    pub phase: DVec3,
}

/// A gust: a step of `value` at `start` that lasts `duration`, with cosine ramps of `rise` at both ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gust {
    /// Start time (s).
    pub start: f64,
    /// How long the gust lasts, ramps included (s); `inf` for a permanent step.
    pub duration: f64,
    /// Peak value per axis (N or N·m).
    pub value: DVec3,
    /// Ramp time at each end (s); zero for an ideal step.
    pub rise: f64,
}

impl Gust {
    pub const START: Limit = Limit::new(Range::closed(0.0, 1e7), "s");
    pub const RISE: Limit = Limit::new(Range::closed(0.0, 1e4), "s");

    /// Checks the gusts under `key` (`disturbance.force`, `wind`), whose values are in `values` (`unit`).
    pub fn check_all(c: &mut Checker, key: &str, gusts: &[Gust], values: Range, unit: &'static str) {
        for (i, g) in gusts.iter().enumerate() {
            let k = format!("{key}.gusts[{i}]");
            c.limit(&format!("{k}.start"), g.start, Self::START);
            if g.duration.is_nan() || g.duration <= 0.0 {
                c.fail(
                    &format!("{k}.duration"),
                    format!("{k}.duration = {} s is out of range: allowed (0, inf] s", g.duration),
                );
            }
            c.vec3(&format!("{k}.value"), g.value, values, unit);
            c.limit(&format!("{k}.rise"), g.rise, Self::RISE);
            if g.rise > 0.0 && 2.0 * g.rise > g.duration {
                c.fail(
                    &format!("{k}.rise"),
                    format!("{k}.rise = {} s: two ramps must fit in duration = {} s", g.rise, g.duration),
                );
            }
        }
    }
}

impl Default for Gust {
    fn default() -> Self {
        Self { start: 0.0, duration: f64::INFINITY, value: DVec3::ZERO, rise: 0.0 }
    }
}

impl Gust {
    /// The gust's value at time `t`.
    pub fn value_at(&self, t: f64) -> DVec3 {
        let local = t - self.start;
        if local < 0.0 || local >= self.duration {
            return DVec3::ZERO;
        }
        let edge = local.min(self.duration - local);
        if self.rise > 0.0 && edge < self.rise {
            self.value * (0.5 - 0.5 * (std::f64::consts::PI * edge / self.rise).cos())
        } else {
            self.value
        }
    }
}

/// Band-limited random disturbance: per axis, a sum of `components` sinusoids with frequencies drawn
/// uniformly in (0, `bandwidth`] and random phases, scaled to the standard deviation `std`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomDisturbance {
    /// Standard deviation per axis (N or N·m); zero turns the random part off.
    pub std: DVec3,
    /// Highest frequency present (Hz).
    pub bandwidth: f64,
    /// Number of sinusoids per axis.
    pub components: u32,
}

impl Default for RandomDisturbance {
    fn default() -> Self {
        Self { std: DVec3::ZERO, bandwidth: 2.0, components: 32 }
    }
}

/// One disturbance channel (`[disturbance.force]` or `[disturbance.torque]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceParams {
    /// Amplitude A of the main sinusoid per axis (N or N·m).
    pub amplitude: DVec3,
    /// Frequency f of the main sinusoid per axis (Hz).
    pub frequency: DVec3,
    /// Phase φ of the main sinusoid per axis (rad).
    pub phase: DVec3,
    /// Constant offset per axis (N or N·m).
    pub constant: DVec3,
    /// Further sinusoids added to the main one.
    pub sinusoids: Vec<Sinusoid>,
    /// Gusts and steps.
    pub gusts: Vec<Gust>,
    /// Band-limited random part.
    pub random: RandomDisturbance,
}

impl DisturbanceParams {
    pub const AMPLITUDE: Limit = Limit::new(Range::closed(-1e4, 1e4), "");
    pub const PHASE: Limit = Limit::new(Range::closed(-1e3, 1e3), "rad");
    pub const CONSTANT: Limit = Self::AMPLITUDE;
    pub const STD: Limit = Limit::new(Range::closed(0.0, 1e4), "");
    pub const COMPONENTS: Limit = Limit::new(Range::closed(1.0, 4096.0), "");

    /// A sinusoid's frequency: up to the step rate's Nyquist frequency `nyquist` (Hz).
    pub fn frequency(nyquist: f64) -> Limit {
        Limit { range: Range::closed(0.0, nyquist), unit: "Hz" }
    }

    /// The ranges of a channel under `key` (`disturbance.force` in N, `disturbance.torque` in N·m); its
    /// frequencies below the step rate's Nyquist frequency `nyquist` (Hz).
    pub fn check(&self, c: &mut Checker, key: &str, unit: &'static str, nyquist: f64) {
        let freq = Self::frequency(nyquist);
        c.limit3(&format!("{key}.amplitude"), self.amplitude, Self::AMPLITUDE.in_unit(unit));
        c.depending_on("sim.dt", |c| c.limit3(&format!("{key}.frequency"), self.frequency, freq));
        c.limit3(&format!("{key}.phase"), self.phase, Self::PHASE);
        c.limit3(&format!("{key}.constant"), self.constant, Self::CONSTANT.in_unit(unit));
        for (i, s) in self.sinusoids.iter().enumerate() {
            c.limit3(&format!("{key}.sinusoids[{i}].amplitude"), s.amplitude, Self::AMPLITUDE.in_unit(unit));
            c.depending_on("sim.dt", |c| c.limit3(&format!("{key}.sinusoids[{i}].frequency"), s.frequency, freq));
            c.limit3(&format!("{key}.sinusoids[{i}].phase"), s.phase, Self::PHASE);
        }
        Gust::check_all(c, key, &self.gusts, Self::AMPLITUDE.range, unit);
        let r = &self.random;
        c.limit3(&format!("{key}.random.std"), r.std, Self::STD.in_unit(unit));
        c.depending_on("sim.dt", |c| {
            c.num(
                &format!("{key}.random.bandwidth"),
                r.bandwidth,
                Range { lo: 0.0, hi: nyquist, lo_open: true, hi_open: false },
                "Hz",
            )
        });
        c.limit(&format!("{key}.random.components"), f64::from(r.components), Self::COMPONENTS);
    }
}

impl DisturbanceParams {
    /// The paper's force disturbance (Section 4.1).
    pub fn paper_force() -> Self {
        use std::f64::consts::PI;
        Self {
            amplitude: DVec3::new(0.5, 0.4, 0.3),
            frequency: DVec3::new(0.6, 0.8, 0.4),
            phase: DVec3::new(0.0, PI / 3.0, PI / 6.0),
            ..Self::default()
        }
    }

    /// The paper's torque disturbance (Section 4.1).
    pub fn paper_torque() -> Self {
        use std::f64::consts::PI;
        Self {
            amplitude: DVec3::new(0.08, 0.08, 0.05),
            frequency: DVec3::new(1.0, 0.7, 0.5),
            phase: DVec3::new(PI / 4.0, PI / 2.0, 0.0),
            ..Self::default()
        }
    }
}

/// One sinusoidal term on one axis, with its angular frequency precomputed. It adds to its own axis only
/// (one multiply-add, not three with two zeros).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Term {
    axis: usize,
    amplitude: f64,
    omega: f64,
    phase: f64,
}

/// A disturbance channel compiled for evaluation: every sinusoid flattened into one list.
#[derive(Clone, Debug, PartialEq)]
pub struct Disturbance {
    terms: Vec<Term>,
    constant: DVec3,
    gusts: Vec<Gust>,
}

impl Disturbance {
    /// Compiles `params`; `seed` fixes the random part.
    pub fn new(params: &DisturbanceParams, seed: u64, stream: u64) -> Self {
        let mut terms = Vec::new();
        let mut push = |s: &Sinusoid| {
            for axis in 0..3 {
                if s.amplitude[axis] != 0.0 {
                    terms.push(Term {
                        axis,
                        amplitude: s.amplitude[axis],
                        omega: TAU * s.frequency[axis],
                        phase: s.phase[axis],
                    });
                }
            }
        };
        push(&Sinusoid { amplitude: params.amplitude, frequency: params.frequency, phase: params.phase });
        params.sinusoids.iter().for_each(&mut push);
        let random = &params.random;
        let n = random.components.max(1);
        for axis in 0..3 {
            let std = random.std[axis];
            if std == 0.0 {
                continue;
            }
            let mut rng = SplitMix64::stream(seed, stream * 3 + axis as u64);
            // Equal amplitudes a with a² n / 2 = std², so the sum has the requested variance.
            let amplitude = std * (2.0 / n as f64).sqrt();
            for _ in 0..n {
                let f = random.bandwidth * (1.0 - rng.uniform()); // in (0, bandwidth]
                let phase = TAU * rng.uniform();
                terms.push(Term { axis, amplitude, omega: TAU * f, phase });
            }
        }
        Self { terms, constant: params.constant, gusts: params.gusts.clone() }
    }

    /// The disturbance at time `t`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        let mut sum = self.constant.to_array();
        for term in &self.terms {
            sum[term.axis] += term.amplitude * (term.omega * t + term.phase).sin();
        }
        let mut d = DVec3::from_array(sum);
        for gust in &self.gusts {
            d += gust.value_at(t);
        }
        d
    }

    /// True when the channel is zero at all times.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty() && self.constant == DVec3::ZERO && self.gusts.iter().all(|g| g.value == DVec3::ZERO)
    }
}

/// Evaluates a disturbance channel at the three stage times of each RK4 step, t_k, t_k + h/2 and t_k + h.
///
/// The sinusoids are advanced by rotating their phasors (sin, cos) by the half step instead of calling
/// `sin` twelve times a step; the phasors are re-anchored on an exact evaluation every [`Self::ANCHOR`]
/// steps and whenever a step is not the continuation of the last one, so the values agree with
/// [`Disturbance::at`] to about 1e-13 of the amplitude.
#[derive(Clone, Debug)]
pub struct DisturbanceSampler {
    disturbance: Disturbance,
    h: f64,
    /// Rotation by ω h/2 per term: (cos, sin).
    half_turn: Vec<(f64, f64)>,
    /// Phasor (sin, cos) of each term at the start of the next expected step.
    phasor: Vec<(f64, f64)>,
    next_step: Option<usize>,
}

impl DisturbanceSampler {
    /// Steps between exact re-evaluations of the phasors.
    pub const ANCHOR: usize = 512;

    /// A sampler for steps of `h` seconds.
    pub fn new(disturbance: Disturbance, h: f64) -> Self {
        let half_turn =
            disturbance.terms.iter().map(|t| ((0.5 * t.omega * h).cos(), (0.5 * t.omega * h).sin())).collect();
        let phasor = vec![(0.0, 1.0); disturbance.terms.len()];
        Self { disturbance, h, half_turn, phasor, next_step: None }
    }

    /// The channel it samples.
    pub fn disturbance(&self) -> &Disturbance {
        &self.disturbance
    }

    /// The disturbance at t_k = k h, t_k + h/2 and t_k + h.
    #[inline]
    pub fn stages(&mut self, k: usize) -> [DVec3; 3] {
        let t = k as f64 * self.h;
        let t_end = (k + 1) as f64 * self.h;
        if self.next_step != Some(k) || k.is_multiple_of(Self::ANCHOR) {
            for (p, term) in self.phasor.iter_mut().zip(&self.disturbance.terms) {
                *p = (term.omega * t + term.phase).sin_cos();
            }
        }
        let d = &self.disturbance;
        let mut sum = [d.constant.to_array(); 3];
        for ((p, &(c, s)), term) in self.phasor.iter_mut().zip(&self.half_turn).zip(&d.terms) {
            let (s0, c0) = *p;
            let (s1, c1) = (s0 * c + c0 * s, c0 * c - s0 * s);
            let (s2, c2) = (s1 * c + c1 * s, c1 * c - s1 * s);
            sum[0][term.axis] += term.amplitude * s0;
            sum[1][term.axis] += term.amplitude * s1;
            sum[2][term.axis] += term.amplitude * s2;
            *p = (s2, c2);
        }
        let mut out = sum.map(DVec3::from_array);
        if !d.gusts.is_empty() {
            for (value, time) in out.iter_mut().zip([t, t + 0.5 * self.h, t_end]) {
                for gust in &d.gusts {
                    *value += gust.value_at(time);
                }
            }
        }
        self.next_step = Some(k + 1);
        out
    }
}
