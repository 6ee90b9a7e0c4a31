//! An exported quadsim controller: a `no_std` crate with no dependencies.
//!
//! @ORIGIN@
//!
//! The hierarchical controller (the paper's Figure 2):
//! - position loop, eqs. 14 and 37: u_v = p̈_d − f(e, ė) − (d̂ + k m e_o)/m, e = p − p_d;
//! - thrust and attitude commands, eqs. 14 and 38: u1 = m (g + u_vz)/(cos φ cos θ),
//!   φ_d = asin(m (u_vx sin ψ − u_vy cos ψ)/u1), θ_d = atan((u_vx cos ψ + u_vy sin ψ)/(g + u_vz)), both
//!   limited to ±`MAX_TILT`;
//! - attitude loop, eq. 51: u_{2..4} = I (η̈_d − f(e_a, ė_a) − D̂ − k e_o), e_a = η − η_d;
//!
//! where the feedback f is the sliding-mode law (eqs. 9, 37, 51: s = c e + ė, f = c ė + k_s sw(s)) or a PID
//! (f = kp e + ki ∫e + kd ė), and the extended state observers (eqs. 10, 34–35, 48) are the exact
//! zero-order-hold discretisation quadsim runs. Every operation is in quadsim's order, so that this code
//! gives quadsim's commands to rounding.
//!
//! Units are SI: metres, seconds, radians, newtons, newton-metres; the inertial frame has z up; the
//! attitude is the ZYX Euler angles (φ, θ, ψ); body rates are in the body frame. Use: [`Controller::new`]
//! with the measurement at start, then [`Controller::step`] every [`CONTROL_PERIOD`] seconds. Nothing is
//! allocated; the whole state is the [`Controller`].
//!
//! The few libm functions it needs (sin, cos, asin, atan, tanh, floor) are the C library's, declared below:
//! `core` has none, and the platform's libm is what quadsim itself calls.
#![no_std]
#![allow(clippy::excessive_precision, clippy::unreadable_literal, dead_code)]

mod libm {
    #[link(name = "m")]
    extern "C" {
        fn sin(x: f64) -> f64;
        fn cos(x: f64) -> f64;
        fn asin(x: f64) -> f64;
        fn atan(x: f64) -> f64;
        fn tanh(x: f64) -> f64;
        fn floor(x: f64) -> f64;
    }
    // SAFETY (each): a pure C function of one double.
    pub fn s(x: f64) -> f64 {
        unsafe { sin(x) }
    }
    pub fn c(x: f64) -> f64 {
        unsafe { cos(x) }
    }
    pub fn asin_(x: f64) -> f64 {
        unsafe { asin(x) }
    }
    pub fn atan_(x: f64) -> f64 {
        unsafe { atan(x) }
    }
    pub fn tanh_(x: f64) -> f64 {
        unsafe { tanh(x) }
    }
    pub fn floor_(x: f64) -> f64 {
        unsafe { floor(x) }
    }
}

/// What the flight computer knows at a control step.
#[derive(Clone, Copy, Debug, Default)]
pub struct Measurement {
    /// p (m, inertial).
    pub position: [f64; 3],
    /// ṗ (m/s, inertial).
    pub velocity: [f64; 3],
    /// (φ, θ, ψ) (rad), ZYX; roll and yaw may run past ±π.
    pub attitude: [f64; 3],
    /// ω (rad/s, body frame).
    pub body_rate: [f64; 3],
    /// The estimator's position/velocity resets so far: their count and summed jumps (m, m/s); zero for an
    /// estimator that never jumps. A new one moves the observer with the belief.
    pub reset_count: u64,
    pub reset_position: [f64; 3],
    pub reset_velocity: [f64; 3],
}

