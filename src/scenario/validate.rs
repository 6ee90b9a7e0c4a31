//! Range checks of every scenario value. Each problem names the key, the value, the unit and the range.

use glam::DVec3;

use super::{ModelSection, Scenario};
use crate::control::LoopGains;
use crate::world::disturbance::{DisturbanceParams, Gust};
use crate::world::wind::TurbulenceModel;

/// An interval of allowed values.
#[derive(Clone, Copy, Debug)]
struct Range {
    lo: f64,
    hi: f64,
    lo_open: bool,
    hi_open: bool,
}

impl Range {
    const fn closed(lo: f64, hi: f64) -> Self {
        Self { lo, hi, lo_open: false, hi_open: false }
    }
    /// (lo, hi]
    const fn positive(hi: f64) -> Self {
        Self { lo: 0.0, hi, lo_open: true, hi_open: false }
    }
    const fn open(lo: f64, hi: f64) -> Self {
        Self { lo, hi, lo_open: true, hi_open: true }
    }
    fn contains(&self, x: f64) -> bool {
        let above = if self.lo_open { x > self.lo } else { x >= self.lo };
        let below = if self.hi_open { x < self.hi } else { x <= self.hi };
        x.is_finite() && above && below
    }
    fn text(&self) -> String {
        format!(
            "{}{}, {}{}",
            if self.lo_open { '(' } else { '[' },
            crate::support::format::format_number(self.lo),
            crate::support::format::format_number(self.hi),
            if self.hi_open { ')' } else { ']' }
        )
    }
}

/// One value out of range: the key it belongs to, and the whole message (which names the key again).
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub key: String,
    /// Other keys the check depends on (`sim.dt` for a frequency's Nyquist limit): a `--set` of one of
    /// them may be what put the value out of range.
    pub also: Vec<&'static str>,
    pub message: String,
}

#[derive(Default)]
struct Checker {
    problems: Vec<Problem>,
    /// The keys the checks being made now also depend on.
    depends: Vec<&'static str>,
}

impl Checker {
    fn num(&mut self, key: &str, x: f64, range: Range, unit: &str) {
        self.num_because(key, x, range, unit, "");
    }
    /// [`Checker::num`] whose message ends with why the range is what it is (`why` in parentheses).
    fn num_because(&mut self, key: &str, x: f64, range: Range, unit: &str, why: &str) {
        if !range.contains(x) {
            let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
            let what = if x.is_nan() { "is not a number".to_string() } else { format!("= {x}{unit} is out of range") };
            let why = if why.is_empty() { String::new() } else { format!(" ({why})") };
            self.fail(key, format!("{key} {what}: allowed {}{unit}{why}", range.text()));
        }
    }
    fn vec3(&mut self, key: &str, v: DVec3, range: Range, unit: &str) {
        for i in 0..3 {
            self.num(&format!("{key}[{i}]"), v[i], range, unit);
        }
    }
    fn fail(&mut self, key: &str, message: String) {
        self.problems.push(Problem { key: key.to_string(), also: self.depends.clone(), message });
    }

