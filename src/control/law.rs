//! The feedback law of one loop, behind one small trait, so that the cascade composes a position law and an
//! attitude law instead of branching on the controller's kind.
//!
//! Each law gives the feedback f of u = ff − f − compensation for the error e = y − y_d and its rate ė:
//! - sliding mode (eqs. 9, 37, 51): s = c e + ė, f = c ė + k_s sw(s) with the loop's switching function;
//! - PID: f = kp e + ki ∫e + kd ė, the integral advanced once per control period from the error at its
//!   start and held while the actuators do not realise the command (conditional integration against
//!   wind-up).

use glam::DVec3;

use super::params::ControllerParams;
use super::switching::Switching;

/// Which loop of the cascade a law closes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Loop {
    /// Position x, y, z → the virtual control u_v (m/s²).
    Position,
    /// Euler angles φ, θ, ψ → the angular acceleration command (rad/s²).
    Attitude,
}

impl Loop {
    /// This loop's part of a pair of per-loop settings.
    #[inline]
    pub fn pick<'a, T>(self, position: &'a T, attitude: &'a T) -> &'a T {
        match self {
            Loop::Position => position,
            Loop::Attitude => attitude,
        }
    }
}

/// One loop's feedback law.
pub trait LoopLaw: Clone + std::fmt::Debug + Send + 'static {
    /// The law of `which` loop as the scenario's `[controller]` table configures it.
    fn new(params: &ControllerParams, which: Loop) -> Self;

    /// The feedback f for the error `e` and its rate `de`, and the sliding surface (zero for a law without
    /// one).
    fn feedback(&self, e: DVec3, de: DVec3) -> (DVec3, DVec3);

    /// Advances the law's own state over one control period `h` from the error `e` at its start; `hold`
    /// says the actuators did not realise the command.
    fn advance(&mut self, h: f64, e: DVec3, hold: bool);
}

/// The sliding-mode law s = c e + ė, f = c ė + k_s sw(s).
#[derive(Clone, Debug)]
pub struct SlidingMode {
    c: DVec3,
    k_s: DVec3,
    switching: Switching,
    boundary_layer: f64,
}

impl SlidingMode {
    /// c, k_s, the switching function and the boundary layer Φ, for code that runs this law elsewhere.
    pub fn parts(&self) -> (DVec3, DVec3, Switching, f64) {
        (self.c, self.k_s, self.switching, self.boundary_layer)
    }
}

impl LoopLaw for SlidingMode {
    fn new(params: &ControllerParams, which: Loop) -> Self {
        let gains = which.pick(&params.position, &params.attitude);
        let (switching, boundary_layer) = params.switching_of(gains);
        Self { c: gains.c, k_s: gains.k_s, switching, boundary_layer }
    }

    #[inline]
    fn feedback(&self, e: DVec3, de: DVec3) -> (DVec3, DVec3) {
        let s = self.c * e + de;
        let (sw, phi) = (self.switching, self.boundary_layer); // short names for the three axes below
        let reach = DVec3::new(sw.apply(s.x, phi), sw.apply(s.y, phi), sw.apply(s.z, phi));
        (self.c * de + self.k_s * reach, s)
    }

    #[inline]
    fn advance(&mut self, _h: f64, _e: DVec3, _hold: bool) {}
}

/// The PID law f = kp e + ki ∫e + kd ė.
#[derive(Clone, Debug)]
pub struct Pid {
    kp: DVec3,
    ki: DVec3,
    kd: DVec3,
    integral: DVec3,
}

impl Pid {
    /// kp, ki, kd, for code that runs this law elsewhere.
    pub fn gains(&self) -> (DVec3, DVec3, DVec3) {
        (self.kp, self.ki, self.kd)
    }
}

impl LoopLaw for Pid {
    fn new(params: &ControllerParams, which: Loop) -> Self {
        let gains = which.pick(&params.pid.position, &params.pid.attitude);
        Self { kp: gains.kp, ki: gains.ki, kd: gains.kd, integral: DVec3::ZERO }
    }

    #[inline]
    fn feedback(&self, e: DVec3, de: DVec3) -> (DVec3, DVec3) {
        (self.kp * e + self.ki * self.integral + self.kd * de, DVec3::ZERO)
    }

    #[inline]
    fn advance(&mut self, h: f64, e: DVec3, hold: bool) {
        if !hold {
            self.integral += h * e;
        }
    }
}
