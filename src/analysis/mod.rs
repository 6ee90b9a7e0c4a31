//! Tuning and analysis on the simulation core: grid sweeps, Monte Carlo, automatic tuning, the paper's
//! figures and report, and the frequency response of disturbance rejection. Every command runs its points
//! in parallel (rayon), writes `results.csv` and `results.json` (one row per run: the varied keys, then the
//! metrics), its pictures, and optionally one recording.

pub mod band;
pub mod bandwidth;
pub mod belief;
pub mod design;
pub mod freqresp;
pub mod margins;
pub mod montecarlo;
pub mod noise_probe;
pub mod paper;
pub mod plot;
pub mod report;
pub mod shard;
pub mod spec;
pub mod sweep;
pub mod tune;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::control::ControllerKind;
use crate::metrics::Metrics;
use crate::record::{Destination, Recorder, ViewerRequest};
use crate::scenario::Scenario;
use crate::sim::Simulation;
use crate::support::output::Output;
use spec::Value;

/// Where a study's outputs go: the folder for `results.csv`, `results.json` and the pictures, and
/// optionally one recording of its best and worst runs (a file and/or a viewer).
#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    pub dir: PathBuf,
    /// A recording file of the chosen runs.
    pub rrd: Option<PathBuf>,
    /// How many best and how many worst runs the recording holds (sweep, montecarlo, freqresp).
    pub rrd_runs: usize,
    pub viewer: ViewerRequest,
}

impl Outputs {
    /// How many best and worst runs a recording holds unless told.
    pub const RRD_RUNS: usize = 3;

    /// The tables and pictures in `dir`, and no recording.
    pub fn folder(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into(), rrd: None, rrd_runs: Self::RRD_RUNS, viewer: ViewerRequest::default() }
    }

    /// True when a recording is asked for, to a file or a viewer.
    pub fn records(&self) -> bool {
        self.rrd.is_some() || self.viewer.connect.is_some() || self.viewer.spawn
    }

    /// Creates the output folder and checks it is writable, opens the recording file and connects the
    /// viewer (one that cannot be reached is a warning), before any simulation: where the recording goes,
    /// if anywhere.
    pub fn prepare(&self) -> Result<Option<Destination>> {
        let dir = &self.dir;
        if dir.exists() && !dir.is_dir() {
            anyhow::bail!("--out {}: is not a folder; give a folder for the results", dir.display());
        }
        std::fs::create_dir_all(dir).with_context(|| format!("--out {}: cannot create the folder", dir.display()))?;
        drop(
            Output::create("--out", &dir.join("results.json"))
                .with_context(|| format!("--out {}: the folder is not writable", dir.display()))?,
        );
        let file = self.rrd.as_deref().map(|p| Output::create_binary("--rrd", p)).transpose()?;
        Ok(Destination::of(file, self.viewer.viewer_or_warn()))
    }
}

/// A study's identity, for checking that shards and chunks belong together: its options serialised
/// (JSON, fields in declaration order), independent of how they were spelled on a command line.
pub fn fingerprint_of(study: &impl serde::Serialize) -> String {
    serde_json::to_string(study).expect("a study serialises")
}

/// One run of a table: its controller, the keys it varied, and its metrics.
#[derive(Clone, Debug)]
pub struct Row {
    pub controller: ControllerKind,
    pub keys: Vec<(String, Value)>,
    pub metrics: Metrics,
}

/// A run to make: the base scenario with these keys set.
#[derive(Clone, Debug)]
pub struct Job {
    pub controller: ControllerKind,
    pub keys: Vec<(String, Value)>,
}

impl Job {
    /// The scenario of this run, validated.
    pub fn scenario(&self, base: &Scenario) -> Result<Scenario> {
        let context = || {
            let keys: Vec<String> = self.keys.iter().map(|(k, v)| v.assignment(k)).collect();
            format!("the point {} is not a valid scenario", keys.join(" "))
        };
        let settings: Vec<_> =
            self.keys.iter().map(|(k, v)| v.setting(k)).collect::<Result<_, _>>().with_context(context)?;
        let mut scenario = base.with_settings(&settings).with_context(context)?;
        scenario.controller.kind = self.controller;
        Ok(scenario)
    }
}

