//! Rigid-body dynamics of eqs. 1 and 4 with ZYX Euler angles, inertial z up:
//!
//! ṗ = v,  m v̇ = −m g e3 + R(η) e3 u1 + d_f,  η̇ = W(η) ω,  I ω̇ = u_τ − ω × (I ω) + d_τ.

use glam::DVec3;

use super::params::{RotorParams, VehicleParams};
use super::rotor::Mixer;
use super::state::State;

/// What the plant is driven with over one integration step (held constant across the step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlantInput {
    /// Ideal actuators: thrust u1 (N) and torques u2..u4 (N·m) applied as they are.
    Wrench([f64; 4]),
    /// Lagged motors: commanded rotor speeds (rad/s) that the rotor states follow with time constant τ.
    RotorCommand([f64; 4]),
}

/// Sines and cosines of the Euler angles, computed once per evaluation and shared by R(η) and W(η).
#[derive(Clone, Copy, Debug)]
pub struct EulerTrig {
    pub sin_roll: f64,
    pub cos_roll: f64,
    pub sin_pitch: f64,
    pub cos_pitch: f64,
    pub sin_yaw: f64,
    pub cos_yaw: f64,
}

impl EulerTrig {
    /// Evaluates the sines and cosines of (φ, θ, ψ).
    #[inline]
    pub fn new(attitude: DVec3) -> Self {
        let (sin_roll, cos_roll) = attitude.x.sin_cos();
        let (sin_pitch, cos_pitch) = attitude.y.sin_cos();
        let (sin_yaw, cos_yaw) = attitude.z.sin_cos();
        Self { sin_roll, cos_roll, sin_pitch, cos_pitch, sin_yaw, cos_yaw }
    }

    /// The trigonometry of `angles`, which lie close to `base_angles` whose trigonometry is `self`: each
    /// angle is reached by the addition theorems from the small increment, whose sine and cosine come from
    /// their Taylor series (exact to rounding for |δ| ≤ 1/64 rad; beyond that, the library functions).
    /// RK4's later stages differ from the first by h·η̇, so this replaces nine sin/cos pairs a step.
    #[inline]
    pub fn near(&self, base_angles: DVec3, angles: DVec3) -> Self {
        let d = angles - base_angles;
        if d.abs().max_element() > 1.0 / 64.0 {
            return Self::new(angles);
        }
        let (sr, cr) = rotate(self.sin_roll, self.cos_roll, d.x);
        let (sp, cp) = rotate(self.sin_pitch, self.cos_pitch, d.y);
        let (sy, cy) = rotate(self.sin_yaw, self.cos_yaw, d.z);
        Self { sin_roll: sr, cos_roll: cr, sin_pitch: sp, cos_pitch: cp, sin_yaw: sy, cos_yaw: cy }
    }

    /// R(η) e3: the body z axis in the inertial frame, the direction of the thrust.
    #[inline]
    pub fn thrust_direction(&self) -> DVec3 {
        let (sf, cf, st, ct, sp, cp) = self.unpack();
        DVec3::new(cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct)
    }

    /// η̇ = W(η) ω (eq. 2).
    #[inline]
    pub fn euler_rates(&self, body_rate: DVec3) -> DVec3 {
        let (sf, cf) = (self.sin_roll, self.cos_roll);
        // One division for both tan θ and sec θ.
        let sec = 1.0 / self.cos_pitch;
        let (p, q, r) = (body_rate.x, body_rate.y, body_rate.z);
        let a = (q * sf + r * cf) * sec;
        DVec3::new(p + a * self.sin_pitch, q * cf - r * sf, a)
    }

    /// The full rotation matrix R(η) from body to inertial frame, as columns (body x, y, z axes).
    pub fn rotation_columns(&self) -> [DVec3; 3] {
        let (sf, cf, st, ct, sp, cp) = self.unpack();
        [
            DVec3::new(ct * cp, ct * sp, -st),
            DVec3::new(sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct),
            self.thrust_direction(),
        ]
    }

    #[inline]
    fn unpack(&self) -> (f64, f64, f64, f64, f64, f64) {
        (self.sin_roll, self.cos_roll, self.sin_pitch, self.cos_pitch, self.sin_yaw, self.cos_yaw)
    }
}

/// Wraps an angle to [−π, π]: angle errors (yaw especially) are measured the short way round.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if (-PI..=PI).contains(&a) { a } else { a - TAU * ((a + PI) / TAU).floor() }
}

/// (sin, cos) of a + d from (sin a, cos a) and a small d.
#[inline]
fn rotate(s: f64, c: f64, d: f64) -> (f64, f64) {
    let d2 = d * d;
    let sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0 + d2 * (1.0 / 362_880.0)))));
    let cd =
        1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40_320.0 + d2 * (-1.0 / 3_628_800.0)))));
    (s * cd + c * sd, c * cd - s * sd)
}

