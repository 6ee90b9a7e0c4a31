//! Controller parameters: the `[controller]` table of a scenario. Defaults are Table 3 of the paper.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::command_filter::{CommandDerivatives, CommandFilterParams};
use super::switching::Switching;
use crate::control::observer::{Discretization, EsoGains};
use crate::support::check::{Checker, Limit, Range};

crate::named_enum! {
    /// The controllers quadsim offers (`--controller`, `controller.kind`).
    pub enum ControllerKind {
        /// The paper's SMC with the improved ESO: d̂ + k m e_o compensated.
        SmcIeso => "smc-ieso",
        /// SMC with a plain ESO: k = 0.
        SmcEso => "smc-eso",
        /// Standard SMC (eq. 9 and its attitude twin), no observer.
        Smc => "smc",
        /// PID with reference feed-forward, no observer.
        Pid => "pid",
        /// PID with reference feed-forward and ESO compensation of d̂.
        PidEso => "pid-eso",
        /// The geometric tracking controller on SE(3) of Lee, Leok and McClamroch (2010): the attitude error
        /// on the rotation matrix, no Euler angles, no observer (`[controller.se3]`).
        Se3 => "se3",
        /// se3 with disturbance observers fed forward: the position ESO's d̂ off the force, a body-rate
        /// observer's D̂ off the torque.
        Se3Eso => "se3-eso",
        /// PX4's multicopter cascade (position P, velocity PID, quaternion attitude P, rate PID) with PX4's
        /// parameters under their names (`[controller.px4]`).
        Px4 => "px4",
        /// No feedback: a constant thrust (`controller.open_loop_thrust`) and zero torques, for exercising
        /// the plant alone.
        None => "none",
    }
}

/// The law both loops of a controller kind use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    SlidingMode,
    Pid,
    /// The geometric law on SE(3): force and body torque from the rotation matrix (the kind `se3`).
    Geometric,
    /// PX4's cascade, in PX4's normalised units (the kind `px4`).
    Px4,
    /// No loop at all (the kind `none`).
    OpenLoop,
}

/// What a controller kind's extended state observers contribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observers {
    /// No observer.
    None,
    /// Compensation by d̂ (k = 0).
    Eso,
    /// Compensation by d̂ + k m e_o (position) and D̂ + k e_o (attitude): the paper's IESO.
    Ieso,
}

impl ControllerKind {
    /// What the kind is made of: one line per kind.
    pub fn design(self) -> (Law, Observers) {
        match self {
            Self::SmcIeso => (Law::SlidingMode, Observers::Ieso),
            Self::SmcEso => (Law::SlidingMode, Observers::Eso),
            Self::Smc => (Law::SlidingMode, Observers::None),
            Self::Pid => (Law::Pid, Observers::None),
            Self::PidEso => (Law::Pid, Observers::Eso),
            Self::Se3 => (Law::Geometric, Observers::None),
            Self::Se3Eso => (Law::Geometric, Observers::Eso),
            Self::Px4 => (Law::Px4, Observers::None),
            Self::None => (Law::OpenLoop, Observers::None),
        }
    }

    /// True for the kinds that close a loop (every kind but `none`): the ones a comparison flies.
    pub fn is_feedback(self) -> bool {
        self.design().0 != Law::OpenLoop
    }

    /// True for the kinds that run extended state observers.
    pub fn has_observer(self) -> bool {
        self.design().1 != Observers::None
    }

    /// True for the sliding-mode kinds.
    pub fn is_sliding_mode(self) -> bool {
        self.design().0 == Law::SlidingMode
    }

