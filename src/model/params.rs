//! Physical parameters of the vehicle (the paper's Table 2) and of its rotors.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::frame::{Frame, Layout, PerRotor, RotorList, RotorPlace};
use crate::support::check::{Checker, Limit, Range};

/// Rigid-body and rotor coefficients of a quadrotor (Table 2 and its "+" frame by default).
/// Its keys are `[vehicle]`'s own (flattened there, so serde cannot deny unknown ones; the scenario's
/// template check does).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct VehicleParams {
    /// Mass m (kg).
    pub mass: f64,
    /// Principal moments of inertia (Ix, Iy, Iz) (kg·m²).
    pub inertia: DVec3,
    /// Rotor arm length l (m).
    pub arm_length: f64,
    /// Lift coefficient b (N·s²/rad²): one rotor's thrust is b ωi².
    pub lift_coefficient: f64,
    /// Drag coefficient d (N·m·s²/rad²): one rotor's reaction torque is d ωi².
    pub drag_coefficient: f64,
    /// Gravitational acceleration g (m/s²).
    pub gravity: f64,
    /// Where the rotors sit: `plus` (the paper's, on the body axes), `x` (between them), the six- and
    /// eight-rotor frames, or `custom` (the rotors of `rotor_layout`).
    pub frame: Frame,
    /// With `frame = "custom"`: each rotor's hub (x, y) (m, body frame) and spin, 4 to 8 of them.
    #[serde(skip_serializing_if = "RotorList::is_empty")]
    pub rotor_layout: RotorList<RotorPlace>,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            mass: 1.2,
            inertia: DVec3::new(0.035, 0.045, 0.055),
            arm_length: 0.25,
            lift_coefficient: 1.2e-6,
            drag_coefficient: 2.3e-8,
            gravity: 9.81,
            frame: Frame::Plus,
            rotor_layout: RotorList::default(),
        }
    }
}

impl VehicleParams {
    /// Where the rotors sit and how they turn.
    pub fn layout(&self) -> Layout {
        Layout::of(self.frame, self.arm_length, self.rotor_layout.as_slice())
    }

    /// How many rotors.
    pub fn rotor_count(&self) -> usize {
        self.layout().count
    }

    /// Rotor speed squared (rad²/s²) at which the n rotors, alike, carry the weight: m g / (n b).
    pub fn hover_speed_squared(&self) -> f64 {
        self.mass * self.gravity / (self.rotor_count() as f64 * self.lift_coefficient)
    }
}

crate::named_enum! {
    /// What the controller's thrust and torques act through (`vehicle.actuation`).
    #[derive(Default)]
    pub enum Actuation {
        /// Real rotors, the default: the allocation turns (u1..u4) into rotor speeds within
        /// [`RotorParams::min_speed`, `RotorParams::max_speed`] (desaturating what does not fit), the
        /// motors follow with their lag, and the thrust and torques are what those speeds make. What is
        /// recorded is what acted.
        #[default]
        Rotors => "rotors",
        /// The paper's idealisation: (u1..u4) act as commanded, even where they would need a rotor to spin
        /// backwards or faster than it can. No rotor speed is recorded, as no rotor made the wrench; the rotor
        /// options but the coefficient errors cannot act and are warned of.
        Wrench => "wrench",
    }
}

