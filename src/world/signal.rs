//! Test signals for tuning one loop at a time (`[trajectory.test]`), added to the reference path on one
//! axis, with analytic first and second derivatives (fed forward on x, y, z and yaw; on roll and pitch the
//! command filter makes them, as for the position loop's commands):
//!
//! - `step`: v = A for t ≥ t0 (v̇ = v̈ = 0: a setpoint step, no impulse fed forward);
//! - `doublet`: v = +A on [t0, t0 + T/2), −A on [t0 + T/2, t0 + T), 0 after;
//! - `chirp`: v = A w(τ) sin φ(τ), τ = t − t0 ∈ [0, T], φ(τ) = 2π (f0 τ + (f1 − f0) τ²/(2T)) — a linear sweep
//!   from f0 to f1 (φ̇ = 2π (f0 + (f1 − f0) τ/T), φ̈ = 2π (f1 − f0)/T) — under a taper w that rises as the
//!   smoothstep 10u³ − 15u⁴ + 6u⁵ (u = τ/τr) over the first τr = T/10 and falls likewise over the last, so
//!   that the reference, its rate and its acceleration start and end at zero (no jump fed forward); v̇ = A (ẇ sin φ + w φ̇ cos φ),
//!   v̈ = A (ẅ sin φ + 2 ẇ φ̇ cos φ + w (φ̈ cos φ − φ̇² sin φ)); zero outside the sweep.
//!
//! On x, y or z (metres) the signal moves the position reference and the whole cascade flies it. On roll,
//! pitch or yaw (degrees) it tests the attitude loop alone: the position loop is off (thrust m g/(cos φ
//! cos θ), no position feedback, so the vehicle drifts while tilted — keep attitude tests short), the roll
//! and pitch commands are the signal (through the command filter, as the position loop's commands go) and
//! the yaw reference is the path's plus the signal.

use std::f64::consts::TAU;

use crate::support::check::{Checker, Limit, Range};
use glam::DVec2;
use serde::{Deserialize, Serialize};

crate::named_enum! {
    /// The test signal's shape (`trajectory.test.kind`).
    pub enum SignalKind {
        /// No test signal: the path alone.
        None => "none",
        /// A setpoint step of `amplitude` at `start`; step metrics over [start, start + duration].
        Step => "step",
        /// +amplitude for duration/2, then −amplitude for duration/2.
        Doublet => "doublet",
        /// A linear frequency sweep from `start_frequency` to `stop_frequency` over `duration`.
        Chirp => "chirp",
    }
}

crate::named_enum! {
    /// The axis a test signal drives (`trajectory.test.axis`).
    pub enum SignalAxis {
        /// Position x (m), the whole cascade.
        X => "x",
        /// Position y (m).
        Y => "y",
        /// Position z (m).
        Z => "z",
        /// Roll φ (deg), the attitude loop alone.
        Roll => "roll",
        /// Pitch θ (deg), the attitude loop alone.
        Pitch => "pitch",
        /// Yaw ψ (deg), the attitude loop alone.
        Yaw => "yaw",
    }
}

impl SignalAxis {
    /// The axis's index among x, y, z or among φ, θ, ψ.
    pub fn index(self) -> usize {
        match self {
            Self::X | Self::Roll => 0,
            Self::Y | Self::Pitch => 1,
            Self::Z | Self::Yaw => 2,
        }
    }

    /// True for roll, pitch and yaw: the attitude loop alone.
    pub fn is_attitude(self) -> bool {
        matches!(self, Self::Roll | Self::Pitch | Self::Yaw)
    }

    /// The unit of the amplitude and of the response.
    pub fn unit(self) -> &'static str {
        if self.is_attitude() { "deg" } else { "m" }
    }
}

/// The `[trajectory.test]` table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TestSignal {
    pub kind: SignalKind,
    pub axis: SignalAxis,
    /// A (m on x, y, z; deg on roll, pitch, yaw).
    pub amplitude: f64,
    /// t0 (s).
    pub start: f64,
    /// T (s): the doublet's length, the chirp's sweep, the window of a step's metrics.
    pub duration: f64,
    /// f0 (Hz), chirp.
    pub start_frequency: f64,
    /// f1 (Hz), chirp.
    pub stop_frequency: f64,
}

impl Default for TestSignal {
    fn default() -> Self {
        Self {
            kind: SignalKind::None,
            axis: SignalAxis::X,
            amplitude: 0.5,
            start: 1.0,
            duration: 4.0,
            start_frequency: 0.1,
            stop_frequency: 5.0,
        }
    }
}

impl TestSignal {
    pub const START: Limit = Limit::new(Range::closed(0.0, 1e6), "s");
    pub const DURATION: Limit = Limit::new(Range::positive(1e6), "s");

    /// The amplitude on this signal's axis: an attitude test's tilt stays clear of the Euler angles'
    /// singularity (deg), a position test within a kilometre (m).
    pub fn amplitude_limit(&self) -> Limit {
        let limit = if self.axis.is_attitude() { 60.0 } else { 1e3 };
        Limit { range: Range::closed(-limit, limit), unit: self.axis.unit() }
    }

