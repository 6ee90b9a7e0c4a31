//! `quadsim run` and `quadsim compare`.

use std::path::Path;
use std::process::ExitCode;

use super::console::{say, tell};
use anyhow::{Result, bail};
use rayon::prelude::*;

use super::ScenarioArgs;
use super::{csv, table};
use crate::control::ControllerKind;
use crate::metrics::Metrics;
use crate::record::{Destination, Recorder, Viewer};
use crate::scenario::Scenario;
use crate::sim::Simulation;
use crate::support::output::Output;

/// With no subcommand: the desktop app when built in, else a pointer to the headless commands.
pub fn default_command() -> Result<ExitCode> {
    #[cfg(feature = "gui")]
    {
        crate::gui::launch(crate::gui::GuiArgs::default())
    }
    #[cfg(not(feature = "gui"))]
    {
        tell!(
            "quadsim was built without the desktop app (feature `gui`). Try:\n  \
             quadsim run scenarios/paper_spiral.toml --rrd paper.rrd\n  quadsim --help"
        );
        Ok(ExitCode::from(2))
    }
}

/// Loads the scenario with its overrides, and the controller given by `--controller`.
/// Prints the scenario's warnings once (an empty metric window, a tilt limit given in radians, ...).
pub fn load(args: &ScenarioArgs, kind: Option<ControllerKind>) -> Result<Scenario> {
    let mut scenario = Scenario::load(&args.scenario, &args.overrides)?;
    if let Some(kind) = kind {
        scenario.controller.kind = kind;
    }
    for warning in scenario.warnings() {
        tell!("warning: {warning}");
    }
    Ok(scenario)
}

/// `quadsim show`: the effective scenario as loadable TOML.
pub fn show(args: &ScenarioArgs, controller: Option<ControllerKind>) -> Result<ExitCode> {
    let scenario = load(args, controller)?;
    say!(
        "# The effective scenario of {}{}: every key, defaults included.\n\
         # [model] keys left out equal the vehicle's; quadsim run loads this file as it is.",
        args.scenario.display(),
        args.overrides.iter().map(|o| format!(" --set {o}")).collect::<String>()
    );
    say!("{}", vehicle_header(&scenario));
    say!("{}", scenario.to_toml().trim_end());
    Ok(ExitCode::SUCCESS)
}

/// The vehicle's preset, actuation and derived figures, as TOML comments.
fn vehicle_header(scenario: &Scenario) -> String {
    let v = &scenario.vehicle;
    let name = match v.preset {
        Some(preset) => format!("preset `{preset}`: {}", preset.description()),
        None => "quadsim's default vehicle (the paper's airframe)".to_string(),
    };
    let frame = format!("{} rotors, frame \"{}\"", v.params.rotor_count(), v.params.frame);
    let mut lines = vec![format!("# The vehicle: {name}; {frame}; actuation \"{}\".", v.actuation)];
    if v.actuation == crate::model::Actuation::Wrench {
        lines.push(
            "#   the ideal wrench: thrust and torques act as commanded; the rotor figures below do not bind".into(),
        );
    }
    let figures = crate::model::figures::Figures::of(&v.params, &v.rotors);
    lines.extend(figures.lines(&v.rotors).into_iter().map(|l| format!("#   {l}")));
    lines.join("\n")
}

/// A run's metrics as the `--metrics` file holds them: every metric of the registry, then `loop_margins`,
/// the loop model's margins of `scenario` flown by `kind` (as `quadsim margins` prints them, from the same
/// code; computed here, once per file, not in every run of a sweep).
fn with_margins(metrics: &Metrics, scenario: &Scenario, kind: ControllerKind) -> Result<serde_json::Value> {
    let mut json = serde_json::to_value(metrics)?;
    let mut flown = scenario.clone();
    flown.controller.kind = kind;
    if let serde_json::Value::Object(map) = &mut json {
        map.insert("loop_margins".into(), serde_json::to_value(crate::analysis::margins::report(&flown))?);
    }
    Ok(json)
}

