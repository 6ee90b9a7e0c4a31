//! The scenario's checks: each section checks its own keys beside its defaults (`SimParams::check`,
//! `VehicleSection::check`, `WindParams::check`, `SensorsSection::check`, …); here they are called in
//! the scenario's order, and the rules that tie keys of different sections together are made: frequencies
//! below the step rate's Nyquist frequency, a take-off above its pad, a tilt test within the tilt limit,
//! the ground's contact resolved by the step, and the estimator against the sensors' rates and latencies.

use crate::support::check::Checker;

pub use crate::support::check::Problem;

use super::Scenario;

/// The keys that decide how many rotors a vehicle has and where.
const LAYOUT_KEYS: [&str; 3] = ["vehicle.frame", "vehicle.rotor_layout", "vehicle.arm_length"];

/// Every problem found in `s`, empty when it is valid.
pub fn problems(s: &Scenario) -> Vec<Problem> {
    check(s, Checker::default()).problems
}

/// Every numeric check `s` is given (key, range, unit), in order: what the key reference documents.
pub fn checks(s: &Scenario) -> Vec<crate::support::check::Checked> {
    check(s, Checker::recording()).checked
}

/// `c` after every check of `s`.
fn check(s: &Scenario, mut c: Checker) -> Checker {
    let sim = &s.sim;
    sim.check(&mut c);
    s.vehicle.check(&mut c);
    // Which rotors there are, and what the allocation can do without some, is the vehicle's layout.
    c.depending_on_all(&LAYOUT_KEYS, |c| s.faults.check(c, "faults", &s.model_params()));
    // The model's own keys only: one left out is the vehicle's, already checked.
    s.model.check(&mut c, "model");
    c.depending_on_all(&LAYOUT_KEYS, |c| model_frame(c, s));
    let nyquist = if sim.dt > 0.0 { 0.5 / sim.dt } else { f64::INFINITY };
    let t = &s.trajectory;
    t.check(&mut c, "trajectory");
    takeoff(&mut c, s);
    battery(&mut c, s);
    t.test.check(&mut c, nyquist);
    tilt_test(&mut c, s);
    s.disturbance.force.check(&mut c, "disturbance.force", "N", nyquist);
    s.disturbance.torque.check(&mut c, "disturbance.torque", "N·m", nyquist);
    s.wind.check(&mut c, "wind");
    s.ground.check(&mut c, "ground");
    ground(&mut c, s);
    s.sensors.check(&mut c, (sim.dt, sim.duration));
    s.estimator.check(&mut c);
    estimation(&mut c, s);
    s.controller.check(&mut c);
    s.metrics.check(&mut c);
    c
}

/// The controller's model allocates to the vehicle's rotors: its frame (`model.frame`, where given) must
/// have as many, and a custom one is the vehicle's own layout.
fn model_frame(c: &mut Checker, s: &Scenario) {
    let Some(frame) = s.model.frame else { return };
    let vehicle = &s.vehicle.params;
    let model = s.model_params();
    if frame == crate::model::Frame::Custom && vehicle.frame != crate::model::Frame::Custom {
        c.fail(
            "model.frame",
            format!(
                "model.frame = \"custom\" takes the vehicle's vehicle.rotor_layout, but vehicle.frame = \"{}\" has \
                 none",
                vehicle.frame
            ),
        );
    } else if model.rotor_count() != vehicle.rotor_count() {
        c.fail(
            "model.frame",
            format!(
                "model.frame = \"{frame}\" has {} rotors but the vehicle (vehicle.frame = \"{}\") has {}: the \
                 controller's allocation commands the vehicle's rotors",
                model.rotor_count(),
                vehicle.frame,
                vehicle.rotor_count()
            ),
        );
    }
}

/// A battery must hold a hover from its initial charge: the power its n rotors draw at the hover speed,
/// delivered at the voltage it sags to, must leave the motors that speed (`model::battery`).
fn battery(c: &mut Checker, s: &Scenario) {
    let v = &s.vehicle;
    let b = &v.battery;
    if !b.enabled || v.actuation == crate::model::Actuation::Wrench || !c.problems.is_empty() {
        return;
    }
    let p = &v.params;
    let n = p.rotor_count();
    let hover = v.rotors.speed_of(p.hover_speed_squared(), p.lift_coefficient);
    let power = b.rotor_power(&vec![p.drag_coefficient; n], &vec![hover; n], &v.rotors, p.lift_coefficient);
    let e = b.open_circuit(b.initial_charge);
    let (voltage, current) = b.terminal(b.initial_charge, power);
    let top = v.rotors.max_speed * b.speed_fraction(voltage);
    let short = if e * e < 4.0 * b.internal_resistance * power {
        Some(format!(
            "the pack cannot deliver the {power:.0} W a hover draws (at most E²/4R = {:.0} W from E = {e:.2} V, \
             R = {} Ω)",
            e * e / (4.0 * b.internal_resistance),
            b.internal_resistance
        ))
    } else if top < hover {
        Some(format!(
            "hovering draws {power:.0} W, {current:.1} A, and sags the pack to {voltage:.2} V, where the motors reach \
             {top:.0} rad/s (vehicle.rotors.max_speed × V / (cells × cell_full)), below the {hover:.0} rad/s a hover \
             needs"
        ))
    } else {
        None
    };
    if let Some(why) = short {
        c.fail("vehicle.battery", format!("vehicle.battery is too weak to hover: {why}"));
    }
}

/// A take-off needs a climb, to above its pad.
fn takeoff(c: &mut Checker, s: &Scenario) {
    let t = &s.trajectory;
    if t.kind != crate::world::trajectory::TrajectoryKind::Takeoff {
        return;
    }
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

/// A roll or pitch test within the controller's tilt limit, which would clamp it.
fn tilt_test(c: &mut Checker, s: &Scenario) {
    use crate::world::signal::SignalAxis;
    let test = s.trajectory.test;
    let tilt = matches!(test.axis, SignalAxis::Roll | SignalAxis::Pitch);
    if test.is_on() && tilt && test.amplitude.abs() > s.controller.max_tilt_deg {
        c.depending_on_all(&["trajectory.test.kind", "trajectory.test.axis", "controller.max_tilt_deg"], |c| {
            c.fail(
                "trajectory.test.amplitude",
                format!(
                    "trajectory.test.amplitude = {} deg is beyond controller.max_tilt_deg = {} deg: the command \
                     would be clamped",
                    test.amplitude, s.controller.max_tilt_deg
                ),
            )
        });
    }
}

/// How a step must resolve the ground's contact, and where the vehicle may start on it.
fn ground(c: &mut Checker, s: &Scenario) {
    let g = &s.ground;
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

/// The estimator against the sensors: its filters' time scales against the sensors' periods, its history
/// over the fix latencies, its reset window against the fixes' periods.
fn estimation(c: &mut Checker, s: &Scenario) {
    let dt = s.sim.dt;
    let e = &s.estimator;
    let accel_period = crate::sensors::every(s.sensors.accel.rate, dt) as f64 * dt;
    let tau = e.attitude.linear_acceleration_time_constant;
    let fusion = e.kind == crate::estimator::EstimatorKind::Fusion;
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
}
