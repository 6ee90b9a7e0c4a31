//! `px4`: PX4's multicopter cascade, written from PX4-Autopilot's `PositionControl`, `AttitudeControl`,
//! `RateControl` and the control allocator's normalisation, with PX4's parameters under PX4's names
//! (`[controller.px4]`, [`params`]).
//!
//! position P → velocity PID → acceleration and thrust (tilt limit, hover thrust, vertical priority) →
//! attitude setpoint → quaternion attitude P with its yaw weight → rate PID (D on the measured rate, FF,
//! integrator limits) → normalised thrust and torques → the vehicle's rotors.
//!
//! PX4 works in NED (z down) with FRD body axes; quadsim in z up with FLU body axes. Both are right-handed
//! and differ by a half turn about x, C = diag(1, −1, −1): positions and velocities map by C, the attitude
//! by C R C (the quaternion (w, x, −y, −z)), body rates and torques by C, the yaw by −ψ. The three
//! controllers below run in PX4's frames, as PX4's own tests state their cases.
//!
//! **Normalised units.** PX4 commands a collective thrust in [0, 1] (1: every rotor at full thrust) and
//! torques in [−1, 1]; its allocator scales the pseudo-inverse B⁺ of the rotors' effectiveness (per unit of
//! rotor thrust) so that a unit roll or pitch torque asks each rotor, on the root mean square, for √(2/n)…
//! precisely: roll and pitch columns by s_rp = √(max(|B⁺_roll|², |B⁺_pitch|²)/(n/2)), yaw by the largest
//! entry of its column, thrust by the mean |B⁺_thrust| entry. With each rotor's thrust linear in its
//! command up to T_max (PX4's `THR_MDL_FAC` fitted), a normalised command c then makes thrust
//! c_T T_max/s_T and torques c_τ T_max/s_τ, axis by axis (B B⁺ = I): that map, computed from the vehicle's
//! layout and its rotors' T_max at `max_speed`, turns PX4's outputs into quadsim's thrust and torques,
//! which the vehicle's own allocation then gives to its rotors (one allocation: quadsim's desaturation, yaw
//! given up first, stands in for PX4's).
//!
//! **What is and is not PX4's here.** All three loops run every control period (PX4 runs the position loop
//! slower, at its estimator's rate). The hover thrust is what PX4's hover thrust estimator converges to,
//! m̂ ĝ / (n T_max) within `HTE_THR_RANGE` of `MPC_THR_HOVER` (its bounds), with `MPC_USE_HTE` = 1 (its
//! default), else `MPC_THR_HOVER`; the vertical integrator takes up the rest. The gyro filter
//! (`IMU_GYRO_CUTOFF`), the D terms' derivatives (`IMU_DGYRO_CUTOFF`, `MPC_VELD_LP`) are PX4's, run at the
//! control rate (PX4 filters the gyro at its own, faster, rate).
//! The allocation's saturation stops the rate integrators in both directions on every axis (PX4 knows the
//! axis and the sign). In an attitude test the attitude setpoint is the test's roll and pitch at the
//! reference yaw and the thrust the hover thrust over the tilt's cosine, as the other controllers do.

pub mod attitude;
pub mod params;
pub mod position;
pub mod qgc;
pub mod rate;

use glam::{DMat3, DQuat, DVec3};

use self::attitude::AttitudeControl;
use self::position::{PositionControl, PositionGains, bodyz_to_attitude};
use self::rate::{AlphaFilter, LowPass2p, RateControl, RateGains};
use super::{ControlOutput, Controller, ControllerKind, ControllerParams};
use crate::model::euler::{EulerTrig, EulerView};
use crate::model::{RotorParams, VehicleParams};
use crate::sim::measurement::Measurement;
use crate::world::trajectory::Reference;

pub use self::params::Px4Params;

/// quadsim's z-up, FLU vector in PX4's NED, FRD axes (and back: the map is its own inverse).
#[inline]
pub fn ned(v: DVec3) -> DVec3 {
    DVec3::new(v.x, -v.y, -v.z)
}

