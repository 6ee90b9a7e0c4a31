//! Rerun recordings of runs: the only module that speaks Rerun.
//!
//! One `.rrd` holds the 3D world (reference, flown path coloured by tracking error, the quadrotor's pose
//! and mesh, the disturbance force arrow), the time series of the paper's Figures 3–10 on the timeline
//! `sim_time` (s), the effective scenario (TOML), the metrics and the quadsim version, and a blueprint that
//! lays the views out like the paper's figures. Time series are written with the columnar API. The stream
//! is encoded into an [`Output`], so a file appears under its name only once its footer is written and
//! synced, and a device or pipe is written through; and/or it streams to a running viewer ([`viewer`]),
//! the same messages to both (Rerun's multi-sink).

pub mod estimate;
pub mod table;
pub mod viewer;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use glam::DVec3;
use rerun::blueprint::{
    Blueprint, Horizontal, Spatial3DView, Tabs, TextDocumentView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::{
    Arrows3D, LineStrips3D, Mesh3D, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, TextDocument,
    TextLog, TimeColumn, Transform3D,
};

use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::signals::{Presence, Rate, SIGNALS, Signal, Values};
use crate::sim::{StepRecord, StepSink};
use crate::support::output::Output;
use crate::support::style::{FORCE_ARROW_SCALE, PATH_ERROR_SCALE, error_color};
pub use table::{Series, SeriesTable};
pub use viewer::{DEFAULT_URL, Viewer, ViewerError, ViewerRequest};

/// Entity paths relative to a run's prefix (empty for a single run, `"<controller>/"` in a comparison).
/// A time series' path is its signal's ([`crate::sim::signals`], the one table of them); the rest are the
/// 3D world's, the events' and the documents'.
pub mod paths {
    use crate::sim::signals as s;

    pub const POSITION_ACTUAL: &str = s::POSITION.path;
    pub const POSITION_DESIRED: &str = s::POSITION_DESIRED.path;
    pub const POSITION_ERROR: &str = s::POSITION_ERROR.path;
    pub const ATTITUDE_ACTUAL: &str = s::ATTITUDE.path;
    pub const ATTITUDE_DESIRED: &str = s::ATTITUDE_DESIRED.path;
    pub const ATTITUDE_ERROR: &str = s::ATTITUDE_ERROR.path;
    pub const FORCE_TRUE: &str = s::FORCE_TRUE.path;
    pub const FORCE_TOTAL: &str = s::FORCE_TOTAL.path;
    pub const FORCE_ESTIMATED: &str = s::FORCE_ESTIMATED.path;
    pub const FORCE_COMPENSATED: &str = s::FORCE_COMPENSATED.path;
    pub const ATTITUDE_DISTURBANCE_TRUE: &str = s::ATTITUDE_DISTURBANCE_TRUE.path;
    pub const ATTITUDE_DISTURBANCE_KINEMATIC: &str = s::ATTITUDE_DISTURBANCE_KINEMATIC.path;
    pub const ATTITUDE_DISTURBANCE_ESTIMATED: &str = s::ATTITUDE_DISTURBANCE_ESTIMATED.path;
    pub const ESTIMATED_POSITION: &str = s::ESTIMATED_POSITION.path;
    pub const ESTIMATED_ATTITUDE: &str = s::ESTIMATED_ATTITUDE.path;
    pub const THRUST: &str = s::THRUST.path;
    pub const TORQUE: &str = s::TORQUE.path;
    pub const ROTOR_SPEED: &str = s::ROTOR_SPEED.path;
    pub const GYROSCOPIC_TORQUE: &str = s::GYROSCOPIC_TORQUE.path;
    pub const AIR_VELOCITY: &str = s::AIR_VELOCITY.path;
    pub const DRAG_FORCE: &str = s::DRAG_FORCE.path;
    pub const ROTOR_EFFECTIVENESS: &str = s::ROTOR_EFFECTIVENESS.path;
    pub const CONTACT_FORCE: &str = s::CONTACT_FORCE.path;
    pub const SENSOR_GYRO: &str = s::SENSOR_GYRO.path;
    pub const SENSOR_ACCEL: &str = s::SENSOR_ACCEL.path;
    pub const SENSOR_POSITION: &str = s::SENSOR_POSITION.path;
    pub const SENSOR_VELOCITY: &str = s::SENSOR_VELOCITY.path;
    pub const SENSOR_HEADING: &str = s::SENSOR_HEADING.path;
    pub const BELIEF_POSITION: &str = s::BELIEF_POSITION.path;
    pub const BELIEF_VELOCITY: &str = s::BELIEF_VELOCITY.path;
    pub const BELIEF_ATTITUDE: &str = s::BELIEF_ATTITUDE.path;
    pub const BELIEF_ERROR_POSITION: &str = s::BELIEF_ERROR_POSITION.path;
    pub const BELIEF_ERROR_VELOCITY: &str = s::BELIEF_ERROR_VELOCITY.path;
    pub const BELIEF_ERROR_ATTITUDE: &str = s::BELIEF_ERROR_ATTITUDE.path;
    pub const SLIDING_SURFACES: &str = s::SLIDING_SURFACES.path;
    /// The wind as an arrow at the vehicle (1 m per m/s).
    pub const WORLD_WIND: &str = "world/wind";
    /// The believed pose in the 3D view, beside the true one.
    pub const WORLD_BELIEF: &str = "world/belief";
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

/// Sampling period (s) of the smooth series (states, references, true disturbances) and of the 3D pose and
/// force arrow; everything that chatters or is compared with a truth is logged at every step.
pub const SLOW_PERIOD: f64 = 0.01;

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

/// Where a recording goes: a file (or a device, FIFO or standard output), a running viewer, or both.
#[derive(Default)]
pub struct Destination {
    pub file: Option<Output>,
    pub viewer: Option<Viewer>,
    /// The recording's name in the viewer (default: `quadsim <labels>`); it also keys the recording's id,
    /// so that runs named apart stand side by side in the viewer.
    pub name: Option<String>,
}

impl Destination {
    /// A file only.
    pub fn file(output: Output) -> Self {
        Self { file: Some(output), ..Self::default() }
    }

    /// A file and/or a viewer; None when neither is asked for.
    pub fn of(file: Option<Output>, viewer: Option<Viewer>) -> Option<Self> {
        (file.is_some() || viewer.is_some()).then_some(Self { file, viewer, name: None })
    }
}

/// What became of a finished recording.
#[derive(Debug)]
pub struct Finished {
    /// The file's path as it was given, when there was one.
    pub file: Option<String>,
    /// The viewer's address, or what went wrong with the stream (the file is written regardless).
    pub viewer: Option<std::result::Result<String, String>>,
}

impl Finished {
    /// What to tell the user of the viewer's stream: where it went, or a warning saying what went wrong.
    pub fn viewer_note(&self) -> Option<String> {
        self.viewer.as_ref().map(|v| match v {
            Ok(url) => format!("streamed to the viewer at {url}"),
            Err(why) if self.file.is_some() => format!("warning: {why}; the file is written regardless"),
            Err(why) => format!("warning: {why}; the run is not affected"),
        })
    }
}

/// A recording being written. The encoded stream goes straight into an [`Output`] (a partial file renamed
/// when complete, a device or FIFO, or standard output), and a failed write is an error of
/// [`Recorder::finish`], not a log line; a viewer's stream that fails is reported there too, and loses
/// nothing else.
pub struct Recorder {
    rec: RecordingStream,
    sink: Option<Arc<Mutex<SinkState>>>,
    viewer: Option<viewer::ViewerLink>,
    prefixed: bool,
    rate: Option<f64>,
    /// How far the mesh turns to put its rotors on the frame's arms (deg).
    mesh_turn: f64,
    /// The scenario has a world beyond the paper's (wind, drag, faults, rotor errors, a ground): its runs
    /// log the world's series from t = 0.
    world: bool,
    /// The scenario has sensors or an estimator: its runs log samples, the belief and lost fixes.
    sensing: bool,
}

/// The encoder of a [`Recorder`]'s stream and the first error it met.
struct SinkState {
    encoder: Option<Encoder<Output>>,
    error: Option<String>,
}

/// Rerun's side of a [`Recorder`]: encodes each message into the output as it arrives.
struct OutputSink(Arc<Mutex<SinkState>>);

impl OutputSink {
    fn state(&self) -> std::sync::MutexGuard<'_, SinkState> {
        self.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

impl LogSink for OutputSink {
    fn send(&self, msg: LogMsg) {
        let mut state = self.state();
        let SinkState { encoder, error } = &mut *state;
        if let (Some(encoder), None) = (encoder.as_mut(), error.as_ref())
            && let Err(e) = encoder.append(&msg)
        {
            *error = Some(e.to_string());
        }
    }

    fn flush_blocking(&self, _timeout: std::time::Duration) -> std::result::Result<(), SinkFlushError> {
        let mut state = self.state();
        if let Some(e) = &state.error {
            return Err(SinkFlushError::failed(e.clone()));
        }
        match state.encoder.as_mut().map(Encoder::flush_blocking) {
            Some(Err(e)) => Err(SinkFlushError::failed(e.to_string())),
            _ => Ok(()),
        }
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

impl Recorder {
    /// Starts a recording to `to` for runs labelled `labels` (prefixed entity paths when there are
    /// several). Open the output and connect the viewer before simulating, so that an unwritable file or a
    /// missing viewer is reported first.
    pub fn create(to: Destination, scenario: &Scenario, labels: &[&str]) -> Result<Self> {
        let shown = to
            .file
            .as_ref()
            .map_or_else(|| to.viewer.as_ref().map(Viewer::url).unwrap_or_default(), |o| o.shown().to_string());
        let fail =
            |e: &dyn std::fmt::Display| RecordError::Output { path: shown.clone().into(), message: e.to_string() };
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        let sink = match to.file {
            Some(output) => {
                let encoder = Encoder::new_eager(CrateVersion::LOCAL, EncodingOptions::PROTOBUF_COMPRESSED, output)
                    .map_err(|e| fail(&e))?;
                let state = Arc::new(Mutex::new(SinkState { encoder: Some(encoder), error: None }));
                sinks.push(Box::new(OutputSink(state.clone())));
                Some(state)
            }
            None => None,
        };
        let viewer = to.viewer.map(|v| {
            let (sink, link) = v.sink();
            sinks.push(Box::new(sink));
            link
        });
        let prefixed = labels.len() > 1;
        let toml = scenario.to_toml();
        // A file's id is its contents' (two builds' recordings compare equal); a stream's also carries the
        // process and the time, so that two runs of one scenario (a rebuild, another app) are two
        // recordings in the viewer, and its name, so that the app's restarts are too.
        let mut key = to.name.as_ref().map_or_else(|| toml.clone(), |n| format!("{n}\n{toml}"));
        if viewer.is_some() {
            let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
            key += &format!("\n{} {}", std::process::id(), now.as_nanos());
        }
        let id = fnv1a(key.as_bytes());
        let name = to.name.unwrap_or_else(|| format!("quadsim {}", labels.join(" vs ")));
        let mut builder = RecordingStreamBuilder::new("quadsim");
        if sink.is_none() {
            // A stream alone goes out as it comes (a file's batching would hold it for 200 ms).
            builder = builder.batcher_config(rerun::log::ChunkBatcherConfig::LOW_LATENCY);
        }
        let rec = builder
            .recording_id(format!("quadsim-{}-{id:016x}", labels.join("-")))
            .send_properties(true)
            .recording_name(name)
            .recording_started(0i64)
            .enabled(true)
            .with_blueprint(blueprint(labels, prefixed))
            .set_sinks(sinks)
            .map_err(|e| fail(&e))?;
        rec.send_property(
            "quadsim",
            &rerun::AnyValues::default()
                .with_component::<rerun::components::Text>("version", [env!("CARGO_PKG_VERSION")])
                .with_component::<rerun::components::Text>("controllers", [labels.join(",")])
                .with_component::<rerun::components::Text>("description", [scenario.description.as_str()]),
        )
        .map_err(RecordError::rerun)?;
        rec.log_static(paths::SCENARIO, &TextDocument::new(toml).with_media_type(rerun::MediaType::plain_text()))
            .map_err(RecordError::rerun)?;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP()).map_err(RecordError::rerun)?;
        log_reference(&rec, scenario)?;
        let mesh_turn = scenario.vehicle.params.frame.arm_angles_deg()[0];
        Ok(Self {
            rec,
            sink,
            viewer,
            prefixed,
            rate: None,
            mesh_turn,
            world: scenario.has_world(),
            sensing: scenario.has_sensing(),
        })
    }

    /// Logs every series at most `hz` times per simulated second (`--rrd-rate`), for long runs; by default
    /// what chatters is logged at every step and the smooth series at 1/[`SLOW_PERIOD`].
    pub fn with_rate(mut self, hz: Option<f64>) -> Self {
        self.rate = hz;
        self
    }

    /// Stores `values` (key, value) as the recording properties `__properties/<name>`: what one run of an
    /// analysis varied.
    pub fn log_properties(&self, name: &str, values: &[(String, String)]) -> Result<()> {
        let mut any = rerun::AnyValues::default();
        for (key, value) in values {
            let field = rerun::ComponentIdentifier::try_new(key).map_err(RecordError::rerun)?;
            any = any.with_component::<rerun::components::Text>(field, [value.as_str()]);
        }
        self.rec.send_property(name, &any).map_err(RecordError::rerun)
    }

    /// A sink that streams one run labelled `label` into the recording as it goes, for a run whose records
    /// arrive every `record_period` seconds (the integration step, times the trace's decimation).
    pub fn run_sink(&self, label: &str, record_period: f64) -> RunSink {
        let prefix = if self.prefixed { format!("{label}/") } else { String::new() };
        let mut sink = RunSink::new(Target::Rerun(self.rec.clone()), prefix, label, record_period, self.rate);
        sink.mesh_turn = self.mesh_turn;
        sink.world = self.world;
        sink.sensing = self.sensing;
        sink
    }

    /// [`Recorder::run_sink`] for a run of its own `scenario` (the app's pinned runs): its world, sensors
    /// and frame decide what the sink logs, and its effective scenario is stored under `<label>/scenario`.
    pub fn run_sink_of(&self, label: &str, scenario: &Scenario) -> Result<RunSink> {
        let mut sink = self.run_sink(label, scenario.sim.dt);
        sink.mesh_turn = scenario.vehicle.params.frame.arm_angles_deg()[0];
        sink.world = scenario.has_world();
        sink.sensing = scenario.has_sensing();
        // A single run's scenario is the recording's own (`/scenario`, logged by `create`).
        if !sink.prefix.is_empty() {
            let entity = format!("{}{}", sink.prefix, paths::SCENARIO);
            let text = TextDocument::new(scenario.to_toml()).with_media_type(rerun::MediaType::plain_text());
            self.rec.log_static(entity.as_str(), &text).map_err(RecordError::rerun)?;
        }
        Ok(sink)
    }

    /// The reason the viewer's stream was given up, while the recording goes on (None: no viewer, or
    /// streaming well).
    pub fn viewer_problem(&self) -> Option<String> {
        self.viewer.as_ref().and_then(viewer::ViewerLink::problem)
    }

    /// Writes the footer and puts the file in place, and waits for the viewer to take the stream and
    /// close it (at most [`viewer::FLUSH_TIMEOUT`] for the two).
    pub fn finish(mut self) -> Result<Finished> {
        self.rec.flush_blocking().map_err(RecordError::rerun)?;
        let started = std::time::Instant::now();
        let flushed = self.viewer.as_ref().map(viewer::ViewerLink::finish);
        let output = match &self.sink {
            Some(sink) => {
                let encoder = {
                    let mut state = sink.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                    if let Some(e) = state.error.take() {
                        return Err(RecordError::Rerun(e));
                    }
                    state.encoder.take()
                };
                let mut encoder =
                    encoder.ok_or_else(|| RecordError::Rerun("the recording was already finished".into()))?;
                encoder.finish().map_err(RecordError::rerun)?;
                Some(encoder.into_inner().map_err(RecordError::rerun)?)
            }
            None => None,
        };
        self.rec.disconnect();
        let file = output.map(|o| o.commit().map_err(|e| RecordError::Rerun(format!("{e:#}")))).transpose()?;
        let viewer = match (self.viewer.take(), flushed) {
            (Some(link), Some(Ok(url))) => {
                Some(link.close(viewer::FLUSH_TIMEOUT.saturating_sub(started.elapsed())).map(|()| url))
            }
            (_, flushed) => flushed,
        };
        Ok(Finished { file, viewer })
    }
}

/// FNV-1a of `bytes`: a stable fingerprint (recording ids, a study's chunks).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
}

/// Logs the reference path, sampled at 100 Hz over the run.
fn log_reference(rec: &RecordingStream, scenario: &Scenario) -> Result<()> {
    let n = (scenario.sim.duration * 100.0).ceil() as usize;
    let points: Vec<[f32; 3]> =
        (0..=n).map(|i| f32x3(scenario.trajectory.reference(i as f64 * 0.01).position)).collect();
    rec.log_static(
        paths::WORLD_REFERENCE,
        &LineStrips3D::new([points]).with_colors([[120, 170, 255]]).with_radii([0.008f32]),
    )
    .map_err(RecordError::rerun)
}

fn f32x3(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Where a [`RunSink`] writes: a recording, or a [`SeriesTable`] in memory that receives the same time
/// series through the same code (the 3D world, events and metrics are the recording's alone).
enum Target {
    Rerun(RecordingStream),
    Table(std::cell::RefCell<SeriesTable>),
}

/// Records per chunk a [`RunSink`] buffers before it writes them: memory stays flat in the run's length.
const CHUNK_RECORDS: usize = 16_384;

/// One run streamed into a recording as it goes: a [`StepSink`] that buffers [`CHUNK_RECORDS`] records,
/// writes their columns and forgets them. What needs the whole run (the flown path, at the smooth rate,
/// and the metrics) is written by [`RunSink::finish`].
pub struct RunSink {
    target: Target,
    prefix: String,
    label: String,
    /// Records between two samples of the series logged "every step", and of the smooth ones.
    fast: usize,
    slow: usize,
    buffer: Vec<StepRecord>,
    /// Index, among all records this sink was given, of `buffer[0]`.
    offset: usize,
    /// The flown path at the smooth rate: position and tracking error.
    path: Vec<([f32; 3], f64)>,
    /// The world's series (air, rotor effectiveness, ground contact) have begun: from t = 0 when the scenario
    /// has such a world, else from the first chunk with wind, drag, a fault or a touch of the ground (a fault
    /// injected live), so that a recording of the paper's ideal world has none of them.
    world_started: bool,
    /// Rotor effectiveness of the last record seen, to log each fault as an event.
    effectiveness: [f64; 4],
    /// The mesh's turn onto the frame's arms (deg).
    mesh_turn: f64,
    /// Log the world's series from the first chunk on (the scenario has a world).
    world: bool,
    /// Log the sensors' samples and the belief (the scenario has sensing).
    sensing: bool,
    /// The streak of lost position fixes under way: its first lost fix's time and how many were lost.
    lost_streak: Option<(f64, usize)>,
    /// With `--rrd-rate`, the shortest time between two logged samples of a sensor (s), and each sensor's
    /// last logged sample time: sensors are thinned by their own samples, not by the step index.
    sample_interval: f64,
    last_sample: [std::cell::Cell<f64>; 5],
    error: Option<RecordError>,
}

impl RunSink {
    fn new(target: Target, prefix: String, label: &str, record_period: f64, rate: Option<f64>) -> Self {
        // At most `hz`: the whole number of records per sample rounded up (less a hair for 1/(100 · 0.001)).
        let fast = rate.map_or(1, |hz| ((1.0 / (hz * record_period) - 1e-9).ceil() as usize).max(1));
        Self {
            target,
            label: if prefix.is_empty() { String::new() } else { format!("{label} ") },
            prefix,
            fast,
            slow: ((SLOW_PERIOD / record_period).round() as usize).max(fast),
            buffer: Vec::with_capacity(CHUNK_RECORDS),
            offset: 0,
            path: Vec::new(),
            world_started: false,
            effectiveness: [1.0; 4],
            mesh_turn: 0.0,
            world: false,
            sensing: false,
            lost_streak: None,
            sample_interval: rate.map_or(0.0, |hz| 1.0 / hz),
            last_sample: std::array::from_fn(|_| std::cell::Cell::new(f64::NEG_INFINITY)),
            error: None,
        }
    }

    /// A sink that keeps the time series of one run of `scenario` in memory, as its recording would hold
    /// them (`rate` as `--rrd-rate`), for [`RunSink::into_table`].
    pub fn table(scenario: &Scenario, record_period: f64, rate: Option<f64>) -> Self {
        let mut sink = Self::new(Target::Table(Default::default()), String::new(), "", record_period, rate);
        sink.world = scenario.has_world();
        sink.sensing = scenario.has_sensing();
        sink
    }

    /// The series of a [`RunSink::table`] sink, once the run is over.
    pub fn into_table(mut self) -> Result<SeriesTable> {
        self.flush();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        match self.target {
            Target::Table(table) => Ok(table.into_inner()),
            Target::Rerun(_) => Err(RecordError::Rerun("this sink writes a recording, not a table".into())),
        }
    }

    /// Writes the buffered records' columns now (the app's live run does at each frame, so that a viewer
    /// sees the run as it plays; a recording's contents do not depend on where its chunks end).
    pub fn flush(&mut self) {
        if self.buffer.is_empty() || self.error.is_some() {
            self.buffer.clear();
            return;
        }
        let first = self.offset == 0;
        let result = self.write_chunk(first);
        if let Err(e) = result {
            self.error = Some(RecordError::rerun(e));
        }
        self.offset += self.buffer.len();
        self.buffer.clear();
    }

    /// The time series of the buffered records (every signal of [`SIGNALS`] the run has), the 3D pose,
    /// the wind arrow and the believed position.
    fn write_chunk(&mut self, first: bool) -> rerun::RecordingStreamResult<()> {
        let w = SeriesWriter {
            target: &self.target,
            prefix: &self.prefix,
            label: &self.label,
            every_step: sampled(&self.buffer, self.offset, self.fast),
            smooth: sampled(&self.buffer, self.offset, self.slow),
            all: &self.buffer,
        };
        let head = &self.buffer[0];
        let eventful = |r: &StepRecord| {
            r.wind != DVec3::ZERO
                || r.drag_force != DVec3::ZERO
                || r.contact_force != DVec3::ZERO
                || r.rotor_effectiveness != [1.0; 4]
        };
        let world = self.world || self.world_started || self.buffer.iter().any(eventful);
        let mut sample = 0;
        for signal in SIGNALS {
            let (holds, first) = match signal.presence {
                Presence::Always => (true, first),
                Presence::PositionObserver => (head.control.position_estimate.is_some(), first),
                Presence::AttitudeObserver => (head.control.attitude_estimate.is_some(), first),
                Presence::Sensing => (self.sensing, first),
                Presence::Belief => (self.sensing && head.belief.is_some(), first),
                Presence::World => (world, !self.world_started),
                Presence::Never => (false, first),
            };
            if signal.rate == Rate::Samples {
                let last = &self.last_sample[sample];
                sample += 1;
                if holds {
                    w.samples(signal, first, (self.sample_interval, last))?;
                }
            } else if holds {
                w.series(signal, first)?;
            }
        }
        self.path.extend(w.smooth.iter().map(|r| (f32x3(r.state.position), r.position_error().length())));
        if let Target::Rerun(rec) = &self.target {
            log_pose(rec, &self.prefix, &w.smooth, first.then_some(self.mesh_turn))?;
            if self.sensing && head.belief.is_some() {
                log_belief(rec, &self.prefix, &w.smooth)?;
            }
            if world {
                log_wind(rec, &self.prefix, &w.smooth)?;
            }
        }
        self.world_started |= world;
        self.fault_events()?;
        self.outage_events()
    }

    /// Logs each streak of two or more lost position fixes (an outage; single random drops are counted in
    /// the metrics) as a warning event at its start, once it ends.
    fn outage_events(&mut self) -> rerun::RecordingStreamResult<()> {
        for i in 0..self.buffer.len() {
            let r = &self.buffer[i];
            if r.samples.position_lost {
                let streak = self.lost_streak.get_or_insert((r.t, 0));
                streak.1 += 1;
            } else if r.samples.position.is_some()
                && let Some((start, lost)) = self.lost_streak.take()
            {
                self.outage_event(start, r.t, lost)?;
            }
        }
        Ok(())
    }

    fn outage_event(&self, start: f64, end: f64, lost: usize) -> rerun::RecordingStreamResult<()> {
        let Target::Rerun(rec) = &self.target else { return Ok(()) };
        if lost < 2 {
            return Ok(());
        }
        rec.send_columns(
            format!("{}{}", self.prefix, paths::EVENTS).as_str(),
            [TimeColumn::new_duration_secs("sim_time", [start])],
            TextLog::new(format!(
                "{}position fixes lost from t = {start:.3} s to {end:.3} s ({lost} fixes)",
                self.label
            ))
            .with_level(rerun::components::TextLogLevel::WARN)
            .columns_of_unit_batches()?,
        )
    }

    /// Logs each change of a rotor's effectiveness in the buffer as a warning event.
    fn fault_events(&mut self) -> rerun::RecordingStreamResult<()> {
        let Target::Rerun(rec) = &self.target else { return Ok(()) };
        let events = format!("{}{}", self.prefix, paths::EVENTS);
        for r in &self.buffer {
            for (i, (&now, before)) in r.rotor_effectiveness.iter().zip(&mut self.effectiveness).enumerate() {
                if now != *before {
                    let what =
                        if now == 0.0 { "stopped".to_string() } else { format!("effectiveness {before} → {now}") };
                    rec.send_columns(
                        events.as_str(),
                        [TimeColumn::new_duration_secs("sim_time", [r.t])],
                        TextLog::new(format!("{}rotor {} fault at t = {:.3} s: {what}", self.label, i + 1, r.t))
                            .with_level(rerun::components::TextLogLevel::WARN)
                            .columns_of_unit_batches()?,
                    )?;
                    *before = now;
                }
            }
        }
        Ok(())
    }

    /// Writes what is left and what needs the whole run: the flown path, the metrics, a divergence event.
    pub fn finish(mut self, metrics: &Metrics) -> Result<()> {
        self.flush();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let Target::Rerun(rec) = &self.target else { return Ok(()) };
        let prefix = &self.prefix;
        (|| -> rerun::RecordingStreamResult<()> {
            if let Some((start, lost)) = self.lost_streak {
                self.outage_event(start, metrics.sim_time_s, lost)?;
            }
            log_path(rec, prefix, &self.path)?;
            rec.log_static(
                format!("{prefix}{}", paths::METRICS).as_str(),
                &TextDocument::new(metrics.markdown()).with_media_type(rerun::MediaType::markdown()),
            )?;
            if let Some(t) = metrics.divergence_time_s {
                let cause = metrics.divergence_cause.clone().unwrap_or_default();
                let name =
                    if self.label.is_empty() { metrics.controller.clone() } else { self.label.trim().to_string() };
                rec.send_columns(
                    format!("{prefix}{}", paths::EVENTS).as_str(),
                    [TimeColumn::new_duration_secs("sim_time", [t])],
                    TextLog::new(format!("{name} diverged at t = {t:.3} s: {cause}"))
                        .with_level(rerun::components::TextLogLevel::ERROR)
                        .columns_of_unit_batches()?,
                )?;
            }
            Ok(())
        })()
        .map_err(RecordError::rerun)
    }
}

impl StepSink for RunSink {
    fn record(&mut self, record: &StepRecord) {
        self.buffer.push(*record);
        if self.buffer.len() >= CHUNK_RECORDS {
            self.flush();
        }
    }
}

/// Writes the time series of one chunk of a run.
struct SeriesWriter<'a> {
    target: &'a Target,
    prefix: &'a str,
    label: &'a str,
    /// The chunk's records that the series logged "every step" keep (every one, or at `--rrd-rate`).
    every_step: Vec<&'a StepRecord>,
    /// Those the smooth series keep.
    smooth: Vec<&'a StepRecord>,
    /// All of the chunk's records (sensor samples are thinned by their own times).
    all: &'a [StepRecord],
}

/// The records of a chunk whose first record is the run's `offset`-th that a series sampled every `every`
/// records keeps: the run's phase, whatever the chunk boundaries.
fn sampled(records: &[StepRecord], offset: usize, every: usize) -> Vec<&StepRecord> {
    let skip = (every - offset % every) % every;
    records.iter().skip(skip).step_by(every).collect()
}

impl SeriesWriter<'_> {
    /// Logs `signal` at every kept record (its rate's), with its names and colours in the first chunk.
    fn series(&self, signal: &Signal, first: bool) -> rerun::RecordingStreamResult<()> {
        let rows = if signal.rate == Rate::Smooth { &self.smooth } else { &self.every_step };
        if rows.is_empty() {
            return Ok(());
        }
        let rows = rows.iter().filter_map(|r| Some((r.t, signal.shown(r)?))).collect();
        self.columns(signal, first, rows)
    }

    /// Logs `signal` at the chunk's records where it has a value (a sensor's samples at their own
    /// times), at least `gap` seconds apart after the one logged at `last`.
    fn samples(
        &self,
        signal: &Signal,
        first: bool,
        (gap, last): (f64, &std::cell::Cell<f64>),
    ) -> rerun::RecordingStreamResult<()> {
        let mut rows = Vec::new();
        for r in self.all {
            if let Some(v) = signal.shown(r)
                && r.t >= last.get() + gap - 1e-9
            {
                rows.push((r.t, v));
                last.set(r.t);
            }
        }
        self.columns(signal, first, rows)
    }

    /// Writes `rows` (time, values) of `signal`, with the series' names and colours when `first`.
    fn columns(&self, signal: &Signal, first: bool, rows: Vec<(f64, Values)>) -> rerun::RecordingStreamResult<()> {
        let entity = format!("{}{}", self.prefix, signal.path);
        let names: Vec<String> = signal.names.iter().map(|n| format!("{}{n}", self.label)).collect();
        let n = signal.len();
        let rec = match self.target {
            Target::Rerun(rec) => rec,
            Target::Table(table) => {
                table.borrow_mut().append(&entity, names, n, &rows);
                return Ok(());
            }
        };
        if first {
            rec.log_static(entity.as_str(), &SeriesLines::new().with_names(names).with_colors(signal.colors.to_vec()))?;
        }
        if rows.is_empty() {
            return Ok(());
        }
        let flat: Vec<f64> = rows.iter().flat_map(|(_, v)| v[..n].iter().copied()).collect();
        rec.send_columns(
            entity.as_str(),
            [TimeColumn::new_duration_secs("sim_time", rows.iter().map(|(t, _)| *t))],
            Scalars::new(flat).columns(std::iter::repeat_n(n, rows.len()))?,
        )
    }
}

/// The wind as an arrow at the vehicle, at the smooth rate.
fn log_wind(rec: &RecordingStream, prefix: &str, rows: &[&StepRecord]) -> rerun::RecordingStreamResult<()> {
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
fn log_belief(rec: &RecordingStream, prefix: &str, rows: &[&StepRecord]) -> rerun::RecordingStreamResult<()> {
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

/// The quadrotor's mesh (once, turned by `mesh_turn` onto the frame's arms, in the first chunk) and its pose
/// and force arrow at the smooth rate, for one chunk.
fn log_pose(
    rec: &RecordingStream,
    prefix: &str,
    sampled: &[&StepRecord],
    mesh_turn: Option<f64>,
) -> rerun::RecordingStreamResult<()> {
    let force = format!("{prefix}{}", paths::WORLD_FORCE);
    if let Some(turn) = mesh_turn {
        let mesh = crate::support::mesh::quadrotor().turned(turn);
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
fn log_path(rec: &RecordingStream, prefix: &str, path: &[([f32; 3], f64)]) -> rerun::RecordingStreamResult<()> {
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

fn blueprint(labels: &[&str], prefixed: bool) -> Blueprint {
    let paths_of = |path: &str| -> Vec<String> {
        if prefixed { labels.iter().map(|l| format!("/{l}/{path}")).collect() } else { vec![format!("/{path}")] }
    };
    let view = |name: &str, entities: &[&str]| -> rerun::blueprint::ContainerLike {
        TimeSeriesView::new(name).with_contents(entities.iter().flat_map(|p| paths_of(p))).into()
    };
    let figure = |name: &str, views: Vec<rerun::blueprint::ContainerLike>| -> rerun::blueprint::ContainerLike {
        Vertical::new(views).with_name(name).into()
    };
    let mut world = vec!["/world/**".to_string()];
    if prefixed {
        world.extend(labels.iter().map(|l| format!("/{l}/world/**")));
    }
    use paths::*;
    let figures = Tabs::new([
        figure(
            "Fig. 4 Position",
            vec![
                view("Position: actual and desired (m)", &[POSITION_ACTUAL, POSITION_DESIRED]),
                view("Position error (m)", &[POSITION_ERROR]),
            ],
        ),
        figure(
            "Fig. 5 Attitude",
            vec![
                view("Attitude: actual and desired (deg)", &[ATTITUDE_ACTUAL, ATTITUDE_DESIRED]),
                view("Attitude error (deg)", &[ATTITUDE_ERROR]),
            ],
        ),
        figure(
            "Fig. 6 Force disturbance",
            vec![view(
                "Force disturbance: injected, total, d̂ and d̂ + k m e_o (N)",
                &[FORCE_TRUE, FORCE_TOTAL, FORCE_ESTIMATED, FORCE_COMPENSATED],
            )],
        ),
        figure(
            "Fig. 7 Attitude disturbance",
            vec![view(
                "Attitude disturbance: eq. 46 truth, kinematic truth and D̂ (rad/s²)",
                &[ATTITUDE_DISTURBANCE_TRUE, ATTITUDE_DISTURBANCE_KINEMATIC, ATTITUDE_DISTURBANCE_ESTIMATED],
            )],
        ),
        figure(
            "Fig. 8 State estimation",
            vec![
                view("Position and its estimate (m)", &[POSITION_ACTUAL, ESTIMATED_POSITION]),
                view("Attitude and its estimate (deg)", &[ATTITUDE_ACTUAL, ESTIMATED_ATTITUDE]),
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
        figure("Fig. 10 Gyroscopic torques", vec![view("−ω × (I ω) (N·m)", &[GYROSCOPIC_TORQUE])]),
        figure(
            "Wind, faults, ground",
            vec![
                view("Air velocity w (m/s) and drag (N)", &[AIR_VELOCITY, DRAG_FORCE]),
                view("Rotor effectiveness η", &[ROTOR_EFFECTIVENESS]),
                view("Ground contact force (N)", &[CONTACT_FORCE]),
            ],
        ),
        figure(
            "Sensing",
            vec![
                view("Position: truth, fixes and belief (m)", &[POSITION_ACTUAL, SENSOR_POSITION, BELIEF_POSITION]),
                view("Attitude: truth and belief (deg)", &[ATTITUDE_ACTUAL, BELIEF_ATTITUDE]),
                view("Belief − truth: position (m)", &[BELIEF_ERROR_POSITION]),
                view(
                    "Belief − truth: velocity (m/s) and attitude (deg)",
                    &[BELIEF_ERROR_VELOCITY, BELIEF_ERROR_ATTITUDE],
                ),
                view("Gyro (rad/s) and accelerometer (m/s²) samples", &[SENSOR_GYRO, SENSOR_ACCEL]),
            ],
        ),
        figure(
            "Sliding surfaces",
            vec![view("Sliding surfaces: position (m/s) and attitude (rad/s)", &[SLIDING_SURFACES])],
        ),
        Horizontal::new(
            std::iter::once(TextDocumentView::new("Scenario").with_origin(format!("/{SCENARIO}")).into())
                .chain(paths_of(METRICS).into_iter().map(|p| TextDocumentView::new("Metrics").with_origin(p).into())),
        )
        .with_name("Scenario and metrics")
        .into(),
    ]);
    Blueprint::new(
        Horizontal::new([
            Spatial3DView::new("Fig. 3 Trajectory").with_origin("/").with_contents(world).into(),
            figures.into(),
        ])
        .with_column_shares([1.0, 1.4]),
    )
    .with_time_panel(TimePanel::new().with_timeline("sim_time"))
    .with_auto_views(false)
}
