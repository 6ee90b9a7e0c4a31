//! PX4's multicopter position controller (`PositionControl` with `ControlMath`), in PX4's NED frame and its
//! normalised thrust (1 = every rotor at full thrust):
//!
//! - position P: v_sp = v_ff + K_pos (p_sp − p), the horizontal part limited to `MPC_XY_VEL_MAX` keeping the
//!   component towards the position setpoint first (`constrainXY`), the vertical one to
//!   [−`MPC_Z_VEL_MAX_UP`, `MPC_Z_VEL_MAX_DN`];
//! - velocity PID with the derivative on the measurement: a_sp = a_ff + K_P e_v + ∫ − K_D v̇;
//! - acceleration to thrust: the body z axis along (−a_x, −a_y, g) (the vertical acceleration kept out of
//!   the tilt), limited to `MPC_TILTMAX_AIR` from the vertical; the collective thrust
//!   T_z = a_z T_h/g − T_h with the hover thrust T_h, projected on that axis, at least `MPC_THR_MIN`;
//! - vertical priority with a horizontal margin: T_z is limited so that min(|T_xy|, `MPC_THR_XY_MARG`) is
//!   left for the horizontal, the horizontal thrust then to what `MPC_THR_MAX` leaves;
//! - anti-windup: the vertical integrator stops while the thrust sits on a limit, the horizontal one is
//!   tracked back by 2/K_P times the acceleration the saturation cut (Rundqwist's anti-reset windup).
//!
//! The attitude setpoint is the thrust's direction at the yaw setpoint (`bodyzToAttitude`): body x is
//! y_C × body z with y_C = (−sin ψ, cos ψ, 0), turned round when the vehicle would be upside down.

use glam::{DMat3, DQuat, DVec2, DVec3};

/// PX4's standard gravity (`CONSTANTS_ONE_G`, m/s²).
pub const ONE_G: f64 = 9.80665;

/// The limits and gains of the position controller, in PX4's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionGains {
    pub position_p: DVec3,
    pub velocity_p: DVec3,
    pub velocity_i: DVec3,
    pub velocity_d: DVec3,
    /// Horizontal, up and down speed limits (m/s).
    pub velocity_limits: (f64, f64, f64),
    /// Collective thrust limits, normalised.
    pub thrust_min: f64,
    pub thrust_max: f64,
    /// The horizontal thrust kept when the vertical takes priority, normalised.
    pub thrust_xy_margin: f64,
    /// The tilt limit (rad).
    pub tilt_max: f64,
    /// The thrust that hovers, normalised.
    pub hover_thrust: f64,
}

/// What the position controller asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionOutput {
    /// The velocity setpoint after the limits (m/s, NED).
    pub velocity_setpoint: DVec3,
    /// The acceleration setpoint (m/s², NED, gravity excluded).
    pub acceleration_setpoint: DVec3,
    /// The thrust vector, normalised (NED: up is −z).
    pub thrust: DVec3,
    /// The tilt limit bound the body z axis.
    pub tilt_limited: bool,
}

/// The position controller's state: the velocity integral.
#[derive(Clone, Debug)]
pub struct PositionControl {
    pub gains: PositionGains,
    integral: DVec3,
}

/// `v0 + v1` limited to a length `max`, keeping as much of `v0` (which has priority) as fits.
pub fn constrain_xy(v0: DVec2, v1: DVec2, max: f64) -> DVec2 {
    if (v0 + v1).length() <= max {
        v0 + v1
    } else if v0.length() >= max || (v1 - v0).length() < 0.001 {
        // The priority alone reaches the limit, or the two are the same vector.
        v0.normalize() * max
    } else if v0.length() < 0.001 {
        v1.normalize() * max
    } else {
        // |v0 + s u1| = max for the positive root s.
        let u1 = v1.normalize();
        let m = u1.dot(v0);
        let c = v0.dot(v0) - max * max;
        v0 + u1 * (-m + (m * m - c).sqrt())
    }
}

/// The unit vector `body` turned towards `world` until it is at most `max_angle` (rad) from it; whether it
/// had to be.
pub fn limit_tilt(body: DVec3, world: DVec3, max_angle: f64) -> (DVec3, bool) {
    let dot = body.dot(world);
    let angle = dot.clamp(-1.0, 1.0).acos();
    let limited = angle > max_angle;
    let angle = angle.min(max_angle);
    let mut rejection = body - dot * world;
    // The corner case of exactly parallel vectors. PX4 tests against FLT_EPSILON in single precision, where
    // acosf already reads a tilt under 3.4e-4 rad as none; in double precision that threshold would turn
    // such a tilt towards +x whatever its sign (a relay that limit-cycled a hover), so it is exactly none.
    if rejection.length_squared() == 0.0 {
        rejection.x = 1.0;
    }
    (angle.cos() * world + angle.sin() * rejection.normalize(), limited)
}