    /// Runs `check` with its problems also depending on every one of `keys`.
    fn depending_on_all(&mut self, keys: &[&'static str], check: impl FnOnce(&mut Self)) {
        self.depends.extend_from_slice(keys);
        check(self);
        self.depends.truncate(self.depends.len() - keys.len());
    }

    /// Runs `check` with its problems also depending on `key`.
    fn depending_on(&mut self, key: &'static str, check: impl FnOnce(&mut Self)) {
        self.depends.push(key);
        check(self);
        self.depends.pop();
    }
}

const BIG: f64 = 1e6;

/// True when `ratio` is a whole number (to 1e-9 relative), or not a number to judge (an infinite or NaN
/// ratio, whose operands' own checks fail).
fn is_whole(ratio: f64) -> bool {
    !ratio.is_finite() || (ratio - ratio.round()).abs() <= 1e-9 * ratio.abs().max(1.0)
}

/// The ranges of the physical parameters under `prefix` (`vehicle` or `model`), for each one given.
fn physical(c: &mut Checker, prefix: &str, p: &ModelSection) {
    let key = |field: &str| format!("{prefix}.{field}");
    if let Some(x) = p.mass {
        c.num(&key("mass"), x, Range::positive(1000.0), "kg");
    }
    if let Some(x) = p.inertia {
        c.vec3(&key("inertia"), x, Range::positive(1000.0), "kg·m²");
    }
    if let Some(x) = p.arm_length {
        c.num(&key("arm_length"), x, Range::positive(10.0), "m");
    }
    if let Some(x) = p.lift_coefficient {
        c.num(&key("lift_coefficient"), x, Range::positive(1.0), "N·s²/rad²");
    }
    if let Some(x) = p.drag_coefficient {
        c.num(&key("drag_coefficient"), x, Range::positive(1.0), "N·m·s²/rad²");
    }
    if let Some(x) = p.gravity {
        // Without gravity there is no hover: the position loop's thrust and tilt commands (eqs. 14, 38)
        // divide by g + u_vz, which a zero g makes 0/0 at the start of a hover.
        let why =
            "a multirotor's controller holds a hover against gravity: its thrust and tilt commands divide by g + u_z";
        c.num_because(&key("gravity"), x, Range::positive(100.0), "m/s²", why);
    }
}

/// Every problem found in `s`, empty when it is valid.
pub fn problems(s: &Scenario) -> Vec<Problem> {
    let mut c = Checker::default();
    let sim = &s.sim;
    c.num("sim.duration", sim.duration, Range::positive(86_400.0), "s");
    c.num("sim.dt", sim.dt, Range::closed(1e-6, 0.1), "s");
    if let Some(control_dt) = sim.control_dt {
        c.depending_on("sim.dt", |c| {
            c.num("sim.control_dt", control_dt, Range::closed(sim.dt, 1.0), "s");
            if !is_whole(control_dt / sim.dt) {
                c.fail(
                    "sim.control_dt",
                    format!("sim.control_dt = {control_dt} s must be a whole multiple of sim.dt = {} s", sim.dt),
                );
            }
        });
    }
    if sim.duration.is_finite() && sim.dt > 0.0 && sim.duration / sim.dt > 5e8 {
        c.depending_on("sim.dt", |c| {
            c.fail(
                "sim.duration",
                format!("sim.duration / sim.dt = {:.3e} steps: at most 5e8 allowed", sim.duration / sim.dt),
            )
        });
    }
    let div = &sim.divergence;
    c.num("sim.divergence.max_position_error", div.max_position_error, Range::positive(BIG), "m");
    c.num("sim.divergence.max_tilt_deg", div.max_tilt_deg, Range::positive(180.0), "deg");
    c.num("sim.divergence.max_body_rate", div.max_body_rate, Range::positive(BIG), "rad/s");

    let v = &s.vehicle;
    physical(&mut c, "vehicle", &v.params.into());
    c.vec3("vehicle.initial_position", v.initial_position, Range::closed(-BIG, BIG), "m");
    c.vec3("vehicle.initial_velocity", v.initial_velocity, Range::closed(-1000.0, 1000.0), "m/s");
    use std::f64::consts::{FRAC_PI_2, PI};
    c.num("vehicle.initial_attitude[0]", v.initial_attitude.x, Range::closed(-PI, PI), "rad");
    c.num("vehicle.initial_attitude[1]", v.initial_attitude.y, Range::closed(-FRAC_PI_2, FRAC_PI_2), "rad");
    c.num("vehicle.initial_attitude[2]", v.initial_attitude.z, Range::closed(-100.0, 100.0), "rad");
    c.vec3("vehicle.initial_body_rate", v.initial_body_rate, Range::closed(-1000.0, 1000.0), "rad/s");
    c.num("vehicle.rotors.max_speed", v.rotors.max_speed, Range::positive(1e5), "rad/s");
    c.num("vehicle.rotors.time_constant", v.rotors.time_constant, Range::closed(0.0, 10.0), "s");
    for i in 0..4 {
        let spread = Range { lo: -1.0, hi: 1.0, lo_open: true, hi_open: false };
        c.num(&format!("vehicle.rotors.lift_error[{i}]"), v.rotors.lift_error[i], spread, "");
        c.num(&format!("vehicle.rotors.drag_error[{i}]"), v.rotors.drag_error[i], spread, "");
    }
    for (i, f) in s.faults.rotors.iter().enumerate() {
        let k = format!("faults.rotors[{i}]");
        c.num(&format!("{k}.rotor"), f64::from(f.rotor), Range::closed(1.0, 4.0), "");
        c.num(&format!("{k}.start"), f.start, Range::closed(0.0, 1e7), "s");
        c.num(&format!("{k}.effectiveness"), f.effectiveness, Range::closed(0.0, 1.0), "");
        if f.known && f.effectiveness == 0.0 {
            c.fail(
                &format!("{k}.known"),
                format!(
                    "{k}.known = true with effectiveness = 0: the controller's mixer cannot allocate with a \
                     stopped rotor it knows of; leave the fault unknown or give an effectiveness in (0, 1]"
                ),
            );
        }
    }

    // The model's own keys only: one left out is the vehicle's, already checked.
    physical(&mut c, "model", &s.model);

    let t = &s.trajectory;
    c.vec3("trajectory.center", t.center, Range::closed(-BIG, BIG), "m");
    c.num("trajectory.radius", t.radius, Range::closed(0.0, 1e4), "m");
    c.num("trajectory.angular_rate", t.angular_rate, Range::closed(-100.0, 100.0), "rad/s");
    c.num("trajectory.climb_rate", t.climb_rate, Range::closed(-100.0, 100.0), "m/s");
    c.num("trajectory.pad_height", t.pad_height, Range::closed(0.0, 10.0), "m");
    c.num("trajectory.hold", t.hold, Range::closed(0.0, 1e6), "s");
    c.num("trajectory.hover_time", t.hover_time, Range::closed(0.0, 1e6), "s");
    if t.kind == crate::world::trajectory::TrajectoryKind::Takeoff {
        if t.climb_rate == 0.0 {
            c.fail("trajectory.climb_rate", "trajectory.climb_rate = 0 m/s: a takeoff needs a climb rate".into());
        }
        if t.center.z <= t.pad_height {
            c.depending_on("trajectory.pad_height", |c| {
                c.fail(
                    "trajectory.center[2]",
                    format!(
                        "trajectory.center[2] = {} m must be above trajectory.pad_height = {} m for a takeoff",
                        t.center.z, t.pad_height
                    ),
                )
            });
        }
    }
    c.num("trajectory.yaw_offset", t.yaw_offset, Range::closed(-100.0, 100.0), "rad");
    c.num("trajectory.yaw_amplitude", t.yaw_amplitude, Range::closed(0.0, 10.0), "rad");
    c.num("trajectory.yaw_frequency", t.yaw_frequency, Range::closed(0.0, 100.0), "Hz");

    let nyquist = if sim.dt > 0.0 { 0.5 / sim.dt } else { f64::INFINITY };
    let test = t.test;
    if test.is_on() {
        // Whether a key is checked, and against what, depends on the signal's kind and axis.
        c.depending_on_all(&["trajectory.test.kind", "trajectory.test.axis"], |c| {
            // An attitude test's tilt stays clear of the Euler angles' singularity.
            let limit = if test.axis.is_attitude() { 60.0 } else { 1e3 };
            c.num("trajectory.test.amplitude", test.amplitude, Range::closed(-limit, limit), test.axis.unit());
            if test.amplitude == 0.0 {
                c.fail(
                    "trajectory.test.amplitude",
                    "trajectory.test.amplitude = 0: a test signal needs an amplitude".into(),
                );
            }
            let tilt =
                matches!(test.axis, crate::world::signal::SignalAxis::Roll | crate::world::signal::SignalAxis::Pitch);
            if tilt && test.amplitude.abs() > s.controller.max_tilt_deg {
                c.depending_on("controller.max_tilt_deg", |c| {
                    c.fail(
                        "trajectory.test.amplitude",
                        format!(
                            "trajectory.test.amplitude = {} deg is beyond controller.max_tilt_deg = {} deg: the \
                             command would be clamped",
                            test.amplitude, s.controller.max_tilt_deg
                        ),
                    )
                });
            }
            c.num("trajectory.test.start", test.start, Range::closed(0.0, 1e6), "s");
            c.num("trajectory.test.duration", test.duration, Range::positive(1e6), "s");
            if test.kind == crate::world::signal::SignalKind::Chirp {
                c.depending_on("sim.dt", |c| {
                    c.num("trajectory.test.start_frequency", test.start_frequency, Range::positive(nyquist), "Hz");
                    c.num("trajectory.test.stop_frequency", test.stop_frequency, Range::positive(nyquist), "Hz");
                });
            }
        });
    }
    disturbance(&mut c, "disturbance.force", &s.disturbance.force, "N", nyquist);
    disturbance(&mut c, "disturbance.torque", &s.disturbance.torque, "N·m", nyquist);

    air(&mut c, s);
    ground(&mut c, s);
    sensing(&mut c, s);

    let ctl = &s.controller;
    c.num("controller.boundary_layer", ctl.boundary_layer, Range::positive(1e3), "");
    c.num("controller.max_tilt_deg", ctl.max_tilt_deg, Range::open(0.0, 90.0), "deg");
    c.num("controller.open_loop_thrust", ctl.open_loop_thrust, Range::closed(0.0, 4.0), "× weight");
    gains(&mut c, "controller.position", &ctl.position, "m/s²");
    gains(&mut c, "controller.attitude", &ctl.attitude, "rad/s²");
    c.num(
        "controller.command_filter.natural_frequency",
        ctl.command_filter.natural_frequency,
        Range::positive(1e4),
        "rad/s",
    );
    c.num("controller.command_filter.damping", ctl.command_filter.damping, Range::positive(10.0), "");
    c.num(
        "controller.command_filter.difference_time_constant",
        ctl.command_filter.difference_time_constant,
        Range::closed(0.0, 10.0),
        "s",
    );
    for (name, g) in [("position", &ctl.pid.position), ("attitude", &ctl.pid.attitude)] {
        c.vec3(&format!("controller.pid.{name}.kp"), g.kp, Range::closed(0.0, 1e8), "1/s²");
        c.vec3(&format!("controller.pid.{name}.ki"), g.ki, Range::closed(0.0, 1e8), "1/s³");
        c.vec3(&format!("controller.pid.{name}.kd"), g.kd, Range::closed(0.0, 1e8), "1/s");
    }

    c.num("metrics.transient", s.metrics.transient, Range::closed(0.0, 86_400.0), "s");
    c.num("metrics.settle_fraction", s.metrics.settle_fraction, Range::open(0.0, 1.0), "");
    c.problems
}

fn disturbance(c: &mut Checker, key: &str, d: &DisturbanceParams, unit: &str, nyquist: f64) {
    let freq = Range::closed(0.0, nyquist);
    c.vec3(&format!("{key}.amplitude"), d.amplitude, Range::closed(-1e4, 1e4), unit);
    c.depending_on("sim.dt", |c| c.vec3(&format!("{key}.frequency"), d.frequency, freq, "Hz"));
    c.vec3(&format!("{key}.phase"), d.phase, Range::closed(-1e3, 1e3), "rad");
    c.vec3(&format!("{key}.constant"), d.constant, Range::closed(-1e4, 1e4), unit);
    for (i, s) in d.sinusoids.iter().enumerate() {
        c.vec3(&format!("{key}.sinusoids[{i}].amplitude"), s.amplitude, Range::closed(-1e4, 1e4), unit);
        c.depending_on("sim.dt", |c| c.vec3(&format!("{key}.sinusoids[{i}].frequency"), s.frequency, freq, "Hz"));
        c.vec3(&format!("{key}.sinusoids[{i}].phase"), s.phase, Range::closed(-1e3, 1e3), "rad");
    }
    gusts(c, key, &d.gusts, Range::closed(-1e4, 1e4), unit);
    let r = &d.random;
    c.vec3(&format!("{key}.random.std"), r.std, Range::closed(0.0, 1e4), unit);
    c.depending_on("sim.dt", |c| {
        c.num(
            &format!("{key}.random.bandwidth"),
            r.bandwidth,
            Range { lo: 0.0, hi: nyquist, lo_open: true, hi_open: false },
            "Hz",
        )
    });
    c.num(&format!("{key}.random.components"), f64::from(r.components), Range::closed(1.0, 4096.0), "");
}

/// Checks the gusts under `key` (`disturbance.force`, `wind`), whose values are in `unit`.
fn gusts(c: &mut Checker, key: &str, gusts: &[Gust], values: Range, unit: &str) {
    for (i, g) in gusts.iter().enumerate() {
        let k = format!("{key}.gusts[{i}]");
        c.num(&format!("{k}.start"), g.start, Range::closed(0.0, 1e7), "s");
        if g.duration.is_nan() || g.duration <= 0.0 {
            c.fail(
                &format!("{k}.duration"),
                format!("{k}.duration = {} s is out of range: allowed (0, inf] s", g.duration),
            );
        }
        c.vec3(&format!("{k}.value"), g.value, values, unit);
        c.num(&format!("{k}.rise"), g.rise, Range::closed(0.0, 1e4), "s");
        if g.rise > 0.0 && 2.0 * g.rise > g.duration {
            c.fail(
                &format!("{k}.rise"),
                format!("{k}.rise = {} s: two ramps must fit in duration = {} s", g.rise, g.duration),
            );
        }
    }
}

/// Checks the ground and where the vehicle starts on it.
fn ground(c: &mut Checker, s: &Scenario) {
    let g = &s.ground;
    c.num("vehicle.leg_length", s.vehicle.leg_length, Range::closed(0.0, 10.0), "m");
    c.num("ground.stiffness", g.stiffness, Range::positive(1e7), "N/m");
    c.num("ground.damping", g.damping, Range::closed(0.0, 1e5), "N·s/m");
    c.num("ground.friction", g.friction, Range::closed(0.0, 5.0), "");
    c.num("ground.crash_speed", g.crash_speed, Range::positive(1e3), "m/s");
    let Some(contact) = s.contact() else { return };
    let v = &s.vehicle;
    // RK4 integrates the contact only if a step is a small part of each of its time scales: the bounce
    // √(k/m) and the rocking on the feet √(k l²/(2 I)) (l the feet's horizontal lever) with ω h ≤ 0.5; the
    // damping c/m and its rocking c l²/(2 I), and the friction's regularised slope μ g / v_ε, which the
    // legs (L below the centre of mass) couple into rotation as μ g / v_ε (1 + m L²/I), with rate · h ≤ 2
    // (RK4's real stability limit is 2.79).
    let h = s.sim.dt;
    let lever = crate::model::rotor::hubs(&v.params)[0].length();
    let (m, inertia, legs) = (v.params.mass, v.params.inertia.min_element(), v.leg_length);
    let friction = g.friction * v.params.gravity / crate::model::ground::FRICTION_VELOCITY;
    let scales = [
        ("ground.stiffness", g.stiffness, "N/m", "its bounce √(k/m)", (g.stiffness / m).sqrt(), 0.5),
        (
            "ground.stiffness",
            g.stiffness,
            "N/m",
            "the rocking on its feet √(k l²/(2 I))",
            (g.stiffness * lever * lever / (2.0 * inertia)).sqrt(),
            0.5,
        ),
        ("ground.damping", g.damping, "N·s/m", "its damping c/m", g.damping / m, 2.0),
        (
            "ground.damping",
            g.damping,
            "N·s/m",
            "its rocking damping c l²/(2 I)",
            g.damping * lever * lever / (2.0 * inertia),
            2.0,
        ),
        (
            "ground.friction",
            g.friction,
            "",
            "the slope of its friction on the legs μ g / v_ε (1 + m L²/I)",
            friction * (1.0 + m * legs * legs / inertia),
            2.0,
        ),
    ];
    // One message per key: the first time scale it breaks.
    let mut named: Vec<&str> = Vec::new();
    for (key, value, unit, what, rate, limit) in scales {
        if rate * h > limit && h > 0.0 && !named.contains(&key) {
            named.push(key);
            let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
            let also = [
                "sim.dt",
                "vehicle.mass",
                "vehicle.inertia",
                "vehicle.arm_length",
                "vehicle.leg_length",
                "vehicle.gravity",
            ];
            c.depending_on_all(&also, |c| {
                c.fail(
                    key,
                    format!(
                        "{key} = {value}{unit} is too large for sim.dt = {h} s: {what} = {rate:.0} /s needs \
                         rate · h ≤ {limit}, i.e. sim.dt ≤ {:.2e} s",
                        limit / rate
                    ),
                )
            });
        }
    }
    let q = crate::model::quaternion::from_euler(v.initial_attitude);
    let lowest = contact.lowest(v.initial_position, q);
    if lowest < -1e-9 {
        // Where the lowest foot or rotor is depends on the attitude, the legs and the arms too.
        let also = ["vehicle.initial_attitude", "vehicle.leg_length", "vehicle.arm_length"];
        c.depending_on_all(&also, |c| {
            c.fail(
                "vehicle.initial_position[2]",
                format!(
                    "vehicle.initial_position[2] = {} m puts a foot or rotor {:.3} m below the ground (vehicle.leg_length \
                     = {} m): with ground.enabled the vehicle must start at or above z = 0",
                    v.initial_position.z, -lowest, v.leg_length
                ),
            )
        });
    }
}

/// Checks that `rate` (Hz), when given, divides the step rate 1/sim.dt.
fn sample_rate(c: &mut Checker, key: &str, rate: Option<f64>, dt: f64) {
    let Some(rate) = rate else { return };
    c.depending_on("sim.dt", |c| {
        let top = 1.0 / dt;
        c.num(key, rate, Range { lo: 0.0, hi: top * (1.0 + 1e-9), lo_open: true, hi_open: false }, "Hz");
        let n = top / rate;
        if rate > 0.0 && n >= 1.0 && !is_whole(n) {
            let (below, above) = (top / n.ceil(), top / n.floor());
            c.fail(
                key,
                format!(
                    "{key} = {rate} Hz must divide the step rate 1/sim.dt = {top} Hz (one sample every whole number \
                     of steps); the nearest allowed rates are {below:.6} Hz and {above:.6} Hz"
                ),
            );
        }
    });
}

/// Checks that a delay `value` (s) is a whole number of steps and shorter than the run.
fn delay(c: &mut Checker, key: &str, value: f64, sim: &super::SimParams) {
    c.num(key, value, Range::closed(0.0, 2.0), "s");
    c.depending_on_all(&["sim.dt", "sim.duration"], |c| {
        if value > 0.0 && !is_whole(value / sim.dt) {
            c.fail(key, format!("{key} = {value} s must be a whole multiple of sim.dt = {} s", sim.dt));
        }
        if value >= sim.duration {
            c.fail(key, format!("{key} = {value} s is not shorter than the run (sim.duration = {} s)", sim.duration));
        }
    });
}

/// Checks the sensors, the estimator and the latencies.
fn sensing(c: &mut Checker, s: &Scenario) {
    let (sim, dt) = (&s.sim, s.sim.dt);
    delay(c, "sim.control_latency", sim.control_latency, sim);
    // A command takes effect at a control step, where the observers expect the command in effect.
    let control_dt = sim.control_every() as f64 * dt;
    if sim.control_every() > 1 && !is_whole(sim.control_latency / control_dt) {
        c.depending_on("sim.control_dt", |c| {
            c.fail(
                "sim.control_latency",
                format!(
                    "sim.control_latency = {} s must be a whole multiple of the control period sim.control_dt = \
                     {control_dt} s",
                    sim.control_latency
                ),
            )
        });
    }
    let big = 1e3;
    for (name, imu, unit, density, walk) in [
        ("gyro", &s.sensors.gyro, "rad/s", "rad/s/√Hz", "rad/s²/√Hz"),
        ("accel", &s.sensors.accel, "m/s²", "m/s²/√Hz", "m/s³/√Hz"),
    ] {
        let key = |k: &str| format!("sensors.{name}.{k}");
        sample_rate(c, &key("rate"), imu.rate, dt);
        c.num(&key("noise_density"), imu.noise_density, Range::closed(0.0, big), density);
        c.num(&key("bias_random_walk"), imu.bias_random_walk, Range::closed(0.0, big), walk);
        c.num(&key("turn_on_bias"), imu.turn_on_bias, Range::closed(0.0, big), unit);
        c.vec3(&key("scale_error"), imu.scale_error, Range::open(-1.0, 1.0), "");
        if let Some(r) = imu.range {
            c.num(&key("range"), r, Range::positive(1e5), unit);
        }
    }
    for (name, fix, unit) in [("position", &s.sensors.position, "m"), ("velocity", &s.sensors.velocity, "m/s")] {
        let key = |k: &str| format!("sensors.{name}.{k}");
        sample_rate(c, &key("rate"), fix.rate, dt);
        c.vec3(&key("noise"), fix.noise, Range::closed(0.0, big), unit);
        delay(c, &key("latency"), fix.latency, sim);
        c.num(
            &key("drop_probability"),
            fix.drop_probability,
            Range { lo: 0.0, hi: 1.0, lo_open: false, hi_open: true },
            "",
        );
        let mut windows: Vec<(usize, [f64; 2])> = fix.outages.iter().copied().enumerate().collect();
        windows.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]));
        for pair in windows.windows(2) {
            let ((i, [s0, d0]), (j, [s1, _])) = (pair[0], pair[1]);
            if s1 < s0 + d0 {
                c.fail(
                    &format!("sensors.{name}.outages[{j}]"),
                    format!(
                        "sensors.{name}.outages[{j}] starts at {s1} s, inside outages[{i}] = [{s0}, {d0}]: \
                         outages may not overlap (join them into one)"
                    ),
                );
            }
        }
        for (i, &[start, duration]) in fix.outages.iter().enumerate() {
            let k = format!("sensors.{name}.outages[{i}]");
            c.depending_on("sim.duration", |c| {
                c.num(
                    &format!("{k}[0]"),
                    start,
                    Range { lo: 0.0, hi: sim.duration, lo_open: false, hi_open: true },
                    "s",
                );
                let room = (sim.duration - start).max(0.0);
                if !(duration > 0.0 && duration <= room + 1e-9) {
                    c.fail(
                        &format!("{k}[1]"),
                        format!(
                            "{k} = [{start}, {duration}]: the duration {duration} s is out of range: allowed (0, {}] s \
                             (the outage must end by the end of the run, sim.duration = {} s)",
                            crate::support::format::format_number(room),
                            sim.duration
                        ),
                    );
                }
            });
        }
    }
    let h = &s.sensors.heading;
    sample_rate(c, "sensors.heading.rate", h.rate, dt);
    c.num("sensors.heading.noise", h.noise, Range::closed(0.0, std::f64::consts::PI), "rad");

    let e = &s.estimator;
    c.num("estimator.attitude.kp", e.attitude.kp, Range::closed(0.0, big), "1/s");
    c.num("estimator.attitude.ki", e.attitude.ki, Range::closed(0.0, big), "1/s²");
    c.num("estimator.attitude.heading_gain", e.attitude.heading_gain, Range::closed(0.0, big), "1/s");
    let accel_period = crate::sensors::every(s.sensors.accel.rate, dt) as f64 * dt;
    let tau = e.attitude.linear_acceleration_time_constant;
    let fusion = e.kind == crate::estimator::EstimatorKind::Fusion;
    c.num("estimator.attitude.linear_acceleration_time_constant", tau, Range::closed(0.0, 100.0), "s");
    if fusion && tau > 0.0 && tau < accel_period {
        c.depending_on_all(&["sim.dt", "sensors.accel.rate"], |c| {
            c.fail(
                "estimator.attitude.linear_acceleration_time_constant",
                format!(
                    "estimator.attitude.linear_acceleration_time_constant = {tau} s is shorter than the \
                     accelerometer's period {accel_period} s: allowed 0 (off) or at least the period"
                ),
            )
        });
    }
    c.vec3("estimator.position.acceleration_noise", e.position.acceleration_noise, Range::positive(big), "m/s²/√Hz");
    c.vec3("estimator.position.bias_noise", e.position.bias_noise, Range::closed(0.0, big), "m/s³/√Hz");
    c.vec3("estimator.position.bias_start", e.position.bias_start, Range::closed(0.0, big), "m/s²");
    if fusion && e.attitude.kp == 0.0 && e.attitude.ki > 0.0 {
        c.fail(
            "estimator.attitude.ki",
            format!(
                "estimator.attitude.ki = {} with kp = 0: the bias estimate learns from the correction kp makes, so \
                 it would be ignored; give kp > 0 or ki = 0",
                e.attitude.ki
            ),
        );
    }
    // The Kalman filter keeps its history over the longest fix latency, an entry per accelerometer sample.
    let velocity = if s.sensors.velocity.enabled { s.sensors.velocity.latency } else { 0.0 };
    let latency = s.sensors.position.latency.max(velocity);
    // The problem is the longer latency's.
    let longest =
        if velocity > s.sensors.position.latency { "sensors.velocity.latency" } else { "sensors.position.latency" };
    let entries = latency / accel_period;
    if fusion && entries > 20_000.0 {
        c.depending_on_all(&["sensors.accel.rate", "sim.dt"], |c| {
            c.fail(
                longest,
                format!(
                    "a fix latency of {latency} s is {entries:.0} accelerometer samples: the Kalman filter's history \
                     over it allows at most 20000 (lower the latency or the accelerometer's rate)"
                ),
            )
        });
    }
    c.num("estimator.reset_after", e.reset_after, Range::positive(1e6), "s");
    // A fix source's own period is no outage: the reset window must be longer than the slowest one's.
    let sources = [
        ("position", "sensors.position.rate", &s.sensors.position),
        ("velocity", "sensors.velocity.rate", &s.sensors.velocity),
    ];
    for (name, rate, source) in sources.into_iter().filter(|(.., f)| f.enabled) {
        let period = crate::sensors::every(source.rate, dt) as f64 * dt;
        if e.kind != crate::estimator::EstimatorKind::Ideal && e.reset_after <= period {
            c.depending_on(rate, |c| {
                c.fail(
                    "estimator.reset_after",
                    format!(
                        "estimator.reset_after = {} s is not longer than the {name} fixes' period {period} s: every \
                         fix would count as a reset; give more than {period} s",
                        e.reset_after
                    ),
                )
            });
        }
    }
    if let Some(sigma) = e.position.fix_noise {
        c.vec3("estimator.position.fix_noise", sigma, Range::positive(big), "m");
    }
    if let Some(sigma) = e.position.velocity_noise {
        c.vec3("estimator.position.velocity_noise", sigma, Range::positive(big), "m/s");
    }
    // The attitude filter's steps must be small against its own rates for its discretisation to hold.
    let gyro_period = crate::sensors::every(s.sensors.gyro.rate, dt) as f64 * dt;
    if e.kind == crate::estimator::EstimatorKind::Fusion {
        for (key, gain) in
            [("estimator.attitude.kp", e.attitude.kp), ("estimator.attitude.heading_gain", e.attitude.heading_gain)]
        {
            if gain * gyro_period > 0.5 {
                c.depending_on_all(&["sim.dt", "sensors.gyro.rate"], |c| {
                    c.fail(
                        key,
                        format!(
                            "{key} = {gain} /s is too fast for the gyro's period {gyro_period} s: gain · period must \
                             be at most 0.5"
                        ),
                    )
                });
            }
        }
    }
    let ctl = &s.controller;
    if ctl.velocity_source == crate::control::VelocitySource::Observer && !ctl.kind.has_observer() {
        c.depending_on("controller.kind", |c| {
            c.fail(
                "controller.velocity_source",
                format!(
                    "controller.velocity_source = observer needs an observer, and controller.kind = {} has none: \
                     use smc-ieso, smc-eso or pid-eso, or velocity_source = estimate",
                    ctl.kind
                ),
            )
        });
    }
}

