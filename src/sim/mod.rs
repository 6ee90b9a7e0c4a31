//! The simulation loop: one control step as decision 4 fixes it (docs/src/decisions.md), at the controller's rate,
//! with RK4 integration of the plant in between. The desktop app, the headless runs and the tests all
//! drive this one loop.

pub mod measurement;
pub mod phase;
pub mod sensing;
pub mod signals;
pub mod step;

use std::collections::VecDeque;
use std::time::Instant;

use glam::DVec3;

use crate::control::observer::ObserverReport;
use crate::control::{Controller, ControllerKind};
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::model::dynamics::{Environment, Loads, gyroscopic_torque, integrate_step};
use crate::model::euler::{EulerView, euler_accelerations};
use crate::model::{Actuation, MAX_ROTORS, Mixer, PerRotor, Plant, PlantInput, State, quaternion};
use crate::scenario::Scenario;
use crate::sim::measurement::Measurement;
use crate::sim::phase::{Phase, PhaseClock};
use crate::sim::sensing::Sensing;
use crate::world::disturbance::{Disturbance, DisturbanceSampler};
use crate::world::fault::{FaultSchedule, RotorFault};
use crate::world::trajectory::{Reference, ReferenceSampler};
use crate::world::wind::WindSampler;

pub use crate::sim::step::{Divergence, StepRecord, StepSink, Trace};

/// Steps between fresh evaluations of the attitude's Euler view.
const EULER_ANCHOR: usize = 64;

/// Where a run stands.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Running,
    Finished,
    Diverged(Divergence),
}

/// How a step begins.
enum Begin {
    /// The step at time t with its reference.
    Step(f64, Reference),
    /// The state at time t, with its reference, has just been found diverged: it is recorded, then the run
    /// stops.
    Diverged(f64, Reference),
    /// The run had already stopped.
    Stopped,
}

/// The input in effect over one control period.
#[derive(Clone, Copy, Debug)]
struct InEffect {
    plant_input: PlantInput,
    /// What the flight controller believes it applied (fed to the observers).
    believed: [f64; 4],
    /// The rotor speeds commanded (rad/s); NaN with the ideal wrench, which no rotor makes (never recorded).
    speed: PerRotor,
    /// The squared rotor speeds the command asked for, M⁻¹ u (rad²/s², negative where it needs a rotor
    /// to spin backwards).
    wanted: PerRotor,
    /// The squared rotor speeds realised: within the rotors' range, or the wanted ones with the ideal
    /// wrench.
    realised: PerRotor,
    unrealisable: bool,
    /// The rotors could not realise the command as asked.
    clamped: bool,
}

/// One run of a scenario.
pub struct Simulation {
    plant: Plant,
    model_mixer: Mixer,
    /// The plant's rotors are the model's (compared once per change of either, not every step).
    mixers_agree: bool,
    model_params: crate::model::VehicleParams,
    faults: FaultSchedule,
    reference: ReferenceSampler,
    force: DisturbanceSampler,
    torque: DisturbanceSampler,
    /// The wind, or None when the air is still.
    wind: Option<WindSampler>,
    controller: Box<dyn Controller>,
    /// Sensors and estimator; None when the controller reads the truth through ideal sensors.
    sensing: Option<Sensing>,
    /// Steps from sampling to applying a command (`sim.control_latency`), and the commands in flight with
    /// the step at which each takes effect.
    latency_steps: usize,
    pending: VecDeque<(usize, [f64; 4])>,
    dt: f64,
    control_dt: f64,
    control_every: usize,
    total_steps: usize,
    limits: crate::scenario::DivergenceParams,
    /// cos(sim.divergence.max_tilt_deg), when the tilt limit is on (below 180°).
    tilt_limit_cos: Option<f64>,
    step: usize,
    state: State,
    /// The record of the step being taken, filled in place and lent to the sinks: its controller output
    /// (that of the last control step) and samples are written where they are made, not copied in.
    record: StepRecord,
    /// Real rotors, or the ideal wrench (`vehicle.actuation`).
    actuation: Actuation,
    /// The battery, when the vehicle flies real rotors on one.
    battery: Option<crate::model::battery::Battery>,
    in_effect: InEffect,
    status: Status,
    /// The pitch the controller last measured (rad), to name its Euler singularity when a run fails near it.
    measured_pitch: f64,
    /// The Euler view of the state's attitude, carried by [`EulerView::following`] from step to step and
    /// evaluated afresh every [`EULER_ANCHOR`] steps (only `integrate` changes the attitude); roll and yaw
    /// are continuous, not wrapped.
    euler: EulerView,
    /// The ground touched the vehicle at the last step's start (a new touch is checked for a crash), and
    /// the vehicle's descent rate −v_z then (m/s).
    touching: bool,
    descent: f64,
    crash_speed: f64,
    metrics: MetricsAccumulator,
    wall_time: f64,
}