    /// Why this controller does not read the scenario key `key` (`controller.pid.position.kp[0]`), if it
    /// does not: tuning or sweeping such a key changes nothing.
    pub fn ignores(self, key: &str) -> Option<&'static str> {
        let key = key.split_once('[').map_or(key, |(k, _)| k);
        let rest = key.strip_prefix("controller.")?;
        let field = rest.rsplit('.').next().unwrap_or(rest);
        let in_loop = rest.starts_with("position.") || rest.starts_with("attitude.");
        if !self.is_feedback() && !matches!(rest, "kind" | "open_loop_thrust") {
            Some("the open-loop controller none reads only controller.open_loop_thrust")
        } else if self.is_feedback() && rest == "open_loop_thrust" {
            Some("it is the thrust of the open-loop controller none")
        } else if rest.starts_with("pid.") && self.design().0 != Law::Pid {
            Some("it is a PID gain")
        } else if rest.starts_with("se3.") && self.design().0 != Law::Geometric {
            Some("it is a gain of the geometric controller se3")
        } else if self.design().0 == Law::Geometric && matches!(rest, "xy_observer_input" | "observer_feed") {
            Some("se3-eso feeds its observers the acceleration that acted, always")
        } else if self.design().0 == Law::Geometric
            && (rest.starts_with("command_filter.") || matches!(rest, "command_derivatives" | "velocity_source"))
        {
            Some("the geometric controller se3 takes its attitude from the force it asks, with no Euler-angle command")
        } else if rest.starts_with("px4.") && self.design().0 != Law::Px4 {
            Some("it is a PX4 parameter of the controller px4")
        } else if self.design().0 == Law::Px4
            && (rest.starts_with("command_filter.")
                || matches!(rest, "command_derivatives" | "velocity_source" | "max_tilt_deg"))
        {
            Some("the controller px4 reads its own parameters (controller.px4.*; its tilt limit is MPC_TILTMAX_AIR)")
        } else if (in_loop && matches!(field, "c" | "k_s" | "switching" | "boundary_layer")
            || matches!(rest, "switching" | "boundary_layer"))
            && !self.is_sliding_mode()
        {
            Some("it shapes the sliding-mode law")
        } else if (in_loop && matches!(field, "beta" | "omega0")
            || matches!(rest, "observer_feed" | "xy_observer_input" | "observer_discretization"))
            && !self.has_observer()
        {
            Some("it configures the observers")
        } else if in_loop && field == "k" && self.design().1 != Observers::Ieso {
            Some("it is the IESO's compensation gain k, which only smc-ieso applies")
        } else {
            None
        }
    }
}

crate::named_enum! {
    /// Which velocity (and Euler-angle rate) the sliding surfaces and PID derivatives use.
    pub enum VelocitySource {
        /// The measurement's: the estimator's belief, the truth with the ideal estimator (the paper's case).
        Estimate => "estimate",
        /// The extended state observer's own x̂2, as ADRC designs do (needs a kind with observers).
        Observer => "observer",
    }
}

crate::named_enum! {
    /// What the observers are fed (decision 1, docs/src/decisions.md).
    pub enum ObserverFeed {
        /// The control actually applied, compensation included: the standard ESO error dynamics
        /// λ³ + β1 λ² + β2 λ + β3' (our reading).
        Applied => "applied",
        /// The loop whose error dynamics are the paper's eq. 16 (entry −β2 + k): λ³ + β1 λ² + (β2 − k) λ + β3',
        /// i.e. the observer's second gain becomes β2 − k. Unstable at Table 3's k = β2.
        PaperEq16 => "paper-eq16",
    }
}

crate::named_enum! {
    /// What the x/y observers take as their acceleration input (decision 2, docs/src/decisions.md).
    pub enum XyObserverInput {
        /// The acceleration realised at the measured attitude, u1 (R(η) e3)_{x,y} / m, as eq. 10 does for z.
        Realised => "realised",
        /// The commanded virtual control u_vx, u_vy: the literal eq. 34.
        Commanded => "commanded",
    }
}

/// Sliding-mode and observer gains of one loop (`[controller.position]`, `[controller.attitude]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopGains {
    /// Sliding-surface slope c per axis (1/s): s = c e + ė.
    pub c: DVec3,
    /// Sliding gain k_s per axis (m/s² for position, rad/s² for attitude).
    pub k_s: DVec3,
    /// Observer gains (β1, β2, β3), shared by the three axes (1/s, 1/s², and 1/s³ times N/m or 1).
    pub beta: [f64; 3],
    /// Observer bandwidth ω0 (rad/s); when given it replaces `beta` by the bandwidth rule, with β3 scaled
    /// so that all three error poles sit at −ω0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega0: Option<f64>,
    /// Observation-error compensation gain k per axis (1/s²).
    pub k: DVec3,
    /// This loop's switching function; left out, `controller.switching` (the shorthand for both loops).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switching: Option<Switching>,
    /// This loop's boundary layer Φ (m/s for position, rad/s for attitude); left out,
    /// `controller.boundary_layer`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary_layer: Option<f64>,
}