/// An attitude between the conventions (C R C), as a quaternion: (w, x, −y, −z).
#[inline]
pub fn ned_attitude(q: DQuat) -> DQuat {
    DQuat::from_xyzw(q.x, -q.y, -q.z, q.w)
}

/// What one unit of PX4's normalised thrust and torques is on a vehicle: N, and N·m per axis (FLU).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normalisation {
    pub thrust: f64,
    pub torque: DVec3,
}

impl Normalisation {
    /// The normalisation of PX4's allocator for the rotors of `model` (their layout, b and d) each giving
    /// at most `rotor_thrust_max` (N).
    pub fn of(model: &VehicleParams, rotor_thrust_max: f64) -> Self {
        // The vehicle's own allocation B⁺ (per squared speed); per unit of rotor thrust it is b B⁺. Column j
        // is what a unit of u_j asks of each rotor.
        let mixer = crate::model::rotor::Mixer::new(model);
        let (n, b) = (mixer.count(), model.lift_coefficient);
        let column = |j: usize| {
            let mut u = [0.0; 4];
            u[j] = 1.0;
            mixer.speed_squared(u)[..n].iter().map(|s| b * s).collect::<Vec<f64>>()
        };
        let norm_sq = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
        let (thrust, roll, pitch, yaw) = (column(0), column(1), column(2), column(3));
        let s_rp = (norm_sq(&roll).max(norm_sq(&pitch)) / (n as f64 / 2.0)).sqrt();
        let s_yaw = yaw.iter().copied().fold(f64::MIN, f64::max);
        let s_thrust = thrust.iter().map(|x| x.abs()).sum::<f64>() / n as f64;
        Self {
            thrust: rotor_thrust_max / s_thrust,
            torque: DVec3::new(rotor_thrust_max / s_rp, rotor_thrust_max / s_rp, rotor_thrust_max / s_yaw),
        }
    }
}

/// The thrust each rotor of `rotors` gives at its `max_speed` on a vehicle of lift coefficient b (N).
pub fn rotor_thrust_max(model: &VehicleParams, rotors: &RotorParams) -> f64 {
    model.lift_coefficient * rotors.thrust_units(rotors.max_speed, model.lift_coefficient)
}

/// The hover thrust the position loop uses (normalised): with `MPC_USE_HTE` what PX4's hover thrust
/// estimator converges to, the thrust that holds the weight, within `HTE_THR_RANGE` of `MPC_THR_HOVER` (its
/// own bounds); without it, `MPC_THR_HOVER` as given.
pub fn hover_thrust(p: &Px4Params, model: &VehicleParams, normalisation: &Normalisation) -> f64 {
    if p.mpc_use_hte >= 0.5 {
        let (lo, hi) = (p.mpc_thr_hover - p.hte_thr_range, p.mpc_thr_hover + p.hte_thr_range);
        (model.mass * model.gravity / normalisation.thrust).clamp(lo.max(0.05), hi.min(0.95))
    } else {
        p.mpc_thr_hover
    }
}

/// What PX4's parameters make of one vehicle at one control period: the gains and limits each loop
/// runs with (`MC_*RATE_K` times P, I and D; the rate limits in rad/s; the tilt limit in rad), the filters,
/// the hover thrust and the normalised units. `Px4` flies it; the loop model linearises the same one.
#[derive(Clone, Copy, Debug)]
pub struct Tuning {
    pub normalisation: Normalisation,
    pub position: PositionGains,
    pub rate: RateGains,
    /// MC_ROLL_P, MC_PITCH_P, MC_YAW_P (1/s), MC_YAW_WEIGHT, and the rate limits (rad/s).
    pub attitude_gain: DVec3,
    pub yaw_weight: f64,
    pub rate_limit: DVec3,
    /// The gyro's low-pass (`IMU_GYRO_CUTOFF`) and the D term's (`IMU_DGYRO_CUTOFF`).
    pub gyro_filter: LowPass2p,
    pub angular_accel_filter: AlphaFilter,
    /// `MPC_VELD_LP`'s first-order coefficient on the velocity's backward difference (PX4's
    /// `BlockLowPass`: b = 2π f_c h, a = b/(1 + b)).
    pub velocity_alpha: f64,
}