/// A progress bar on a terminal, nothing otherwise.
pub fn progress(len: usize, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, {per_sec}, eta {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// Runs every job on all cores, in order of the jobs whatever the thread count. Every job's scenario is
/// validated before anything runs.
pub fn run_jobs(base: &Scenario, jobs: &[Job], what: &str) -> Result<Vec<Row>> {
    let scenarios: Vec<Scenario> = jobs.iter().map(|j| j.scenario(base)).collect::<Result<_>>()?;
    let bar = progress(jobs.len(), what);
    let rows = jobs
        .par_iter()
        .zip(scenarios.par_iter())
        .map(|(job, scenario)| {
            let metrics = Simulation::new(scenario).run(&mut ());
            bar.inc(1);
            Row { controller: job.controller, keys: job.keys.clone(), metrics }
        })
        .collect();
    bar.finish_and_clear();
    Ok(rows)
}

/// The rows of `results.json`: the controller, the varied keys, then the metrics (their JSON, without the
/// controller and the observers' reports).
pub fn table_rows(rows: &[Row]) -> Vec<serde_json::Value> {
    rows.iter()
        .map(|row| {
            let mut object = serde_json::Map::new();
            object.insert("controller".into(), row.controller.name().into());
            for (key, value) in &row.keys {
                object.insert(key.clone(), value.into());
            }
            if let serde_json::Value::Object(metrics) = serde_json::to_value(&row.metrics).expect("metrics serialise") {
                for (k, v) in metrics {
                    if k != "controller" && k != "observers" {
                        object.insert(k, v);
                    }
                }
            }
            serde_json::Value::Object(object)
        })
        .collect()
}

/// Writes `results.csv` and `results.json` into `dir`.
pub fn write_tables(dir: &Path, rows: &[Row]) -> Result<(PathBuf, PathBuf)> {
    let json_rows = table_rows(rows);
    let json_path = dir.join("results.json");
    Output::create("--out", &json_path)?.commit_bytes(serde_json::to_string_pretty(&json_rows)?.as_bytes())?;

    // CSV: the same columns, arrays spread over `name[i]` columns.
    let mut header: Vec<String> = Vec::new();
    let mut lines: Vec<Vec<String>> = Vec::new();
    for object in &json_rows {
        let mut cells: Vec<(String, String)> = Vec::new();
        for (k, v) in object.as_object().expect("an object") {
            match v {
                serde_json::Value::Array(items) => {
                    for (i, item) in items.iter().enumerate() {
                        cells.push((format!("{k}[{i}]"), csv_cell(item)));
                    }
                }
                other => cells.push((k.clone(), csv_cell(other))),
            }
        }
        if header.is_empty() {
            header = cells.iter().map(|(k, _)| k.clone()).collect();
        }
        lines.push(
            header
                .iter()
                .map(|h| cells.iter().find(|(k, _)| k == h).map(|(_, v)| v.clone()).unwrap_or_default())
                .collect(),
        );
    }
    let mut csv = header.join(",");
    csv.push('\n');
    for line in lines {
        csv.push_str(&line.join(","));
        csv.push('\n');
    }
    let csv_path = dir.join("results.csv");
    Output::create("--out", &csv_path)?.commit_bytes(csv.as_bytes())?;
    Ok((csv_path, json_path))
}

fn csv_cell(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => format!("\"{}\"", s.replace('"', "\"\"")),
        serde_json::Value::Array(items) => items.iter().map(csv_cell).collect::<Vec<_>>().join(";"),
        other => other.to_string(),
    }
}

/// Writes one recording holding the chosen runs, each under its own label, re-simulated and streamed in.
/// Each run's entity name carries its varied values (`smc-ieso-best1-run0003-k_s-1.25`), and its recording
/// properties (`__properties/<name>`) hold every varied key with its value. Returns the file written, if
/// one was asked for; how the viewer's stream went is said on standard error.
pub fn record(to: Destination, base: &Scenario, runs: &[(String, Job)]) -> Result<Option<PathBuf>> {
    let names: Vec<String> = runs.iter().map(|(label, job)| run_name(label, &job.keys)).collect();
    let labels: Vec<&str> = names.iter().map(String::as_str).collect();
    let recorder = Recorder::create(to, base, &labels)?;
    for (name, (_, job)) in names.iter().zip(runs) {
        let scenario = job.scenario(base)?;
        let mut varied: Vec<(String, String)> = job.keys.iter().map(|(k, v)| (k.clone(), v.text())).collect();
        varied.push(("controller.kind".into(), job.controller.name().into()));
        recorder.log_properties(name, &varied)?;
        let mut sink = recorder.run_sink(name, scenario.sim.dt);
        let metrics = Simulation::new(&scenario).run(&mut sink);
        sink.finish(&metrics)?;
    }
    let finished = recorder.finish()?;
    if let Some(note) = finished.viewer_note() {
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "{note}");
    }
    Ok(finished.file.map(PathBuf::from))
}

/// A run's entity name: its label, then each varied key's last segment and value, in the characters an
/// entity path keeps as they are (letters, digits, `-`, `_`, `.`). The per-run seed is left out.
fn run_name(label: &str, keys: &[(String, Value)]) -> String {
    let mut name = label.to_string();
    for (key, value) in keys.iter().filter(|(k, _)| k != "sim.seed") {
        let last = key.rsplit('.').next().unwrap_or(key);
        let value = match value {
            Value::Vector(v) if v.windows(2).all(|w| w[0] == w[1]) => spec::short(v[0]),
            Value::Vector(v) => v.iter().map(|x| spec::short(*x)).collect::<Vec<_>>().join("_"),
            other => spec::short(other.scalar()),
        };
        name += &format!("-{last}-{value}");
    }
    name.chars().map(|c| if c.is_alphanumeric() || matches!(c, '_' | '-' | '.') { c } else { '_' }).collect()
}

/// Picks, for each controller, its best and worst `n` rows by `key` (lower is better; NaN counts as
/// worst), as jobs labelled `<controller>-best1-run0007`.
pub fn best_and_worst(rows: &[Row], n: usize, key: impl Fn(&Row) -> f64) -> Vec<(String, Job)> {
    let score = |i: usize| {
        let v = key(&rows[i]);
        if v.is_nan() { f64::INFINITY } else { v }
    };
    let mut controllers: Vec<ControllerKind> = Vec::new();
    for r in rows {
        if !controllers.contains(&r.controller) {
            controllers.push(r.controller);
        }
    }
    let mut chosen: Vec<(String, usize)> = Vec::new();
    for c in controllers {
        let mut order: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].controller == c).collect();
        order.sort_by(|&a, &b| score(a).total_cmp(&score(b)));
        for (k, &i) in order.iter().take(n).enumerate() {
            chosen.push((format!("{}-best{}-run{i:04}", c.name(), k + 1), i));
        }
        for (k, &i) in order.iter().rev().take(n).enumerate() {
            if !chosen.iter().any(|(_, j)| *j == i) {
                chosen.push((format!("{}-worst{}-run{i:04}", c.name(), k + 1), i));
            }
        }
    }
    chosen
        .into_iter()
        .map(|(label, i)| (label, Job { controller: rows[i].controller, keys: rows[i].keys.clone() }))
        .collect()
}