    /// A chirp's frequencies: below the step rate's Nyquist frequency `nyquist` (Hz).
    pub fn frequency(nyquist: f64) -> Limit {
        Limit { range: Range::positive(nyquist), unit: "Hz" }
    }

    /// The ranges of `trajectory.test.*` when a signal is on; a chirp's frequencies below the step rate's
    /// Nyquist frequency `nyquist` (Hz). (Its tilt against `controller.max_tilt_deg` is the scenario's
    /// rule.)
    pub fn check(&self, c: &mut Checker, nyquist: f64) {
        if !self.is_on() {
            return;
        }
        let key = "trajectory.test";
        // Whether a key is checked, and against what, depends on the signal's kind and axis.
        c.depending_on_all(&["trajectory.test.kind", "trajectory.test.axis"], |c| {
            let amplitude = format!("{key}.amplitude");
            c.limit(&amplitude, self.amplitude, self.amplitude_limit());
            if self.amplitude == 0.0 {
                c.fail(&amplitude, format!("{amplitude} = 0: a test signal needs an amplitude"));
            }
            c.limit(&format!("{key}.start"), self.start, Self::START);
            c.limit(&format!("{key}.duration"), self.duration, Self::DURATION);
            if self.kind == SignalKind::Chirp {
                c.depending_on("sim.dt", |c| {
                    c.limit(&format!("{key}.start_frequency"), self.start_frequency, Self::frequency(nyquist));
                    c.limit(&format!("{key}.stop_frequency"), self.stop_frequency, Self::frequency(nyquist));
                });
            }
        });
    }
}

/// A signal's value and its first two derivatives at one instant, in the axis's SI unit (m or rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SignalValue {
    pub value: f64,
    pub rate: f64,
    pub acceleration: f64,
}

/// The chirp's taper at τ of a sweep of `len`: (w, ẇ, ẅ), smoothstep ramps over the first and last tenth.
fn taper(tau: f64, len: f64) -> (f64, f64, f64) {
    let ramp = 0.1 * len;
    let (x, sign) = if tau < ramp {
        (tau, 1.0)
    } else if tau > len - ramp {
        (len - tau, -1.0)
    } else {
        return (1.0, 0.0, 0.0);
    };
    // The quintic smoothstep 10u³ − 15u⁴ + 6u⁵: value, rate and acceleration all continuous at both ends.
    let u = x / ramp;
    let w = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    let dw = 30.0 * u * u * (1.0 - u) * (1.0 - u) / ramp;
    let ddw = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (ramp * ramp);
    (w, sign * dw, ddw)
}

impl TestSignal {
    /// True when a signal is on.
    pub fn is_on(&self) -> bool {
        self.kind != SignalKind::None
    }

    /// The amplitude in SI units (m, or rad for the attitude axes).
    pub fn amplitude_si(&self) -> f64 {
        if self.axis.is_attitude() { self.amplitude.to_radians() } else { self.amplitude }
    }

    /// The signal at time `t` (s).
    pub fn at(&self, t: f64) -> SignalValue {
        let (a, tau, len) = (self.amplitude_si(), t - self.start, self.duration);
        let constant = |value| SignalValue { value, ..SignalValue::default() };
        match self.kind {
            SignalKind::None => SignalValue::default(),
            _ if tau < 0.0 => SignalValue::default(),
            SignalKind::Step => constant(a),
            SignalKind::Doublet if tau < 0.5 * len => constant(a),
            SignalKind::Doublet if tau < len => constant(-a),
            SignalKind::Doublet => SignalValue::default(),
            SignalKind::Chirp if tau > len => SignalValue::default(),
            SignalKind::Chirp => {
                let (f0, f1) = (self.start_frequency, self.stop_frequency);
                let phase = TAU * (f0 * tau + 0.5 * (f1 - f0) * tau * tau / len);
                let phase_rate = TAU * (f0 + (f1 - f0) * tau / len);
                let phase_accel = TAU * (f1 - f0) / len;
                let (s, c) = phase.sin_cos();
                let (w, dw, ddw) = taper(tau, len);
                SignalValue {
                    value: a * w * s,
                    rate: a * (dw * s + w * phase_rate * c),
                    acceleration: a
                        * (ddw * s + 2.0 * dw * phase_rate * c + w * (phase_accel * c - phase_rate * phase_rate * s)),
                }
            }
        }
    }

    /// The roll and pitch commands of an attitude test at `t` (rad): the signal on its axis, zero on the
    /// other; None for a position test or none (the position loop commands the tilt).
    pub fn tilt(&self, t: f64) -> Option<DVec2> {
        if !(self.is_on() && self.axis.is_attitude()) {
            return None;
        }
        let mut tilt = DVec2::ZERO;
        if self.axis != SignalAxis::Yaw {
            tilt[self.axis.index()] = self.at(t).value;
        }
        Some(tilt)
    }

    /// The window step metrics cover, for a step: [start, start + duration].
    pub fn step_window(&self) -> Option<(f64, f64)> {
        (self.kind == SignalKind::Step).then_some((self.start, self.start + self.duration))
    }
}