impl Tuning {
    /// The tuning of `p` on `model` with the rotors `rotors`, run every `h` seconds.
    pub fn of(p: &Px4Params, model: &VehicleParams, rotors: &RotorParams, h: f64) -> Self {
        let normalisation = Normalisation::of(model, rotor_thrust_max(model, rotors));
        let position = PositionGains {
            position_p: DVec3::new(p.mpc_xy_p, p.mpc_xy_p, p.mpc_z_p),
            velocity_p: DVec3::new(p.mpc_xy_vel_p_acc, p.mpc_xy_vel_p_acc, p.mpc_z_vel_p_acc),
            velocity_i: DVec3::new(p.mpc_xy_vel_i_acc, p.mpc_xy_vel_i_acc, p.mpc_z_vel_i_acc),
            velocity_d: DVec3::new(p.mpc_xy_vel_d_acc, p.mpc_xy_vel_d_acc, p.mpc_z_vel_d_acc),
            velocity_limits: (p.mpc_xy_vel_max, p.mpc_z_vel_max_up, p.mpc_z_vel_max_dn),
            thrust_min: p.mpc_thr_min,
            thrust_max: p.mpc_thr_max,
            thrust_xy_margin: p.mpc_thr_xy_marg,
            tilt_max: p.mpc_tiltmax_air.to_radians(),
            hover_thrust: hover_thrust(p, model, &normalisation),
        };
        let k = DVec3::new(p.mc_rollrate_k, p.mc_pitchrate_k, p.mc_yawrate_k);
        let rate = RateGains {
            p: k * DVec3::new(p.mc_rollrate_p, p.mc_pitchrate_p, p.mc_yawrate_p),
            i: k * DVec3::new(p.mc_rollrate_i, p.mc_pitchrate_i, p.mc_yawrate_i),
            d: k * DVec3::new(p.mc_rollrate_d, p.mc_pitchrate_d, p.mc_yawrate_d),
            ff: DVec3::new(p.mc_rollrate_ff, p.mc_pitchrate_ff, p.mc_yawrate_ff),
            integrator_limit: DVec3::new(p.mc_rr_int_lim, p.mc_pr_int_lim, p.mc_yr_int_lim),
        };
        let b = std::f64::consts::TAU * p.mpc_veld_lp * h;
        Self {
            normalisation,
            position,
            rate,
            attitude_gain: DVec3::new(p.mc_roll_p, p.mc_pitch_p, p.mc_yaw_p),
            yaw_weight: p.mc_yaw_weight,
            rate_limit: DVec3::new(p.mc_rollrate_max, p.mc_pitchrate_max, p.mc_yawrate_max) * std::f64::consts::PI
                / 180.0,
            gyro_filter: LowPass2p::new(1.0 / h, p.imu_gyro_cutoff),
            angular_accel_filter: AlphaFilter::new(h, p.imu_dgyro_cutoff),
            velocity_alpha: if p.mpc_veld_lp > 0.0 { b / (1.0 + b) } else { 1.0 },
        }
    }
}

/// PX4's cascade.
#[derive(Clone, Debug)]
pub struct Px4 {
    h: f64,
    normalisation: Normalisation,
    position: PositionControl,
    attitude: AttitudeControl,
    rate: RateControl,
    /// The last filtered body rate and measured velocity (PX4 frames), for their derivatives.
    last_rate: Option<DVec3>,
    last_velocity: Option<DVec3>,
    gyro_filter: LowPass2p,
    angular_accel_filter: AlphaFilter,
    /// v̇ through `MPC_VELD_LP` (PX4's `BlockDerivative`): its coefficient and state.
    velocity_alpha: f64,
    velocity_dot: DVec3,
    /// The allocation could not give the last command.
    saturated: bool,
}

