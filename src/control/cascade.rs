//! The cascade of Figure 2, shared by every controller kind.
//!
//! Position loop (eqs. 14, 37): u_v = p̈_d − c ė − k_s sw(s) − (d̂ + k m e_o)/m, s = c e + ė;
//! thrust and attitude commands (eqs. 14, 38): u1 = m (g + u_vz)/(cφ cθ),
//! φ_d = asin(m (u_vx sψ − u_vy cψ)/u1), θ_d = atan((u_vx cψ + u_vy sψ)/(g + u_vz)), both limited (Remark 3);
//! attitude loop (eq. 51): u_{j+1} = I_j (η̈_d − c ė − k_s sw(s) − D̂ − k e_o).
//! The loop laws (sliding mode, PID) are the `law` module's types; kinds without observer drop the estimates.
//!
//! An estimator reset (a fix after an outage moves the belief by δp, δv) shifts the position observer's
//! ŷ and v̂ by the same δp, δv before the command is made, so that its innovation e_o = y − ŷ does not step:
//! k m e_o would turn a 0.3 m jump into tens of newtons. The laws' own states need no shift: a PID's
//! integral and the command filter hold integrals of errors and commands, not positions, and a step of the
//! position error is answered as a step of the reference would be.

use glam::{DVec2, DVec3};

use super::command_filter::CommandFilter;
use super::law::{Loop, LoopLaw};
use super::params::{
    ControllerKind, ControllerParams, LoopGains, ObserverFeed, Observers, VelocitySource, XyObserverInput,
};
use super::{ControlOutput, Controller, Estimate};
use crate::control::observer::{
    Cubic, CubicNames, EsoGains, EsoLoop, ObserverReport, discrete_spectral_radius, error_polynomial,
};
use crate::estimator::EstimatorReset;
use crate::model::VehicleParams;
use crate::model::euler::wrap_angle;
use crate::sim::measurement::Measurement;
use crate::world::trajectory::Reference;

/// One loop's observer with the gain its law applies to the innovation.
#[derive(Clone, Debug)]
pub(crate) struct ObservedLoop {
    pub(crate) eso: EsoLoop,
    /// k·m (position) or k (attitude): the compensation is d̂ + `innovation_gain` · e_o.
    pub(crate) innovation_gain: DVec3,
}

/// What tells the two observed loops apart.
struct LoopSpec {
    name: &'static str,
    axes: [&'static str; 3],
    /// The name of β3 in the error polynomial: β3/m for position (the disturbance enters as d/m).
    beta3_name: &'static str,
    /// The gain g with which the disturbance enters: 1/m (position) or 1 (attitude).
    input_gain: f64,
    /// m (position) or 1 (attitude): the compensation is d̂ + k·`unit_scale`·e_o.
    unit_scale: f64,
}

impl ObservedLoop {
    /// The observer of one loop, started at `(y0, rate0)`, with its stability report.
    fn new(
        spec: &LoopSpec,
        gains: &LoopGains,
        params: &ControllerParams,
        h: f64,
        (y0, rate0): (DVec3, DVec3),
    ) -> (Self, ObserverReport) {
        let k = if params.kind.design().1 == Observers::Ieso { gains.k } else { DVec3::ZERO };
        let axis_gains = observer_gains(gains, spec.input_gain, k, params.observer_feed);
        let report = report(spec, &axis_gains, k, params, h);
        let eso = EsoLoop::new(axis_gains, spec.input_gain, h, params.observer_discretization, y0, rate0);
        (Self { eso, innovation_gain: k * spec.unit_scale }, report)
    }