/// The attitude whose body z axis is `body_z` (NED: pointing down through the vehicle) at the heading
/// `yaw` (rad), as PX4's `bodyzToAttitude` builds it.
pub fn bodyz_to_attitude(mut body_z: DVec3, yaw: f64) -> DQuat {
    if body_z.length_squared() < f64::from(f32::EPSILON) {
        body_z.z = 1.0;
    }
    let body_z = body_z.normalize();
    let y_c = DVec3::new(-yaw.sin(), yaw.cos(), 0.0);
    let mut body_x = y_c.cross(body_z);
    // Keep the nose to the front while upside down.
    if body_z.z < 0.0 {
        body_x = -body_x;
    }
    if body_z.z.abs() < 1e-6 {
        // The thrust in the horizontal plane: the yaw is not used.
        body_x = DVec3::Z;
    }
    let body_x = body_x.normalize();
    let body_y = body_z.cross(body_x);
    DQuat::from_mat3(&DMat3::from_cols(body_x, body_y, body_z))
}

impl PositionControl {
    pub fn new(gains: PositionGains) -> Self {
        Self { gains, integral: DVec3::ZERO }
    }

    /// The velocity integral (m/s²).
    pub fn integral(&self) -> DVec3 {
        self.integral
    }

    /// One update at the position `p`, velocity `v` and its derivative `v_dot` (NED), for the setpoints
    /// and feed-forwards `p_sp`, `v_ff`, `a_ff`, over `dt` (s).
    pub fn update(
        &mut self,
        (p, v, v_dot): (DVec3, DVec3, DVec3),
        (p_sp, v_ff, a_ff): (DVec3, DVec3, DVec3),
        dt: f64,
    ) -> PositionOutput {
        let g = self.gains;
        // Position P with the velocity limits.
        let from_position = (p_sp - p) * g.position_p;
        let mut v_sp = v_ff + from_position;
        let xy = constrain_xy(from_position.truncate(), (v_sp - from_position).truncate(), g.velocity_limits.0);
        v_sp = DVec3::new(xy.x, xy.y, v_sp.z.clamp(-g.velocity_limits.1, g.velocity_limits.2));

        // Velocity PID, the integral's vertical part within ±g.
        self.integral.z = self.integral.z.clamp(-ONE_G, ONE_G);
        let mut error = v_sp - v;
        let a_sp = a_ff + error * g.velocity_p + self.integral - v_dot * g.velocity_d;

        // Acceleration to thrust.
        let (thrust, tilt_limited) = self.acceleration_to_thrust(a_sp);
        let mut thrust = thrust;
        if (thrust.z >= -g.thrust_min && error.z >= 0.0) || (thrust.z <= -g.thrust_max && error.z <= 0.0) {
            error.z = 0.0;
        }
        // Vertical priority, keeping a horizontal margin.
        let xy = thrust.truncate();
        let xy_norm = xy.length();
        let max_sq = g.thrust_max * g.thrust_max;
        let kept = xy_norm.min(g.thrust_xy_margin);
        thrust.z = thrust.z.max(-(max_sq - kept * kept).sqrt());
        let xy_max_sq = max_sq - thrust.z * thrust.z;
        let xy_max = if xy_max_sq > 0.0 { xy_max_sq.sqrt() } else { 0.0 };
        if xy_norm > xy_max {
            let limited = xy / xy_norm * xy_max;
            thrust.x = limited.x;
            thrust.y = limited.y;
        }
        // Tracking anti-windup on the horizontal.
        let produced = thrust.truncate() * (ONE_G / g.hover_thrust);
        let asked = a_sp.truncate();
        let limited = if asked.length_squared() > produced.length_squared() { produced } else { asked };
        let arw = 2.0 / g.velocity_p.x;
        let xy_error = error.truncate() - arw * (asked - limited);
        error.x = xy_error.x;
        error.y = xy_error.y;
        if error.is_finite() {
            self.integral += error * g.velocity_i * dt;
        }
        PositionOutput { velocity_setpoint: v_sp, acceleration_setpoint: a_sp, thrust, tilt_limited }
    }

    /// The thrust vector for the acceleration `a_sp` (before the thrust limits but the minimum), and whether
    /// the tilt limit bound it.
    fn acceleration_to_thrust(&self, a_sp: DVec3) -> (DVec3, bool) {
        let g = self.gains;
        let body_z = DVec3::new(-a_sp.x, -a_sp.y, ONE_G).normalize();
        let (body_z, limited) = limit_tilt(body_z, DVec3::Z, g.tilt_max);
        let thrust_z = a_sp.z * (g.hover_thrust / ONE_G) - g.hover_thrust;
        let collective = (thrust_z / body_z.z).min(-g.thrust_min);
        (body_z * collective, limited)
    }
}