impl LoopGains {
    /// Table 3, position loop.
    pub fn paper_position() -> Self {
        Self {
            c: DVec3::splat(2.0),
            k_s: DVec3::splat(0.5),
            beta: [300.0, 3.0e4, 1.0e6],
            omega0: None,
            k: DVec3::splat(3.0e4),
            switching: None,
            boundary_layer: None,
        }
    }

    /// Table 3, attitude loop.
    pub fn paper_attitude() -> Self {
        Self {
            c: DVec3::splat(10.0),
            k_s: DVec3::splat(5.0),
            beta: [300.0, 3.0e4, 1.0e6],
            omega0: None,
            k: DVec3::splat(3.0e4),
            switching: None,
            boundary_layer: None,
        }
    }
}

impl LoopGains {
    /// The observer gains of one axis whose disturbance enters with gain `g`: the bandwidth rule when ω0
    /// is given, else `beta`.
    pub fn observer_gains(&self, g: f64) -> EsoGains {
        match self.omega0 {
            Some(w) => EsoGains::from_bandwidth(w, g),
            None => EsoGains { beta1: self.beta[0], beta2: self.beta[1], beta3: self.beta[2] },
        }
    }
}

impl Default for LoopGains {
    fn default() -> Self {
        Self::paper_position()
    }
}

impl LoopGains {
    pub const BOUNDARY_LAYER: Limit = ControllerParams::BOUNDARY_LAYER;
    pub const C: Limit = Limit::new(Range::closed(0.0, 1e4), "1/s");
    /// k_s of the position loop (m/s²) and of the attitude loop (rad/s²).
    pub const POSITION_K_S: Limit = Limit::new(Range::closed(0.0, 1e5), "m/s²");
    pub const ATTITUDE_K_S: Limit = Limit::new(Range::closed(0.0, 1e5), "rad/s²");
    pub const BETA: Limit = Limit::new(Range::closed(0.0, 1e13), "");
    pub const OMEGA0: Limit = Limit::new(Range::positive(1e5), "rad/s");
    pub const K: Limit = Limit::new(Range::closed(0.0, 1e13), "1/s²");

    /// The ranges of a loop's gains under `key` (`controller.position` or `controller.attitude`): its k_s
    /// against `k_s`, its own boundary layer in its surface's unit `surface` (m/s, rad/s).
    pub fn check(&self, c: &mut Checker, key: &str, k_s: Limit, surface: &'static str) {
        if let Some(phi) = self.boundary_layer {
            c.limit(&format!("{key}.boundary_layer"), phi, Self::BOUNDARY_LAYER.in_unit(surface));
        }
        c.limit3(&format!("{key}.c"), self.c, Self::C);
        c.limit3(&format!("{key}.k_s"), self.k_s, k_s);
        for (i, b) in self.beta.iter().enumerate() {
            c.limit(&format!("{key}.beta[{i}]"), *b, Self::BETA);
        }
        if let Some(w) = self.omega0 {
            c.limit(&format!("{key}.omega0"), w, Self::OMEGA0);
        }
        c.limit3(&format!("{key}.k"), self.k, Self::K);
    }
}

/// PID gains of one loop (`[controller.pid.position]`, `[controller.pid.attitude]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidLoopGains {
    /// Proportional gain per axis (1/s²).
    pub kp: DVec3,
    /// Integral gain per axis (1/s³).
    pub ki: DVec3,
    /// Derivative gain per axis (1/s).
    pub kd: DVec3,
}

impl Default for PidLoopGains {
    fn default() -> Self {
        PidParams::default().position
    }
}

impl PidLoopGains {
    pub const KP: Limit = Limit::new(Range::closed(0.0, 1e8), "1/s²");
    pub const KI: Limit = Limit::new(Range::closed(0.0, 1e8), "1/s³");
    pub const KD: Limit = Limit::new(Range::closed(0.0, 1e8), "1/s");

    /// The ranges of a PID loop's gains under `key`.
    pub fn check(&self, c: &mut Checker, key: &str) {
        c.limit3(&format!("{key}.kp"), self.kp, Self::KP);
        c.limit3(&format!("{key}.ki"), self.ki, Self::KI);
        c.limit3(&format!("{key}.kd"), self.kd, Self::KD);
    }
}