    #[inline]
    pub(crate) fn estimate(&self, y: DVec3) -> Estimate {
        let innovation = self.eso.innovation(y);
        let disturbance = self.eso.disturbance();
        Estimate {
            value: self.eso.value,
            rate: self.eso.rate,
            disturbance,
            innovation,
            compensated_disturbance: disturbance + self.innovation_gain * innovation,
        }
    }
}

/// The hierarchical controller: a position law and an attitude law of type `L`, optional observers.
#[derive(Clone, Debug)]
pub struct Cascade<L: LoopLaw> {
    params: ControllerParams,
    position_law: L,
    attitude_law: L,
    model: VehicleParams,
    max_tilt: f64,
    filter: CommandFilter,
    position_observer: Option<ObservedLoop>,
    attitude_observer: Option<ObservedLoop>,
    reports: Vec<ObserverReport>,
    // What `observe` needs from the preceding `command`.
    last_virtual_control: DVec3,
    last_tilt_command: DVec2,
    last_thrust_direction: DVec3,
    last_position_error: DVec3,
    last_attitude_error: DVec3,
    last_tilt_limited: bool,
    /// The estimator's resets as last seen.
    resets: EstimatorReset,
}

/// The position loop's observer as the cascade wires it (world frame, the disturbance in N), started on
/// `initial`, with its stability report (the cascade's own, and what `se3-eso` feeds forward).
pub(crate) fn position_observer(
    params: &ControllerParams,
    model: &VehicleParams,
    control_dt: f64,
    initial: &Measurement,
) -> (ObservedLoop, ObserverReport) {
    let spec = LoopSpec {
        name: "position",
        axes: ["x", "y", "z"],
        beta3_name: "β3/m",
        input_gain: 1.0 / model.mass,
        unit_scale: model.mass,
    };
    ObservedLoop::new(&spec, &params.position, params, control_dt, (initial.position(), initial.velocity()))
}

/// The attitude loop's observer as the cascade wires it (Euler angles, the disturbance in rad/s²), started
/// on `initial`, with its stability report.
pub(crate) fn attitude_observer(
    params: &ControllerParams,
    control_dt: f64,
    initial: &Measurement,
) -> (ObservedLoop, ObserverReport) {
    let spec =
        LoopSpec { name: "attitude", axes: ["φ", "θ", "ψ"], beta3_name: "β3", input_gain: 1.0, unit_scale: 1.0 };
    ObservedLoop::new(&spec, &params.attitude, params, control_dt, (initial.attitude(), initial.euler_rates()))
}

impl<L: LoopLaw> Cascade<L> {
    /// A controller configured by `params` that believes the vehicle is `model`, runs every `control_dt`
    /// seconds and starts its observers on the `initial` measurement.
    pub fn new(params: &ControllerParams, model: &VehicleParams, control_dt: f64, initial: &Measurement) -> Self {
        let mut reports = Vec::new();
        let mut position_observer = None;
        let mut attitude_observer = None;
        if params.kind.has_observer() {
            let (observer, report) = self::position_observer(params, model, control_dt, initial);
            position_observer = Some(observer);
            reports.push(report);
            let (observer, report) = self::attitude_observer(params, control_dt, initial);
            attitude_observer = Some(observer);
            reports.push(report);
        }
        Self {
            params: *params,
            position_law: L::new(params, Loop::Position),
            attitude_law: L::new(params, Loop::Attitude),
            model: *model,
            max_tilt: params.max_tilt_deg.to_radians(),
            filter: CommandFilter::new(&params.command_filter, params.command_derivatives, control_dt),
            position_observer,
            attitude_observer,
            reports,
            last_virtual_control: DVec3::ZERO,
            last_tilt_command: DVec2::ZERO,
            last_thrust_direction: DVec3::Z,
            last_position_error: DVec3::ZERO,
            last_attitude_error: DVec3::ZERO,
            last_tilt_limited: false,
            resets: initial.resets(),
        }
    }
}

/// Per-axis observer gains as wired: the bandwidth rule when ω0 is given, and β2 − k for the paper-eq16
/// loop.
fn observer_gains(gains: &LoopGains, g: f64, k: DVec3, feed: ObserverFeed) -> [EsoGains; 3] {
    std::array::from_fn(|axis| wired_observer_gains(gains, g, k[axis], feed))
}

/// One axis's observer gains as wired (see `observer_gains`), with that axis's k (the β are shared by the
/// axes).
pub fn wired_observer_gains(gains: &LoopGains, g: f64, k: f64, feed: ObserverFeed) -> EsoGains {
    let base = gains.observer_gains(g);
    match feed {
        ObserverFeed::Applied => base,
        ObserverFeed::PaperEq16 => EsoGains { beta2: base.beta2 - k, ..base },
    }
}

/// The stability report of one loop: the first unstable axis, or the first axis when all are stable.
fn report(spec: &LoopSpec, gains: &[EsoGains; 3], k: DVec3, params: &ControllerParams, h: f64) -> ObserverReport {
    let eq16 = params.observer_feed == ObserverFeed::PaperEq16 && k != DVec3::ZERO;
    let names = CubicNames {
        a2: "β1".into(),
        a1: if eq16 { "(β2 − k)".into() } else { "β2".into() },
        a0: spec.beta3_name.into(),
    };
    let per_axis: Vec<ObserverReport> = (0..3)
        .map(|axis| {
            let polynomial: Cubic = error_polynomial(&gains[axis], spec.input_gain);
            let routh_hurwitz = polynomial.routh_hurwitz(&names);
            let radius = discrete_spectral_radius(&gains[axis], spec.input_gain, h, params.observer_discretization);
            let stable = routh_hurwitz.iter().all(|c| c.holds) && radius < 1.0;
            ObserverReport {
                name: spec.name.into(),
                axis: spec.axes[axis].into(),
                polynomial,
                poles: polynomial.roots().iter().map(|z| [z.re, z.im]).collect(),
                routh_hurwitz,
                discrete_spectral_radius: radius,
                stable,
            }
        })
        .collect();
    per_axis.iter().find(|r| !r.stable).unwrap_or(&per_axis[0]).clone()
}

impl<L: LoopLaw> Controller for Cascade<L> {
    fn kind(&self) -> Option<ControllerKind> {
        Some(self.params.kind)
    }