/// The rotors and their motors (`[vehicle.rotors]`): speed range, lag and manufacturing spread.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorParams {
    /// Lowest rotor speed ω_min (rad/s): an ESC's idle, or 0 for motors that may stop in flight.
    pub min_speed: f64,
    /// Highest rotor speed ω_max (rad/s).
    pub max_speed: f64,
    /// First-order motor time constant τ (s) spinning up, and down unless `time_constant_down` is given:
    /// τ ω̇i = ωi,cmd − ωi. Zero means the rotors take the commanded speed at once.
    pub time_constant: f64,
    /// The time constant spinning down (s), where it differs (PX4's and Gazebo's motor models have both).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_constant_down: Option<f64>,
    /// A thrust-stand fit in place of b ω²: one rotor's thrust T(ω) = c0 + c1 ω + c2 ω² (N), from
    /// `[c0, c1, c2]`, non-negative and increasing over [ω_min, ω_max]. Its reaction torque is (d/b) T(ω):
    /// `drag_coefficient / lift_coefficient` is then the moment constant (N·m per N), as Gazebo's and
    /// RotorS's motor models have it, and b itself no longer sets the thrust (the allocation works in
    /// thrust, which it cancels from).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thrust_curve: Option<[f64; 3]>,
    /// Each rotor's lift coefficient error ε_i (a fraction): b_i = b (1 + ε_i), manufacturing spread the
    /// controller's model does not know. One per rotor, or all zero.
    pub lift_error: RotorList<f64>,
    /// Each rotor's drag (reaction-torque) coefficient error δ_i: d_i = d (1 + δ_i).
    pub drag_error: RotorList<f64>,
    /// The propellers' radius R (m), for the ground effect; 0 (the default) leaves it out.
    pub radius: f64,
    /// Rotor drag (the H force of blade flapping and induced drag, RotorPy's model), per rotor and per
    /// rad/s of its speed, in body axes (k_d, k_d, k_z) (N·s/m per rad/s): rotor i at hub r_i, turning
    /// at ωi in air moving at v_i = v_air + ω × r_i past it, feels H_i = −ωi K v_i at its hub. 0 (the
    /// default) leaves it out.
    pub drag: glam::DVec3,
    /// Translational lift (RotorPy's k_h, an induced-inflow effect) (N per (m/s)²): a turning rotor whose hub
    /// meets the air at v_i = v_air + ω × r_i (body axes) lifts k_h (v_i,x² + v_i,y²) more along body z, at
    /// its hub; edgewise flow feeds it fresh air. 0 (the default) leaves it out.
    pub translational_lift: f64,
    /// Each rotor's (propeller and motor bell's) moment of inertia about its axis J_r (kg·m²): spinning
    /// rotors carry the angular momentum h = −J_r Σ c_i ωi along body z (c_i = +1 for a rotor turning
    /// clockwise seen from above, so about −z), which turns with the body, −ω × h e3, and whose change
    /// reacts on it, −ḣ e3. 0 (the default) leaves it out.
    pub inertia: f64,
}

impl Default for RotorParams {
    fn default() -> Self {
        Self {
            min_speed: 0.0,
            max_speed: 2500.0,
            time_constant: 0.0,
            time_constant_down: None,
            thrust_curve: None,
            lift_error: RotorList::new(&[0.0; 4]),
            drag_error: RotorList::new(&[0.0; 4]),
            radius: 0.0,
            drag: glam::DVec3::ZERO,
            translational_lift: 0.0,
            inertia: 0.0,
        }
    }
}

impl RotorParams {
    pub const MAX_SPEED: Limit = Limit::new(Range::positive(1e5), "rad/s");
    pub const MIN_SPEED: Limit = Limit::new(Range::closed(0.0, 1e5), "rad/s");
    pub const TIME_CONSTANT: Limit = Limit::new(Range::closed(0.0, 10.0), "s");
    pub const RADIUS: Limit = Limit::new(Range::closed(0.0, 5.0), "m");
    pub const INERTIA: Limit = Limit::new(Range::closed(0.0, 1.0), "kg·m²");
    pub const ROTOR_DRAG: Limit = Limit::new(Range::closed(0.0, 1.0), "N·s/m per rad/s");
    pub const TRANSLATIONAL_LIFT: Limit = Limit::new(Range::closed(0.0, 1.0), "N·s²/m²");
    /// A rotor's lift or drag coefficient error ε_i, δ_i (fraction): −1 would be no rotor at all.
    pub const COEFFICIENT_ERROR: Limit = Limit::new(Range { lo: -1.0, hi: 1.0, lo_open: true, hi_open: false }, "");

