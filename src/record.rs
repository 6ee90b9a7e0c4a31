//! Rerun recordings of runs: the only module that speaks Rerun.
//!
//! One `.rrd` holds the 3D world (reference, flown path coloured by tracking error, the quadrotor's pose
//! and mesh, the disturbance force arrow), the time series of the paper's Figures 3–10 on the timeline
//! `sim_time` (s), the effective scenario (TOML), the metrics and the quadsim version, and a blueprint that
//! lays the views out like the paper's figures. Time series are written with the columnar API. The file is
//! written under a temporary name and renamed once its footer is on disk, so the path asked for never holds
//! a half-written recording.

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3, EulerRot};
use rerun::blueprint::{
    Blueprint, Horizontal, Spatial3DView, Tabs, TextDocumentView, TimePanel, TimeSeriesView,
    Vertical,
};
use rerun::{
    Arrows3D, LineStrips3D, Mesh3D, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines,
    TextDocument, TextLog, TimeColumn, Transform3D,
};

use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::{StepRecord, Trace};

/// Entity paths relative to a run's prefix (empty for a single run, `"<controller>/"` in a comparison).
pub mod paths {
    pub const POSITION_ACTUAL: &str = "position/actual";
    pub const POSITION_DESIRED: &str = "position/desired";
    pub const POSITION_ERROR: &str = "position/error";
    pub const ATTITUDE_ACTUAL: &str = "attitude/actual";
    pub const ATTITUDE_DESIRED: &str = "attitude/desired";
    pub const ATTITUDE_ERROR: &str = "attitude/error";
    pub const FORCE_TRUE: &str = "disturbance/force/true";
    pub const FORCE_ESTIMATED: &str = "disturbance/force/estimated";
    pub const FORCE_COMPENSATED: &str = "disturbance/force/compensated";
    pub const ATTITUDE_DISTURBANCE_TRUE: &str = "disturbance/attitude/true";
    pub const ATTITUDE_DISTURBANCE_KINEMATIC: &str = "disturbance/attitude/kinematic";
    pub const ATTITUDE_DISTURBANCE_ESTIMATED: &str = "disturbance/attitude/estimated";
    pub const ESTIMATED_POSITION: &str = "estimation/position";
    pub const ESTIMATED_ATTITUDE: &str = "estimation/attitude";
    pub const THRUST: &str = "control/thrust";
    pub const TORQUE: &str = "control/torque";
    pub const ROTOR_SPEED: &str = "rotors/speed";
    pub const GYROSCOPIC_TORQUE: &str = "gyroscopic/torque";
    pub const POSITION_SURFACE: &str = "sliding/position";
    pub const ATTITUDE_SURFACE: &str = "sliding/attitude";
    pub const EVENTS: &str = "events";
    pub const METRICS: &str = "metrics";
    pub const WORLD_REFERENCE: &str = "world/reference";
    pub const WORLD_PATH: &str = "world/flown_path";
    pub const WORLD_QUADROTOR: &str = "world/quadrotor";
    pub const WORLD_BODY: &str = "world/quadrotor/body";
    pub const WORLD_FORCE: &str = "world/disturbance_force";
    /// Shared by every run of a recording.
    pub const SCENARIO: &str = "scenario";
}

/// Steps between two samples of the 3D pose and force arrow (the time series keep every step).
pub const WORLD_DECIMATION: usize = 10;
/// Scale of the disturbance-force arrow (m per N).
pub const FORCE_ARROW_SCALE: f64 = 1.0;
/// Tracking error (m) at which the flown path is drawn fully red.
pub const PATH_ERROR_SCALE: f64 = 0.25;

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The output location is not writable.
    #[error("cannot write the recording {path}: {message}")]
    Output { path: PathBuf, message: String },
    /// Rerun refused data.
    #[error("rerun: {0}")]
    Rerun(String),
}

impl RecordError {
    fn rerun(e: impl std::fmt::Display) -> Self {
        Self::Rerun(e.to_string())
    }
}

type Result<T> = std::result::Result<T, RecordError>;

/// One run to put into a recording.
pub struct RunLog<'a> {
    /// The controller's name; also the entity prefix in a comparison.
    pub label: &'a str,
    pub trace: &'a Trace,
    pub metrics: &'a Metrics,
}

/// A recording being written.
pub struct Recorder {
    rec: RecordingStream,
    temp: PathBuf,
    target: PathBuf,
    prefixed: bool,
}

