//! Rerun recordings of runs: the only module that speaks Rerun.
//!
//! One `.rrd` holds the 3D world (reference, flown path coloured by tracking error, the quadrotor's pose
//! and mesh, the disturbance force arrow), the time series of the paper's Figures 3–10 on the timeline
//! `sim_time` (s), the effective scenario (TOML), the metrics and the quadsim version, and a blueprint that
//! lays the views out like the paper's figures. Time series are written with the columnar API. The stream
//! is encoded into an [`Output`], so a file appears under its name only once its footer is written and
//! synced, and a device or pipe is written through; and/or it streams to a running viewer ([`viewer`]),
//! the same messages to both (Rerun's multi-sink).

mod blueprint;
pub mod estimate;
mod run_sink;
pub mod table;
pub mod viewer;
mod world;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use rerun::external::re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::{RecordingStream, RecordingStreamBuilder, TextDocument};

use crate::scenario::Scenario;
use crate::support::output::Output;
pub use run_sink::RunSink;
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
    /// Where the vehicle's rotors sit: the mesh is arranged on them.
    layout: crate::model::frame::Layout,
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
            .with_blueprint(blueprint::blueprint(labels, prefixed))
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
        world::log_reference(&rec, scenario)?;
        let layout = scenario.vehicle.params.layout();
        Ok(Self {
            rec,
            sink,
            viewer,
            prefixed,
            rate: None,
            layout,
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
        let mut sink = RunSink::new(run_sink::Target::Rerun(self.rec.clone()), prefix, label, record_period, self.rate);
        sink.layout = self.layout;
        sink.run_color = self.prefixed.then(|| crate::support::style::run_color(label));
        sink.world = self.world;
        sink.sensing = self.sensing;
        sink
    }

    /// [`Recorder::run_sink`] for a run of its own `scenario` (the app's pinned runs): its world, sensors
    /// and frame decide what the sink logs, and its effective scenario is stored under `<label>/scenario`.
    pub fn run_sink_of(&self, label: &str, scenario: &Scenario) -> Result<RunSink> {
        let mut sink = self.run_sink(label, scenario.sim.dt);
        sink.layout = scenario.vehicle.params.layout();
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