/// PID gains for `pid` and `pid-eso` (`[controller.pid]`).
///
/// The defaults give the PID loop the closed-loop poles of the sliding-mode loop inside its boundary
/// layer (−c and −k_s/Φ, with Table 3's gains and Φ = 0.1) plus an integral pole at half the slower one:
/// position (s + 1)(s + 2)(s + 5), attitude (s + 5)(s + 10)(s + 50).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidParams {
    pub position: PidLoopGains,
    pub attitude: PidLoopGains,
}

impl Default for PidParams {
    fn default() -> Self {
        Self {
            position: PidLoopGains { kp: DVec3::splat(17.0), ki: DVec3::splat(10.0), kd: DVec3::splat(8.0) },
            attitude: PidLoopGains { kp: DVec3::splat(800.0), ki: DVec3::splat(2500.0), kd: DVec3::splat(65.0) },
        }
    }
}

/// Gains of the geometric controller `se3` (`[controller.se3]`), per axis and in acceleration units: per
/// unit of the model's mass (k_x, k_v) and inertia (k_R, k_Ω). The defaults are Lee, Leok and McClamroch's
/// example (k_x = 16 m, k_v = 5.6 m, k_R = 8.81, k_Ω = 2.54 for m = 4.34 kg, J = diag(0.0820, 0.0845,
/// 0.1377) kg·m²) per unit of their vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Se3Gains {
    /// Position gain k_x per axis (1/s²).
    pub k_x: DVec3,
    /// Velocity gain k_v per axis (1/s).
    pub k_v: DVec3,
    /// Attitude gain k_R per body axis (1/s²): torque J k_R e_R.
    pub k_r: DVec3,
    /// Body-rate gain k_Ω per body axis (1/s).
    pub k_omega: DVec3,
}

impl Default for Se3Gains {
    fn default() -> Self {
        // Lee et al.'s inertia, by which their k_R and k_Ω are divided.
        let inertia = DVec3::new(0.0820, 0.0845, 0.1377);
        Self {
            k_x: DVec3::splat(16.0),
            k_v: DVec3::splat(5.6),
            k_r: DVec3::splat(8.81) / inertia,
            k_omega: DVec3::splat(2.54) / inertia,
        }
    }
}

impl Se3Gains {
    pub const K_X: Limit = Limit::new(Range::closed(0.0, 1e8), "1/s²");
    pub const K_V: Limit = Limit::new(Range::closed(0.0, 1e8), "1/s");
    pub const K_R: Limit = Limit::new(Range::closed(0.0, 1e8), "1/s²");
    pub const K_OMEGA: Limit = Limit::new(Range::closed(0.0, 1e8), "1/s");

    /// The ranges of `controller.se3.*`.
    pub fn check(&self, c: &mut Checker, key: &str) {
        c.limit3(&format!("{key}.k_x"), self.k_x, Self::K_X);
        c.limit3(&format!("{key}.k_v"), self.k_v, Self::K_V);
        c.limit3(&format!("{key}.k_r"), self.k_r, Self::K_R);
        c.limit3(&format!("{key}.k_omega"), self.k_omega, Self::K_OMEGA);
    }
}