impl Recorder {
    /// Starts a recording at `target` for runs labelled `labels` (prefixed entity paths when there are
    /// several). Fails before anything is simulated when the location is not writable.
    pub fn create(target: &Path, scenario: &Scenario, labels: &[&str]) -> Result<Self> {
        let temp = partial_path(target);
        std::fs::File::create(&temp).map_err(|e| RecordError::Output {
            path: target.to_path_buf(),
            message: e.to_string(),
        })?;
        let prefixed = labels.len() > 1;
        let toml = scenario.to_toml();
        let rec = RecordingStreamBuilder::new("quadsim")
            .recording_id(format!(
                "quadsim-{}-{:016x}",
                labels.join("-"),
                fnv1a(toml.as_bytes())
            ))
            .send_properties(true)
            .recording_name(format!("quadsim {}", labels.join(" vs ")))
            .recording_started(0i64)
            .enabled(true)
            .with_blueprint(blueprint(labels, prefixed))
            .save(&temp)
            .map_err(|e| RecordError::Output {
                path: target.to_path_buf(),
                message: e.to_string(),
            })?;
        rec.send_property(
            "quadsim",
            &rerun::AnyValues::default()
                .with_component::<rerun::components::Text>("version", [env!("CARGO_PKG_VERSION")])
                .with_component::<rerun::components::Text>("controllers", [labels.join(",")])
                .with_component::<rerun::components::Text>(
                    "description",
                    [scenario.description.as_str()],
                ),
        )
        .map_err(RecordError::rerun)?;
        rec.log_static(
            paths::SCENARIO,
            &TextDocument::new(toml).with_media_type(rerun::MediaType::plain_text()),
        )
        .map_err(RecordError::rerun)?;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(RecordError::rerun)?;
        log_reference(&rec, scenario)?;
        Ok(Self {
            rec,
            temp,
            target: target.to_path_buf(),
            prefixed,
        })
    }

    /// Writes one run.
    pub fn log_run(&self, run: &RunLog) -> Result<()> {
        let prefix = if self.prefixed {
            format!("{}/", run.label)
        } else {
            String::new()
        };
        log_run(&self.rec, &prefix, run)
    }

    /// Writes the footer and moves the file to the path asked for.
    pub fn finish(self) -> Result<PathBuf> {
        self.rec.flush_blocking().map_err(RecordError::rerun)?;
        self.rec.disconnect();
        drop(self.rec);
        std::fs::rename(&self.temp, &self.target).map_err(|e| RecordError::Output {
            path: self.target.clone(),
            message: e.to_string(),
        })?;
        Ok(self.target)
    }
}

/// The hidden name a file is written under before it is renamed to `target`.
pub fn partial_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    target.with_file_name(format!(".{name}.partial"))
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

const XYZ: [[u8; 3]; 3] = [[230, 70, 60], [70, 180, 70], [60, 110, 230]];
const XYZ_LIGHT: [[u8; 3]; 3] = [[245, 160, 150], [160, 220, 160], [150, 180, 245]];
const XYZ_DARK: [[u8; 3]; 3] = [[140, 30, 25], [30, 100, 30], [25, 50, 140]];

/// Logs the reference path, sampled at 100 Hz over the run.
fn log_reference(rec: &RecordingStream, scenario: &Scenario) -> Result<()> {
    let n = (scenario.sim.duration * 100.0).ceil() as usize;
    let points: Vec<[f32; 3]> = (0..=n)
        .map(|i| f32x3(scenario.trajectory.reference(i as f64 * 0.01).position))
        .collect();
    rec.log_static(
        paths::WORLD_REFERENCE,
        &LineStrips3D::new([points])
            .with_colors([[120, 170, 255]])
            .with_radii([0.008f32]),
    )
    .map_err(RecordError::rerun)
}

