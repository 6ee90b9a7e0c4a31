//! The run the 3D view plays back: the simulation core advanced a little each frame, with a history of
//! recent states for the plots, the flown path and the time scrubber; and, with "Stream to Rerun", the
//! same run streamed to a viewer as it plays, through the core's recorder (what `quadsim run --rrd`
//! writes, sent at each frame instead of at the end).

use std::time::{Duration, Instant};

use crate::record::{Destination, Recorder, RunSink, Viewer};
use crate::scenario::Scenario;
use crate::sim::{Simulation, StepRecord, StepSink, Trace};

/// Sampling period of the history (s).
const HISTORY_PERIOD: f64 = 0.01;

/// Keeps the history and the latest step, and streams the step.
struct LiveSink<'a> {
    history: &'a mut Trace,
    last: &'a mut Option<StepRecord>,
    stream: Option<&'a mut RunSink>,
}

impl StepSink for LiveSink<'_> {
    fn record(&mut self, record: &StepRecord) {
        self.history.record(record);
        *self.last = Some(*record);
        if let Some(stream) = self.stream.as_deref_mut() {
            stream.record(record);
        }
    }
}

/// The live run's recording in a viewer: one recording per start of the run.
struct Stream {
    recorder: Recorder,
    sink: RunSink,
}

/// A run in progress.
pub struct LiveRun {
    /// The settings it was started with.
    pub scenario: Scenario,
    pub sim: Simulation,
    /// Every step kept at [`HISTORY_PERIOD`].
    pub history: Trace,
    /// The latest step taken.
    pub last: Option<StepRecord>,
    /// Visual rotor angles (rad), advanced in proportion to the rotor speeds.
    pub rotor_angles: [f32; crate::model::MAX_ROTORS],
    /// The reference path sampled at 20 Hz, computed once for the 3D view.
    pub reference_path: Vec<glam::Vec3>,
    /// Where the vehicle's rotors sit, and the mesh arranged on them where the shipped one, turned, does
    /// not fit (built once per run, not per frame).
    pub layout: crate::model::frame::Layout,
    pub arranged_mesh: Option<crate::support::mesh::Mesh>,
    stream: Option<Stream>,
}

impl LiveRun {
    /// A run of `scenario` at t = 0.
    pub fn new(scenario: Scenario) -> Self {
        let sim = Simulation::new(&scenario);
        let decimation = ((HISTORY_PERIOD / scenario.sim.dt).round() as usize).max(1);
        let history = Trace::new(decimation, sim.total_steps());
        let n = (scenario.sim.duration * 20.0).ceil() as usize;
        let reference_path =
            (0..=n).map(|i| scenario.trajectory.reference(i as f64 * 0.05).position.as_vec3()).collect();
        let layout = scenario.vehicle.params.layout();
        let arranged_mesh = (!crate::support::mesh::fits_turned(&layout))
            .then(|| crate::support::mesh::quadrotor().for_layout(&layout));
        let mut run = Self {
            layout,
            arranged_mesh,
            scenario,
            sim,
            history,
            last: None,
            rotor_angles: [0.0; crate::model::MAX_ROTORS],
            reference_path,
            stream: None,
        };
        run.step(); // the state at t = 0, with the first command
        run
    }

    /// Simulated time of the latest step (s).
    pub fn time(&self) -> f64 {
        self.last.map_or(0.0, |r| r.t)
    }

    /// True while the run can go on.
    pub fn running(&self) -> bool {
        self.sim.status() == &crate::sim::Status::Running && self.sim.steps_done() < self.sim.total_steps()
    }

    /// Takes one integration step.
    pub fn step(&mut self) -> bool {
        let stream = self.stream.as_mut().map(|s| &mut s.sink);
        let mut sink = LiveSink { history: &mut self.history, last: &mut self.last, stream };
        self.sim.step(&mut sink)
    }

    /// Streams the run to `viewer` from its latest step on, as a recording called `name`: from t = 0 for a
    /// new run, from the moment it is turned on mid-run.
    pub fn stream_to(&mut self, viewer: &Viewer, name: String) -> anyhow::Result<()> {
        self.end_stream();
        let label = self.scenario.controller.kind.name();
        let to = Destination { viewer: Some(viewer.clone()), name: Some(name), ..Destination::default() };
        let recorder = Recorder::create(to, &self.scenario, &[label])?;
        let mut sink = recorder.run_sink(label, self.scenario.sim.dt);
        // The step already taken (a new run's t = 0) opens the stream.
        if let Some(last) = &self.last {
            sink.record(last);
        }
        self.stream = Some(Stream { recorder, sink });
        Ok(())
    }

    /// True while the run streams to a viewer.
    pub fn streaming(&self) -> bool {
        self.stream.is_some()
    }

    /// Sends what was simulated since the last frame to the viewer; at the end of the run, the flown path
    /// and the metrics too, and the stream ends (its outcome, as [`LiveRun::end_stream`]'s).
    pub fn send(&mut self) -> Option<Result<String, String>> {
        let stream = self.stream.as_mut()?;
        stream.sink.flush();
        // A stream given up ends at once, so that the app says so while the run goes on.
        let given_up = stream.recorder.viewer_problem().is_some();
        if self.running() && !given_up { None } else { self.end_stream() }
    }

    /// Ends the stream with the run as far as it went (its metrics so far), when there was one: where it
    /// went, or what went wrong.
    pub fn end_stream(&mut self) -> Option<Result<String, String>> {
        let Stream { recorder, sink } = self.stream.take()?;
        let finished = sink.finish(&self.sim.metrics()).and_then(|()| recorder.finish());
        Some(match finished {
            Ok(f) => f.viewer.unwrap_or_else(|| Err("no viewer".into())).map(|url| format!("streamed to {url}")),
            Err(e) => Err(format!("streaming failed: {e}")),
        })
    }

    /// Advances towards simulated time `t`, spending at most `budget` of wall time. Returns the simulated
    /// time actually advanced.
    pub fn advance_to(&mut self, t: f64, budget: Duration) -> f64 {
        let start = Instant::now();
        let before = self.time();
        let target = ((t / self.sim.dt()).round() as usize).min(self.sim.total_steps());
        while self.sim.steps_done() < target {
            if !self.step() {
                break;
            }
            if self.sim.steps_done().is_multiple_of(256) && start.elapsed() > budget {
                break;
            }
        }
        let advanced = self.time() - before;
        if let Some(r) = &self.last {
            // A rotor turning at ω appears to turn at ω/400: hover (1566 rad/s) is about 0.6 turns a second,
            // each the way it spins (c_i = +1 is clockwise seen from above, negative about +z). A stopped
            // rotor (effectiveness 0) stands still.
            let spins = self.layout.spins;
            for (i, (angle, w)) in self.rotor_angles.iter_mut().zip(r.rotor_speed.unwrap_or_default()).enumerate() {
                let direction = if r.rotor_effectiveness[i] == 0.0 { 0.0 } else { -spins[i] as f32 };
                *angle = (*angle + direction * (w * advanced / 400.0) as f32) % std::f32::consts::TAU;
            }
        }
        advanced
    }

    /// The kept step closest to time `t` (for the scrubber), or the latest one.
    pub fn record_at(&self, t: Option<f64>) -> Option<&StepRecord> {
        let Some(t) = t else { return self.last.as_ref() };
        let records = &self.history.records;
        let i = records.partition_point(|r| r.t < t);
        records.get(i.min(records.len().saturating_sub(1)))
    }
}
