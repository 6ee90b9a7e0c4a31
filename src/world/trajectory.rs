//! Reference trajectories with analytic first and second derivatives: the paper's spiral (Section 4.1),
//! hover / setpoint, circle, a figure-eight (Gerono lemniscate) and a take-off and landing. Every kind
//! shares the sinusoidal yaw reference ψ_d = ψ0 + Aψ sin(2π fψ t).
//!
//! Take-off: at the pad (x_c, y_c, z_pad) for `hold` seconds, a climb to `center` over
//! T = (z_c − z_pad)/h_r, a hover of `hover_time`, the same descent and rest on the pad. Climb and descent
//! follow the minimum-jerk profile z = z_pad + Δz σ(τ), σ = 10τ³ − 15τ⁴ + 6τ⁵, τ = (t − t0)/T, whose
//! velocity and acceleration are zero at both ends (peak speed 1.875 h_r).
//!
//! A test signal (`[trajectory.test]`: step, doublet, chirp; [`crate::world::signal`]) is added on one axis of any
//! path.

use std::f64::consts::TAU;

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::support::check::{BIG, Checker, Limit, Range};
use crate::world::signal::{SignalAxis, TestSignal};

crate::named_enum! {
    /// Which path the reference follows.
    pub enum TrajectoryKind {
        /// x = cx + R cos(ωs t), y = cy + R sin(ωs t), z = cz + h_r t (the paper's spiral).
        Spiral => "spiral",
        /// A fixed setpoint at `center`.
        Hover => "hover",
        /// The spiral without climb: z = cz.
        Circle => "circle",
        /// Figure-eight: x = cx + R sin(ωs t), y = cy + (R/2) sin(2 ωs t), z = cz.
        Lemniscate => "lemniscate",
        /// From rest on the pad up to `center`, a hover, and back down to rest.
        Takeoff => "takeoff",
    }
}

/// Reference trajectory parameters (the `[trajectory]` table). Keys a kind does not use are ignored by it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectoryParams {
    /// The path (`spiral`, `hover`, `circle`, `lemniscate`).
    pub kind: TrajectoryKind,
    /// Centre of the path, and its start height (m); the setpoint for `hover`.
    pub center: DVec3,
    /// Radius R of the spiral and circle, half-width of the figure-eight (m).
    pub radius: f64,
    /// Angular rate ωs along the path (rad/s).
    pub angular_rate: f64,
    /// Climb rate h_r of the spiral, and the mean climb and descent rate of `takeoff` (m/s).
    pub climb_rate: f64,
    /// Height of the reference on the pad (`takeoff`) (m): a little below the centre of mass resting on its
    /// feet (0.1 m on the default legs), so that the controller presses the vehicle onto the pad instead of
    /// hovering on tiptoe.
    pub pad_height: f64,
    /// Time on the pad before the climb (`takeoff`) (s).
    pub hold: f64,
    /// Time hovering at `center` before the descent (`takeoff`) (s).
    pub hover_time: f64,
    /// Constant yaw offset ψ0 (rad).
    pub yaw_offset: f64,
    /// Yaw amplitude Aψ (rad).
    pub yaw_amplitude: f64,
    /// Yaw frequency fψ (Hz).
    pub yaw_frequency: f64,
    /// A test signal added on one axis (`[trajectory.test]`, see [`crate::world::signal`]); none by default.
    pub test: TestSignal,
}

impl Default for TrajectoryParams {
    fn default() -> Self {
        Self {
            kind: TrajectoryKind::Spiral,
            center: DVec3::new(0.0, 0.0, 1.0),
            radius: 2.5,
            angular_rate: 0.4,
            climb_rate: 0.3,
            pad_height: 0.08,
            hold: 1.0,
            hover_time: 5.0,
            yaw_offset: 0.0,
            yaw_amplitude: 0.6,
            yaw_frequency: 0.3,
            test: TestSignal::default(),
        }
    }
}