    fn command_into(&mut self, x: &Measurement, r: &Reference, out: &mut ControlOutput) {
        let resets = x.resets();
        if resets.count != self.resets.count {
            if let Some(o) = &mut self.position_observer {
                o.eso.value += resets.position - self.resets.position;
                o.eso.rate += resets.velocity - self.resets.velocity;
            }
            self.resets = resets;
        }
        let trig = x.trig();
        let m = self.model.mass;
        let g = self.model.gravity;

        // Position loop.
        let e = x.position() - r.position;
        let position_estimate = self.position_observer.as_ref().map(|o| o.estimate(x.position()));
        let from_observer = self.params.velocity_source == VelocitySource::Observer;
        let velocity = match &position_estimate {
            Some(est) if from_observer => est.rate,
            _ => x.velocity(),
        };
        let de = velocity - r.velocity;
        let compensation = position_estimate.map_or(DVec3::ZERO, |est| est.compensated_disturbance);
        let (feedback, position_surface) = self.position_law.feedback(e, de);
        // An attitude test turns the position loop off: hover thrust, the test's tilt commands.
        let u_v = if r.tilt.is_some() { DVec3::ZERO } else { r.acceleration - feedback - compensation / m };
        let thrust_direction = trig.thrust_direction();
        let thrust = m * (g + u_v.z) / thrust_direction.z;

        // Attitude commands (eq. 38) at the measured yaw, limited to ±max_tilt.
        let (sy, cy) = (trig.sin_yaw, trig.cos_yaw);
        let (roll_raw, pitch_raw) = match r.tilt {
            Some(tilt) => (tilt.x, tilt.y),
            None => {
                let roll_arg = if thrust != 0.0 { m * (u_v.x * sy - u_v.y * cy) / thrust } else { 0.0 };
                (roll_arg.clamp(-1.0, 1.0).asin(), ((u_v.x * cy + u_v.y * sy) / (g + u_v.z)).atan())
            }
        };
        let roll = roll_raw.clamp(-self.max_tilt, self.max_tilt);
        let pitch = pitch_raw.clamp(-self.max_tilt, self.max_tilt);
        let tilt_command = DVec2::new(roll, pitch);
        let (tilt_rate, tilt_accel) = self.filter.derivatives(tilt_command);
        let eta_d = DVec3::new(roll, pitch, r.yaw);
        let eta_rate_d = DVec3::new(tilt_rate.x, tilt_rate.y, r.yaw_rate);
        let eta_accel_d = DVec3::new(tilt_accel.x, tilt_accel.y, r.yaw_acceleration);

        // Attitude loop.
        // The measured roll and yaw are continuous (whole turns included); their errors go the short way.
        let mut e_a = x.attitude() - eta_d;
        e_a.x = wrap_angle(e_a.x);
        e_a.z = wrap_angle(e_a.z);
        let attitude_estimate = self.attitude_observer.as_ref().map(|o| o.estimate(x.attitude()));
        let euler_rates = match &attitude_estimate {
            Some(est) if from_observer => est.rate,
            _ => x.euler_rates(),
        };
        let de_a = euler_rates - eta_rate_d;
        let compensation_a = attitude_estimate.map_or(DVec3::ZERO, |est| est.compensated_disturbance);
        let (feedback_a, attitude_surface) = self.attitude_law.feedback(e_a, de_a);
        let torque = self.model.inertia * (eta_accel_d - feedback_a - compensation_a);

        self.last_virtual_control = u_v;
        self.last_tilt_command = tilt_command;
        self.last_thrust_direction = thrust_direction;
        self.last_position_error = e;
        self.last_attitude_error = e_a;
        let tilt_limited = roll != roll_raw || pitch != pitch_raw;
        // With the position loop off, its law's state (a PID integrator) holds.
        self.last_tilt_limited = tilt_limited || r.tilt.is_some();

        *out = ControlOutput {
            u: [thrust, torque.x, torque.y, torque.z],
            virtual_control: u_v,
            attitude_desired: eta_d,
            attitude_rate_desired: eta_rate_d,
            attitude_accel_desired: eta_accel_d,
            position_surface,
            attitude_surface,
            position_estimate,
            attitude_estimate,
            tilt_limited,
        };
    }

    fn observe(&mut self, h: f64, x: &Measurement, applied: [f64; 4], clamped: bool) {
        if let Some(o) = &mut self.position_observer {
            let mut a = self.last_thrust_direction * (applied[0] / self.model.mass) - DVec3::Z * self.model.gravity;
            if self.params.xy_observer_input == XyObserverInput::Commanded {
                a.x = self.last_virtual_control.x;
                a.y = self.last_virtual_control.y;
            }
            o.eso.update(x.position(), a);
        }
        if let Some(o) = &mut self.attitude_observer {
            let a = DVec3::new(applied[1], applied[2], applied[3]) / self.model.inertia;
            o.eso.update(x.attitude(), a);
        }
        self.filter.advance(self.last_tilt_command);
        // The laws' own state (PID integrators) holds while the rotors cannot realise the command (both
        // loops) or the tilt command is limited (position loop). Not `applied != last_command`: with a
        // latency the command in effect is an older one, which would hold the integrators nearly always.
        let saturated = clamped;
        self.position_law.advance(h, self.last_position_error, saturated || self.last_tilt_limited);
        self.attitude_law.advance(h, self.last_attitude_error, saturated);
    }

    fn observer_reports(&self) -> Vec<ObserverReport> {
        self.reports.clone()
    }
}
