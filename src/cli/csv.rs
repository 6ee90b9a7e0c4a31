//! `--csv`: every step of a run as one CSV row, SI units (angles in rad), each column named with its unit.

use std::fmt::Write as _;
use std::io::Write as _;

use crate::sim::{StepRecord, StepSink};
use crate::support::output::Output;

/// Streams every step into an output as a CSV row, so memory stays flat in the run's length.
pub struct CsvSink {
    out: Output,
    line: String,
    error: Option<std::io::Error>,
}

impl CsvSink {
    /// Writes the header row.
    pub fn new(mut out: Output) -> Self {
        let error = writeln!(out, "{}", HEADER.join(",")).err();
        Self { out, line: String::with_capacity(1024), error }
    }

    /// Puts the file in place; a write that failed on the way is the error.
    pub fn finish(self) -> anyhow::Result<String> {
        if let Some(e) = self.error {
            anyhow::bail!("--csv {}: cannot write: {e}", self.out.shown());
        }
        self.out.commit()
    }
}

impl StepSink for CsvSink {
    fn record(&mut self, r: &StepRecord) {
        if self.error.is_some() {
            return;
        }
        self.line.clear();
        row(r, &mut self.line);
        if let Err(e) = self.out.write_all(self.line.as_bytes()) {
            self.error = Some(e);
        }
    }
}

/// The columns.
const HEADER: [&str; 66] = {
    // Every column carries its unit as a suffix, as the JSON keys do: m, m_s (m/s), rad, rad_s (rad/s),
    // rad_s2 (rad/s²), n (N), nm (N·m). Angles are in radians here; the recording shows degrees.
    [
        "t_s",
        "x_m",
        "y_m",
        "z_m",
        "vx_m_s",
        "vy_m_s",
        "vz_m_s",
        "roll_rad",
        "pitch_rad",
        "yaw_rad",
        "p_rad_s",
        "q_rad_s",
        "r_rad_s",
        "x_d_m",
        "y_d_m",
        "z_d_m",
        "roll_d_rad",
        "pitch_d_rad",
        "yaw_d_rad",
        "u1_n",
        "u2_nm",
        "u3_nm",
        "u4_nm",
        "w1_rad_s",
        "w2_rad_s",
        "w3_rad_s",
        "w4_rad_s",
        "dfx_n",
        "dfy_n",
        "dfz_n",
        "dfx_total_n",
        "dfy_total_n",
        "dfz_total_n",
        "dfx_hat_n",
        "dfy_hat_n",
        "dfz_hat_n",
        "dfx_comp_n",
        "dfy_comp_n",
        "dfz_comp_n",
        "dtx_nm",
        "dty_nm",
        "dtz_nm",
        "D_roll_rad_s2",
        "D_pitch_rad_s2",
        "D_yaw_rad_s2",
        "D_roll_hat_rad_s2",
        "D_pitch_hat_rad_s2",
        "D_yaw_hat_rad_s2",
        "s_x_m_s",
        "s_y_m_s",
        "s_z_m_s",
        "s_roll_rad_s",
        "s_pitch_rad_s",
        "s_yaw_rad_s",
        // The belief the controller flew on (the truth with the ideal estimator).
        "x_hat_m",
        "y_hat_m",
        "z_hat_m",
        "vx_hat_m_s",
        "vy_hat_m_s",
        "vz_hat_m_s",
        "roll_hat_rad",
        "pitch_hat_rad",
        "yaw_hat_rad",
        "p_hat_rad_s",
        "q_hat_rad_s",
        "r_hat_rad_s",
    ]
};

/// One row of the CSV, newline included, appended to `line` (written value by value: no allocation per
/// step).
fn row(r: &StepRecord, line: &mut String) {
    let pos = r.control.position_estimate.unwrap_or_default();
    let att = r.control.attitude_estimate.unwrap_or_default();
    let c = &r.control;
    let mut columns = 0;
    let mut put = |values: &[f64]| {
        for v in values {
            if columns > 0 {
                line.push(',');
            }
            let _ = write!(line, "{v}");
            columns += 1;
        }
    };
    put(&[r.t]);
    for v in
        [r.state.position, r.state.velocity, r.attitude, r.state.body_rate, r.reference.position, c.attitude_desired]
    {
        put(&v.to_array());
    }
    put(&c.u);
    put(&r.rotor_speed);
    for v in [
        r.force_disturbance,
        r.force_disturbance_total,
        pos.disturbance,
        pos.compensated_disturbance,
        r.torque_disturbance,
        r.attitude_disturbance,
        att.disturbance,
        c.position_surface,
        c.attitude_surface,
    ] {
        put(&v.to_array());
    }
    let b = r.believed();
    for v in [b.position, b.velocity, b.attitude, b.body_rate] {
        put(&v.to_array());
    }
    debug_assert_eq!(columns, HEADER.len());
    line.push('\n');
}