/// Prints a warning for each unstable observer; the run goes on.
fn warn_unstable(sim: &Simulation) {
    for report in sim.observer_reports() {
        if let Some(violation) = report.violation() {
            tell!("warning: {violation}; the run goes on so that you can see what instability does");
        }
    }
}

fn divergence_error(metrics: &[&Metrics]) -> Option<String> {
    let lines: Vec<String> = metrics
        .iter()
        .filter_map(|m| {
            m.divergence_time_s.map(|t| {
                format!(
                    "{} diverged at t = {t:.3} s: {}",
                    m.controller,
                    m.divergence_cause.as_deref().unwrap_or("unknown cause")
                )
            })
        })
        .collect();
    (!lines.is_empty()).then(|| {
        format!(
            "{}. The outputs asked for hold the run up to that moment, with `diverged: true` in the metrics.",
            lines.join("; ")
        )
    })
}

/// Where `run` and `compare` write, opened before anything is simulated.
pub struct Outputs {
    pub rrd: Option<Recorder>,
    pub metrics: Option<Output>,
    pub csv: Option<Output>,
}

/// The output flags of `run` and `compare`.
#[derive(Clone, Default)]
pub struct OutputPaths<'a> {
    pub rrd: Option<&'a Path>,
    /// The viewer the recording streams to (`--connect`, `--spawn`), beside or instead of the file.
    pub viewer: Option<Viewer>,
    pub rrd_rate: Option<f64>,
    pub metrics: Option<&'a Path>,
    pub csv: Option<&'a Path>,
}

impl OutputPaths<'_> {
    /// Opens every output, so that an unwritable one is reported before anything is simulated; then a
    /// long run's recording is estimated, refused when it cannot fit and announced when it is large.
    pub fn open(&self, scenario: &Scenario, kinds: &[ControllerKind]) -> Result<Outputs> {
        if let Some(hz) = self.rrd_rate
            && !(hz.is_finite() && hz > 0.0)
        {
            bail!("--rrd-rate {hz}: give a rate above zero, in Hz (e.g. 100)");
        }
        let rrd = self.rrd.map(|p| Output::create_binary("--rrd", p)).transpose()?;
        let metrics = self.metrics.map(|p| Output::create("--metrics", p)).transpose()?;
        let csv = self.csv.map(|p| Output::create("--csv", p)).transpose()?;
        if let Some(path) = self.rrd {
            self.judge_size(path, scenario, kinds)?;
        }
        let labels: Vec<&str> = kinds.iter().map(|k| k.name()).collect();
        let labels = labels.as_slice();
        let rrd = Destination::of(rrd, self.viewer.clone())
            .map(|to| Recorder::create(to, scenario, labels).map(|r| r.with_rate(self.rrd_rate)))
            .transpose()?;
        Ok(Outputs { rrd, metrics, csv })
    }

    /// A long run's recording to a file at `path`, estimated: an error when it cannot fit, a warning when
    /// it is large. Standard output, a device and a FIFO hold what they are given; an estimate that cannot
    /// be made (a temporary folder that cannot be written) is said and the run goes on.
    fn judge_size(&self, path: &Path, scenario: &Scenario, kinds: &[ControllerKind]) -> Result<()> {
        let regular =
            std::fs::canonicalize(path).ok().and_then(|p| std::fs::metadata(p).ok()).is_none_or(|m| m.is_file());
        if path.as_os_str() == "-" || !regular {
            return Ok(());
        }
        let bytes = match crate::record::estimate::recording_size(scenario, kinds, self.rrd_rate) {
            Ok(Some(bytes)) => bytes,
            Ok(None) => return Ok(()),
            Err(e) => {
                tell!("warning: --rrd {}: the recording's size could not be estimated ({e:#})", path.display());
                return Ok(());
            }
        };
        let free = crate::record::estimate::free_space(path);
        if let Some(warning) = crate::record::estimate::judge(&path.display().to_string(), bytes, free)? {
            tell!("warning: {warning}");
        }
        Ok(())
    }
}