fn f32x3(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn log_run(rec: &RecordingStream, prefix: &str, run: &RunLog) -> Result<()> {
    let records = &run.trace.records;
    let times: Vec<f64> = records.iter().map(|r| r.t).collect();
    let time = || TimeColumn::new_duration_secs("sim_time", times.iter().copied());
    let label = if prefix.is_empty() {
        String::new()
    } else {
        format!("{} ", run.label)
    };
    let series3 =
        |path: &str, names: [&str; 3], colors: [[u8; 3]; 3], f: &dyn Fn(&StepRecord) -> DVec3| {
            let entity = format!("{prefix}{path}");
            let flat: Vec<f64> = records.iter().flat_map(|r| f(r).to_array()).collect();
            rec.log_static(
                entity.as_str(),
                &SeriesLines::new()
                    .with_names(names.map(|n| format!("{label}{n}")))
                    .with_colors(colors),
            )?;
            rec.send_columns(
                entity.as_str(),
                [time()],
                Scalars::new(flat).columns(std::iter::repeat_n(3usize, records.len()))?,
            )
        };
    let deg = 180.0 / std::f64::consts::PI;
    let xyz = ["x", "y", "z"];
    let euler = ["φ", "θ", "ψ"];
    (|| -> rerun::RecordingStreamResult<()> {
        series3(paths::POSITION_ACTUAL, xyz, XYZ, &|r| r.state.position)?;
        series3(
            paths::POSITION_DESIRED,
            xyz.map(|a| {
                if a == "x" {
                    "x_d"
                } else if a == "y" {
                    "y_d"
                } else {
                    "z_d"
                }
            }),
            XYZ_LIGHT,
            &|r| r.reference.position,
        )?;
        series3(paths::POSITION_ERROR, xyz, XYZ, &|r| {
            r.state.position - r.reference.position
        })?;
        series3(paths::ATTITUDE_ACTUAL, euler, XYZ, &|r| {
            r.state.attitude * deg
        })?;
        series3(
            paths::ATTITUDE_DESIRED,
            ["φ_d", "θ_d", "ψ_d"],
            XYZ_LIGHT,
            &|r| r.control.attitude_desired * deg,
        )?;
        series3(paths::ATTITUDE_ERROR, euler, XYZ, &|r| {
            let mut e = r.state.attitude - r.control.attitude_desired;
            e.z = (e.z + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            e * deg
        })?;
        series3(
            paths::FORCE_TRUE,
            ["d_fx", "d_fy", "d_fz"],
            XYZ_LIGHT,
            &|r| r.force_disturbance,
        )?;
        series3(
            paths::ATTITUDE_DISTURBANCE_TRUE,
            ["D_φ (eq. 46)", "D_θ (eq. 46)", "D_ψ (eq. 46)"],
            XYZ_LIGHT,
            &|r| r.attitude_disturbance,
        )?;
        series3(
            paths::ATTITUDE_DISTURBANCE_KINEMATIC,
            ["η̈_φ − u/I", "η̈_θ − u/I", "η̈_ψ − u/I"],
            XYZ_DARK,
            &|r| r.attitude_disturbance_kinematic,
        )?;
        if records
            .first()
            .is_some_and(|r| r.control.position_estimate.is_some())
        {
            let pos = |r: &StepRecord| r.control.position_estimate.unwrap_or_default();
            series3(
                paths::FORCE_ESTIMATED,
                ["d̂x", "d̂y", "d̂z"],
                XYZ,
                &|r| pos(r).disturbance,
            )?;
            series3(
                paths::FORCE_COMPENSATED,
                ["d̂x + k m e_o", "d̂y + k m e_o", "d̂z + k m e_o"],
                XYZ_DARK,
                &|r| pos(r).compensated_disturbance,
            )?;
            series3(
                paths::ESTIMATED_POSITION,
                ["x̂", "ŷ", "ẑ"],
                XYZ_DARK,
                &|r| pos(r).value,
            )?;
        }
        if records
            .first()
            .is_some_and(|r| r.control.attitude_estimate.is_some())
        {
            let att = |r: &StepRecord| r.control.attitude_estimate.unwrap_or_default();
            series3(
                paths::ATTITUDE_DISTURBANCE_ESTIMATED,
                ["D̂_φ", "D̂_θ", "D̂_ψ"],
                XYZ,
                &|r| att(r).disturbance,
            )?;
            series3(
                paths::ESTIMATED_ATTITUDE,
                ["φ̂", "θ̂", "ψ̂"],
                XYZ_DARK,
                &|r| att(r).value * deg,
            )?;
        }
        series3(paths::TORQUE, ["u2", "u3", "u4"], XYZ, &|r| {
            DVec3::new(r.control.u[1], r.control.u[2], r.control.u[3])
        })?;
        series3(paths::GYROSCOPIC_TORQUE, ["x", "y", "z"], XYZ, &|r| {
            r.gyroscopic_torque
        })?;
        series3(paths::POSITION_SURFACE, ["s_x", "s_y", "s_z"], XYZ, &|r| {
            r.control.position_surface
        })?;
        series3(
            paths::ATTITUDE_SURFACE,
            ["s_φ", "s_θ", "s_ψ"],
            XYZ,
            &|r| r.control.attitude_surface,
        )?;

        let thrust = format!("{prefix}{}", paths::THRUST);
        rec.log_static(
            thrust.as_str(),
            &SeriesLines::new()
                .with_names([format!("{label}u1")])
                .with_colors([[200, 120, 40]]),
        )?;
        rec.send_columns(
            thrust.as_str(),
            [time()],
            Scalars::new(records.iter().map(|r| r.control.u[0])).columns_of_unit_batches()?,
        )?;
        let rotors = format!("{prefix}{}", paths::ROTOR_SPEED);
        rec.log_static(
            rotors.as_str(),
            &SeriesLines::new()
                .with_names(["ω1", "ω2", "ω3", "ω4"].map(|n| format!("{label}{n}")))
                .with_colors([[230, 70, 60], [70, 180, 70], [60, 110, 230], [200, 160, 40]]),
        )?;
        rec.send_columns(
            rotors.as_str(),
            [time()],
            Scalars::new(records.iter().flat_map(|r| r.rotor_speed))
                .columns(std::iter::repeat_n(4usize, records.len()))?,
        )?;
        log_world(rec, prefix, records)?;
        rec.log_static(
            format!("{prefix}{}", paths::METRICS).as_str(),
            &TextDocument::new(run.metrics.markdown())
                .with_media_type(rerun::MediaType::markdown()),
        )?;
        if let Some(t) = run.metrics.divergence_time_s {
            let cause = run.metrics.divergence_cause.clone().unwrap_or_default();
            rec.send_columns(
                format!("{prefix}{}", paths::EVENTS).as_str(),
                [TimeColumn::new_duration_secs("sim_time", [t])],
                TextLog::new(format!("{} diverged at t = {t:.3} s: {cause}", run.label))
                    .with_level(rerun::components::TextLogLevel::ERROR)
                    .columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    })()
    .map_err(RecordError::rerun)
}

/// The 3D world of one run: mesh, pose, force arrow (every [`WORLD_DECIMATION`] steps) and the flown path.
fn log_world(
    rec: &RecordingStream,
    prefix: &str,
    records: &[StepRecord],
) -> rerun::RecordingStreamResult<()> {
    let mesh = crate::mesh::quadrotor();
    let (mut positions, mut normals, mut colors) = (Vec::new(), Vec::new(), Vec::new());
    for (p, n, c) in mesh.triangles() {
        positions.push(p);
        normals.push(n);
        colors.push(c);
    }
    let triangles: Vec<[u32; 3]> = (0..positions.len() as u32 / 3)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    rec.log_static(
        format!("{prefix}{}", paths::WORLD_BODY).as_str(),
        &Mesh3D::new(positions)
            .with_vertex_normals(normals)
            .with_vertex_colors(colors)
            .with_triangle_indices(triangles),
    )?;

    let sampled: Vec<&StepRecord> = records.iter().step_by(WORLD_DECIMATION).collect();
    let time = || TimeColumn::new_duration_secs("sim_time", sampled.iter().map(|r| r.t));
    rec.send_columns(
        format!("{prefix}{}", paths::WORLD_QUADROTOR).as_str(),
        [time()],
        Transform3D::new()
            .with_many_translation(sampled.iter().map(|r| f32x3(r.state.position)))
            .with_many_quaternion(sampled.iter().map(|r| {
                let a = r.state.attitude;
                let q = DQuat::from_euler(EulerRot::ZYX, a.z, a.y, a.x);
                rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32])
            }))
            .columns_of_unit_batches()?,
    )?;
    let force = format!("{prefix}{}", paths::WORLD_FORCE);
    rec.log_static(
        force.as_str(),
        &Arrows3D::update_fields().with_colors([[250, 200, 40]]),
    )?;
    rec.send_columns(
        force.as_str(),
        [time()],
        Arrows3D::from_vectors(
            sampled
                .iter()
                .map(|r| f32x3(r.force_disturbance * FORCE_ARROW_SCALE)),
        )
        .with_origins(sampled.iter().map(|r| f32x3(r.state.position)))
        .columns_of_unit_batches()?,
    )?;

    // The flown path, in segments coloured from green (on the reference) to red (≥ PATH_ERROR_SCALE).
    const SEGMENT: usize = 50;
    let mut strips = Vec::new();
    let mut strip_colors = Vec::new();
    for chunk in records.chunks(SEGMENT) {
        let mut strip: Vec<[f32; 3]> = chunk.iter().map(|r| f32x3(r.state.position)).collect();
        if let Some(next) = records.get(strips.len() * SEGMENT + chunk.len()) {
            strip.push(f32x3(next.state.position));
        }
        let error = chunk
            .iter()
            .map(|r| (r.state.position - r.reference.position).length())
            .fold(0.0, f64::max);
        strips.push(strip);
        strip_colors.push(error_color(error / PATH_ERROR_SCALE));
    }
    rec.log_static(
        format!("{prefix}{}", paths::WORLD_PATH).as_str(),
        &LineStrips3D::new(strips)
            .with_colors(strip_colors)
            .with_radii([0.012f32]),
    )
}

/// Green → yellow → red for an error ratio in [0, 1].
pub fn error_color(ratio: f64) -> [u8; 3] {
    let r = ratio.clamp(0.0, 1.0);
    if r < 0.5 {
        [(60.0 + 390.0 * r) as u8, 200, 60]
    } else {
        [250, (200.0 - 300.0 * (r - 0.5)) as u8, 50]
    }
}

fn blueprint(labels: &[&str], prefixed: bool) -> Blueprint {
    let paths_of = |path: &str| -> Vec<String> {
        if prefixed {
            labels.iter().map(|l| format!("/{l}/{path}")).collect()
        } else {
            vec![format!("/{path}")]
        }
    };
    let view = |name: &str, entities: &[&str]| -> rerun::blueprint::ContainerLike {
        TimeSeriesView::new(name)
            .with_contents(entities.iter().flat_map(|p| paths_of(p)))
            .into()
    };
    let figure =
        |name: &str,
         views: Vec<rerun::blueprint::ContainerLike>|
         -> rerun::blueprint::ContainerLike { Vertical::new(views).with_name(name).into() };
    let mut world = vec!["/world/**".to_string()];
    if prefixed {
        world.extend(labels.iter().map(|l| format!("/{l}/world/**")));
    }
    use paths::*;
    let figures = Tabs::new([
        figure(
            "Fig. 4 Position",
            vec![
                view(
                    "Position: actual and desired (m)",
                    &[POSITION_ACTUAL, POSITION_DESIRED],
                ),
                view("Position error (m)", &[POSITION_ERROR]),
            ],
        ),
        figure(
            "Fig. 5 Attitude",
            vec![
                view(
                    "Attitude: actual and desired (deg)",
                    &[ATTITUDE_ACTUAL, ATTITUDE_DESIRED],
                ),
                view("Attitude error (deg)", &[ATTITUDE_ERROR]),
            ],
        ),
        figure(
            "Fig. 6 Force disturbance",
            vec![view(
                "Force disturbance: true, d̂ and d̂ + k m e_o (N)",
                &[FORCE_TRUE, FORCE_ESTIMATED, FORCE_COMPENSATED],
            )],
        ),
        figure(
            "Fig. 7 Attitude disturbance",
            vec![view(
                "Attitude disturbance: eq. 46 truth, kinematic truth and D̂ (rad/s²)",
                &[
                    ATTITUDE_DISTURBANCE_TRUE,
                    ATTITUDE_DISTURBANCE_KINEMATIC,
                    ATTITUDE_DISTURBANCE_ESTIMATED,
                ],
            )],
        ),
        figure(
            "Fig. 8 State estimation",
            vec![
                view(
                    "Position and its estimate (m)",
                    &[POSITION_ACTUAL, ESTIMATED_POSITION],
                ),
                view(
                    "Attitude and its estimate (deg)",
                    &[ATTITUDE_ACTUAL, ESTIMATED_ATTITUDE],
                ),
            ],
        ),
        figure(
            "Fig. 9 Control signals",
            vec![
                view("Thrust u1 (N)", &[THRUST]),
                view("Torques u2..u4 (N·m)", &[TORQUE]),
                view("Rotor speeds (rad/s)", &[ROTOR_SPEED]),
            ],
        ),
        figure(
            "Fig. 10 Gyroscopic torques",
            vec![view("−ω × (I ω) (N·m)", &[GYROSCOPIC_TORQUE])],
        ),
        figure(
            "Sliding surfaces",
            vec![
                view("Position surfaces s (m/s)", &[POSITION_SURFACE]),
                view("Attitude surfaces s (rad/s)", &[ATTITUDE_SURFACE]),
            ],
        ),
        Horizontal::new(
            std::iter::once(
                TextDocumentView::new("Scenario")
                    .with_origin(format!("/{SCENARIO}"))
                    .into(),
            )
            .chain(
                paths_of(METRICS)
                    .into_iter()
                    .map(|p| TextDocumentView::new("Metrics").with_origin(p).into()),
            ),
        )
        .with_name("Scenario and metrics")
        .into(),
    ]);
    Blueprint::new(
        Horizontal::new([
            Spatial3DView::new("Fig. 3 Trajectory")
                .with_origin("/")
                .with_contents(world)
                .into(),
            figures.into(),
        ])
        .with_column_shares([1.0, 1.4]),
    )
    .with_time_panel(TimePanel::new().with_timeline("sim_time"))
    .with_auto_views(false)
}