/// `scenario`'s controller flown as `kind`, believing the controller's model, started on `initial`.
fn controller(scenario: &Scenario, kind: ControllerKind, initial: &Measurement) -> Box<dyn Controller> {
    let mut params = scenario.controller;
    params.kind = kind;
    let control_dt = scenario.sim.control_period();
    crate::control::build(&params, &scenario.model_params(), &scenario.vehicle.rotors, control_dt, initial)
}

/// `scenario`'s own controller: the plug-in it names (`controller.plugin`), else its `controller.kind`.
fn own_controller(scenario: &Scenario, initial: &Measurement) -> Box<dyn Controller> {
    match scenario.controller.plugin {
        Some(name) => crate::control::plugins::build(name, scenario, initial),
        None => controller(scenario, scenario.controller.kind, initial),
    }
}

/// The stability reports of `scenario`'s observers as wired, without preparing a run (they do not depend
/// on the state the observers start from).
pub fn observer_reports(scenario: &Scenario) -> Vec<ObserverReport> {
    own_controller(scenario, &Measurement::of_state(0.0, &State::default())).observer_reports()
}

impl Simulation {
    /// A run of `scenario` with its own controller: the plug-in it names (`controller.plugin`), else its
    /// `controller.kind`.
    pub fn new(scenario: &Scenario) -> Self {
        Self::flown_by(scenario, |initial| own_controller(scenario, &Measurement::of_state(0.0, initial)))
    }

    /// A run of `scenario` flown by the built-in `kind` instead of the scenario's controller (or plug-in).
    pub fn with_controller(scenario: &Scenario, kind: ControllerKind) -> Self {
        Self::flown_by(scenario, |initial| controller(scenario, kind, &Measurement::of_state(0.0, initial)))
    }

    /// A run of `scenario` flown by `kind` handed to `wrap` with the measurement it starts on: a wrapper
    /// that watches the built-in controller (`codegen`'s replay recorder) flies the run the built-in flies.
    pub fn with_wrapped(
        scenario: &Scenario,
        kind: ControllerKind,
        wrap: impl FnOnce(&Measurement, Box<dyn Controller>) -> Box<dyn Controller>,
    ) -> Self {
        Self::flown_by(scenario, |initial| {
            let start = Measurement::of_state(0.0, initial);
            wrap(&start, controller(scenario, kind, &start))
        })
    }

    /// A run of `scenario` flown by a controller of the caller's (a plug-in: any [`Controller`]), made by
    /// `make` from the measurement at t = 0. Everything else is the scenario's, as for a built-in one: the
    /// sensors and estimator, the latency, the actuation, the world, the metrics and the recording.
    pub fn with_plugin(scenario: &Scenario, make: impl FnOnce(&Measurement) -> Box<dyn Controller>) -> Self {
        Self::flown_by(scenario, |initial| make(&Measurement::of_state(0.0, initial)))
    }