/// Where a recording went: its file on standard output, its viewer on standard error.
fn tell_finished(finished: &crate::record::Finished) {
    if let Some(path) = &finished.file {
        say!("recording: {path}");
    }
    if let Some(note) = finished.viewer_note() {
        tell!("{note}");
    }
}

/// `quadsim run`.
pub fn run(args: &ScenarioArgs, controller: Option<ControllerKind>, paths: OutputPaths) -> Result<ExitCode> {
    let scenario = load(args, controller)?;
    let kind = scenario.controller.kind;
    let outputs = paths.open(&scenario, &[kind])?;

    // The run streams into its outputs as it goes: memory does not grow with its length.
    let mut sim = Simulation::new(&scenario);
    warn_unstable(&sim);
    let mut recording = outputs.rrd.as_ref().map(|r| r.run_sink(kind.name(), scenario.sim.dt));
    let rotors = scenario.vehicle.params.rotor_count();
    let mut csv = outputs.csv.map(|out| csv::CsvSink::new(out, rotors));
    let metrics = sim.run(&mut (&mut recording, &mut csv));

    say!("quadsim run: {} — {}", args.scenario.display(), scenario.description);
    say!("{}", metrics.status_line());
    for warning in metrics.warnings() {
        tell!("warning: {warning}");
    }
    table::print_run(&metrics);
    if scenario.is_paper_experiment() {
        table::print_table4(&metrics);
    }

    if let (Some(recorder), Some(recording)) = (outputs.rrd, recording) {
        recording.finish(&metrics)?;
        tell_finished(&recorder.finish()?);
    }
    if let Some(file) = outputs.metrics {
        let json = with_margins(&metrics, &scenario, kind)?;
        say!("metrics: {}", file.commit_bytes(serde_json::to_string_pretty(&json)?.as_bytes())?);
    }
    if let Some(csv) = csv {
        say!("csv: {}", csv.finish()?);
    }
    if let Some(message) = divergence_error(&[&metrics]) {
        tell!("error: {message}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// `quadsim compare`.
pub fn compare(args: &ScenarioArgs, kinds: &[ControllerKind], paths: OutputPaths) -> Result<ExitCode> {
    if kinds.is_empty() {
        bail!("--controllers: give at least one controller");
    }
    let scenario = load(args, None)?;
    let outputs = paths.open(&scenario, kinds)?;
    let sims: Vec<Simulation> = kinds.iter().map(|&kind| Simulation::with_controller(&scenario, kind)).collect();
    for sim in &sims {
        warn_unstable(sim);
    }

    // Each run streams into the recording from its own thread.
    let dt = scenario.sim.dt;
    let runs: Vec<Result<Metrics>> = sims
        .into_par_iter()
        .map(|mut sim| {
            let mut recording = outputs.rrd.as_ref().map(|r| r.run_sink(&sim.controller_name(), dt));
            let metrics = sim.run(&mut recording);
            if let Some(recording) = recording {
                recording.finish(&metrics)?;
            }
            Ok(metrics)
        })
        .collect();
    let runs: Vec<Metrics> = runs.into_iter().collect::<Result<_>>()?;

    say!("quadsim compare: {} — {}", args.scenario.display(), scenario.description);
    for m in &runs {
        say!("{}", m.status_line());
        for warning in m.warnings() {
            tell!("warning: {warning}");
        }
    }
    let all: Vec<&Metrics> = runs.iter().collect();
    table::print_compare(&all);

    if let Some(recorder) = outputs.rrd {
        tell_finished(&recorder.finish()?);
    }
    if let Some(file) = outputs.metrics {
        let object: serde_json::Map<String, serde_json::Value> = runs
            .iter()
            .zip(kinds)
            .map(|(m, &kind)| Ok((m.controller.clone(), with_margins(m, &scenario, kind)?)))
            .collect::<Result<_>>()?;
        say!("metrics: {}", file.commit_bytes(serde_json::to_string_pretty(&object)?.as_bytes())?);
    }
    if let Some(message) = divergence_error(&all) {
        tell!("error: {message}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