/// The `[controller]` table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// Which controller flies (`smc-ieso`, `smc-eso`, `smc`, `pid`, `pid-eso`, `se3`, `px4`, or `none`: open loop).
    pub kind: ControllerKind,
    /// Switching function of the sliding-mode laws (`sign`, `sat`, `tanh`): the shorthand for both loops,
    /// each of which may set its own (`controller.position.switching`).
    pub switching: Switching,
    /// Boundary layer Φ of `sat` and `tanh`, in units of s (m/s for position, rad/s for attitude): the
    /// shorthand for both loops, each of which may set its own.
    pub boundary_layer: f64,
    /// How the attitude loop gets φ̇_d, φ̈_d, θ̇_d, θ̈_d: `filter` (the command filter), `none` (taken as
    /// zero) or `difference` (backward differences, optionally low-passed).
    pub command_derivatives: CommandDerivatives,
    /// Roll and pitch command limit (deg), Remark 3; for `se3`, the largest tilt of the force direction b3d.
    pub max_tilt_deg: f64,
    /// What the observers are fed: `applied` (our reading) or `paper-eq16`.
    pub observer_feed: ObserverFeed,
    /// Acceleration input of the x/y observers: `realised` (our reading) or `commanded` (eq. 34).
    pub xy_observer_input: XyObserverInput,
    /// How observers are discretised at the control period: `euler` (the default, under which k = β2
    /// cancels the β2 e_o term of eq. 13 exactly, step by step) or `exact` (pole-mapped).
    pub observer_discretization: Discretization,
    /// Position loop (x, y, z).
    pub position: LoopGains,
    /// Attitude loop (φ, θ, ψ).
    pub attitude: LoopGains,
    /// Command filter for φ̇_d, φ̈_d, θ̇_d, θ̈_d.
    pub command_filter: CommandFilterParams,
    /// Gains of the PID baselines.
    pub pid: PidParams,
    /// Gains of the geometric controller `se3`.
    pub se3: Se3Gains,
    /// PX4's parameters for the controller `px4`, under PX4's names.
    pub px4: super::px4::Px4Params,
    /// Thrust of the open-loop controller `none`, as a multiple of the model's weight m̂ ĝ (1 holds it,
    /// 0 is free fall).
    pub open_loop_thrust: f64,
    /// Which velocity the surfaces use: `estimate` (the measured one, the paper's) or `observer` (x̂2).
    pub velocity_source: VelocitySource,
    /// A plug-in controller this program registered (`plugins::register`), flown instead of `kind`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plugin: Option<super::plugins::PluginName>,
}

impl ControllerParams {
    /// The switching function and boundary layer one loop uses: its own, else the shorthand's.
    #[inline]
    pub fn switching_of(&self, gains: &LoopGains) -> (Switching, f64) {
        (gains.switching.unwrap_or(self.switching), gains.boundary_layer.unwrap_or(self.boundary_layer))
    }
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            kind: ControllerKind::SmcIeso,
            switching: Switching::Sat,
            boundary_layer: 0.1,
            command_derivatives: CommandDerivatives::Filter,
            max_tilt_deg: 80.0,
            observer_feed: ObserverFeed::Applied,
            xy_observer_input: XyObserverInput::Realised,
            observer_discretization: Discretization::Euler,
            position: LoopGains::paper_position(),
            attitude: LoopGains::paper_attitude(),
            command_filter: CommandFilterParams::default(),
            pid: PidParams::default(),
            se3: Se3Gains::default(),
            px4: super::px4::Px4Params::default(),
            open_loop_thrust: 1.0,
            velocity_source: VelocitySource::Estimate,
            plugin: None,
        }
    }
}

impl ControllerParams {
    pub const BOUNDARY_LAYER: Limit = Limit::new(Range::positive(1e3), "");
    pub const MAX_TILT_DEG: Limit = Limit::new(Range::open(0.0, 90.0), "deg");
    pub const OPEN_LOOP_THRUST: Limit = Limit::new(Range::closed(0.0, 4.0), "× weight");

    /// The ranges of `controller.*`, and a velocity source the controller's kind cannot give.
    pub fn check(&self, c: &mut Checker) {
        c.limit("controller.boundary_layer", self.boundary_layer, Self::BOUNDARY_LAYER);
        c.limit("controller.max_tilt_deg", self.max_tilt_deg, Self::MAX_TILT_DEG);
        c.limit("controller.open_loop_thrust", self.open_loop_thrust, Self::OPEN_LOOP_THRUST);
        self.position.check(c, "controller.position", LoopGains::POSITION_K_S, "m/s");
        self.attitude.check(c, "controller.attitude", LoopGains::ATTITUDE_K_S, "rad/s");
        self.command_filter.check(c, "controller.command_filter");
        self.pid.position.check(c, "controller.pid.position");
        self.pid.attitude.check(c, "controller.pid.attitude");
        self.se3.check(c, "controller.se3");
        self.px4.check(c, "controller.px4");
        if self.velocity_source == VelocitySource::Observer && !self.kind.has_observer() {
            c.depending_on("controller.kind", |c| {
                c.fail(
                    "controller.velocity_source",
                    format!(
                        "controller.velocity_source = observer needs an observer, and controller.kind = {} has \
                         none: use smc-ieso, smc-eso or pid-eso, or velocity_source = estimate",
                        self.kind
                    ),
                )
            });
        }
    }
}
