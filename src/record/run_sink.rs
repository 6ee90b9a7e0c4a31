//! One run streamed into a recording as it goes ([`RunSink`]): its records buffered in chunks, and each
//! chunk's columns written from the signal table ([`crate::sim::signals`]) — every signal the run has, at
//! its rate — with the 3D pose, the events (faults, outages, a divergence) and, at the end, the flown path
//! and the metrics. The same code fills a [`super::SeriesTable`] in memory instead of a recording.

use glam::DVec3;
use rerun::{RecordingStream, Scalars, SeriesLines, TextDocument, TextLog, TimeColumn};

use super::world::{f32x3, log_belief, log_path, log_pose, log_wind};
use super::{RecordError, Result, SLOW_PERIOD, SeriesTable, paths};
use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sim::signals::{Presence, Rate, SIGNALS, Signal, Values};
use crate::sim::{StepRecord, StepSink};

/// Where a [`RunSink`] writes: a recording, or a [`SeriesTable`] in memory that receives the same time
/// series through the same code (the 3D world, events and metrics are the recording's alone).
pub(super) enum Target {
    Rerun(RecordingStream),
    Table(std::cell::RefCell<SeriesTable>),
}

/// Records per chunk a [`RunSink`] buffers before it writes them: memory stays flat in the run's length.
pub(super) const CHUNK_RECORDS: usize = 16_384;

/// One run streamed into a recording as it goes: a [`StepSink`] that buffers [`CHUNK_RECORDS`] records,
/// writes their columns and forgets them. What needs the whole run (the flown path, at the smooth rate,
/// and the metrics) is written by [`RunSink::finish`].
pub struct RunSink {
    pub(super) target: Target,
    pub(super) prefix: String,
    pub(super) label: String,
    /// Records between two samples of the series logged "every step", and of the smooth ones.
    pub(super) fast: usize,
    pub(super) slow: usize,
    pub(super) buffer: Vec<StepRecord>,
    /// Index, among all records this sink was given, of `buffer[0]`.
    pub(super) offset: usize,
    /// The flown path at the smooth rate: position and tracking error.
    pub(super) path: Vec<([f32; 3], f64)>,
    /// The world's series (air, rotor effectiveness, ground contact) have begun: from t = 0 when the scenario
    /// has such a world, else from the first chunk with wind, drag, a fault or a touch of the ground (a fault
    /// injected live), so that a recording of the paper's ideal world has none of them.
    pub(super) world_started: bool,
    /// Rotor effectiveness of the last record seen, to log each fault as an event.
    pub(super) effectiveness: crate::model::PerRotor,
    /// The mesh's turn onto the frame's arms (deg).
    pub(super) layout: crate::model::frame::Layout,
    /// In a recording of several runs, this run's colour: its series are shades of it, so that two runs'
    /// x (or φ) never share one colour in a view. None for a run alone, coloured by axis.
    pub(super) run_color: Option<[u8; 3]>,
    /// Log the world's series from the first chunk on (the scenario has a world).
    pub(super) world: bool,
    /// Log the sensors' samples and the belief (the scenario has sensing).
    pub(super) sensing: bool,
    /// The streak of lost position fixes under way: its first lost fix's time and how many were lost.
    pub(super) lost_streak: Option<(f64, usize)>,
    /// With `--rrd-rate`, the shortest time between two logged samples of a sensor (s), and each sensor's
    /// last logged sample time: sensors are thinned by their own samples, not by the step index.
    pub(super) sample_interval: f64,
    pub(super) last_sample: [std::cell::Cell<f64>; 5],
    pub(super) error: Option<RecordError>,
}

impl RunSink {
    pub(super) fn new(target: Target, prefix: String, label: &str, record_period: f64, rate: Option<f64>) -> Self {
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
            effectiveness: [1.0; crate::model::MAX_ROTORS],
            layout: crate::model::VehicleParams::default().layout(),
            run_color: None,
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
            run_color: self.run_color,
        };
        let head = &self.buffer[0];
        let eventful = |r: &StepRecord| {
            r.wind != DVec3::ZERO
                || r.drag_force != DVec3::ZERO
                || r.contact_force != DVec3::ZERO
                || r.rotor_effectiveness[..r.rotor_count].iter().any(|&e| e != 1.0)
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
                Presence::Rotors => (head.rotor_speed.is_some(), first),
                Presence::Battery => (head.battery.is_some(), first),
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
            log_pose(rec, &self.prefix, &w.smooth, first.then_some(&self.layout))?;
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
            let n = r.rotor_count;
            for (i, (&now, before)) in r.rotor_effectiveness[..n].iter().zip(&mut self.effectiveness).enumerate() {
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
pub(super) struct SeriesWriter<'a> {
    target: &'a Target,
    prefix: &'a str,
    label: &'a str,
    /// The chunk's records that the series logged "every step" keep (every one, or at `--rrd-rate`).
    every_step: Vec<&'a StepRecord>,
    /// Those the smooth series keep.
    smooth: Vec<&'a StepRecord>,
    /// All of the chunk's records (sensor samples are thinned by their own times).
    all: &'a [StepRecord],
    /// The run's colour in a recording of several runs.
    run_color: Option<[u8; 3]>,
}

/// The records of a chunk whose first record is the run's `offset`-th that a series sampled every `every`
/// records keeps: the run's phase, whatever the chunk boundaries.
pub(super) fn sampled(records: &[StepRecord], offset: usize, every: usize) -> Vec<&StepRecord> {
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
        let n = signal.len(self.all.first().map_or(0, |r| r.rotor_count));
        let names: Vec<String> = signal.names[..n].iter().map(|n| format!("{}{n}", self.label)).collect();
        let rec = match self.target {
            Target::Rerun(rec) => rec,
            Target::Table(table) => {
                table.borrow_mut().append(&entity, names, n, &rows);
                return Ok(());
            }
        };
        if first {
            let colors = match self.run_color {
                // Component k lightened towards white by k/n of the way: x darkest, z lightest.
                Some(base) => (0..n)
                    .map(|k| {
                        let t = 0.55 * k as f32 / n.max(1) as f32;
                        base.map(|c| (f32::from(c) + (255.0 - f32::from(c)) * t).round() as u8)
                    })
                    .collect(),
                None => signal.colors[..n].to_vec(),
            };
            rec.log_static(entity.as_str(), &SeriesLines::new().with_names(names).with_colors(colors))?;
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