/// What the vehicle should do at that instant.
#[derive(Clone, Copy, Debug, Default)]
pub struct Reference {
    /// p_d (m), ṗ_d (m/s), p̈_d (m/s²).
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub acceleration: [f64; 3],
    /// ψ_d (rad), ψ̇_d (rad/s), ψ̈_d (rad/s²).
    pub yaw: f64,
    pub yaw_rate: f64,
    pub yaw_acceleration: f64,
    /// An attitude test's (φ_d, θ_d) (rad): the position loop off.
    pub tilt: Option<[f64; 2]>,
}

/// What acted over the previous control period: the thrust (N) and torques (N·m) the actuators realised
/// of the command in effect, and whether they had to clip it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Actuation {
    pub u: [f64; 4],
    pub clamped: bool,
}

/// Thrust u1 (N, along body z) and body torques u2..u4 (N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    pub u: [f64; 4],
}

#[derive(Clone, Copy, PartialEq)]
enum Switching {
    Sign,
    Sat,
    Tanh,
}

#[derive(Clone, Copy, PartialEq)]
enum Derivatives {
    Filter,
    None,
    Difference,
}

/// One loop's law: c, k_s, sw, Φ (sliding mode) or kp, ki, kd (PID), in acceleration units.
struct LawGains {
    c: [f64; 3],
    k_s: [f64; 3],
    switching: Switching,
    boundary_layer: f64,
    kp: [f64; 3],
    ki: [f64; 3],
    kd: [f64; 3],
}

/// value⁺ = value + f01 rate + f02 accel + g0 a + l[0] e_o; rate⁺ = rate + f12 accel + g1 a + l[1] e_o;
/// accel⁺ = accel + l[2] e_o (l[row][axis]); d̂ = disturbance_scale · accel; the law cancels
/// d̂ + innovation_gain e_o.
struct ObserverGains {
    f01: f64,
    f02: f64,
    f12: f64,
    g0: f64,
    g1: f64,
    l: [[f64; 3]; 3],
    disturbance_scale: f64,
    innovation_gain: [f64; 3],
}

/// The command filter ẍ1 = ω² (u − x1) − 2ζω ẋ1 as x⁺ = Φ x + Γ u, or the difference mode's h and low-pass.
struct FilterGains {
    omega: f64,
    zeta: f64,
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
    h: f64,
    smoothing: f64,
}

// ---- the scenario's constants ----------------------------------------------------------------------

@CONSTANTS@

// ---- the controller --------------------------------------------------------------------------------

const PI: f64 = 3.141592653589793;
const TAU: f64 = 6.283185307179586;

fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    let mut x = x;
    if x < lo {
        x = lo;
    }
    if x > hi {
        x = hi;
    }
    x
}

/// An angle error the short way round, to [−π, π].
fn wrap(a: f64) -> f64 {
    if -PI <= a && a <= PI { a } else { a - TAU * libm::floor_((a + PI) / TAU) }
}

fn switch(kind: Switching, s: f64, phi: f64) -> f64 {
    match kind {
        Switching::Sign => {
            if s > 0.0 {
                1.0
            } else if s < 0.0 {
                -1.0
            } else {
                0.0
            }
        }
        Switching::Sat => clamp(s / phi, -1.0, 1.0),
        Switching::Tanh => libm::tanh_(s / phi),
    }
}

/// The feedback f of a loop for the error e, its rate de and (PID) the error's integral.
fn feedback(k: &LawGains, e: [f64; 3], de: [f64; 3], integral: [f64; 3]) -> [f64; 3] {
    let mut f = [0.0; 3];
    for i in 0..3 {
        f[i] = if SLIDING_MODE {
            let s = k.c[i] * e[i] + de[i];
            k.c[i] * de[i] + k.k_s[i] * switch(k.switching, s, k.boundary_layer)
        } else {
            k.kp[i] * e[i] + k.ki[i] * integral[i] + k.kd[i] * de[i]
        };
    }
    f
}

/// One loop's three-channel extended state observer: value, rate and disturbance (acceleration units).
#[derive(Clone, Copy, Debug, Default)]
struct Observer {
    value: [f64; 3],
    rate: [f64; 3],
    accel: [f64; 3],
}

