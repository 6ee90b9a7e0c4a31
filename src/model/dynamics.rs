//! Rigid-body dynamics of eqs. 1 and 4 with the attitude as a unit quaternion (inertial z up):
//!
//! ṗ = v,  m v̇ = −m g e3 + R(q) e3 u1 + R(q) f_drag + d_f,  q̇ = ½ q ⊗ (0, ω),  I ω̇ = u_τ − ω × (I ω) + d_τ,
//!
//! with the airframe drag in body axes on the velocity relative to the air, v_a = R(q)ᵀ (v − w):
//! f_drag = −D_lin v_a − D_quad |v_a| ∘ v_a (component-wise). The paper's plant is the case D = 0, where the
//! wind w moves nothing, and its Euler-angle form η̇ = W(η) ω is the view of [`super::euler`]. With a
//! ground ([`super::ground`]) its contact force and torque join the sums, and with a propeller radius the
//! thrust gains the ground effect ([`super::params::RotorParams::ground_effect`]). Rotor drag (RotorPy's
//! H force, `vehicle.rotors.drag`): rotor i at hub r_i feels H_i = −ωi K (v_a + ω × r_i) (body), which
//! joins f_drag and adds Σ r_i × H_i to the torque; translational lift (RotorPy's k_h,
//! `vehicle.rotors.translational_lift`) adds k_h (v_i,x² + v_i,y²) e3 at each turning rotor's hub the same way. Spinning rotors of inertia J_r
//! (`vehicle.rotors.inertia`) carry h = −J_r Σ c_i ωi along body z (c_i = +1 turns clockwise seen from
//! above, about −z) and add −ω × h e3 − ḣ e3, with ω̇i the motors' own rate (zero without lag).
//!
//! With lagged motors the rotor speeds are states too: τ ω̇_i = ω_i,cmd − ω_i, with τ = τ_up while the
//! rotor spins up and τ_down while it spins down, and (u1..u4) = M ω² of the speeds as they are
//! ([`super::rotor`]). Without lag the input is the wrench the rotors make at once.

use glam::{DMat3, DVec3};

use super::frame::{MAX_ROTORS, PerRotor};
use super::ground::Contact;
use super::params::{DragParams, RotorParams, VehicleParams};
use super::quaternion;
use super::rotor::Mixer;
use super::state::State;

/// What the plant is driven with over one integration step (held constant across the step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlantInput {
    /// Ideal actuators: thrust u1 (N) and torques u2..u4 (N·m) applied as they are.
    Wrench([f64; 4]),
    /// Lagged motors: commanded rotor speeds (rad/s) that the rotor states follow, with the time constant
    /// τ_up while they spin up and τ_down while they spin down.
    RotorCommand(PerRotor),
}

/// What the world applies at one instant: the injected disturbances and the air's velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Environment {
    /// Force disturbance d_f (N, inertial).
    pub force: DVec3,
    /// Torque disturbance d_τ (N·m, body).
    pub torque: DVec3,
    /// Wind w: the air's velocity (m/s, inertial).
    pub wind: DVec3,
}

/// The gyroscopic (rigid-body coupling) torque −ω × (I ω) (N·m, body frame), the term the paper's Fig. 10
/// plots and eq. 46 lumps into the attitude disturbance.
#[inline]
pub fn gyroscopic_torque(inertia: DVec3, body_rate: DVec3) -> DVec3 {
    -body_rate.cross(inertia * body_rate)
}

/// The plant: vehicle parameters, its rotor options, its airframe drag and the mixer of its real rotors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    pub params: VehicleParams,
    pub rotors: RotorParams,
    pub drag: DragParams,
    /// The rotors as they are (coefficient errors and faults included): what lagged motors produce.
    pub mixer: Mixer,
    /// The ground, if there is one.
    pub ground: Option<Contact>,
    /// Neither drag nor ground: the paper's plant, whose derivative needs only the thrust direction.
    bare: bool,
    /// The rotors feel the ground's effect (a ground and a propeller radius).
    ground_effect: bool,
    /// How many rotors, their hubs r_i (m, body), where rotor drag acts, and their spins c_i.
    count: usize,
    hubs: [DVec3; MAX_ROTORS],
    spins: PerRotor,
    /// 1/m and 1/I, so that a derivative multiplies instead of divides.
    inverse_mass: f64,
    inverse_inertia: DVec3,
    /// The motors' 1/τ spinning up and down (1/s), with lag.
    lag_rates: (f64, f64),
}

impl Plant {
    /// A plant with the given vehicle and rotor parameters, nominal rotors and no drag.
    pub fn new(params: VehicleParams, rotors: RotorParams) -> Self {
        let layout = params.layout();
        Self {
            params,
            rotors,
            drag: DragParams::default(),
            mixer: rotors.mixer(&params, [1.0; MAX_ROTORS]),
            ground: None,
            bare: !rotors.has_aero(),
            ground_effect: false,
            count: layout.count,
            hubs: layout.hubs3(),
            spins: layout.spins,
            inverse_mass: 1.0 / params.mass,
            inverse_inertia: DVec3::ONE / params.inertia,
            lag_rates: rotors.lag_rates(),
        }
    }

