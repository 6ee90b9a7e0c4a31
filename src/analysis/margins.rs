//! Linear analysis of one loop as tuned: its loop transfer function at the plant input, Bode data, gain,
//! phase and delay margins, and the disturbance-to-error response — in discrete time, as the controller
//! runs (control period h, zero-order hold, the observer's own discretisation, the control latency).
//!
//! One axis of a loop, in acceleration units (a = u/I for attitude, u/m for position): the plant is a
//! double integrator held over h, y/w = P(z) = h² (z + 1)/(2 (z − 1)²), its velocity v/w = h/(z − 1). The
//! controller at step k reads y_k and its observer's state ẑ_k, and commands
//! a_c = −f(e, ė) − comp, with, inside the boundary layer (sw(s) = s/Φ) or for PID,
//! f = (c + k_s/Φ) ė + (c k_s/Φ) e  or  f = kp e + kd ė + ki h/(z − 1) e (the geometric law's linearisation
//! about hover is the PD kp = k_x, kd = k_v on position and kp = k_R, kd = k_Ω on attitude, e_R → δη;
//! PX4's cascade, an outer P on an inner rate PID with its filters, is written out at [`Px4Loop`]),
//! ė the observer's rate (or the measured velocity), comp = ẑ3 + k e_o (IESO; ẑ3 for ESO; none without an
//! observer), e_o = y − ẑ1. The observer ẑ⁺ = F ẑ + G a + L (y − ẑ1) is fed the command in effect, so
//! ẑ = Z_y(z) y + Z_a(z) a and a_c = A_y y + A_a a_obs. The plant gets the command a latency τ later,
//! D = e^(−jωτ), and so does the observer (x/y fed the commanded acceleration get it at once). Broken at
//! the plant input: L = −D A_y P / (1 − A_a D_obs); the closed loop's error per unit of disturbance
//! acceleration is P/(1 + L).
//!
//! Motor lag (real rotors with `vehicle.rotors.time_constant` τ > 0): linearised about an operating
//! speed ω₀, a rotor's thrust δT = 2 b ω₀ δω follows its command through the motor's first-order lag,
//! so each loop's acceleration lags the command by 1/(τ s + 1); with a different τ spinning up and down
//! the slower is taken (the conservative choice). Held over h, the lagged double integrator is
//! P(z) = h² (z + 1)/(2 (z − 1)²) − τ h/(z − 1) + τ² − τ² (z − 1)/(z − p) and its velocity
//! V(z) = h/(z − 1) − τ + τ (z − 1)/(z − p), p = e^(−h/τ) (the zero-order-hold equivalents of
//! 1/(s² (τ s + 1)) and 1/(s (τ s + 1)) by partial fractions; τ = 0 gives the unlagged ones). The
//! observer is fed the command, not the lagged acceleration, as the controller runs.
//!
//! The allocation: within the rotors' limits the vehicle's mixer makes the wrench it is asked (B B⁺ = I), and
//! linearised each rotor's thrust follows its share through the same motor lag (δT_i = 2 b ω_i δω_i with
//! δω_i lagging the command δ(ω_i²)/(2 ω_i)), so the wrench lags the command by that one first order, on
//! every axis, whatever the layout or the operating speeds. PX4's normalisation is its own scale (see
//! [`Px4Loop`]). The allocation's limits and desaturation are the loop's nonlinear part, outside the model.
//!
//! The estimator: the controller reads y_m = E_yy y and v_m = E_vy y + E_vv v, the belief's linear map of
//! [`BeliefModel`] (sensor ages, the attitude filter's correction, the direct estimator's fixes), so that
//! L = −D (A_y E_yy P + A_v (E_vy P + E_vv V))/(1 − A_a D_obs), A_v the command per unit of read rate.
//!
//! Which loops: the attitude loop as it flies in an attitude test (the position loop off), the position
//! loop on z, which the thrust drives directly, and x and y, which act through the tilt loop: the law's
//! acceleration u is the tilt command u/g (eq. 38 about hover), through the command filter's derivatives
//! into the tilt law's reference path R = ÿ_d + kd ẏ_d + kp y_d (+ ki Σ h y_d), and the tilt θ is the
//! acceleration g θ; so the x plant is T(z) P(z), T = θ/θ_c = P_θ D R/((1 − A_a D_obs)(1 + L_θ)) the tilt
//! loop closed (its lag, latency and estimator included), and the x observer fed the realised acceleration
//! sees E_θ T (the tilt it reads). PX4's x is its velocity PID on the position P (as on z, without the
//! thrust's scale) tilting by a_sp/g with no command filter, the tilt loop's reference its attitude P alone.
//! The geometric law's R_d = F/|F| tilts by u/g, and its Ω_d = Ḟ/|F|, made of the velocity it reads, enters
//! the tilt law's rate error: a second path from x's velocity to the tilt ([`TiltCommand::Geometric`]). x is
//! broken at the acceleration its double integrator receives, where both paths are cut (see
//! [`LoopModel::loop_gain`]); broken at the law's output instead, the second path would sit closed inside
//! the plant, which has unstable poles at high gains, and the margins (which assume none) would call an
//! unstable loop stable. With one path the two breaks are the same.
//! A controller model that differs from the vehicle scales the plant's gain. The model is of the loop
//! inside the rotors' limits: a saturated loop is not linear.