impl Observer {
    fn compensated(&self, k: &ObserverGains, y: [f64; 3]) -> [f64; 3] {
        let mut out = [0.0; 3];
        for i in 0..3 {
            let innovation = y[i] - self.value[i];
            let disturbance = self.accel[i] * k.disturbance_scale;
            out[i] = disturbance + k.innovation_gain[i] * innovation;
        }
        out
    }

    fn update(&mut self, k: &ObserverGains, y: [f64; 3], a: [f64; 3]) {
        for i in 0..3 {
            let e = y[i] - self.value[i];
            let value = self.value[i] + k.f01 * self.rate[i] + k.f02 * self.accel[i] + k.g0 * a[i] + k.l[0][i] * e;
            let rate = self.rate[i] + k.f12 * self.accel[i] + k.g1 * a[i] + k.l[1][i] * e;
            let accel = self.accel[i] + k.l[2][i] * e;
            self.value[i] = value;
            self.rate[i] = rate;
            self.accel[i] = accel;
        }
    }
}

/// sin and cos of (φ, θ, ψ).
fn trig(eta: [f64; 3]) -> [f64; 6] {
    let mut t = [0.0; 6];
    for i in 0..3 {
        t[2 * i] = libm::s(eta[i]);
        t[2 * i + 1] = libm::c(eta[i]);
    }
    t
}

/// η̇ = W(η) ω (eq. 2).
fn euler_rates(t: &[f64; 6], w: [f64; 3]) -> [f64; 3] {
    let (sf, cf) = (t[0], t[1]);
    let sec = 1.0 / t[3];
    let a = (w[1] * sf + w[2] * cf) * sec;
    [w[0] + a * t[2], w[1] * cf - w[2] * sf, a]
}

/// The controller's whole state.
#[derive(Clone, Debug, Default)]
pub struct Controller {
    position_observer: Observer,
    attitude_observer: Observer,
    position_integral: [f64; 3],
    attitude_integral: [f64; 3],
    filter_value: [f64; 2],
    filter_rate: [f64; 2],
    filter_previous: [f64; 2],
    filter_previous_rate: [f64; 2],
    filter_rate_out: [f64; 2],
    filter_accel_out: [f64; 2],
    filter_started: bool,
    last_virtual_control: [f64; 3],
    last_tilt_command: [f64; 2],
    last_thrust_direction: [f64; 3],
    last_position_error: [f64; 3],
    last_attitude_error: [f64; 3],
    last_tilt_limited: bool,
    last_position: [f64; 3],
    last_attitude: [f64; 3],
    commanded: bool,
    reset_count: u64,
    reset_position: [f64; 3],
    reset_velocity: [f64; 3],
}

impl Controller {
    /// The controller started on the measurement at start (its observers at that position, velocity,
    /// attitude and Euler rate).
    pub fn new(initial: &Measurement) -> Self {
        let rates = euler_rates(&trig(initial.attitude), initial.body_rate);
        Self {
            position_observer: Observer { value: initial.position, rate: initial.velocity, accel: [0.0; 3] },
            attitude_observer: Observer { value: initial.attitude, rate: rates, accel: [0.0; 3] },
            last_thrust_direction: [0.0, 0.0, 1.0],
            last_position: initial.position,
            last_attitude: initial.attitude,
            reset_count: initial.reset_count,
            reset_position: initial.reset_position,
            reset_velocity: initial.reset_velocity,
            ..Self::default()
        }
    }