impl TrajectoryParams {
    pub const CENTER: Limit = Limit::new(Range::closed(-BIG, BIG), "m");
    pub const RADIUS: Limit = Limit::new(Range::closed(0.0, 1e4), "m");
    pub const ANGULAR_RATE: Limit = Limit::new(Range::closed(-100.0, 100.0), "rad/s");
    pub const CLIMB_RATE: Limit = Limit::new(Range::closed(-100.0, 100.0), "m/s");
    pub const PAD_HEIGHT: Limit = Limit::new(Range::closed(0.0, 10.0), "m");
    pub const HOLD: Limit = Limit::new(Range::closed(0.0, 1e6), "s");
    pub const HOVER_TIME: Limit = Limit::new(Range::closed(0.0, 1e6), "s");
    pub const YAW_OFFSET: Limit = Limit::new(Range::closed(-100.0, 100.0), "rad");
    pub const YAW_AMPLITUDE: Limit = Limit::new(Range::closed(0.0, 10.0), "rad");
    pub const YAW_FREQUENCY: Limit = Limit::new(Range::closed(0.0, 100.0), "Hz");

    /// The ranges of `trajectory.*` but its test signal's (a take-off's climb above its pad is the
    /// scenario's rule).
    pub fn check(&self, c: &mut Checker, key: &str) {
        let k = |field: &str| format!("{key}.{field}");
        c.limit3(&k("center"), self.center, Self::CENTER);
        c.limit(&k("radius"), self.radius, Self::RADIUS);
        c.limit(&k("angular_rate"), self.angular_rate, Self::ANGULAR_RATE);
        c.limit(&k("climb_rate"), self.climb_rate, Self::CLIMB_RATE);
        c.limit(&k("pad_height"), self.pad_height, Self::PAD_HEIGHT);
        c.limit(&k("hold"), self.hold, Self::HOLD);
        c.limit(&k("hover_time"), self.hover_time, Self::HOVER_TIME);
        c.limit(&k("yaw_offset"), self.yaw_offset, Self::YAW_OFFSET);
        c.limit(&k("yaw_amplitude"), self.yaw_amplitude, Self::YAW_AMPLITUDE);
        c.limit(&k("yaw_frequency"), self.yaw_frequency, Self::YAW_FREQUENCY);
    }
}

/// The reference at one instant: position and yaw with their first two derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    /// p_d (m).
    pub position: DVec3,
    /// ṗ_d (m/s).
    pub velocity: DVec3,
    /// p̈_d (m/s²).
    pub acceleration: DVec3,
    /// ψ_d (rad).
    pub yaw: f64,
    /// ψ̇_d (rad/s).
    pub yaw_rate: f64,
    /// ψ̈_d (rad/s²).
    pub yaw_acceleration: f64,
    /// An attitude test's roll and pitch commands (rad): the attitude loop alone, the position loop off.
    pub tilt: Option<DVec2>,
}

/// sin and cos of one angle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Phase {
    sin: f64,
    cos: f64,
}

impl Phase {
    fn of(angle: f64) -> Self {
        let (sin, cos) = angle.sin_cos();
        Self { sin, cos }
    }

    /// The phase turned further by the angle whose sine and cosine `by` holds.
    fn turned(self, by: Phase) -> Self {
        Self { sin: self.sin * by.cos + self.cos * by.sin, cos: self.cos * by.cos - self.sin * by.sin }
    }
}

/// The phases a reference needs at time t: ωs t, 2 ωs t and 2π fψ t.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Phases {
    path: Phase,
    double: Phase,
    yaw: Phase,
}

impl TrajectoryParams {
    /// Evaluates the reference at time `t` (s).
    pub fn reference(&self, t: f64) -> Reference {
        self.reference_at_phases(t, &self.phases(t))
    }

    fn phases(&self, t: f64) -> Phases {
        let w = self.angular_rate;
        Phases { path: Phase::of(w * t), double: Phase::of(2.0 * w * t), yaw: Phase::of(TAU * self.yaw_frequency * t) }
    }

    fn reference_at_phases(&self, t: f64, p: &Phases) -> Reference {
        let (position, velocity, acceleration) = self.path(t, p);
        let w = TAU * self.yaw_frequency;
        let (s, c) = (p.yaw.sin, p.yaw.cos);
        let a = self.yaw_amplitude;
        let mut reference = Reference {
            position,
            velocity,
            acceleration,
            yaw: self.yaw_offset + a * s,
            yaw_rate: a * w * c,
            yaw_acceleration: -a * w * w * s,
            tilt: None,
        };
        if self.test.is_on() {
            self.add_test(t, &mut reference);
        }
        reference
    }