impl Px4 {
    /// PX4's cascade with `params.px4`, believing the vehicle is `model`, its rotors `rotors`, run every
    /// `control_dt` seconds.
    pub fn new(params: &ControllerParams, model: &VehicleParams, rotors: &RotorParams, control_dt: f64) -> Self {
        let t = Tuning::of(&params.px4, model, rotors, control_dt);
        Self {
            h: control_dt,
            normalisation: t.normalisation,
            position: PositionControl::new(t.position),
            attitude: AttitudeControl::new(t.attitude_gain, t.yaw_weight, t.rate_limit),
            rate: RateControl::new(t.rate),
            last_rate: None,
            last_velocity: None,
            gyro_filter: t.gyro_filter,
            angular_accel_filter: t.angular_accel_filter,
            velocity_alpha: t.velocity_alpha,
            velocity_dot: DVec3::ZERO,
            saturated: false,
        }
    }
}

impl Controller for Px4 {
    fn kind(&self) -> Option<ControllerKind> {
        Some(ControllerKind::Px4)
    }

    fn command_into(&mut self, x: &Measurement, r: &Reference, out: &mut ControlOutput) {
        let body = x.trig().rotation_columns();
        let q = DQuat::from_mat3(&DMat3::from_cols(body[0], body[1], body[2]));
        let q_ned = ned_attitude(q);
        let velocity = ned(x.velocity());
        // The gyro through IMU_GYRO_CUTOFF, started at rest on the first sample.
        let gyro = ned(x.body_rate());
        if self.last_rate.is_none() {
            self.gyro_filter.reset(gyro);
        }
        let rate = self.gyro_filter.apply(gyro);

        // The numerical derivatives: v̇ through MPC_VELD_LP, ω̇ through IMU_DGYRO_CUTOFF.
        if let Some(last) = self.last_velocity {
            let raw = (velocity - last) / self.h;
            self.velocity_dot += self.velocity_alpha * (raw - self.velocity_dot);
        }
        self.last_velocity = Some(velocity);
        let angular_accel = match self.last_rate {
            Some(last) => self.angular_accel_filter.update((rate - last) / self.h),
            None => DVec3::ZERO,
        };
        self.last_rate = Some(rate);

        let (q_d, thrust, acceleration, tilt_limited) = match r.tilt {
            Some(tilt) => {
                let level = EulerTrig::new(DVec3::new(tilt.x, tilt.y, r.yaw)).rotation_columns();
                let q_d = ned_attitude(DQuat::from_mat3(&DMat3::from_cols(level[0], level[1], level[2])));
                let up = body[2].z;
                let g = &self.position.gains;
                let thrust = if up > 0.0 { g.hover_thrust / up.max(g.tilt_max.cos()) } else { 0.0 };
                (q_d, thrust, DVec3::ZERO, false)
            }
            None => {
                let state = (ned(x.position()), velocity, self.velocity_dot);
                let setpoint = (ned(r.position), ned(r.velocity), ned(r.acceleration));
                let o = self.position.update(state, setpoint, self.h);
                let q_d = bodyz_to_attitude(-o.thrust, -r.yaw);
                (q_d, o.thrust.length(), o.acceleration_setpoint, o.tilt_limited)
            }
        };
        self.attitude.set_setpoint(q_d, -r.yaw_rate);
        let rate_sp = self.attitude.update(q_ned);
        // quadsim's allocation says only that it saturated: the integrators hold both ways.
        self.rate.set_saturation([self.saturated; 3], [self.saturated; 3]);
        let torque_n = self.rate.update(rate, rate_sp, angular_accel, self.h, false);
        let torque = ned(torque_n) * self.normalisation.torque;
        *out = ControlOutput {
            u: [thrust * self.normalisation.thrust, torque.x, torque.y, torque.z],
            virtual_control: ned(acceleration),
            attitude_desired: EulerView::of(ned_attitude(q_d)).angles,
            tilt_limited,
            ..ControlOutput::default()
        };
    }

    fn observe(&mut self, _h: f64, _measured: &Measurement, _applied: [f64; 4], clamped: bool) {
        self.saturated = clamped;
    }
}
