//! What one integration step hands on: the [`StepRecord`] (truth, reference, command, disturbances at
//! t_k), the [`StepSink`]s a caller composes to receive them (metrics, recorder, CSV, the app's history),
//! and why a run stopped. Its own module, so that the loop (`sim`) and the accumulators (`metrics`,
//! `record`) depend on it and not on each other.

use glam::DVec3;

use crate::control::ControlOutput;
use crate::model::euler::wrap_angle;
use crate::model::{PerRotor, State};
use crate::sensors::Samples;
use crate::world::trajectory::Reference;

/// Everything known about one integration step at its start time t_k.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepRecord {
    /// Step index k.
    pub step: usize,
    /// t_k = k dt (s).
    pub t: f64,
    /// True state at t_k.
    pub state: State,
    /// Its ZYX Euler angles η = (φ, θ, ψ) (rad), the view of `state.attitude` the paper's plots use; roll and
    /// yaw are continuous (not wrapped to ±π), as the paper's Euler states are.
    pub attitude: DVec3,
    /// Euler-angle rates η̇ = W(η) ω at t_k (rad/s).
    pub euler_rate: DVec3,
    /// What the flight computer believed at t_k, when an estimator (not the ideal one) makes its belief.
    pub belief: Option<BeliefRecord>,
    /// What the sensors delivered at t_k.
    pub samples: Samples,
    /// Reference at t_k.
    pub reference: Reference,
    /// The controller's output of the last control step (with `sim.control_latency` it takes effect that
    /// much later; `applied` is what acts on the plant now).
    pub control: ControlOutput,
    /// Thrust and torques the plant produced (N, N·m).
    pub applied: [f64; 4],
    /// Rotor speeds (rad/s), the ones that made `applied`: the motor states with lag, else the realised
    /// command; None with the ideal wrench (`vehicle.actuation = "wrench"`), which no rotor makes.
    pub rotor_speed: Option<PerRotor>,
    /// The squared rotor speeds the command in effect asked the allocation for, B⁺ u (rad²/s²): negative
    /// where it would need a rotor to spin backwards.
    pub rotor_demand: PerRotor,
    /// How many rotors the vehicle has: the per-rotor fields' entries past it are unused.
    pub rotor_count: usize,
    /// The rotor command needed some ωi outside [ω_min, ω_max] (ωi² < 0 included; ω_max as the battery
    /// lets the motors reach it).
    pub unrealisable: bool,
    /// The battery over this step, when the vehicle has one.
    pub battery: Option<BatteryRecord>,
    /// Each rotor's effectiveness η_i (1 healthy, 0 stopped; faults change it).
    pub rotor_effectiveness: PerRotor,
    /// Wind: the air's velocity at t_k (m/s, inertial).
    pub wind: DVec3,
    /// Airframe drag on the vehicle (N, inertial); zero without drag coefficients.
    pub drag_force: DVec3,
    /// The ground's force on the vehicle (N, inertial); zero in the air or without a ground.
    pub contact_force: DVec3,
    /// True force disturbance d_f (N, inertial): the one injected.
    pub force_disturbance: DVec3,
    /// The total force disturbance in the position observer's own model p̈ = a + d/m̂ (N, inertial):
    /// m̂ p̈ − u1 R(η) e3 + m̂ ĝ e3 with the controller's model m̂, ĝ and the thrust it believes it applied.
    /// It equals d_f when the model is the vehicle; under mismatch (mass, motor lag, rotor limits) it
    /// also holds what the model does not explain, which is what an observer estimates.
    pub force_disturbance_total: DVec3,
    /// True torque disturbance d_τ (N·m, body).
    pub torque_disturbance: DVec3,
    /// Gyroscopic torque −ω × (I ω) (N·m, body).
    pub gyroscopic_torque: DVec3,
    /// The paper's attitude-disturbance truth, eq. 46: (−ω × (I ω) + d_τ)/I (rad/s²). The torques eq. 46
    /// does not know (the ground's, rotor drag's, the rotors' gyroscope) are in the kinematic truth below.
    pub attitude_disturbance: DVec3,
    /// The truth of the observer's own model η̈ = u/I + D: η̈ − u/I (rad/s²), which also holds the W(η)
    /// kinematics.
    pub attitude_disturbance_kinematic: DVec3,
}