use num_complex::Complex64;

use super::belief::BeliefModel;
use crate::control::observer::{EsoGains, discrete_observer};
use crate::control::{ControllerKind, Loop, Observers, Switching};
use crate::scenario::Scenario;

/// The loop axes the model covers, named as the app shows them: the attitude loop (as an attitude test flies
/// it), the position loop on z, and x and y on the tilt loop (the order keeps the first four's places).
pub const LOOP_AXES: [(Loop, usize, &str); 6] = [
    (Loop::Attitude, 0, "attitude φ"),
    (Loop::Attitude, 1, "attitude θ"),
    (Loop::Attitude, 2, "attitude ψ"),
    (Loop::Position, 2, "position z"),
    (Loop::Position, 0, "position x"),
    (Loop::Position, 1, "position y"),
];

/// One axis of one loop, linearised as the controller runs it.
#[derive(Clone, Debug)]
pub struct LoopModel {
    /// Control period (s).
    pub h: f64,
    /// From sampling to applying a command (s).
    pub latency: f64,
    /// The observer is fed the command in effect (after the latency), not the one just issued.
    observer_delayed: bool,
    law: Feedback,
    observer: Option<Observer>,
    /// From the observer's rate (else the measured velocity).
    rate_from_observer: bool,
    /// The vehicle's m for position (a disturbance force in N per m/s²), I for attitude.
    pub inertia: f64,
    /// Realised per commanded acceleration: the controller's model mass (inertia) over the vehicle's.
    plant_gain: f64,
    /// The motors' time constant τ (s), 0 without lag (or on the ideal wrench).
    pub motor_lag: f64,
    /// What the controller reads of the truth: the estimator's map ([`BeliefModel`]).
    pub belief: BeliefModel,
    /// x and y: the tilt loop that turns the law's acceleration into the vehicle's.
    inner: Option<Box<Inner>>,
}

/// Inside an x or y loop: its tilt loop (pitch for x, roll for y) and how the law's output reaches it. The
/// law's acceleration u becomes the tilt command u/g (eq. 38 about hover, `se3`'s F/|F|, PX4's body z along
/// (−a_x, −a_y, g)), the tilt θ the acceleration g θ, so the loop's plant is the tilt's closed-loop response
/// times the double integrator.
#[derive(Clone, Debug)]
struct Inner {
    tilt: LoopModel,
    command: TiltCommand,
}

/// How a tilt command enters the tilt law.
#[derive(Clone, Debug)]
enum TiltCommand {
    /// The cascade: through the command filter, whose rate and acceleration enter the law's reference path
    /// ÿ_d + kd ẏ_d + kp y_d (+ ki Σ h y_d).
    Filtered(crate::control::command_filter::FilterCoefficients),
    /// PX4: the setpoint alone, into its attitude P and the rate PID's P, I and feed-forward.
    Setpoint,
    /// `se3`: the attitude error from R_d = F/|F| and the rate error from Ω_d = Ḟ/|F|, Ḟ made of the velocity
    /// the law reads (m (−k_x e_v − k_v ė_v), ė_v a backward difference): θ = T_θ θ_c + T_Ω Ω_d, so the
    /// acceleration feeds back on itself through the rate, g Ω_d = k B v_m with B = −k_x − k_v (1 − z⁻¹)/h.
    Geometric { k_x: f64, k_v: f64 },
}

/// The command filter's rate and acceleration per unit of command at z, as `CommandFilter` makes them:
/// the filter's state X = (zI − Φ)⁻¹ Γ U, rate X2 and ω² (U − X1) − 2 ζ ω X2 (`filter`); backward
/// differences d = (1 − z⁻¹)/h through the low-pass a/(1 − (1 − a) z⁻¹), d and d² (`difference`); zero (`none`).
fn command_derivatives(f: &crate::control::command_filter::FilterCoefficients, z: Complex64) -> (Complex64, Complex64) {
    use crate::control::CommandDerivatives;
    let one = Complex64::new(1.0, 0.0);
    match f.mode {
        CommandDerivatives::None => (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0)),
        CommandDerivatives::Filter => {
            let ([p00, p01], [p10, p11]) = (f.phi[0], f.phi[1]);
            let det = (z - p00) * (z - p11) - p01 * p10;
            let x1 = ((z - p11) * f.gamma[0] + p01 * f.gamma[1]) / det;
            let x2 = (p10 * f.gamma[0] + (z - p00) * f.gamma[1]) / det;
            (x2, f.omega * f.omega * (one - x1) - 2.0 * f.zeta * f.omega * x2)
        }
        CommandDerivatives::Difference => {
            let d = (one - one / z) / f.h;
            let low_pass = f.smoothing / (one - (1.0 - f.smoothing) / z);
            (low_pass * d, low_pass * d * d)
        }
    }
}