    /// The derivatives (rate, acceleration) the attitude loop uses for the roll and pitch command u.
    fn filter_derivatives(&mut self, u: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let k = &FILTER;
        if !self.filter_started {
            self.filter_value = u;
            self.filter_rate = [0.0; 2];
            self.filter_previous = u;
            self.filter_started = true;
        }
        let (mut rate, mut accel) = ([0.0; 2], [0.0; 2]);
        for i in 0..2 {
            match DERIVATIVES {
                Derivatives::Filter => {
                    rate[i] = self.filter_rate[i];
                    accel[i] = k.omega * k.omega * (u[i] - self.filter_value[i])
                        - 2.0 * k.zeta * k.omega * self.filter_rate[i];
                }
                Derivatives::None => {}
                Derivatives::Difference => {
                    let raw_rate = (u[i] - self.filter_previous[i]) / k.h;
                    let raw_accel = (raw_rate - self.filter_previous_rate[i]) / k.h;
                    rate[i] = self.filter_rate_out[i] + k.smoothing * (raw_rate - self.filter_rate_out[i]);
                    accel[i] = self.filter_accel_out[i] + k.smoothing * (raw_accel - self.filter_accel_out[i]);
                }
            }
        }
        (rate, accel)
    }

    /// One period of the filter with the command u held.
    fn filter_advance(&mut self, u: [f64; 2]) {
        let k = &FILTER;
        match DERIVATIVES {
            Derivatives::Filter => {
                for i in 0..2 {
                    let (x1, x2) = (self.filter_value[i], self.filter_rate[i]);
                    self.filter_value[i] = k.phi[0][0] * x1 + k.phi[0][1] * x2 + k.gamma[0] * u[i];
                    self.filter_rate[i] = k.phi[1][0] * x1 + k.phi[1][1] * x2 + k.gamma[1] * u[i];
                }
            }
            Derivatives::None => {}
            Derivatives::Difference => {
                let (rate, accel) = self.filter_derivatives(u);
                for i in 0..2 {
                    self.filter_previous_rate[i] = (u[i] - self.filter_previous[i]) / k.h;
                    self.filter_previous[i] = u[i];
                    self.filter_rate_out[i] = rate[i];
                    self.filter_accel_out[i] = accel[i];
                }
            }
        }
    }

    /// The observers, the filter and the integrators over the period that began with the last command.
    fn update(&mut self, applied: &Actuation) {
        if OBSERVERS {
            let mut a = [0.0; 3];
            for i in 0..3 {
                let unit_z = if i == 2 { 1.0 } else { 0.0 };
                a[i] = self.last_thrust_direction[i] * (applied.u[0] / MASS) - unit_z * GRAVITY;
            }
            if XY_INPUT_COMMANDED {
                a[0] = self.last_virtual_control[0];
                a[1] = self.last_virtual_control[1];
            }
            self.position_observer.update(&POSITION_OBSERVER, self.last_position, a);
            for i in 0..3 {
                a[i] = applied.u[i + 1] / INERTIA[i];
            }
            self.attitude_observer.update(&ATTITUDE_OBSERVER, self.last_attitude, a);
        }
        let tilt = self.last_tilt_command;
        self.filter_advance(tilt);
        if !SLIDING_MODE {
            // The integrals advance from the error at the period's start and hold while the command is not
            // realised (conditional integration against wind-up).
            let (hold_position, hold_attitude) = (applied.clamped || self.last_tilt_limited, applied.clamped);
            for i in 0..3 {
                if !hold_position {
                    self.position_integral[i] = self.position_integral[i] + CONTROL_PERIOD * self.last_position_error[i];
                }
                if !hold_attitude {
                    self.attitude_integral[i] = self.attitude_integral[i] + CONTROL_PERIOD * self.last_attitude_error[i];
                }
            }
        }
    }