    /// Sets the effectiveness η_i of each rotor (1 healthy, 0 stopped): faults change the plant's mixer.
    pub fn set_effectiveness(&mut self, effectiveness: PerRotor) {
        self.mixer = self.rotors.mixer(&self.params, effectiveness);
    }

    /// This plant with airframe drag and standing on (or above) a ground of `contact`, if any.
    pub fn with_world(mut self, drag: DragParams, contact: Option<Contact>) -> Self {
        self.drag = drag;
        self.ground = contact;
        self.bare = self.drag.is_none() && self.ground.is_none() && !self.rotors.has_aero();
        self.ground_effect = self.ground.is_some() && self.rotors.radius > 0.0;
        self
    }

    /// The ground's force (N, inertial) and torque (N·m, body) on the vehicle in state `x`.
    #[inline]
    pub fn contact(&self, x: &State) -> (DVec3, DVec3) {
        match &self.ground {
            Some(g) => g.wrench(x.position, &quaternion::matrix(x.attitude), x.velocity, x.body_rate),
            None => (DVec3::ZERO, DVec3::ZERO),
        }
    }

    /// [`Plant::contact`] with the state's rotation matrix given.
    #[inline]
    fn contact_with(&self, x: &State, rotation: &DMat3) -> (DVec3, DVec3) {
        match &self.ground {
            Some(g) => g.wrench(x.position, rotation, x.velocity, x.body_rate),
            None => (DVec3::ZERO, DVec3::ZERO),
        }
    }

    /// The thrust and torques the plant produces from `input` in state `x`: with a ground and a propeller
    /// radius, the thrust is raised by the ground effect at the rotors' height (that of the centre of
    /// mass: the tilt's differences between the rotors are left out).
    #[inline(always)]
    pub fn wrench(&self, x: &State, input: &PlantInput) -> [f64; 4] {
        let mut u = match input {
            PlantInput::Wrench(u) => *u,
            PlantInput::RotorCommand(_) => {
                let b = self.params.lift_coefficient;
                self.mixer.wrench(x.rotor_speed.map(|w| self.rotors.thrust_units(w, b)))
            }
        };
        if self.ground_effect {
            u[0] *= self.rotors.ground_effect(x.position.z);
        }
        u
    }

    /// The drag force (N, inertial) on a vehicle with rotation matrix `rotation` moving at `velocity`
    /// through air moving at `wind`; exactly zero without drag coefficients.
    #[inline]
    fn drag_with(&self, rotation: &DMat3, velocity: DVec3, wind: DVec3) -> DVec3 {
        if self.drag.is_none() {
            return DVec3::ZERO;
        }
        let air = rotation.transpose() * (velocity - wind);
        let body = -(self.drag.linear * air) - self.drag.quadratic * air.abs() * air;
        *rotation * body
    }

    /// The rotors' own aerodynamics (RotorPy's): each rotor's drag, the H force −ωi K v_i, and its
    /// translational lift k_h (v_i,x² + v_i,y²) along body z while it turns, at its hub, with
    /// v_i = v_air + ω × r_i its hub's airspeed (body axes); the force (N, inertial) and its torque about
    /// the centre of mass (N·m, body). The speeds are the state's (the motors' with lag, the commanded
    /// ones without); none with the ideal wrench, whose state has none.
    #[inline]
    fn rotor_aero(&self, rotation: &DMat3, x: &State, wind: DVec3) -> (DVec3, DVec3) {
        let (k, lift) = (self.rotors.drag, self.rotors.translational_lift);
        if !self.rotors.has_aero() {
            return (DVec3::ZERO, DVec3::ZERO);
        }
        let air = rotation.transpose() * (x.velocity - wind);
        let (mut force, mut torque) = (DVec3::ZERO, DVec3::ZERO);
        for (hub, w) in self.hubs.iter().zip(x.rotor_speed).take(self.count) {
            let local = air + x.body_rate.cross(*hub);
            let mut h = -w * (k * local);
            if lift != 0.0 && w != 0.0 {
                h.z += lift * (local.x * local.x + local.y * local.y);
            }
            force += h;
            torque += hub.cross(h);
        }
        (*rotation * force, torque)
    }

    /// ẋ = f(x, u, env) of the module's equations.
    #[inline(always)]
    pub fn derivative(&self, x: &State, input: &PlantInput, env: &Environment) -> State {
        self.derivative_and_loads(x, input, env).0
    }

