//! The figures the paper reports (Table 4 and Section 4.2–4.3), for side-by-side comparison with ours.
//! These are the paper's numbers, never ours: they are only printed beside our results and used to mark
//! claims as reproduced or not.

/// Table 4, whole-run values per axis (x, y, z or φ, θ, ψ).
pub struct Table4 {
    pub position_rmse_m: [f64; 3],
    pub attitude_rmse_deg: [f64; 3],
    pub force_estimation_rmse_n: [f64; 3],
    pub force_estimation_max_error_n: [f64; 3],
    pub attitude_estimation_rmse_rad_s2: [f64; 3],
    pub attitude_estimation_max_error_rad_s2: [f64; 3],
}

/// The paper's Table 4 for SMC-IESO.
pub const TABLE4: Table4 = Table4 {
    position_rmse_m: [0.6328, 0.0824, 0.0836],
    attitude_rmse_deg: [4.1923, 3.7667, 0.1860],
    force_estimation_rmse_n: [0.0726, 0.0631, 0.0278],
    force_estimation_max_error_n: [0.1216, 0.3096, 0.1310],
    attitude_estimation_rmse_rad_s2: [0.4862, 0.5417, 0.1853],
    attitude_estimation_max_error_rad_s2: [1.6420, 1.7778, 0.7964],
};

/// Table 4's rows, the paper's values beside `m`'s: (indicator with unit, paper x/y/z, ours x/y/z). The
/// attitude-disturbance rows use the paper's truth, eq. 46; NaN where `m` has no observer.
pub fn table4_rows(m: &crate::metrics::Metrics) -> [(&'static str, [f64; 3], [f64; 3]); 6] {
    let t = &TABLE4;
    let none = [f64::NAN; 3];
    [
        ("position RMSE (m)", t.position_rmse_m, m.position_rmse_m),
        ("attitude RMSE (deg)", t.attitude_rmse_deg, m.attitude_rmse_deg),
        (
            "force-disturbance estimation RMSE (N)",
            t.force_estimation_rmse_n,
            m.force_disturbance_estimation_rmse_n.unwrap_or(none),
        ),
        (
            "force-disturbance estimation max error (N)",
            t.force_estimation_max_error_n,
            m.force_disturbance_estimation_max_error_n.unwrap_or(none),
        ),
        (
            "attitude-disturbance estimation RMSE (rad/s²)",
            t.attitude_estimation_rmse_rad_s2,
            m.attitude_disturbance_estimation_rmse_rad_s2.unwrap_or(none),
        ),
        (
            "attitude-disturbance estimation max error (rad/s²)",
            t.attitude_estimation_max_error_rad_s2,
            m.attitude_disturbance_estimation_max_error_rad_s2.unwrap_or(none),
        ),
    ]
}

/// Section 4.2: the thrust u1 stays within 10.5–13 N.
pub const THRUST_RANGE_N: [f64; 2] = [10.5, 13.0];
/// Section 4.2: gyroscopic torques reach about 0.01 N·m.
pub const GYROSCOPIC_PEAK_NM: f64 = 0.01;
/// Section 4.3 (3): disturbances are estimated and compensated within 0.1 s.
pub const ESTIMATION_TIME_S: f64 = 0.1;
/// Section 4.2: position errors converge to within ±0.1 m.
pub const POSITION_ERROR_BAND_M: f64 = 0.1;
/// Section 4.2: yaw tracking error below 0.5°, roll and pitch errors within ±5°.
pub const YAW_ERROR_MAX_DEG: f64 = 0.5;
pub const TILT_ERROR_MAX_DEG: f64 = 5.0;
/// Section 4.3 (1): position accuracy about 40 % better than PID, attitude about 20 % better.
pub const IMPROVEMENT_VS_PID: [f64; 2] = [0.40, 0.20];