/// Checks the airframe drag and the wind.
fn air(c: &mut Checker, s: &Scenario) {
    let drag = &s.vehicle.drag;
    c.vec3("vehicle.drag.linear", drag.linear, Range::closed(0.0, 1e3), "N·s/m");
    c.vec3("vehicle.drag.quadratic", drag.quadratic, Range::closed(0.0, 1e3), "N·s²/m²");
    let w = &s.wind;
    c.vec3("wind.mean", w.mean, Range::closed(-100.0, 100.0), "m/s");
    gusts(c, "wind", &w.gusts, Range::closed(-100.0, 100.0), "m/s");
    let t = &w.turbulence;
    c.num("wind.turbulence.wind_speed_6m", t.wind_speed_6m, Range::closed(0.0, 50.0), "m/s");
    c.num("wind.turbulence.height", t.height, Range::positive(304.8), "m");
    if let Some(v) = t.airspeed {
        c.num("wind.turbulence.airspeed", v, Range::positive(100.0), "m/s");
    }
    if let Some(sigma) = t.intensity {
        c.vec3("wind.turbulence.intensity", sigma, Range::closed(0.0, 20.0), "m/s");
    }
    if let Some(l) = t.scale_length {
        c.vec3("wind.turbulence.scale_length", l, Range::positive(1e4), "m");
    }
    if t.model == TurbulenceModel::Dryden && t.airspeed.is_none() && t.airspeed_for(w.mean) <= 0.0 {
        c.depending_on("wind.mean", |c| {
            c.fail(
                "wind.turbulence.airspeed",
                "wind.turbulence.model = dryden needs an airspeed V to turn the spatial spectra into time: \
                 give wind.mean a horizontal component or wind.turbulence.airspeed in (0, 100] m/s"
                    .into(),
            )
        });
    }
}

fn gains(c: &mut Checker, key: &str, g: &LoopGains, ks_unit: &str) {
    if let Some(phi) = g.boundary_layer {
        c.num(&format!("{key}.boundary_layer"), phi, Range::positive(1e3), "");
    }
    c.vec3(&format!("{key}.c"), g.c, Range::closed(0.0, 1e4), "1/s");
    c.vec3(&format!("{key}.k_s"), g.k_s, Range::closed(0.0, 1e5), ks_unit);
    for (i, b) in g.beta.iter().enumerate() {
        c.num(&format!("{key}.beta[{i}]"), *b, Range::closed(0.0, 1e13), "");
    }
    if let Some(w) = g.omega0 {
        c.num(&format!("{key}.omega0"), w, Range::positive(1e5), "rad/s");
    }
    c.vec3(&format!("{key}.k"), g.k, Range::closed(0.0, 1e13), "1/s²");
}