/// The vehicle's mass (position) or inertia about `axis` (attitude).
fn vehicle_inertia(which: Loop, axis: usize, vehicle: &crate::model::VehicleParams) -> f64 {
    match which {
        Loop::Position => vehicle.mass,
        Loop::Attitude => vehicle.inertia[axis],
    }
}

/// What closes the loop: a law on the error and its rate, that law less a body-rate observer's D̂
/// (`se3-eso`'s attitude), or PX4's cascade.
///
/// The body-rate observer Ω̂⁺ = Ω̂ + h (a + D̂ + l1 (v − Ω̂)), D̂⁺ = D̂ + h l2 (v − Ω̂), fed the measured rate v
/// and the acceleration a in effect, gives D̂ = h l2 ((z − 1) v − h a)/Δ with Δ = (z − 1)(z − 1 + h l1) +
/// h² l2; the command a_c = −kp y − kd v − D̂.
#[derive(Clone, Copy, Debug)]
enum Feedback {
    Law(Law),
    RateObserved { law: Law, l1: f64, l2: f64 },
    Px4(Px4Loop),
}

/// PX4's cascade on one axis about hover: an outer P (`outer`: MC_*_P on the attitude, MPC_Z_P on the
/// position) makes the setpoint of an inner PID on the rate (the measured rate through `rate_filter`, the
/// derivative through its first-order low-pass of coefficient `derivative_alpha`, the feed-forward of the
/// setpoint), whose output `scale` turns into acceleration: N/I for PX4's normalised torque, N_T T_h/(m g)
/// for its acceleration setpoint through the thrust. Linearised: a_c = scale [(kp + I + ff)(−outer y) −
/// (kp + I + kd D) G v] with I = ki h/(z − 1), D = α/(1 − (1 − α) z⁻¹) · (1 − z⁻¹)/h, G the rate filter.
#[derive(Clone, Copy, Debug)]
struct Px4Loop {
    outer: f64,
    kp: f64,
    ki: f64,
    kd: f64,
    ff: f64,
    scale: f64,
    rate_filter: Option<([f64; 3], [f64; 2])>,
    derivative_alpha: f64,
}

/// The law's feedback f = kd ė + kp e (+ ki Σ h e): sliding mode inside its boundary layer, or PID.
#[derive(Clone, Copy, Debug)]
struct Law {
    kp: f64,
    kd: f64,
    ki: f64,
}

#[derive(Clone, Copy, Debug)]
struct Observer {
    f: glam::DMat3,
    g: glam::DVec3,
    l: glam::DVec3,
    /// comp = ẑ3 + k e_o.
    k: f64,
}