    /// Adds the test signal to its axis of `reference` at `t`.
    fn add_test(&self, t: f64, reference: &mut Reference) {
        let v = self.test.at(t);
        match self.test.axis {
            SignalAxis::X | SignalAxis::Y | SignalAxis::Z => {
                let i = self.test.axis.index();
                reference.position[i] += v.value;
                reference.velocity[i] += v.rate;
                reference.acceleration[i] += v.acceleration;
            }
            SignalAxis::Yaw => {
                reference.yaw += v.value;
                reference.yaw_rate += v.rate;
                reference.yaw_acceleration += v.acceleration;
            }
            SignalAxis::Roll | SignalAxis::Pitch => {}
        }
        reference.tilt = self.test.tilt(t);
    }

    fn path(&self, t: f64, p: &Phases) -> (DVec3, DVec3, DVec3) {
        let (r, w, c) = (self.radius, self.angular_rate, self.center);
        match self.kind {
            TrajectoryKind::Hover => (c, DVec3::ZERO, DVec3::ZERO),
            TrajectoryKind::Spiral | TrajectoryKind::Circle => {
                let climb = if self.kind == TrajectoryKind::Spiral { self.climb_rate } else { 0.0 };
                let (s, co) = (p.path.sin, p.path.cos);
                (
                    c + DVec3::new(r * co, r * s, climb * t),
                    DVec3::new(-r * w * s, r * w * co, climb),
                    DVec3::new(-r * w * w * co, -r * w * w * s, 0.0),
                )
            }
            TrajectoryKind::Takeoff => {
                let (pad, rise) = (self.pad_height, c.z - self.pad_height);
                let climb = rise.abs() / self.climb_rate.abs();
                let descent_start = self.hold + climb + self.hover_time;
                let (tau, sign) = if t < descent_start {
                    ((t - self.hold) / climb, 1.0)
                } else {
                    ((t - descent_start) / climb, -1.0)
                };
                let tau = tau.clamp(0.0, 1.0);
                let moving = tau > 0.0 && tau < 1.0;
                let (t2, t3) = (tau * tau, tau * tau * tau);
                let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
                let ds = if moving { 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / climb } else { 0.0 };
                let dds = if moving { 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (climb * climb) } else { 0.0 };
                let z = if sign > 0.0 { pad + rise * s } else { c.z - rise * s };
                (DVec3::new(c.x, c.y, z), DVec3::Z * (sign * rise * ds), DVec3::Z * (sign * rise * dds))
            }
            TrajectoryKind::Lemniscate => {
                let (s1, c1) = (p.path.sin, p.path.cos);
                let (s2, c2) = (p.double.sin, p.double.cos);
                let h = 0.5 * r;
                (
                    c + DVec3::new(r * s1, h * s2, 0.0),
                    DVec3::new(r * w * c1, 2.0 * h * w * c2, 0.0),
                    DVec3::new(-r * w * w * s1, -4.0 * h * w * w * s2, 0.0),
                )
            }
        }
    }
}

/// Evaluates a reference at t_k = k h step after step, advancing its phases by rotation instead of
/// calling sin and cos; exact evaluations re-anchor them every [`ReferenceSampler::ANCHOR`] steps and
/// whenever a step is not the continuation of the last one.
#[derive(Clone, Debug)]
pub struct ReferenceSampler {
    params: TrajectoryParams,
    h: f64,
    step: Phases,
    now: Phases,
    next: Option<usize>,
}

impl ReferenceSampler {
    /// Steps between exact evaluations.
    pub const ANCHOR: usize = 512;

    /// A sampler of `params` for steps of `h` seconds.
    pub fn new(params: TrajectoryParams, h: f64) -> Self {
        let step = params.phases(h);
        Self { params, h, step, now: Phases::default(), next: None }
    }

    /// The reference at t_k = k h.
    #[inline]
    pub fn at_step(&mut self, k: usize) -> Reference {
        let t = k as f64 * self.h;
        if self.next != Some(k) || k.is_multiple_of(Self::ANCHOR) {
            self.now = self.params.phases(t);
        }
        let reference = self.params.reference_at_phases(t, &self.now);
        let (n, s) = (self.now, self.step);
        self.now = Phases { path: n.path.turned(s.path), double: n.double.turned(s.double), yaw: n.yaw.turned(s.yaw) };
        self.next = Some(k + 1);
        reference
    }
}