    /// One control period: first the observers, filters and integrators advance over the period that ended
    /// (from the measurement it began with and `applied`, ignored on the first call), then the command for
    /// `x` and `r`.
    pub fn step(&mut self, x: &Measurement, r: &Reference, applied: &Actuation) -> Command {
        if self.commanded {
            self.update(applied);
        }
        self.commanded = true;
        // A new estimator reset moves the position observer with the belief.
        if x.reset_count != self.reset_count {
            for i in 0..3 {
                if OBSERVERS {
                    self.position_observer.value[i] += x.reset_position[i] - self.reset_position[i];
                    self.position_observer.rate[i] += x.reset_velocity[i] - self.reset_velocity[i];
                }
            }
            self.reset_position = x.reset_position;
            self.reset_velocity = x.reset_velocity;
            self.reset_count = x.reset_count;
        }
        let t = trig(x.attitude);
        let (sf, cf, st, ct, sy, cy) = (t[0], t[1], t[2], t[3], t[4], t[5]);
        let (m, g) = (MASS, GRAVITY);

        // Position loop (eq. 37).
        let mut velocity = x.velocity;
        let mut compensation = [0.0; 3];
        if OBSERVERS {
            compensation = self.position_observer.compensated(&POSITION_OBSERVER, x.position);
            if VELOCITY_FROM_OBSERVER {
                velocity = self.position_observer.rate;
            }
        }
        let (mut e, mut de) = ([0.0; 3], [0.0; 3]);
        for i in 0..3 {
            e[i] = x.position[i] - r.position[i];
            de[i] = velocity[i] - r.velocity[i];
        }
        let f = feedback(&POSITION_LAW, e, de, self.position_integral);
        let mut u_v = [0.0; 3];
        for i in 0..3 {
            u_v[i] = if r.tilt.is_some() { 0.0 } else { r.acceleration[i] - f[i] - compensation[i] / m };
        }
        let thrust_direction = [cf * st * cy + sf * sy, cf * st * sy - sf * cy, cf * ct];
        let thrust = m * (g + u_v[2]) / thrust_direction[2];

        // Attitude commands (eq. 38) at the measured yaw, limited.
        let (roll_raw, pitch_raw) = match r.tilt {
            Some(tilt) => (tilt[0], tilt[1]),
            None => {
                let roll_arg = if thrust != 0.0 { m * (u_v[0] * sy - u_v[1] * cy) / thrust } else { 0.0 };
                (libm::asin_(clamp(roll_arg, -1.0, 1.0)), libm::atan_((u_v[0] * cy + u_v[1] * sy) / (g + u_v[2])))
            }
        };
        let roll = clamp(roll_raw, -MAX_TILT, MAX_TILT);
        let pitch = clamp(pitch_raw, -MAX_TILT, MAX_TILT);
        let (tilt_rate, tilt_accel) = self.filter_derivatives([roll, pitch]);
        let eta_d = [roll, pitch, r.yaw];
        let eta_rate_d = [tilt_rate[0], tilt_rate[1], r.yaw_rate];
        let eta_accel_d = [tilt_accel[0], tilt_accel[1], r.yaw_acceleration];

        // Attitude loop (eq. 51); the roll and yaw errors go the short way.
        let mut e_a = [0.0; 3];
        for i in 0..3 {
            e_a[i] = x.attitude[i] - eta_d[i];
        }
        e_a[0] = wrap(e_a[0]);
        e_a[2] = wrap(e_a[2]);
        let mut rates = euler_rates(&t, x.body_rate);
        let mut compensation_a = [0.0; 3];
        if OBSERVERS {
            compensation_a = self.attitude_observer.compensated(&ATTITUDE_OBSERVER, x.attitude);
            if VELOCITY_FROM_OBSERVER {
                rates = self.attitude_observer.rate;
            }
        }
        let mut de_a = [0.0; 3];
        for i in 0..3 {
            de_a[i] = rates[i] - eta_rate_d[i];
        }
        let f_a = feedback(&ATTITUDE_LAW, e_a, de_a, self.attitude_integral);
        let mut out = Command { u: [thrust, 0.0, 0.0, 0.0] };
        for i in 0..3 {
            out.u[i + 1] = INERTIA[i] * (eta_accel_d[i] - f_a[i] - compensation_a[i]);
        }

        self.last_virtual_control = u_v;
        self.last_thrust_direction = thrust_direction;
        self.last_position_error = e;
        self.last_attitude_error = e_a;
        self.last_position = x.position;
        self.last_attitude = x.attitude;
        self.last_tilt_command = [roll, pitch];
        // With the position loop off (an attitude test), its integral holds.
        self.last_tilt_limited = roll != roll_raw || pitch != pitch_raw || r.tilt.is_some();
        out
    }
}