    /// The ranges of `vehicle.rotors.*`, ω_min below ω_max, and one coefficient error per rotor of the
    /// vehicle's `count`.
    pub fn check(&self, c: &mut Checker, key: &str, count: usize) {
        c.limit(&format!("{key}.min_speed"), self.min_speed, Self::MIN_SPEED);
        c.limit(&format!("{key}.max_speed"), self.max_speed, Self::MAX_SPEED);
        // Compared only when both are in range (an out-of-range one is its own problem).
        let in_range = Self::MIN_SPEED.range.contains(self.min_speed) && Self::MAX_SPEED.range.contains(self.max_speed);
        if in_range && self.min_speed >= self.max_speed {
            c.fail(
                &format!("{key}.min_speed"),
                format!(
                    "{key}.min_speed = {} rad/s is not below {key}.max_speed = {} rad/s: the rotors would have no \
                     speed to give",
                    self.min_speed, self.max_speed
                ),
            );
        }
        c.limit(&format!("{key}.time_constant"), self.time_constant, Self::TIME_CONSTANT);
        if let Some(down) = self.time_constant_down {
            c.limit(&format!("{key}.time_constant_down"), down, Self::TIME_CONSTANT);
            let in_range =
                Self::TIME_CONSTANT.range.contains(down) && Self::TIME_CONSTANT.range.contains(self.time_constant);
            if in_range && (down == 0.0) != (self.time_constant == 0.0) {
                c.fail(
                    &format!("{key}.time_constant_down"),
                    format!(
                        "{key}.time_constant_down = {down} s and {key}.time_constant = {} s: a motor with lag lags \
                         both ways; give both non-zero, or leave time_constant_down out",
                        self.time_constant
                    ),
                );
            }
        }
        if let Some([c0, c1, c2]) = self.thrust_curve {
            let key = format!("{key}.thrust_curve");
            let (low, high) = (self.min_speed, self.max_speed);
            let at = |w: f64| c0 + c1 * w + c2 * w * w;
            if ![c0, c1, c2].iter().all(|c| c.is_finite()) || c2 < 0.0 {
                c.fail(&key, format!("{key} = [{c0}, {c1}, {c2}]: the coefficients must be numbers, c2 ≥ 0"));
            } else if at(low) < 0.0 || c1 + 2.0 * c2 * low < 0.0 || at(high) <= at(low) {
                c.fail(
                    &key,
                    format!(
                        "{key} = [{c0}, {c1}, {c2}] is not a thrust over the rotors' speeds: T(ω) = c0 + c1 ω + c2 ω² \
                         must be ≥ 0 and increasing on [min_speed, max_speed] = [{low}, {high}] rad/s; it is {:.4} N at \
                         {low} rad/s and {:.4} N at {high} rad/s",
                        at(low),
                        at(high)
                    ),
                );
            }
        }
        c.limit(&format!("{key}.radius"), self.radius, Self::RADIUS);
        c.limit3(&format!("{key}.drag"), self.drag, Self::ROTOR_DRAG);
        c.limit(&format!("{key}.translational_lift"), self.translational_lift, Self::TRANSLATIONAL_LIFT);
        c.limit(&format!("{key}.inertia"), self.inertia, Self::INERTIA);
        for (name, list) in [("lift_error", &self.lift_error), ("drag_error", &self.drag_error)] {
            for (i, &e) in list.as_slice().iter().enumerate() {
                c.limit(&format!("{key}.{name}[{i}]"), e, Self::COEFFICIENT_ERROR);
            }
            if list.len() != count && list.as_slice().iter().any(|&e| e != 0.0) {
                c.fail(
                    &format!("{key}.{name}"),
                    format!(
                        "{key}.{name} has {} entries but the vehicle has {count} rotors: give one per rotor",
                        list.len()
                    ),
                );
            }
        }
    }

    /// True when some rotor's lift or drag coefficient differs from the nominal one.
    pub fn has_errors(&self) -> bool {
        self.lift_error.as_slice().iter().chain(self.drag_error.as_slice()).any(|&e| e != 0.0)
    }

    /// True when the motors lag (τ > 0): the rotor speeds are then states of the plant.
    #[inline]
    pub fn lag(&self) -> bool {
        self.time_constant > 0.0
    }

    /// The motors' rates 1/τ spinning up and down (1/s); only meaningful with [`RotorParams::lag`].
    #[inline]
    pub fn lag_rates(&self) -> (f64, f64) {
        let down = self.time_constant_down.unwrap_or(self.time_constant);
        (1.0 / self.time_constant, 1.0 / down)
    }

    /// True when the rotors feel the air they move through: rotor drag or translational lift.
    #[inline]
    pub fn has_aero(&self) -> bool {
        self.drag != glam::DVec3::ZERO || self.translational_lift != 0.0
    }

    /// The ground effect on the thrust of rotors whose plane is `height` above the ground (Cheeseman and
    /// Bennett 1955, from the method of images): T / T_∞ = 1 / (1 − (R / 4z)²). The formula is singular
    /// at z = R/4 and is not meant below about z = R/2, where it gives 4/3: the height is taken at least
    /// R/2. 1 without a radius.
    pub fn ground_effect(&self, height: f64) -> f64 {
        if self.radius <= 0.0 {
            return 1.0;
        }
        let ratio = self.radius / (4.0 * height.max(0.5 * self.radius));
        1.0 / (1.0 - ratio * ratio)
    }

    /// The squared speeds a rotor can hold, [ω_min², ω_max²] (rad²/s²).
    #[inline]
    pub fn speed_squared_range(&self) -> (f64, f64) {
        (self.min_speed * self.min_speed, self.max_speed * self.max_speed)
    }