/// The gyroscopic (rigid-body coupling) torque −ω × (I ω) (N·m, body frame), the term the paper's Fig. 10
/// plots and eq. 46 lumps into the attitude disturbance.
#[inline]
pub fn gyroscopic_torque(inertia: DVec3, body_rate: DVec3) -> DVec3 {
    -body_rate.cross(inertia * body_rate)
}

/// η̈ = d/dt (W(η) ω) = Ẇ(η, η̇) ω + W(η) ω̇: the Euler-angle accelerations of a state whose body
/// acceleration is `body_accel`.
pub fn euler_accelerations(trig: &EulerTrig, body_rate: DVec3, body_accel: DVec3) -> DVec3 {
    let rates = trig.euler_rates(body_rate);
    let (sf, cf, st, ct) = (trig.sin_roll, trig.cos_roll, trig.sin_pitch, trig.cos_pitch);
    let (dphi, dtheta) = (rates.x, rates.y);
    let (q, r) = (body_rate.y, body_rate.z);
    let tt = st / ct;
    let sec2 = 1.0 / (ct * ct);
    // Row by row, the derivative of W(η) along η̇, applied to ω.
    let a = q * sf + r * cf; // first and third rows share this combination
    let da = (q * cf - r * sf) * dphi; // its derivative through φ
    let wdot_omega =
        DVec3::new(da * tt + a * sec2 * dtheta, (-q * sf - r * cf) * dphi, da / ct + a * st * sec2 * dtheta);
    wdot_omega + trig.euler_rates(body_accel)
}

/// The plant: vehicle parameters, its rotor options and its mixer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    pub params: VehicleParams,
    pub rotors: RotorParams,
    pub mixer: Mixer,
    /// 1/m and 1/I, so that a derivative multiplies instead of divides.
    inverse_mass: f64,
    inverse_inertia: DVec3,
}

impl Plant {
    /// A plant with the given vehicle and rotor parameters.
    pub fn new(params: VehicleParams, rotors: RotorParams) -> Self {
        Self {
            params,
            rotors,
            mixer: Mixer::new(&params),
            inverse_mass: 1.0 / params.mass,
            inverse_inertia: DVec3::ONE / params.inertia,
        }
    }

    /// The thrust and torques the plant produces from `input` in state `x`.
    #[inline]
    pub fn wrench(&self, x: &State, input: &PlantInput) -> [f64; 4] {
        match input {
            PlantInput::Wrench(u) => *u,
            PlantInput::RotorCommand(_) => self.mixer.wrench(x.rotor_speed.map(|w| w * w)),
        }
    }

    /// ẋ = f(x, u, d_f, d_τ) of eq. 4, with the force disturbance `force` (N, inertial) and the torque
    /// disturbance `torque` (N·m, body).
    #[inline]
    pub fn derivative(&self, x: &State, input: &PlantInput, force: DVec3, torque: DVec3) -> State {
        self.derivative_with(x, &EulerTrig::new(x.attitude), input, force, torque)
    }

    /// [`Plant::derivative`] with the trigonometry of `x.attitude` supplied by the caller.
    #[inline]
    pub fn derivative_with(
        &self,
        x: &State,
        trig: &EulerTrig,
        input: &PlantInput,
        force: DVec3,
        torque: DVec3,
    ) -> State {
        let p = &self.params;
        let u = self.wrench(x, input);
        let accel = (trig.thrust_direction() * u[0] + force) * self.inverse_mass - DVec3::Z * p.gravity;
        let torque_total = DVec3::new(u[1], u[2], u[3]) + gyroscopic_torque(p.inertia, x.body_rate) + torque;
        let rotor_speed = match input {
            PlantInput::Wrench(_) => [0.0; 4],
            PlantInput::RotorCommand(cmd) => {
                let rate = 1.0 / self.rotors.time_constant;
                std::array::from_fn(|i| (cmd[i] - x.rotor_speed[i]) * rate)
            }
        };
        State {
            position: x.velocity,
            velocity: accel,
            attitude: trig.euler_rates(x.body_rate),
            body_rate: torque_total * self.inverse_inertia,
            rotor_speed,
        }
    }
}

/// One RK4 step of the plant from t_k over h with `input` held: `k1` and `trig` are the derivative and
/// trigonometry at the start, `disturbances` the (force, torque) pairs at t_k + h/2 and t_k + h.
#[must_use]
#[inline]
#[allow(clippy::too_many_arguments)] // the inputs of one step; a struct would only rename them
pub fn integrate_step(
    plant: &Plant,
    x: &State,
    k1: &State,
    trig: &EulerTrig,
    input: &PlantInput,
    t: f64,
    h: f64,
    disturbances: [(DVec3, DVec3); 2],
) -> State {
    let threshold = t + 0.75 * h;
    super::integrator::rk4_from(t, h, x, k1, |ts, xs| {
        let (force, torque) = if ts < threshold { disturbances[0] } else { disturbances[1] };
        plant.derivative_with(xs, &trig.near(x.attitude, xs.attitude), input, force, torque)
    })
}