/// Why a loop has no linear model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NotLinear {
    #[error("{0} has no feedback loop")]
    NoFeedback(&'static str),
    #[error("sign switching has no linear region (use sat or tanh for a boundary layer)")]
    Sign,
    #[error("{0} is not in the linear model")]
    NotModelled(&'static str),
}

impl LoopModel {
    /// The model of `which` loop's `axis` (0, 1, 2: x, y, z or φ, θ, ψ) of `scenario`'s controller.
    pub fn new(scenario: &Scenario, which: Loop, axis: usize) -> Result<Self, NotLinear> {
        let c = &scenario.controller;
        let kind = c.kind;
        if kind == ControllerKind::None {
            return Err(NotLinear::NoFeedback(kind.name()));
        }
        if c.plugin.is_some() {
            return Err(NotLinear::NotModelled("a plug-in controller's law"));
        }
        let horizontal = which == Loop::Position && axis < 2;
        let motor_lag = scenario.motor_lag().unwrap_or(0.0);
        let belief = BeliefModel::of(scenario, which, axis)?;
        // The controller's model sets the law's and the observer's units; the vehicle, the plant's gain.
        let (model, vehicle) = (scenario.model_params(), scenario.vehicle.params);
        let law_kind = kind.design().0;
        let (g, plant_gain) = match which {
            // PX4 tilts by a_sp/g with its own g, and its vertical integrator makes the thrust the weight.
            Loop::Position if horizontal && law_kind == crate::control::Law::Px4 => {
                (1.0 / model.mass, vehicle.gravity / crate::control::px4::position::ONE_G)
            }
            Loop::Position => (1.0 / model.mass, model.mass / vehicle.mass),
            Loop::Attitude => (1.0, model.inertia[axis] / vehicle.inertia[axis]),
        };
        let h = scenario.sim.control_period();
        let law = if law_kind == crate::control::Law::Px4 {
            Feedback::Px4(px4_loop(scenario, which, axis, h))
        } else if kind.is_sliding_mode() {
            let gains = which.pick(&c.position, &c.attitude);
            let (switching, phi) = c.switching_of(gains);
            if switching == Switching::Sign {
                return Err(NotLinear::Sign);
            }
            // sat and tanh have slope 1/Φ at s = 0.
            let (cc, ks) = (gains.c[axis], gains.k_s[axis] / phi);
            Feedback::Law(Law { kp: cc * ks, kd: cc + ks, ki: 0.0 })
        } else if law_kind == crate::control::Law::Geometric {
            // Linearised about hover, e_R is the small rotation and e_Ω its rate: a PD on each axis.
            let g = &c.se3;
            let (kp, kd) = *which.pick(&(g.k_x[axis], g.k_v[axis]), &(g.k_r[axis], g.k_omega[axis]));
            let law = Law { kp, kd, ki: 0.0 };
            if kind.has_observer() && which == Loop::Attitude {
                // se3-eso's body-rate observer, both poles at −ω0 (see `control::geometric`).
                let omega0 = c.attitude.omega0.unwrap_or(c.attitude.beta[0] / 3.0);
                Feedback::RateObserved { law, l1: 2.0 * omega0, l2: omega0 * omega0 }
            } else {
                Feedback::Law(law)
            }
        } else {
            let p = which.pick(&c.pid.position, &c.pid.attitude);
            Feedback::Law(Law { kp: p.kp[axis], kd: p.kd[axis], ki: p.ki[axis] })
        };
        let rate_observed = matches!(law, Feedback::RateObserved { .. });
        let observer = (kind.has_observer() && !rate_observed).then(|| {
            let gains = which.pick(&c.position, &c.attitude);
            let k = if kind.design().1 == Observers::Ieso { gains.k[axis] } else { 0.0 };
            let eso: EsoGains = crate::control::wired_observer_gains(gains, g, k, c.observer_feed);
            let (f, g_in, l) = discrete_observer(&eso, g, h, c.observer_discretization);
            Observer { f, g: g_in, l, k }
        });
        // se3-eso feeds its observer the acceleration that acted whatever `xy_observer_input` says.
        let commanded_xy = horizontal
            && law_kind != crate::control::Law::Geometric
            && c.xy_observer_input == crate::control::XyObserverInput::Commanded;
        // x flies on pitch and y on roll: the tilt loop closed inside, as the controller runs it.
        let inner = if horizontal {
            let tilt = LoopModel::new(scenario, Loop::Attitude, 1 - axis)?;
            let command = match law_kind {
                crate::control::Law::Px4 => TiltCommand::Setpoint,
                crate::control::Law::Geometric => TiltCommand::Geometric { k_x: c.se3.k_x[axis], k_v: c.se3.k_v[axis] },
                _ => TiltCommand::Filtered(
                    crate::control::CommandFilter::new(&c.command_filter, c.command_derivatives, h).coefficients(),
                ),
            };
            Some(Box::new(Inner { tilt, command }))
        } else {
            None
        };
        Ok(Self {
            h,
            latency: if horizontal { 0.0 } else { scenario.latency_steps() as f64 * scenario.sim.dt },
            observer_delayed: !commanded_xy,
            law,
            // The geometric law reads the measured velocity whatever `velocity_source` says.
            rate_from_observer: observer.is_some()
                && law_kind != crate::control::Law::Geometric
                && c.velocity_source == crate::control::VelocitySource::Observer,
            observer,
            inertia: vehicle_inertia(which, axis, &vehicle),
            plant_gain,
            motor_lag: if horizontal { 0.0 } else { motor_lag },
            belief,
            inner,
        })
    }

    /// The motor time constant the model holds (s): its own plant's, or the tilt loop's inside it.
    pub fn motor_lag(&self) -> f64 {
        self.inner.as_ref().map_or(self.motor_lag, |i| i.tilt.motor_lag)
    }

    /// The true tilt per unit of tilt command and per unit of desired tilt rate, the loop closed (this model an
    /// attitude loop), for a command that enters as `command` says: the law's reference path R through the
    /// closed loop, θ = P D R / ((1 − A_a D_obs)(1 + L)). The cascade's R = ÿ_d + kd ẏ_d + kp y_d (+ ki Σ h
    /// y_d), ẏ_d and ÿ_d the command filter's; PX4's R = −A_y (its attitude P into the rate PID's P, I and
    /// feed-forward); the geometric law's kp on the angle and kd on the desired rate Ω_d.
    fn tilt_response(&self, omega: f64, command: &TiltCommand) -> (Complex64, Complex64) {
        let (z, one, zero) = (self.z(omega), Complex64::new(1.0, 0.0), Complex64::new(0.0, 0.0));
        let (plant, controller) = (self.plant(omega), self.controller(omega));
        let ((p, _), (a_y, _, a_a)) = (plant, controller);
        let delay = Complex64::from_polar(1.0, -omega * self.latency);
        let observed = if self.observer_delayed { delay } else { one };
        let closed = p * delay / ((one - a_a * observed) * (one + self.loop_gain_of(omega, plant, controller)));
        match (command, self.law) {
            (TiltCommand::Filtered(filter), Feedback::Law(Law { kp, kd, ki })) => {
                let (rate, accel) = command_derivatives(filter, z);
                let integral = if ki != 0.0 { Complex64::new(ki * self.h, 0.0) / (z - one) } else { zero };
                (closed * (accel + kd * rate + kp + integral), zero)
            }
            (TiltCommand::Setpoint, Feedback::Px4(_)) => (-closed * a_y, zero),
            (TiltCommand::Geometric { .. }, Feedback::Law(law) | Feedback::RateObserved { law, .. }) => {
                (closed * law.kp, closed * law.kd)
            }
            _ => unreachable!("the tilt command is chosen with the law"),
        }
    }

    /// z = e^(jωh) at `omega` (rad/s).
    fn z(&self, omega: f64) -> Complex64 {
        Complex64::from_polar(1.0, omega * self.h)
    }

    /// (A_y, A_v, A_a): the command per unit of measured y, of measured velocity v and of the observer's
    /// acceleration input.
    fn controller(&self, omega: f64) -> (Complex64, Complex64, Complex64) {
        let z = self.z(omega);
        let (zero, one) = (Complex64::new(0.0, 0.0), Complex64::new(1.0, 0.0));
        let Law { kp, kd, ki } = match self.law {
            Feedback::Law(law) => law,
            Feedback::RateObserved { law, l1, l2 } => {
                let h = self.h;
                let delta = (z - one) * (z - one + h * l1) + h * h * l2;
                let a_y = Complex64::new(-law.kp, 0.0);
                let a_v = -law.kd - h * l2 * (z - one) / delta;
                let a_a = h * h * l2 / delta;
                return (a_y, a_v, a_a);
            }
            Feedback::Px4(p) => {
                let inv = one / z;
                let integral = Complex64::new(p.ki * self.h, 0.0) / (z - one);
                let a = p.derivative_alpha;
                let derivative = a / (one - (1.0 - a) * inv) * (one - inv) / self.h;
                let filter = p.rate_filter.map_or(one, |(b, den)| {
                    (b[0] + b[1] * inv + b[2] * inv * inv) / (one + den[0] * inv + den[1] * inv * inv)
                });
                let a_y = -p.scale * (p.kp + integral + p.ff) * p.outer;
                let a_v = -p.scale * (p.kp + integral + p.kd * derivative) * filter;
                return (a_y, a_v, zero);
            }
        };
        let integral = if ki != 0.0 { Complex64::new(ki * self.h, 0.0) / (z - one) } else { zero };
        match &self.observer {
            // a_c = −(kp + ki I) y − kd v.
            None => (-(Complex64::new(kp, 0.0) + integral), Complex64::new(-kd, 0.0), zero),
            Some(o) => {
                // ẑ = (zI − F + L C)⁻¹ (G a + L y).
                // M = zI − F + L C with C = [1 0 0]; glam's matrices are column-major.
                let m: [[Complex64; 3]; 3] = std::array::from_fn(|r| {
                    std::array::from_fn(|c| {
                        let identity = if r == c { z } else { Complex64::new(0.0, 0.0) };
                        let injected = if c == 0 { o.l[r] } else { 0.0 };
                        identity - o.f.col(c)[r] + injected
                    })
                });
                let inv = inverse3(m);
                let apply = |v: glam::DVec3| -> [Complex64; 3] {
                    std::array::from_fn(|r| inv[r][0] * v.x + inv[r][1] * v.y + inv[r][2] * v.z)
                };
                let (zy, za) = (apply(o.l), apply(o.g));
                // ė: the observer's rate ẑ2, or the measured velocity.
                let (rate_y, rate_v, rate_a) =
                    if self.rate_from_observer { (zy[1], zero, za[1]) } else { (zero, one, zero) };
                // comp = ẑ3 + k (y − ẑ1).
                let comp_y = zy[2] + o.k * (one - zy[0]);
                let comp_a = za[2] - o.k * za[0];
                let a_y = -(Complex64::new(kp, 0.0) + integral) - kd * rate_y - comp_y;
                (a_y, -kd * rate_v, -kd * rate_a - comp_a)
            }
        }
    }

    /// The plant held over h, per unit of input acceleration: position P(z) and velocity V(z) (for x and y,
    /// the double integrator after the tilt loop).
    fn plant(&self, omega: f64) -> (Complex64, Complex64) {
        let z = self.z(omega);
        let one = Complex64::new(1.0, 0.0);
        let (k, h, tau) = (self.plant_gain, self.h, self.motor_lag);
        let mut p = h * h * (z + one) / (2.0 * (z - one) * (z - one));
        let mut v = h / (z - one);
        if tau > 0.0 {
            let pole = (-h / tau).exp();
            let lagged = (z - one) / (z - pole);
            p += -tau * h / (z - one) + tau * tau - tau * tau * lagged;
            v += -tau + tau * lagged;
        }
        (k * p, k * v)
    }

    /// x and y: the tilt loop `inner`'s response at `omega` to the law's tilt command and to the desired rate
    /// per unit of read velocity, (T_θ, T_Ω B) (B = 0 but for the geometric law).
    fn tilt(&self, inner: &Inner, omega: f64) -> (Complex64, Complex64) {
        let (through_angle, through_rate) = inner.tilt.tilt_response(omega, &inner.command);
        let TiltCommand::Geometric { k_x, k_v } = inner.command else {
            return (through_angle, Complex64::new(0.0, 0.0));
        };
        let one = Complex64::new(1.0, 0.0);
        (through_angle, through_rate * (-k_x - k_v * (one - one / self.z(omega)) / self.h))
    }

    /// The loop transfer function at the plant input, L(e^(jωh)), at `omega` (rad/s). For x and y the plant
    /// input is the acceleration g θ that x's double integrator receives: a = k (T_θ u + T_Ω B v_m), u the
    /// law's output, so L = −(T_θ (A_y y_m + A_v v_m) + T_Ω B v_m)/(1 − A_a E_θ T_θ) per unit of a, the
    /// observer fed the tilt it reads (E_θ T_θ) closed inside as on the other loops. With one path (B = 0)
    /// this is also the loop broken at the law's output.
    pub fn loop_gain(&self, omega: f64) -> Complex64 {
        self.loop_gain_of(omega, self.plant(omega), self.controller(omega))
    }

    /// [`Self::loop_gain`] from the plant's (P, V) and the controller's (A_y, A_v, A_a) at `omega`.
    fn loop_gain_of(
        &self,
        omega: f64,
        (p, v): (Complex64, Complex64),
        (a_y, a_v, a_a): (Complex64, Complex64, Complex64),
    ) -> Complex64 {
        let one = Complex64::new(1.0, 0.0);
        // What the controller reads of them: the belief's y_m = E_yy y, v_m = E_vy y + E_vv v.
        let (e_yy, e_vy, e_vv) = self.belief.at(omega);
        let (y_m, v_m) = (e_yy * p, e_vy * p + e_vv * v);
        let law = a_y * y_m + a_v * v_m;
        match &self.inner {
            Some(inner) => {
                let (through_angle, through_rate) = self.tilt(inner, omega);
                // x and y fed the realised acceleration: g times the tilt the controller reads.
                let observed = if self.observer_delayed { inner.tilt.belief.at(omega).0 * through_angle } else { one };
                -(through_angle * law + through_rate * v_m) / (one - a_a * observed)
            }
            None => {
                let delay = Complex64::from_polar(1.0, -omega * self.latency);
                let observed = if self.observer_delayed { delay } else { one };
                -delay * law / (one - a_a * observed)
            }
        }
    }

    /// The closed loop's error per unit of disturbance at `omega`: m/N (position) or rad/(N·m) (attitude).
    pub fn disturbance_response(&self, omega: f64) -> Complex64 {
        // A force d accelerates the vehicle by d/m_vehicle at the plant input (for x and y after the tilt
        // loop); P holds the model's gain, which d does not see.
        let (p, _) = self.plant(omega);
        p / (self.plant_gain * self.inertia * (Complex64::new(1.0, 0.0) + self.loop_gain(omega)))
    }

    /// The Nyquist frequency of the control period (rad/s).
    pub fn nyquist(&self) -> f64 {
        std::f64::consts::PI / self.h
    }

    /// Magnitude (dB) and phase (deg, unwrapped from the lowest frequency) of L at each of `omegas`
    /// (rad/s, increasing).
    pub fn bode(&self, omegas: &[f64]) -> Vec<(f64, f64, f64)> {
        let mut out = Vec::with_capacity(omegas.len());
        // The first phase on the branch its integrators set: n of them (the slope of |L| there, −20 n dB per
        // decade) give −90° n, so that a phase unwrapped from it is the loop's own (a margin below −180°,
        // far past a delay margin, is negative and not wrapped back to a positive one).
        let mut last: Option<f64> = omegas.first().map(|&w| {
            let lower = 0.999 * w;
            let slope = (self.loop_gain(w).norm() / self.loop_gain(lower).norm()).ln() / (w / lower).ln();
            -90.0 * (-slope).round()
        });
        for &w in omegas {
            let l = self.loop_gain(w);
            let mut phase = l.arg().to_degrees();
            if let Some(previous) = last {
                phase += 360.0 * ((previous - phase) / 360.0).round();
            }
            last = Some(phase);
            out.push((w, 20.0 * l.norm().log10(), phase));
        }
        out
    }

    /// The classical margins over (0, Nyquist], for a loop whose only open-loop poles on or outside the
    /// unit circle are its integrators (the plant's, a PID's): the phase margin at each gain crossover
    /// (|L| = 1, the least reported), the gain margin at each phase crossover (∠L = −180°, the Nyquist
    /// frequency included, where a loop fed the measured rate crosses) above the last gain crossover; the
    /// crossings below it (a PID's −270° at low frequency) bound a gain decrease and are not reported.
    pub fn margins(&self) -> Margins {
        let omegas = log_space(1e-3 * 2.0 * std::f64::consts::PI, self.nyquist() * (1.0 - 1e-12), 4000);
        let bode = self.bode(&omegas);
        let (mut gain_crossings, mut phase_crossings) = (Vec::new(), Vec::new());
        for pair in bode.windows(2) {
            let ((w0, g0, p0), (w1, g1, p1)) = (pair[0], pair[1]);
            if (g0 >= 0.0) != (g1 >= 0.0) {
                let w = refine(w0, w1, |w| self.loop_gain(w).norm().ln());
                let phase = p0 + (p1 - p0) * (w - w0) / (w1 - w0);
                // The unwrapped phase: a margin past −180° is still negative (wrapped, it would read positive).
                let margin = phase + 180.0;
                gain_crossings.push((w, if margin > 180.0 { wrap180(margin) } else { margin }));
            }
            let turns0 = ((p0 + 180.0) / 360.0 + 1e-9).floor();
            let turns1 = ((p1 + 180.0) / 360.0 + 1e-9).floor();
            if turns0 != turns1 {
                let target = 360.0 * turns0.max(turns1) - 180.0;
                let w = refine(w0, w1, |w| {
                    // The phase unwrapped next to p0 (it moves little between two grid points).
                    let phase = self.loop_gain(w).arg().to_degrees();
                    phase + 360.0 * ((p0 - phase) / 360.0).round() - target
                });
                phase_crossings.push((w, -20.0 * self.loop_gain(w).norm().log10()));
            }
        }
        // At the Nyquist frequency L is real: a negative L there is a phase crossover of its own.
        let l = self.loop_gain(self.nyquist());
        if l.re < 0.0 && l.im.abs() <= 1e-9 * l.norm() {
            phase_crossings.push((self.nyquist(), -20.0 * l.norm().log10()));
        }
        let last_crossover = gain_crossings.iter().map(|c| c.0).fold(0.0, f64::max);
        let least = |items: &mut dyn Iterator<Item = (f64, f64)>| items.min_by(|a, b| a.1.total_cmp(&b.1));
        let phase = least(&mut gain_crossings.iter().copied());
        let gain = least(&mut phase_crossings.iter().copied().filter(|c| c.0 > last_crossover));
        let hz = |w: f64| w / std::f64::consts::TAU;
        Margins {
            gain_margin_db: gain.map(|g| g.1),
            phase_crossover_hz: gain.map(|g| hz(g.0)),
            phase_margin_deg: phase.map(|p| p.1),
            gain_crossover_hz: phase.map(|p| hz(p.0)),
            delay_margin_s: gain_crossings.iter().map(|&(w, pm)| pm.max(0.0).to_radians() / w).reduce(f64::min),
            stable: phase.is_none_or(|p| p.1 > 0.0) && gain.is_none_or(|g| g.1 > 0.0),
        }
    }
}

/// PX4's cascade on `which` loop's `axis` of `scenario` as the controller `px4` runs it (see [`Px4Loop`]),
/// from the same [`crate::control::px4::Tuning`].
fn px4_loop(scenario: &Scenario, which: Loop, axis: usize, h: f64) -> Px4Loop {
    let model = scenario.model_params();
    let t = crate::control::px4::Tuning::of(&scenario.controller.px4, &model, &scenario.vehicle.rotors, h);
    match which {
        Loop::Attitude => Px4Loop {
            outer: t.attitude_gain[axis],
            kp: t.rate.p[axis],
            ki: t.rate.i[axis],
            kd: t.rate.d[axis],
            ff: t.rate.ff[axis],
            scale: t.normalisation.torque[axis] / model.inertia[axis],
            rate_filter: t.gyro_filter.coefficients(),
            derivative_alpha: t.angular_accel_filter.alpha(),
        },
        Loop::Position => Px4Loop {
            outer: t.position.position_p[axis],
            kp: t.position.velocity_p[axis],
            ki: t.position.velocity_i[axis],
            kd: t.position.velocity_d[axis],
            ff: 0.0,
            // z: the acceleration setpoint through the normalised thrust; x and y: the tilt a_sp/g itself.
            scale: if axis == 2 {
                t.normalisation.thrust * t.position.hover_thrust / (model.mass * crate::control::px4::position::ONE_G)
            } else {
                1.0
            },
            rate_filter: None,
            derivative_alpha: t.velocity_alpha,
        },
    }
}

/// A loop's stability margins; None where the loop has no such crossing below the Nyquist frequency.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Margins {
    /// −|L| in dB at the phase crossover (∠L = −180°) above the gain crossover of least gain increase to
    /// instability (negative: unstable).
    pub gain_margin_db: Option<f64>,
    pub phase_crossover_hz: Option<f64>,
    /// 180° + ∠L at the gain crossover (|L| = 1) of least margin.
    pub phase_margin_deg: Option<f64>,
    pub gain_crossover_hz: Option<f64>,
    /// The least PM/ω over the gain crossovers (s): an extra delay at the plant input alone that uses up
    /// the phase margin. Not the `sim.control_latency` the loop tolerates when it has an observer: that
    /// latency also delays what the observer is fed.
    pub delay_margin_s: Option<f64>,
    /// Both margins positive (where the loop has them).
    pub stable: bool,
}