    /// [`Plant::derivative`] and the loads it used that a step's record shows: the drag force and the
    /// ground's force (N, inertial).
    #[inline(always)]
    pub fn derivative_and_loads(&self, x: &State, input: &PlantInput, env: &Environment) -> (State, Loads) {
        let p = &self.params;
        let q = x.attitude;
        let Forces { u, thrust_direction, drag, contact_force, other_torque } = self.forces(x, input, env);
        let force = thrust_direction * u[0] + env.force + drag + contact_force;
        let accel = force * self.inverse_mass - DVec3::Z * p.gravity;
        let mut torque_total =
            DVec3::new(u[1], u[2], u[3]) + gyroscopic_torque(p.inertia, x.body_rate) + env.torque + other_torque;
        let rotor_speed = match input {
            PlantInput::Wrench(_) => [0.0; MAX_ROTORS],
            PlantInput::RotorCommand(cmd) => {
                let (up, down) = self.lag_rates;
                // Past the rotor count both the command and the speed are zero: so is their rate.
                std::array::from_fn(|i| {
                    let gap = cmd[i] - x.rotor_speed[i];
                    gap * if gap > 0.0 { up } else { down }
                })
            }
        };
        let j = self.rotors.inertia;
        if j > 0.0 {
            // The rotors' angular momentum along body z, h = −J_r Σ c_i ωi (a rotor turning clockwise seen
            // from above, c_i = +1, spins about −z), turns with the body and its change reacts on it:
            // I ω̇ = … − ω × h e3 − ḣ e3.
            let spins = &self.spins[..self.count];
            let h = -j * spins.iter().zip(x.rotor_speed).map(|(c, w)| c * w).sum::<f64>();
            let h_rate = -j * spins.iter().zip(rotor_speed).map(|(c, w)| c * w).sum::<f64>();
            torque_total += -x.body_rate.cross(DVec3::Z * h) - DVec3::Z * h_rate;
        }
        let rate = State {
            position: x.velocity,
            velocity: accel,
            attitude: quaternion::rate(q, x.body_rate),
            body_rate: torque_total * self.inverse_inertia,
            rotor_speed,
        };
        (rate, Loads { drag, contact: contact_force })
    }
}

/// What acts on the airframe in one state: the wrench, the thrust's direction, drag (the airframe's and
/// the rotors'), contact.
struct Forces {
    u: [f64; 4],
    thrust_direction: DVec3,
    drag: DVec3,
    contact_force: DVec3,
    /// The ground's torque and the rotor drag's (N·m, body).
    other_torque: DVec3,
}

impl Plant {
    #[inline(always)]
    fn forces(&self, x: &State, input: &PlantInput, env: &Environment) -> Forces {
        let u = self.wrench(x, input);
        let q = x.attitude;
        // The paper's plant needs only the thrust direction; drag and contact rotate more, with one matrix.
        let (thrust_direction, drag, (contact_force, other_torque)) = if self.bare {
            (quaternion::body_z(q), DVec3::ZERO, (DVec3::ZERO, DVec3::ZERO))
        } else {
            let rotation = quaternion::matrix(q);
            let (rotor_force, rotor_torque) = self.rotor_aero(&rotation, x, env.wind);
            let (contact, contact_torque) = self.contact_with(x, &rotation);
            let drag = self.drag_with(&rotation, x.velocity, env.wind) + rotor_force;
            (rotation.z_axis, drag, (contact, contact_torque + rotor_torque))
        };
        Forces { u, thrust_direction, drag, contact_force, other_torque }
    }

    /// The specific force f = Rᵀ (p̈ + g e3) in the body frame (m/s²): every force but gravity over the
    /// mass, what an accelerometer measures. The thrust is along body z by construction.
    #[inline]
    pub fn specific_force(&self, x: &State, input: &PlantInput, env: &Environment) -> DVec3 {
        let f = self.forces(x, input, env);
        let other = (env.force + f.drag + f.contact_force) * self.inverse_mass;
        DVec3::Z * (f.u[0] * self.inverse_mass) + x.attitude.inverse() * other
    }
}

/// The forces on the airframe besides thrust and the injected disturbances (N, inertial).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Loads {
    pub drag: DVec3,
    pub contact: DVec3,
}

/// One RK4 step of the plant from t_k over h with `input` held: `k1` is the derivative at the start,
/// `env` the world at t_k + h/2 and t_k + h. The attitude is renormalised at the end of the step.
#[must_use]
#[inline]
pub fn integrate_step(
    plant: &Plant,
    x: &State,
    k1: &State,
    input: &PlantInput,
    (t, h): (f64, f64),
    env: [Environment; 2],
) -> State {
    let threshold = t + 0.75 * h;
    let mut next = super::integrator::rk4_from(
        t,
        h,
        x,
        k1,
        #[inline(always)]
        |ts, xs| plant.derivative(xs, input, if ts < threshold { &env[0] } else { &env[1] }),
    );
    next.attitude = next.attitude.normalize();
    next
}
