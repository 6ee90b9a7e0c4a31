//! `--csv`: every step of a run as one CSV row, SI units (angles in rad).

use std::fmt::Write;

use crate::sim::Trace;

/// The CSV text of a trace: a header row, then one row per kept step.
pub fn trace_csv(trace: &Trace) -> String {
    let header = [
        "t",
        "x",
        "y",
        "z",
        "vx",
        "vy",
        "vz",
        "roll",
        "pitch",
        "yaw",
        "p",
        "q",
        "r",
        "x_d",
        "y_d",
        "z_d",
        "roll_d",
        "pitch_d",
        "yaw_d",
        "u1",
        "u2",
        "u3",
        "u4",
        "w1",
        "w2",
        "w3",
        "w4",
        "dfx",
        "dfy",
        "dfz",
        "dfx_hat",
        "dfy_hat",
        "dfz_hat",
        "dfx_comp",
        "dfy_comp",
        "dfz_comp",
        "dtx",
        "dty",
        "dtz",
        "D_roll",
        "D_pitch",
        "D_yaw",
        "D_roll_hat",
        "D_pitch_hat",
        "D_yaw_hat",
        "s_x",
        "s_y",
        "s_z",
        "s_roll",
        "s_pitch",
        "s_yaw",
    ];
    let mut out = header.join(",");
    out.push('\n');
    for r in &trace.records {
        let pos = r.control.position_estimate.unwrap_or_default();
        let att = r.control.attitude_estimate.unwrap_or_default();
        let c = &r.control;
        let mut values = vec![r.t];
        for v in [
            r.state.position,
            r.state.velocity,
            r.state.attitude,
            r.state.body_rate,
            r.reference.position,
            c.attitude_desired,
        ] {
            values.extend(v.to_array());
        }
        values.extend(c.u);
        values.extend(r.rotor_speed);
        for v in [
            r.force_disturbance,
            pos.disturbance,
            pos.compensated_disturbance,
            r.torque_disturbance,
            r.attitude_disturbance,
            att.disturbance,
            c.position_surface,
            c.attitude_surface,
        ] {
            values.extend(v.to_array());
        }
        let mut line = String::with_capacity(values.len() * 12);
        for (i, v) in values.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            let _ = write!(line, "{v}");
        }
        out.push_str(&line);
        out.push('\n');
    }
    out
}