    /// A run of `scenario` with the controller `make` builds on the initial state.
    fn flown_by(scenario: &Scenario, make: impl FnOnce(&State) -> Box<dyn Controller>) -> Self {
        let vehicle = scenario.vehicle.params;
        let model = scenario.model_params();
        // The ideal wrench has no rotors: nothing of theirs acts (their speeds, drag, inertia, ground effect).
        let rotors = match scenario.vehicle.actuation {
            Actuation::Rotors => scenario.vehicle.rotors,
            Actuation::Wrench => {
                let rotors = scenario.vehicle.rotors;
                crate::model::RotorParams {
                    radius: 0.0,
                    drag: DVec3::ZERO,
                    translational_lift: 0.0,
                    inertia: 0.0,
                    ..rotors
                }
            }
        };
        let plant = Plant::new(vehicle, rotors).with_world(scenario.vehicle.drag, scenario.contact());
        let sim = &scenario.sim;
        let control_every = sim.control_every();
        let control_dt = control_every as f64 * sim.dt;
        let v = &scenario.vehicle;
        let mut state = State {
            position: v.initial_position,
            velocity: v.initial_velocity,
            attitude: quaternion::from_euler(v.initial_attitude),
            body_rate: v.initial_body_rate,
            rotor_speed: [0.0; MAX_ROTORS],
        };
        if scenario.vehicle.actuation == Actuation::Rotors && plant.rotors.lag() {
            // Lagged motors start at the hover speed, held within the rotors' range.
            let b = vehicle.lift_coefficient;
            let (lower, upper) = plant.rotors.units_range(b, 1.0);
            let hover = plant.rotors.speed_of(vehicle.hover_speed_squared().clamp(lower, upper), b);
            for w in &mut state.rotor_speed[..vehicle.rotor_count()] {
                *w = hover;
            }
        }
        let controller = make(&state);
        let metrics = MetricsAccumulator::new(scenario, controller.name(), controller.observer_reports());
        let mut sim = Self {
            plant,
            model_mixer: Mixer::new(&model),
            mixers_agree: false,
            model_params: model,
            faults: FaultSchedule::new(&scenario.faults),
            reference: ReferenceSampler::new(scenario.trajectory, sim.dt),
            force: DisturbanceSampler::new(Disturbance::new(&scenario.disturbance.force, sim.seed, 0), sim.dt),
            torque: DisturbanceSampler::new(Disturbance::new(&scenario.disturbance.torque, sim.seed, 1), sim.dt),
            wind: (!scenario.wind.is_calm()).then(|| WindSampler::new(&scenario.wind, sim.dt, sim.seed)),
            controller,
            sensing: Sensing::new(scenario, &state),
            latency_steps: scenario.latency_steps(),
            pending: VecDeque::new(),
            dt: sim.dt,
            control_dt,
            control_every,
            total_steps: sim.steps(),
            limits: sim.divergence,
            tilt_limit_cos: (sim.divergence.max_tilt_deg < 180.0)
                .then(|| sim.divergence.max_tilt_deg.to_radians().cos()),
            step: 0,
            state,
            record: StepRecord::default(),
            actuation: scenario.vehicle.actuation,
            battery: (scenario.vehicle.battery.enabled && scenario.vehicle.actuation == Actuation::Rotors)
                .then(|| crate::model::battery::Battery::new(scenario.vehicle.battery)),
            in_effect: InEffect {
                plant_input: PlantInput::Wrench([0.0; 4]),
                believed: [0.0; 4],
                speed: [0.0; MAX_ROTORS],
                wanted: [0.0; MAX_ROTORS],
                realised: [0.0; MAX_ROTORS],
                unrealisable: false,
                clamped: false,
            },
            status: Status::Running,
            measured_pitch: v.initial_attitude.y,
            euler: state.euler(),
            touching: false,
            crash_speed: scenario.ground.crash_speed,
            descent: -state.velocity.z,
            metrics,
            wall_time: 0.0,
        };
        sim.mixers_agree = sim.plant.mixer == sim.model_mixer;
        sim.record.rotor_count = sim.plant.mixer.count();
        // A vehicle that starts on the ground has not just landed there.
        sim.touching = sim.touches();
        sim
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Simulated time of the current state (s).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// Steps taken so far.
    pub fn steps_done(&self) -> usize {
        self.step
    }

    /// Steps in the whole run.
    pub fn total_steps(&self) -> usize {
        self.total_steps
    }

    /// The integration step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Where the run stands.
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// Which built-in controller flies; None for a plug-in.
    pub fn controller_kind(&self) -> Option<ControllerKind> {
        self.controller.kind()
    }

    /// Why the controller could not command, when it could not ([`Controller::failure`]): a plug-in's own
    /// error, which then ended the run.
    pub fn controller_failure(&self) -> Option<String> {
        self.controller.failure()
    }

    /// The name of the controller that flies, as the metrics give it.
    pub fn controller_name(&self) -> String {
        self.controller.name()
    }

    /// The observers' stability reports.
    pub fn observer_reports(&self) -> Vec<ObserverReport> {
        self.controller.observer_reports()
    }

    /// Applies `fault` now, whatever its `start` (the app's "fail rotor now").
    pub fn inject_fault(&mut self, fault: &RotorFault) {
        self.faults.apply(fault);
        self.effectiveness_changed();
    }

    /// Rebuilds the plant's mixer, and the model's when it knows, from the rotors' effectiveness; with ideal
    /// motors the wrench held until the next control step changes at once, as the rotors' thrust does.
    fn effectiveness_changed(&mut self) {
        let now = self.faults.effectiveness();
        self.plant.set_effectiveness(now.plant);
        let model = Mixer::with_rotors(&self.model_params, now.model, now.model);
        if model != self.model_mixer {
            // A known fault: the controller now believes its rotors make what the new model says they do.
            self.model_mixer = model;
            self.in_effect.believed = self.model_mixer.wrench(self.in_effect.realised);
        }
        self.mixers_agree = self.plant.mixer == self.model_mixer;
        if let PlantInput::Wrench(_) = self.in_effect.plant_input {
            self.in_effect.plant_input = PlantInput::Wrench(self.plant.mixer.wrench(self.in_effect.realised));
        }
    }

    /// Loses the position fixes for `duration` seconds from now (the app's "lose position now"); without
    /// sensors (the ideal measurement) there is nothing to lose.
    pub fn lose_position(&mut self, duration: f64) {
        let t = self.time();
        if let Some(sensing) = &mut self.sensing {
            sensing.lose_position(t, duration);
        }
    }

    /// True when the controller reads sensors rather than the truth's ideal measurement.
    pub fn has_sensing(&self) -> bool {
        self.sensing.is_some()
    }

    /// The metrics of the steps taken so far.
    pub fn metrics(&self) -> Metrics {
        let divergence = match &self.status {
            Status::Diverged(d) => Some(d.clone()),
            _ => None,
        };
        self.metrics.finish(self.step, self.dt, self.wall_time, divergence)
    }

    /// Runs to the end (or to divergence), handing every step to `sink`, and returns the metrics.
    pub fn run(&mut self, sink: &mut impl StepSink) -> Metrics {
        self.run_timed(sink, &mut ())
    }

    /// [`Simulation::run`] with each phase of each step charged to `clock` (`quadsim bench`'s breakdown).
    pub fn run_timed(&mut self, sink: &mut impl StepSink, clock: &mut impl PhaseClock) -> Metrics {
        let start = Instant::now();
        while self.step_timed(sink, clock) {}
        self.wall_time += start.elapsed().as_secs_f64();
        self.metrics()
    }

    /// Runs until simulated time `t` (or the end), handing steps to `sink`. Returns false once stopped.
    pub fn run_until(&mut self, t: f64, sink: &mut impl StepSink) -> bool {
        let start = Instant::now();
        let target = ((t / self.dt).round() as usize).min(self.total_steps);
        let mut running = self.status == Status::Running;
        while running && self.step < target {
            running = self.step(sink);
        }
        self.wall_time += start.elapsed().as_secs_f64();
        running && self.step < self.total_steps
    }

    /// Takes one integration step. Returns false when the run has stopped (finished or diverged).
    ///
    /// The phases of decision 4: sense the state (its Euler view; the sensors and the estimator when
    /// there are any), control (at the controller's rate: command, actuate, observe; a delayed command
    /// takes effect when due), account for the step (its record, to the metrics and the caller's sink),
    /// integrate.
    pub fn step(&mut self, sink: &mut impl StepSink) -> bool {
        self.step_timed(sink, &mut ())
    }

    /// [`Simulation::step`] with its phases charged to `clock`; with `()` the marks compile away.
    #[inline]
    pub fn step_timed(&mut self, sink: &mut impl StepSink, clock: &mut impl PhaseClock) -> bool {
        let (t, reference) = match self.begin_step() {
            Begin::Step(t, reference) => (t, reference),
            Begin::Diverged(t, reference) => {
                self.account_divergence(t, reference, sink);
                return false;
            }
            Begin::Stopped => return false,
        };
        clock.mark(Phase::Begin);
        let euler = self.euler;
        let [env, env_mid, env_end] = self.environment();
        self.sense(t, &env);
        clock.mark(Phase::Sense);
        if self.latency_steps > 0 {
            self.apply_due();
            clock.mark(Phase::Actuate);
        }
        if self.step.is_multiple_of(self.control_every)
            && let Err(cause) = self.control(t, &euler, &reference, clock)
        {
            self.status = Status::Diverged(Divergence { time: t, cause });
            return false;
        }
        let (k1, loads) = self.plant.derivative_and_loads(&self.state, &self.in_effect.plant_input, &env);
        clock.mark(Phase::Integrate);
        self.account(t, reference, &euler, &k1, (&env, &loads));
        (&mut self.metrics, &mut *sink).record(&self.record);
        clock.mark(Phase::Account);
        self.integrate(t, &k1, [env_mid, env_end]);
        clock.mark(Phase::Integrate);
        true
    }

    /// The world at the stage times t_k, t_k + h/2, t_k + h of this step.
    fn environment(&mut self) -> [Environment; 3] {
        let force = self.force.stages(self.step);
        let torque = self.torque.stages(self.step);
        let wind = self.wind.as_mut().map_or([DVec3::ZERO; 3], |w| w.stages(self.step));
        std::array::from_fn(|i| Environment { force: force[i], torque: torque[i], wind: wind[i] })
    }

    /// The time and reference of the step about to be taken; or, when the state at t_k counts as diverged,
    /// that time and reference (the status says why); or that the run has stopped.
    fn begin_step(&mut self) -> Begin {
        if self.status != Status::Running {
            return Begin::Stopped;
        }
        if self.step >= self.total_steps {
            self.status = Status::Finished;
            return Begin::Stopped;
        }
        let t = self.step as f64 * self.dt;
        if self.faults.due(t) {
            self.effectiveness_changed();
        }
        let reference = self.reference.at_step(self.step);
        let touching = self.touches();
        let cause = self.crash(touching).or_else(|| self.divergence(&reference));
        self.touching = touching;
        self.descent = -self.state.velocity.z;
        if let Some(cause) = cause {
            self.status = Status::Diverged(Divergence { time: t, cause });
            return Begin::Diverged(t, reference);
        }
        Begin::Step(t, reference)
    }

    /// Records the state at t_k that was found diverged, as the run's last step: the error its cause names
    /// is then the one the metrics, the recording and the CSV end on. Nothing is sensed or commanded at it
    /// (the controller's last output stands); a state that is not finite is not recorded.
    fn account_divergence(&mut self, t: f64, reference: Reference, sink: &mut impl StepSink) {
        if !self.state.is_finite() {
            return;
        }
        let euler = self.euler;
        let [env, ..] = self.environment();
        self.record.samples = Default::default();
        let (k1, loads) = self.plant.derivative_and_loads(&self.state, &self.in_effect.plant_input, &env);
        // The step is recorded, not flown: the battery gives no charge for it.
        let battery = self.battery;
        self.account(t, reference, &euler, &k1, (&env, &loads));
        self.battery = battery;
        self.metrics.push_diverged(&self.record);
        sink.record(&self.record);
    }

    /// The sensors sample the truth at t_k (the accelerometer the specific force under the input held up
    /// to now) and the estimator updates its belief; what they delivered goes into the step's record
    /// (without sensors its samples stay empty, as they were made).
    #[inline]
    fn sense(&mut self, t: f64, env: &Environment) {
        let Some(sensing) = self.sensing.as_mut() else { return };
        let specific_force = sensing
            .accel_due(self.step)
            .then(|| self.plant.specific_force(&self.state, &self.in_effect.plant_input, env));
        self.record.samples = sensing.sense(self.step, t, &self.state, specific_force);
    }

    /// One control period's work: the measurement (the belief, or the ideal sensor), the command, what the
    /// rotors realise of it (now, or `sim.control_latency` later), and the observers' update with the
    /// command in effect. A command that is not a number stops the run, saying why.
    fn control(
        &mut self,
        t: f64,
        euler: &EulerView,
        reference: &Reference,
        clock: &mut impl PhaseClock,
    ) -> Result<(), String> {
        let measured = match self.sensing.as_ref().and_then(|s| s.measurement(t)) {
            Some(belief) => belief,
            None => Measurement::ideal(t, &self.state, euler),
        };
        self.measured_pitch = measured.attitude().y;
        self.controller.command_into(&measured, reference, &mut self.record.control);
        let u = self.record.control.u;
        if !u.iter().all(|u| u.is_finite()) {
            return Err(match self.controller.failure() {
                Some(why) => why,
                None => format!("the controller's command became non-finite{}", self.singularity_note()),
            });
        }
        clock.mark(Phase::Control);
        if self.latency_steps == 0 || self.step == 0 {
            // The first command of a delayed loop stands for those issued before the run began.
            self.apply(u);
        }
        if self.latency_steps > 0 {
            self.pending.push_back((self.step + self.latency_steps, u));
        }
        clock.mark(Phase::Actuate);
        self.controller.observe(self.control_dt, &measured, self.in_effect.believed, self.in_effect.clamped);
        clock.mark(Phase::Control);
        Ok(())
    }

    /// Puts the command `u` into effect.
    fn apply(&mut self, u: [f64; 4]) {
        self.in_effect = self.actuate(u);
        if self.actuation == Actuation::Rotors && !self.plant.rotors.lag() {
            // Rotors without lag are at the commanded speed at once (a state only with lag).
            self.state.rotor_speed = self.in_effect.speed;
        }
    }

    /// Puts into effect the delayed commands that are due.
    fn apply_due(&mut self) {
        while let Some(&(due, u)) = self.pending.front() {
            if due > self.step {
                break;
            }
            self.pending.pop_front();
            self.apply(u);
        }
    }

    /// When the controller last measured a pitch within 5° of ±90°, a clause saying so: its ZYX Euler
    /// angles are singular there (the plant's quaternion is not), which is then the likely cause.
    fn singularity_note(&self) -> String {
        let pitch = self.measured_pitch.to_degrees();
        if pitch.abs() > 85.0 {
            format!(
                " (the controller measured pitch θ = {pitch:.1}°, near ±90° where its ZYX Euler angles are \
                 singular; the plant itself is not)"
            )
        } else {
            String::new()
        }
    }

    /// Completes the record of the step at t_k (its samples and controller output are already in it), for
    /// the metrics and the sinks.
    fn account(
        &mut self,
        t: f64,
        reference: Reference,
        euler: &EulerView,
        k1: &State,
        (env, loads): (&Environment, &Loads),
    ) {
        let rotor_speed = match (self.actuation, &self.in_effect.plant_input) {
            (Actuation::Wrench, _) => None,
            (Actuation::Rotors, PlantInput::RotorCommand(_)) => Some(self.state.rotor_speed),
            (Actuation::Rotors, PlantInput::Wrench(_)) => Some(self.in_effect.speed),
        };
        let battery = self.draw_battery(rotor_speed);
        let x = &self.state;
        let input = &self.in_effect.plant_input;
        let inertia = self.plant.params.inertia;
        let gyro = gyroscopic_torque(inertia, x.body_rate);
        let trig = &euler.trig;
        let eta_accel = euler_accelerations(trig, x.body_rate, k1.body_rate);
        let (force, torque) = (env.force, env.torque);
        let model = &self.model_params;
        let believed = &self.in_effect.believed;
        let believed_torque = DVec3::new(believed[1], believed[2], believed[3]);
        let belief = self.sensing.as_ref().and_then(|s| s.belief(t));
        let applied = self.plant.wrench(x, input);
        let rotor_demand = self.in_effect.wanted;
        let effectiveness = self.faults.effectiveness().plant;
        let r = &mut self.record;
        r.step = self.step;
        r.t = t;
        r.state = *x;
        r.attitude = euler.angles;
        r.euler_rate = trig.euler_rates(x.body_rate);
        r.belief = belief;
        r.reference = reference;
        r.applied = applied;
        r.rotor_speed = rotor_speed;
        r.rotor_demand = rotor_demand;
        r.battery = battery;
        r.unrealisable = self.in_effect.unrealisable;
        r.rotor_effectiveness = effectiveness;
        r.wind = env.wind;
        r.drag_force = loads.drag;
        r.contact_force = loads.contact;
        r.force_disturbance = force;
        r.force_disturbance_total =
            model.mass * (k1.velocity + DVec3::Z * model.gravity) - trig.thrust_direction() * believed[0];
        r.torque_disturbance = torque;
        r.gyroscopic_torque = gyro;
        r.attitude_disturbance = (gyro + torque) / inertia;
        r.attitude_disturbance_kinematic = eta_accel - believed_torque / model.inertia;
    }

    /// RK4 over one step with the input held and the world at the stage times.
    fn integrate(&mut self, t: f64, k1: &State, stages: [Environment; 2]) {
        let input = &self.in_effect.plant_input;
        self.state = integrate_step(&self.plant, &self.state, k1, input, (t, self.dt), stages);
        self.step += 1;
        let q = self.state.attitude;
        self.euler =
            if self.step.is_multiple_of(EULER_ANCHOR) { self.euler.anchored(q) } else { self.euler.following(q) };
    }

    /// The battery's voltage, current and charge over this step with the rotors at `speed`, when there is
    /// one: each rotor draws its shaft power, the plant's own reaction torque times its speed.
    fn draw_battery(&mut self, speed: Option<PerRotor>) -> Option<crate::sim::step::BatteryRecord> {
        let (battery, speed) = (self.battery.as_mut()?, speed?);
        let d = self.plant.params.drag_coefficient;
        let drag = self.plant.rotors.drag_scales(self.faults.effectiveness().plant).map(|scale| d * scale);
        let n = self.record.rotor_count;
        let b = self.plant.params.lift_coefficient;
        battery.draw(battery.params.rotor_power(&drag[..n], &speed[..n], &self.plant.rotors, b), self.dt);
        Some(crate::sim::step::BatteryRecord {
            voltage: battery.voltage,
            current: battery.current,
            charge: battery.charge,
        })
    }

    /// What the command `u` puts into effect. Real rotors: the allocation's squared speeds M⁻¹ u, held to
    /// [ω_min², ω_max²] by desaturation (yaw given up first, then the collective, then roll and pitch), and
    /// the wrench those speeds make on the plant's rotors — at once, or through the motors' lag. The ideal
    /// wrench: `u` itself (on the plant's rotors when their coefficients differ from the model's). With a
    /// battery, ω_max is the speed its voltage of the last step lets the motors reach.
    fn actuate(&self, u: [f64; 4]) -> InEffect {
        let rotors = &self.plant.rotors;
        // The motors' top speed as the battery's voltage now lets them reach it.
        let fraction = self.battery.as_ref().map_or(1.0, |battery| battery.speed_fraction());
        let b = self.plant.params.lift_coefficient;
        let (lower, upper) = rotors.units_range(b, fraction);
        let wanted = self.model_mixer.speed_squared(u);
        let unrealisable = wanted[..self.model_mixer.count()].iter().any(|s| !(lower..=upper).contains(s));
        let (realised, speed) = match self.actuation {
            Actuation::Rotors => {
                let realised = self.model_mixer.desaturate(u, lower, upper);
                let n = self.model_mixer.count();
                (realised, std::array::from_fn(|i| if i < n { rotors.speed_of(realised[i], b) } else { 0.0 }))
            }
            Actuation::Wrench => (wanted, [f64::NAN; MAX_ROTORS]),
        };
        let clamped = realised != wanted;
        let believed = if clamped { self.model_mixer.wrench(realised) } else { u };
        let plant_input = if self.actuation == Actuation::Rotors && rotors.lag() {
            PlantInput::RotorCommand(speed)
        } else if self.mixers_agree {
            PlantInput::Wrench(believed)
        } else {
            PlantInput::Wrench(self.plant.mixer.wrench(realised))
        };
        InEffect { plant_input, believed, speed, wanted, realised, unrealisable, clamped }
    }

    /// True when the ground pushes on the vehicle now (never without a ground).
    fn touches(&self) -> bool {
        if self.plant.ground.is_none() {
            return false;
        }
        // A non-finite state touches nothing (it is reported as non-finite, not as a crash).
        let force = self.plant.contact(&self.state).0;
        force.is_finite() && force != DVec3::ZERO
    }

    /// A touch-down (`touching` now, not at the last step) faster than the crash speed, said as such. The
    /// speed is the descent rate of the last step in the air: by this step's start the contact has braked
    /// it. A landing that glides sideways is not a crash; a fall is.
    fn crash(&self, touching: bool) -> Option<String> {
        (touching && !self.touching && self.descent > self.crash_speed).then(|| {
            format!(
                "hit the ground at t = {:.3} s, v = {:.2} m/s downwards, above ground.crash_speed = {} m/s",
                self.time(),
                self.descent,
                self.crash_speed
            )
        })
    }

    /// Why the state at t_k counts as diverged, if it does.
    fn divergence(&self, reference: &Reference) -> Option<String> {
        self.limit_passed(reference).map(|cause| cause + &self.singularity_note() + &self.lost_rotor_note())
    }

    /// When a rotor has stopped (a fault of effectiveness 0), a clause saying so. A quadrotor with three
    /// rotors cannot make the thrust and all three torques at once, which is then the likely cause; a
    /// vehicle with more rotors can while the rest still allocate, and the clause says whether its
    /// controller's allocation knows of the loss.
    fn lost_rotor_note(&self) -> String {
        let n = self.record.rotor_count;
        let now = self.faults.effectiveness();
        let stopped: Vec<usize> = (0..n).filter(|&i| now.plant[i] == 0.0).collect();
        if stopped.is_empty() {
            return String::new();
        }
        let names = stopped.iter().map(|i| (i + 1).to_string()).collect::<Vec<_>>().join(", ");
        let rotors = if stopped.len() == 1 { format!("rotor {names} has") } else { format!("rotors {names} have") };
        let healthy = n - stopped.len();
        let known = stopped.iter().all(|&i| now.model[i] == 0.0);
        let mixer = Mixer::with_rotors(&self.plant.params, now.plant, now.plant);
        if !mixer.allocates() {
            format!(
                " ({rotors} stopped: the {healthy} left cannot make the thrust and all three torques at once, so the \
                 vehicle cannot hold a hover; at best it spins about its yaw axis)"
            )
        } else if known {
            // Whether the rotors left can make every torque of either sign about a level hover.
            let p = &self.plant.params;
            let weight = p.mass * p.gravity;
            let reach = p.layout().hubs.iter().map(|(x, y)| x.hypot(*y)).fold(0.0, f64::max);
            let probe =
                [0.01 * weight * reach, 0.01 * weight * reach, 0.01 * weight * p.drag_coefficient / p.lift_coefficient];
            let range = self.plant.rotors.units_range(p.lift_coefficient, 1.0);
            let missing = mixer.missing_authority(weight, range, probe);
            let axes = ["roll", "pitch", "yaw"];
            let lacking: Vec<String> = missing
                .iter()
                .map(|&(k, sign)| format!("{} {}", if sign > 0.0 { "positive" } else { "negative" }, axes[k]))
                .collect();
            if lacking.is_empty() {
                format!(" ({rotors} stopped; the {healthy} left can still make the thrust and every torque at a hover)")
            } else {
                format!(
                    " ({rotors} stopped: the {healthy} left hold a hover only with a rotor at its limit, so they cannot \
                     make {} torque there while holding the others; the allocation gives it up, and the vehicle \
                     turns away, as an alternating hexacopter does after a rotor loss)",
                    lacking.join(" or ")
                )
            }
        } else {
            format!(
                " ({rotors} stopped and the controller's allocation does not know it (faults.rotors[i].known = \
                 false): it still commands the stopped rotor, and the others do not take over its share)"
            )
        }
    }

    /// The divergence limit the state at t_k has passed, if any.
    fn limit_passed(&self, reference: &Reference) -> Option<String> {
        let x = &self.state;
        if !x.is_finite() {
            return Some("the state became non-finite (NaN or infinity)".into());
        }
        // cos(tilt) is body z's vertical component: compared with the limit's cosine, no acos a step.
        if self.tilt_limit_cos.is_some_and(|limit| quaternion::body_z(x.attitude).z < limit) {
            let tilt = quaternion::tilt(x.attitude).to_degrees();
            return Some(format!(
                "the tilt (body z axis from the vertical) reached {tilt:.1}°, past sim.divergence.max_tilt_deg = {}°",
                self.limits.max_tilt_deg
            ));
        }
        let error = (x.position - reference.position).length();
        if error > self.limits.max_position_error {
            return Some(format!(
                "the position error reached {error:.1} m, past sim.divergence.max_position_error = {} m",
                self.limits.max_position_error
            ));
        }
        let rate = x.body_rate.abs().max_element();
        if rate > self.limits.max_body_rate {
            return Some(format!(
                "a body rate reached {rate:.1} rad/s, past sim.divergence.max_body_rate = {} rad/s",
                self.limits.max_body_rate
            ));
        }
        None
    }
}