/// `n` frequencies from `lo` to `hi`, evenly on a log scale.
pub fn log_space(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..n).map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp()).collect()
}

/// The root of `f` between `lo` and `hi` (a sign change), by bisection.
fn refine(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let f_lo = f(lo);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) >= 0.0) == (f_lo >= 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn wrap180(deg: f64) -> f64 {
    let d = (deg + 180.0).rem_euclid(360.0) - 180.0;
    if d == -180.0 { 180.0 } else { d }
}

/// The inverse of a complex 3 × 3 matrix (rows), by its adjugate.
fn inverse3(m: [[Complex64; 3]; 3]) -> [[Complex64; 3]; 3] {
    let c = |r: usize, k: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
        m[r1][k1] * m[r2][k2] - m[r1][k2] * m[r2][k1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    std::array::from_fn(|i| std::array::from_fn(|j| c(j, i) / det))
}

/// One loop axis of a scenario's controller: its margins, or why the linear model does not cover it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LoopReport {
    /// "attitude φ", …, "position z".
    pub name: String,
    /// The margins, when the loop is linear enough to have them.
    #[serde(flatten)]
    pub margins: Option<Margins>,
    /// The motor time constant the model included (s).
    pub motor_lag_s: Option<f64>,
    /// Why there are no margins (written as its phrase).
    #[serde(serialize_with = "as_phrase")]
    pub not_linear: Option<NotLinear>,
    /// Which loop and axis ([`LOOP_AXES`]).
    #[serde(skip)]
    pub axis: (Loop, usize),
}

impl LoopReport {
    /// x or y: a position loop that acts through the tilt loop.
    pub fn is_horizontal(&self) -> bool {
        self.axis.0 == Loop::Position && self.axis.1 < 2
    }
}

/// A reason not to be linear as the phrase it displays.
fn as_phrase<S: serde::Serializer>(reason: &Option<NotLinear>, s: S) -> Result<S::Ok, S::Error> {
    match reason {
        Some(r) => s.serialize_str(&r.to_string()),
        None => s.serialize_none(),
    }
}

/// Every loop axis of `scenario`'s controller ([`LOOP_AXES`]), as `quadsim margins`, the app's table and
/// the Python package report them.
pub fn report(scenario: &Scenario) -> Vec<LoopReport> {
    LOOP_AXES
        .iter()
        .map(|&(which, axis, name)| match LoopModel::new(scenario, which, axis) {
            Ok(model) => LoopReport {
                name: name.to_string(),
                margins: Some(model.margins()),
                motor_lag_s: Some(model.motor_lag()),
                not_linear: None,
                axis: (which, axis),
            },
            Err(e) => LoopReport {
                name: name.to_string(),
                margins: None,
                motor_lag_s: None,
                not_linear: Some(e),
                axis: (which, axis),
            },
        })
        .collect()
}
