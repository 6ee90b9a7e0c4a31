//! `[controller.px4]`: the PX4 parameters the cascade reads, under PX4's own names, with PX4's defaults,
//! units and ranges as PX4 v1.15 defines them (`mc_att_control_params.c`, `mc_rate_control_params.c`,
//! the `multicopter_position_control_*_params.c` files, `imu_gyro_parameters.c`; v1.14 differs only in
//! the ranges of MPC_Z_P and MPC_THR_MIN), in one table: units where PX4's text gives them in words
//! (m/s per m is 1/s), none where it gives none; the struct, its defaults, its checks
//! and the names a QGroundControl `.params` file carries all come from it.

use serde::{Deserialize, Serialize};

use crate::support::check::{Checker, Limit, Range};

/// The parameters PX4 stores as integers (booleans here): QGC's files give them as INT32, the app as a tick
/// box.
pub const INTEGERS: [&str; 1] = ["MPC_USE_HTE"];

/// The upper bound of a parameter PX4 leaves without one.
const NO_MAX: f64 = f64::INFINITY;

macro_rules! px4_parameters {
    ($( $(#[$doc:meta])* $field:ident => $name:literal = $default:expr, [$lo:expr, $hi:expr], $unit:literal; )+) => {
        /// PX4's multicopter control parameters (`[controller.px4]`), keyed by PX4's names.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct Px4Params {
            $( $(#[$doc])* #[serde(rename = $name)] pub $field: f64, )+
        }

        impl Default for Px4Params {
            fn default() -> Self {
                Self { $( $field: $default, )+ }
            }
        }

        impl Px4Params {
            /// Every parameter: PX4's name, its default, its range and unit.
            pub const TABLE: &'static [(&'static str, f64, Range, &'static str)] =
                &[ $( ($name, $default, Range::closed($lo, $hi), $unit), )+ ];

            /// The value of the parameter PX4 calls `name`.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name {
                    $( $name => Some(self.$field), )+
                    _ => None,
                }
            }

            /// Sets the parameter PX4 calls `name`; false for a name this table does not hold.
            pub fn set(&mut self, name: &str, value: f64) -> bool {
                match name {
                    $( $name => { self.$field = value; true } )+
                    _ => false,
                }
            }

            /// Each parameter within PX4's range, under `key` (`controller.px4`).
            pub fn check(&self, c: &mut Checker, key: &str) {
                $( c.limit(&format!("{key}.{}", $name), self.$field, Limit::new(Range::closed($lo, $hi), $unit)); )+
            }
        }
    };
}

px4_parameters! {
    /// Proportional gain for horizontal position error.
    mpc_xy_p => "MPC_XY_P" = 0.95, [0.0, 2.0], "1/s";
    /// Proportional gain for vertical position error.
    mpc_z_p => "MPC_Z_P" = 1.0, [0.1, 1.5], "1/s";
    /// Proportional gain for horizontal velocity error.
    mpc_xy_vel_p_acc => "MPC_XY_VEL_P_ACC" = 1.8, [1.2, 5.0], "1/s";
    /// Integral gain for horizontal velocity error.
    mpc_xy_vel_i_acc => "MPC_XY_VEL_I_ACC" = 0.4, [0.0, 60.0], "1/s²";
    /// Differential gain for horizontal velocity error.
    mpc_xy_vel_d_acc => "MPC_XY_VEL_D_ACC" = 0.2, [0.1, 2.0], "";
    /// Proportional gain for vertical velocity error.
    mpc_z_vel_p_acc => "MPC_Z_VEL_P_ACC" = 4.0, [2.0, 15.0], "1/s";
    /// Integral gain for vertical velocity error.
    mpc_z_vel_i_acc => "MPC_Z_VEL_I_ACC" = 2.0, [0.2, 3.0], "1/s²";
    /// Differential gain for vertical velocity error.
    mpc_z_vel_d_acc => "MPC_Z_VEL_D_ACC" = 0.0, [0.0, 2.0], "";
    /// Maximum horizontal velocity.
    mpc_xy_vel_max => "MPC_XY_VEL_MAX" = 12.0, [0.0, 20.0], "m/s";
    /// Maximum ascent velocity.
    mpc_z_vel_max_up => "MPC_Z_VEL_MAX_UP" = 3.0, [0.5, 8.0], "m/s";
    /// Maximum descent velocity.
    mpc_z_vel_max_dn => "MPC_Z_VEL_MAX_DN" = 1.5, [0.5, 4.0], "m/s";
    /// Maximum tilt angle in air.
    mpc_tiltmax_air => "MPC_TILTMAX_AIR" = 45.0, [20.0, 89.0], "deg";
    /// Minimum collective thrust in climb rate controlled modes.
    mpc_thr_min => "MPC_THR_MIN" = 0.12, [0.05, 0.5], "norm";
    /// Maximum collective thrust in climb rate controlled modes.
    mpc_thr_max => "MPC_THR_MAX" = 1.0, [0.0, 1.0], "norm";
    /// Vertical thrust required to hover (used where `MPC_USE_HTE` = 0).
    mpc_thr_hover => "MPC_THR_HOVER" = 0.5, [0.1, 0.8], "norm";
    /// Hover thrust source: 1 the hover thrust estimator, 0 `MPC_THR_HOVER`.
    mpc_use_hte => "MPC_USE_HTE" = 1.0, [0.0, 1.0], "";
    /// How far the hover thrust estimator may move from `MPC_THR_HOVER`.
    hte_thr_range => "HTE_THR_RANGE" = 0.2, [0.01, 0.4], "norm";
    /// Cutoff of the low-pass on the numerical velocity derivative (the velocity loop's D term).
    mpc_veld_lp => "MPC_VELD_LP" = 5.0, [0.0, 10.0], "Hz";
    /// Horizontal thrust margin kept when the vertical saturates.
    mpc_thr_xy_marg => "MPC_THR_XY_MARG" = 0.3, [0.0, 0.5], "norm";
    /// Roll P gain.
    mc_roll_p => "MC_ROLL_P" = 6.5, [0.0, 12.0], "1/s";
    /// Pitch P gain.
    mc_pitch_p => "MC_PITCH_P" = 6.5, [0.0, 12.0], "1/s";
    /// Yaw P gain.
    mc_yaw_p => "MC_YAW_P" = 2.8, [0.0, 5.0], "1/s";
    /// Yaw weight: how much yaw is deprioritised against roll and pitch.
    mc_yaw_weight => "MC_YAW_WEIGHT" = 0.4, [0.0, 1.0], "";
    /// Maximum roll rate.
    mc_rollrate_max => "MC_ROLLRATE_MAX" = 220.0, [0.0, 1800.0], "deg/s";
    /// Maximum pitch rate.
    mc_pitchrate_max => "MC_PITCHRATE_MAX" = 220.0, [0.0, 1800.0], "deg/s";
    /// Maximum yaw rate.
    mc_yawrate_max => "MC_YAWRATE_MAX" = 200.0, [0.0, 1800.0], "deg/s";
    /// Roll rate P gain.
    mc_rollrate_p => "MC_ROLLRATE_P" = 0.15, [0.01, 0.5], "";
    /// Roll rate I gain.
    mc_rollrate_i => "MC_ROLLRATE_I" = 0.2, [0.0, NO_MAX], "";
    /// Roll rate D gain.
    mc_rollrate_d => "MC_ROLLRATE_D" = 0.003, [0.0, 0.01], "";
    /// Roll rate feed-forward.
    mc_rollrate_ff => "MC_ROLLRATE_FF" = 0.0, [0.0, NO_MAX], "";
    /// Roll rate controller gain (scales P, I and D).
    mc_rollrate_k => "MC_ROLLRATE_K" = 1.0, [0.01, 5.0], "";
    /// Roll rate integrator limit.
    mc_rr_int_lim => "MC_RR_INT_LIM" = 0.3, [0.0, NO_MAX], "";
    /// Pitch rate P gain.
    mc_pitchrate_p => "MC_PITCHRATE_P" = 0.15, [0.01, 0.6], "";
    /// Pitch rate I gain.
    mc_pitchrate_i => "MC_PITCHRATE_I" = 0.2, [0.0, NO_MAX], "";
    /// Pitch rate D gain.
    mc_pitchrate_d => "MC_PITCHRATE_D" = 0.003, [0.0, NO_MAX], "";
    /// Pitch rate feed-forward.
    mc_pitchrate_ff => "MC_PITCHRATE_FF" = 0.0, [0.0, NO_MAX], "";
    /// Pitch rate controller gain (scales P, I and D).
    mc_pitchrate_k => "MC_PITCHRATE_K" = 1.0, [0.01, 5.0], "";
    /// Pitch rate integrator limit.
    mc_pr_int_lim => "MC_PR_INT_LIM" = 0.3, [0.0, NO_MAX], "";
    /// Yaw rate P gain.
    mc_yawrate_p => "MC_YAWRATE_P" = 0.2, [0.0, 0.6], "";
    /// Yaw rate I gain.
    mc_yawrate_i => "MC_YAWRATE_I" = 0.1, [0.0, NO_MAX], "";
    /// Yaw rate D gain.
    mc_yawrate_d => "MC_YAWRATE_D" = 0.0, [0.0, NO_MAX], "";
    /// Yaw rate feed-forward.
    mc_yawrate_ff => "MC_YAWRATE_FF" = 0.0, [0.0, NO_MAX], "";
    /// Yaw rate controller gain (scales P, I and D).
    mc_yawrate_k => "MC_YAWRATE_K" = 1.0, [0.0, 5.0], "";
    /// Yaw rate integrator limit.
    mc_yr_int_lim => "MC_YR_INT_LIM" = 0.3, [0.0, NO_MAX], "";
    /// Cutoff of the gyro's low-pass (two-pole Butterworth) before the rate controller.
    imu_gyro_cutoff => "IMU_GYRO_CUTOFF" = 40.0, [0.0, 1000.0], "Hz";
    /// Cutoff of the low-pass (first order) on the angular acceleration the rate D term uses.
    imu_dgyro_cutoff => "IMU_DGYRO_CUTOFF" = 30.0, [0.0, 1000.0], "Hz";
}
