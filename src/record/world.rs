//! The recording's 3D world: the reference path, the quadrotor's mesh and pose, the disturbance-force and
//! wind arrows, the believed position, and the flown path coloured by tracking error (scales and colours:
//! `support::style`, shared with the app).

use glam::DVec3;
use rerun::{Arrows3D, LineStrips3D, Mesh3D, RecordingStream, TimeColumn, Transform3D};

use super::{RecordError, Result, paths};
use crate::scenario::Scenario;
use crate::sim::StepRecord;
use crate::support::style::{FORCE_ARROW_SCALE, PATH_ERROR_SCALE, error_color};

/// Logs the reference path, sampled at 100 Hz over the run.
pub(super) fn log_reference(rec: &RecordingStream, scenario: &Scenario) -> Result<()> {
    let n = (scenario.sim.duration * 100.0).ceil() as usize;
    let points: Vec<[f32; 3]> =
        (0..=n).map(|i| f32x3(scenario.trajectory.reference(i as f64 * 0.01).position)).collect();
    rec.log_static(
        paths::WORLD_REFERENCE,
        &LineStrips3D::new([points]).with_colors([[120, 170, 255]]).with_radii([0.008f32]),
    )
    .map_err(RecordError::rerun)
}

pub(super) fn f32x3(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// The wind as an arrow at the vehicle, at the smooth rate.
pub(super) fn log_wind(rec: &RecordingStream, prefix: &str, rows: &[&StepRecord]) -> rerun::RecordingStreamResult<()> {
    let wind = format!("{prefix}{}", paths::WORLD_WIND);
    rec.send_columns(
        wind.as_str(),
        [TimeColumn::new_duration_secs("sim_time", rows.iter().map(|r| r.t))],
        Arrows3D::from_vectors(rows.iter().map(|r| f32x3(r.wind)))
            .with_origins(rows.iter().map(|r| f32x3(r.state.position)))
            .with_colors(rows.iter().map(|_| rerun::Color::from_rgb(120, 200, 255)))
            .columns_of_unit_batches()?,
    )
}

/// The believed position as a point in the 3D view, beside the true pose, at the smooth rate.
pub(super) fn log_belief(
    rec: &RecordingStream,
    prefix: &str,
    rows: &[&StepRecord],
) -> rerun::RecordingStreamResult<()> {
    if rows.is_empty() {
        return Ok(());
    }
    let belief = format!("{prefix}{}", paths::WORLD_BELIEF);
    rec.send_columns(
        belief.as_str(),
        [TimeColumn::new_duration_secs("sim_time", rows.iter().map(|r| r.t))],
        rerun::Points3D::new(rows.iter().map(|r| f32x3(r.believed().position)))
            .with_colors(rows.iter().map(|_| rerun::Color::from_rgb(200, 120, 255)))
            .with_radii(rows.iter().map(|_| 0.04f32))
            .columns_of_unit_batches()?,
    )
}

/// The vehicle's mesh (once, arranged on the rotors of `layout`, in the first chunk) and its pose
/// and force arrow at the smooth rate, for one chunk.
pub(super) fn log_pose(
    rec: &RecordingStream,
    prefix: &str,
    sampled: &[&StepRecord],
    layout: Option<&crate::model::frame::Layout>,
) -> rerun::RecordingStreamResult<()> {
    let force = format!("{prefix}{}", paths::WORLD_FORCE);
    if let Some(layout) = layout {
        let mesh = crate::support::mesh::quadrotor().for_layout(layout);
        let (mut positions, mut normals, mut colors) = (Vec::new(), Vec::new(), Vec::new());
        for (p, n, c) in mesh.triangles() {
            positions.push(p);
            normals.push(n);
            colors.push(c);
        }
        let triangles: Vec<[u32; 3]> = (0..positions.len() as u32 / 3).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
        rec.log_static(
            format!("{prefix}{}", paths::WORLD_BODY).as_str(),
            &Mesh3D::new(positions)
                .with_vertex_normals(normals)
                .with_vertex_colors(colors)
                .with_triangle_indices(triangles),
        )?;
        rec.log_static(force.as_str(), &Arrows3D::update_fields().with_colors([[250, 200, 40]]))?;
    }
    if sampled.is_empty() {
        return Ok(());
    }
    let time = || TimeColumn::new_duration_secs("sim_time", sampled.iter().map(|r| r.t));
    rec.send_columns(
        format!("{prefix}{}", paths::WORLD_QUADROTOR).as_str(),
        [time()],
        Transform3D::new()
            .with_many_translation(sampled.iter().map(|r| f32x3(r.state.position)))
            .with_many_quaternion(sampled.iter().map(|r| {
                let q = r.state.attitude;
                rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32])
            }))
            .columns_of_unit_batches()?,
    )?;
    rec.send_columns(
        force.as_str(),
        [time()],
        Arrows3D::from_vectors(sampled.iter().map(|r| f32x3(r.force_disturbance * FORCE_ARROW_SCALE)))
            .with_origins(sampled.iter().map(|r| f32x3(r.state.position)))
            .columns_of_unit_batches()?,
    )
}

/// The flown path, in segments coloured from green (on the reference) to red (≥ PATH_ERROR_SCALE).
/// Segments of SEGMENT samples; each ends where the next begins, so the path has no gaps.
pub(super) fn log_path(
    rec: &RecordingStream,
    prefix: &str,
    path: &[([f32; 3], f64)],
) -> rerun::RecordingStreamResult<()> {
    const SEGMENT: usize = 10;
    let mut strips = Vec::new();
    let mut strip_colors = Vec::new();
    for (i, chunk) in path.chunks(SEGMENT).enumerate() {
        let mut strip: Vec<[f32; 3]> = chunk.iter().map(|p| p.0).collect();
        if let Some(next) = path.get((i + 1) * SEGMENT) {
            strip.push(next.0);
        }
        let error = chunk.iter().map(|p| p.1).fold(0.0, f64::max);
        strips.push(strip);
        strip_colors.push(error_color(error / PATH_ERROR_SCALE));
    }
    rec.log_static(
        format!("{prefix}{}", paths::WORLD_PATH).as_str(),
        &LineStrips3D::new(strips).with_colors(strip_colors).with_radii([0.012f32]),
    )
}