    /// What the mixer multiplies by b for a rotor at ω (rad/s): ω², or T(ω)/b with a thrust curve (so
    /// that b σ is its thrust and d σ its reaction torque either way).
    #[inline(always)]
    pub fn thrust_units(&self, w: f64, b: f64) -> f64 {
        match self.thrust_curve {
            None => w * w,
            Some([c0, c1, c2]) => (c0 + c1 * w + c2 * w * w) / b,
        }
    }

    /// The rotor speed (rad/s) whose [`RotorParams::thrust_units`] are `sigma`: √σ, or the thrust curve's
    /// inverse, the root of c2 ω² + c1 ω + c0 = b σ on its increasing branch (never below zero).
    #[inline]
    pub fn speed_of(&self, sigma: f64, b: f64) -> f64 {
        match self.thrust_curve {
            None => sigma.sqrt(),
            Some([c0, c1, c2]) => {
                let thrust = b * sigma;
                let w = if c2 > 0.0 {
                    (-c1 + (c1 * c1 - 4.0 * c2 * (c0 - thrust)).max(0.0).sqrt()) / (2.0 * c2)
                } else {
                    (thrust - c0) / c1
                };
                w.max(0.0)
            }
        }
    }

    /// The thrust units the rotors can hold, [σ(ω_min), σ(ω_top)], with ω_top = `fraction` ω_max (what a
    /// battery's voltage lets the motors reach; 1 without one): the allocation's bounds.
    #[inline]
    pub fn units_range(&self, b: f64, fraction: f64) -> (f64, f64) {
        match self.thrust_curve {
            None => {
                let (lower, upper) = self.speed_squared_range();
                (lower, (upper * fraction.powi(2)).max(lower))
            }
            Some(_) => {
                let top = (self.max_speed * fraction).max(self.min_speed);
                (self.thrust_units(self.min_speed, b), self.thrust_units(top, b))
            }
        }
    }
}

impl RotorParams {
    /// The plant's mixer: `params`' rotors with these coefficient errors and the effectiveness η_i of each.
    pub fn mixer(&self, params: &VehicleParams, effectiveness: PerRotor) -> super::Mixer {
        let lift = std::array::from_fn(|i| (1.0 + self.lift_error.get(i)) * effectiveness[i]);
        super::Mixer::with_rotors(params, lift, self.drag_scales(effectiveness))
    }

    /// Each rotor's reaction-torque coefficient as a multiple of d: (1 + δ_i) η_i.
    pub fn drag_scales(&self, effectiveness: PerRotor) -> PerRotor {
        std::array::from_fn(|i| (1.0 + self.drag_error.get(i)) * effectiveness[i])
    }
}

/// Airframe drag (`[vehicle.drag]`), in body axes, on the velocity relative to the air v_a:
/// f = −linear ∘ v_a − quadratic ∘ |v_a| ∘ v_a. Zero (the paper's vehicle) by default.
///
/// `linear` is rotor (induced) drag, which blade flapping makes linear in the velocity and smaller along
/// the rotor axis: the model of Faessler, Franchi & Scaramuzza (RA-L 2018), who identify its coefficients
/// per vehicle. (0.3, 0.3, 0.1) N·s/m is our order-of-magnitude choice for a 1.2 kg quadrotor, not a value
/// taken from a paper. `quadratic` is parasitic drag, ½ ρ C_d A per axis: with ρ = 1.225 kg/m³, an
/// assumed C_d ≈ 1 and assumed areas of 0.03–0.04 m² sideways and 0.08 m² from above it is about
/// (0.02, 0.02, 0.05) N·s²/m² (the form of RotorPy's parasitic-drag model).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DragParams {
    /// Linear (rotor) drag coefficients per body axis (N·s/m).
    pub linear: DVec3,
    /// Quadratic (parasitic) drag coefficients per body axis (N·s²/m²).
    pub quadratic: DVec3,
}

impl DragParams {
    pub const LINEAR: Limit = Limit::new(Range::closed(0.0, 1e3), "N·s/m");
    pub const QUADRATIC: Limit = Limit::new(Range::closed(0.0, 1e3), "N·s²/m²");

    /// The ranges of `vehicle.drag.*`.
    pub fn check(&self, c: &mut Checker, key: &str) {
        c.limit3(&format!("{key}.linear"), self.linear, Self::LINEAR);
        c.limit3(&format!("{key}.quadratic"), self.quadratic, Self::QUADRATIC);
    }
}

impl DragParams {
    /// True when there is no drag at all (then the wind has no effect on the vehicle).
    #[inline]
    pub fn is_none(&self) -> bool {
        self.linear == DVec3::ZERO && self.quadratic == DVec3::ZERO
    }
}
