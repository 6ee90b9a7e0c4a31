//! What the flight computer knows at a control step: the one door between the plant's truth and the
//! controller.
//!
//! The plant keeps the truth ([`State`]); a controller sees only a [`Measurement`] — position p, velocity v,
//! ZYX Euler angles η and body rate ω at the sample time — and derives what else it needs from it (the
//! sines and cosines of η, the Euler rates η̇ = W(η) ω). With the ideal estimator it is the truth at t_k,
//! its attitude seen as the Euler angles of the plant's quaternion; otherwise the estimator's belief
//! (`sensing`), with the estimator's resets so far: a controller that keeps states in the belief's
//! coordinates shifts them by a reset's delta, so that a jump of the belief does not look like motion.

use glam::DVec3;

use crate::estimator::EstimatorReset;

use crate::model::State;
use crate::model::euler::{EulerTrig, EulerView};

/// The flight computer's knowledge of the vehicle at one instant. Read-only once made, so that the
/// trigonometry it carries is always that of its attitude.
#[derive(Clone, Copy, Debug)]
pub struct Measurement {
    time: f64,
    position: DVec3,
    velocity: DVec3,
    attitude: DVec3,
    body_rate: DVec3,
    trig: EulerTrig,
    resets: EstimatorReset,
}

impl Measurement {
    /// A measurement of these values; the trigonometry of `attitude` is evaluated here.
    pub fn new(time: f64, position: DVec3, velocity: DVec3, attitude: DVec3, body_rate: DVec3) -> Self {
        let trig = EulerTrig::new(attitude);
        Self { time, position, velocity, attitude, body_rate, trig, resets: EstimatorReset::default() }
    }

    /// The truth as an ideal sensor reports it.
    pub fn of_state(time: f64, state: &State) -> Self {
        Self::ideal(time, state, &state.euler())
    }

    /// The ideal sensor inside the loop: the truth at t_k, with `euler` the Euler view of its attitude that
    /// the loop has already derived.
    #[inline]
    pub(crate) fn ideal(time: f64, state: &State, euler: &EulerView) -> Self {
        Self::from_view(time, state.position, state.velocity, euler, state.body_rate)
    }

    /// A measurement whose attitude is the Euler angles of the view `euler`. Their trigonometry is
    /// evaluated from the angles here, not taken from the view (which has it from the quaternion, equal to
    /// rounding): what a controller computes is then a function of the numbers it is given alone, which a
    /// controller exported as code (`codegen`) can reproduce to the bit from the same numbers.
    #[inline]
    pub(crate) fn from_view(time: f64, position: DVec3, velocity: DVec3, euler: &EulerView, body_rate: DVec3) -> Self {
        Self::new(time, position, velocity, euler.angles, body_rate)
    }

    /// This measurement with the estimator's resets so far.
    #[inline]
    pub(crate) fn with_resets(mut self, resets: EstimatorReset) -> Self {
        self.resets = resets;
        self
    }

    /// The estimator's resets so far (none for the ideal sensor): their count and summed deltas.
    #[inline]
    pub fn resets(&self) -> EstimatorReset {
        self.resets
    }

    /// Sample time (s).
    #[inline]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Position p (m, inertial, z up).
    #[inline]
    pub fn position(&self) -> DVec3 {
        self.position
    }

    /// Velocity ṗ (m/s, inertial).
    #[inline]
    pub fn velocity(&self) -> DVec3 {
        self.velocity
    }

    /// ZYX Euler angles (φ, θ, ψ) (rad).
    #[inline]
    pub fn attitude(&self) -> DVec3 {
        self.attitude
    }

    /// Body rate ω (rad/s, body frame).
    #[inline]
    pub fn body_rate(&self) -> DVec3 {
        self.body_rate
    }

    /// Sines and cosines of the measured Euler angles.
    #[inline]
    pub fn trig(&self) -> &EulerTrig {
        &self.trig
    }

    /// Measured Euler-angle rates η̇ = W(η) ω (eq. 2).
    #[inline]
    pub fn euler_rates(&self) -> DVec3 {
        self.trig.euler_rates(self.body_rate)
    }
}