/// The battery over one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatteryRecord {
    /// Terminal voltage (V).
    pub voltage: f64,
    /// Current drawn (A).
    pub current: f64,
    /// State of charge at the step's end (fraction of the capacity).
    pub charge: f64,
}

/// The estimator's belief at one step, in the record's terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BeliefRecord {
    /// p̂ (m).
    pub position: DVec3,
    /// v̂ (m/s).
    pub velocity: DVec3,
    /// η̂, ZYX Euler angles of q̂, roll and yaw continuous (rad).
    pub attitude: DVec3,
    /// ω̂ (rad/s).
    pub body_rate: DVec3,
}

impl StepRecord {
    /// The belief: the estimator's, or the truth with the ideal estimator.
    #[inline]
    pub fn believed(&self) -> BeliefRecord {
        self.belief.unwrap_or(BeliefRecord {
            position: self.state.position,
            velocity: self.state.velocity,
            attitude: self.attitude,
            body_rate: self.state.body_rate,
        })
    }

    /// Belief minus truth: p̂ − p, v̂ − v (m, m/s) and η̂ − η (rad, roll and yaw the short way), zero with
    /// the ideal estimator.
    #[inline]
    pub fn estimation_error(&self) -> (DVec3, DVec3, DVec3) {
        match &self.belief {
            None => (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO),
            Some(b) => {
                let e = b.attitude - self.attitude;
                (
                    b.position - self.state.position,
                    b.velocity - self.state.velocity,
                    DVec3::new(wrap_angle(e.x), e.y, wrap_angle(e.z)),
                )
            }
        }
    }

    /// p − p_d (m).
    #[inline]
    pub fn position_error(&self) -> DVec3 {
        self.state.position - self.reference.position
    }

    /// η − η_d against the limited command, roll and yaw the short way round (rad), as the controllers form it.
    #[inline]
    pub fn attitude_error(&self) -> DVec3 {
        let e = self.attitude - self.control.attitude_desired;
        DVec3::new(wrap_angle(e.x), e.y, wrap_angle(e.z))
    }
}

/// Receives every step of a run.
pub trait StepSink {
    /// Called once per integration step, in order.
    fn record(&mut self, record: &StepRecord);
}

/// Discards everything.
impl StepSink for () {
    #[inline]
    fn record(&mut self, _record: &StepRecord) {}
}

/// A sink that may be absent (an output not asked for).
impl<S: StepSink> StepSink for Option<S> {
    #[inline]
    fn record(&mut self, record: &StepRecord) {
        if let Some(sink) = self {
            sink.record(record);
        }
    }
}

/// Two sinks, each given every step: the caller composes what a run feeds.
impl<A: StepSink, B: StepSink> StepSink for (A, B) {
    #[inline]
    fn record(&mut self, record: &StepRecord) {
        self.0.record(record);
        self.1.record(record);
    }
}

impl<S: StepSink + ?Sized> StepSink for &mut S {
    #[inline]
    fn record(&mut self, record: &StepRecord) {
        (**self).record(record);
    }
}

/// Keeps every `decimation`-th step, for plots, recordings and CSV.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    pub decimation: usize,
    pub records: Vec<StepRecord>,
}

impl Trace {
    /// A trace keeping one step in `decimation` (1 keeps all).
    pub fn new(decimation: usize, capacity_steps: usize) -> Self {
        let decimation = decimation.max(1);
        Self { decimation, records: Vec::with_capacity(capacity_steps / decimation + 1) }
    }
}

impl StepSink for Trace {
    fn record(&mut self, record: &StepRecord) {
        if record.step.is_multiple_of(self.decimation) {
            self.records.push(*record);
        }
    }
}

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// When it was detected (s).
    pub time: f64,
    /// What went wrong, in a sentence.
    pub cause: String,
}
