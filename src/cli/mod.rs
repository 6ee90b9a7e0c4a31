//! The `quadsim` command line: parsing, and one function per subcommand. `main` only calls [`main`].

mod analysis;
pub mod args;
mod bench;
mod codegen;
mod console;
mod csv;
mod design;
mod margins;
mod px4;
mod run;
mod table;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::control::ControllerKind;
use crate::scenario::Setting;
use args::ViewerArgs;
use console::tell;

/// Quadrotor flight-control simulator: the SMC-IESO controller of Electronics 2025, 14, 4416, and its
/// baselines.
#[derive(Debug, Parser)]
#[command(name = "quadsim", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Options shared by the commands that load a scenario.
#[derive(Debug, clap::Args, Clone)]
pub struct ScenarioArgs {
    /// Scenario file (TOML), e.g. scenarios/paper_spiral.toml.
    pub scenario: PathBuf,
    /// Override a scenario key, e.g. --set vehicle.mass=1.4 --set controller.position.k_s=[1,1,1].
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<Setting>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one scenario, print its metrics and optionally record it.
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Controller: smc-ieso, smc-eso, smc, pid, pid-eso, se3, se3-eso or px4 (default: the scenario's).
        #[arg(long, value_name = "NAME")]
        controller: Option<ControllerKind>,
        /// Write a Rerun recording (`-`: standard output, when it is not a terminal).
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
        /// Log every series of the recording at most this often (Hz), for long runs.
        #[arg(long, value_name = "HZ")]
        rrd_rate: Option<f64>,
        #[command(flatten)]
        viewer: ViewerArgs,
        /// Write the metrics as JSON (`-`: standard output).
        #[arg(long, value_name = "PATH")]
        metrics: Option<PathBuf>,
        /// Write every step as CSV (`-`: standard output).
        #[arg(long, value_name = "PATH")]
        csv: Option<PathBuf>,
    },
    /// Print the effective scenario (the file over the defaults, with every --set applied) as TOML that
    /// `quadsim run` loads as it is.
    Show {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Controller: smc-ieso, smc-eso, smc, pid, pid-eso, se3, se3-eso or px4 (default: the scenario's).
        #[arg(long, value_name = "NAME")]
        controller: Option<ControllerKind>,
    },
    /// Print every loop's gain, phase and delay margins with their crossovers, and the observers' poles,
    /// from the linear model of the controller as it runs (control period, hold, latency, motor lag).
    Margins {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Controller: smc-ieso, smc-eso, smc, pid, pid-eso, se3, se3-eso or px4 (default: the scenario's).
        #[arg(long, value_name = "NAME")]
        controller: Option<ControllerKind>,
        /// Write the margins and the observers' reports as JSON (`-`: standard output).
        #[arg(long, value_name = "PATH")]
        json: Option<PathBuf>,
    },
    /// Write the scenario's controller for another tool: with --lang c or rust, the controller as code for a
    /// flight computer, with a replay of the run and a check that the code gives quadsim's commands; with
    /// --format px4-params, QGroundControl's parameter file of its [controller.px4] (every parameter quadsim
    /// holds, PX4's names, values and types), which QGC loads.
    Export {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// The controller as code: c (C99) or rust (a no_std crate); --out is then a new folder.
        #[arg(long, value_name = "LANG", conflicts_with = "format", required_unless_present = "format")]
        lang: Option<crate::codegen::Language>,
        /// A file for another tool: px4-params.
        #[arg(long, value_name = "FORMAT")]
        format: Option<String>,
        /// With --lang: the controller to export (default: the scenario's): smc-ieso, smc-eso, smc, pid or
        /// pid-eso.
        #[arg(long, value_name = "NAME")]
        controller: Option<ControllerKind>,
        /// With --lang: how much of the run the replay holds, from its start (s; default 10, or the run's
        /// duration when shorter).
        #[arg(long, value_name = "S")]
        replay_seconds: Option<f64>,
        /// The file (--format) or new folder (--lang) to write; refused where it exists.
        #[arg(long, value_name = "PATH")]
        out: PathBuf,
    },
    /// Read a QGroundControl parameter file (.params) into the scenario's [controller.px4], fly px4, and write
    /// the scenario; the parameters quadsim does not model are listed and ignored.
    Import {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// The .params file QGroundControl saved (vehicle id, component id, name, value, type per line).
        #[arg(long = "px4-params", value_name = "FILE.params")]
        px4_params: PathBuf,
        /// The scenario file to write.
        #[arg(long, value_name = "FILE.toml")]
        out: PathBuf,
    },
    /// Derive a complete set of gains for the scenario's vehicle, control rate and latency (loop bandwidths
    /// from the motor, the rate and the rotors' authority; pole placement; observers from the loops), checked
    /// on the loop model until every loop keeps 30° of phase and two control periods of delay margin, and
    /// write the scenario with them.
    Design {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Controller: smc-ieso, smc-eso, smc, pid, pid-eso, se3, se3-eso or px4 (default: the scenario's).
        #[arg(long, value_name = "NAME")]
        controller: Option<ControllerKind>,
        /// The scenario file to write, with the designed gains and a header saying how they were derived.
        #[arg(long, value_name = "FILE.toml")]
        out: PathBuf,
    },
    /// Run several controllers on one scenario and print one table.
    Compare {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Comma-separated controllers.
        #[arg(
            long,
            alias = "controller",
            value_delimiter = ',',
            default_value = "smc-ieso,smc-eso,smc,pid,pid-eso,se3,se3-eso,px4"
        )]
        controllers: Vec<ControllerKind>,
        /// Write one Rerun recording holding every run (`-`: standard output, when it is not a terminal).
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
        /// Log every series of the recording at most this often (Hz), for long runs.
        #[arg(long, value_name = "HZ")]
        rrd_rate: Option<f64>,
        #[command(flatten)]
        viewer: ViewerArgs,
        /// Write the metrics as JSON, keyed by controller (`-`: standard output).
        #[arg(long, value_name = "PATH")]
        metrics: Option<PathBuf>,
    },
    /// Open the desktop app (the default without a command).
    #[cfg(feature = "gui")]
    Gui {
        /// Scenario file (default: the paper's experiment).
        scenario: Option<PathBuf>,
        /// Override a scenario key, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<Setting>,
        /// Render the window once to this PNG and exit.
        #[arg(long, value_name = "PNG")]
        screenshot: Option<PathBuf>,
        /// Simulated time of the screenshot (s).
        #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
        at: f64,
        /// Window size, WxH pixels.
        #[arg(long, value_name = "WxH")]
        size: Option<String>,
        /// Start with "Stream to Rerun" on: the live run streams to this viewer as it plays.
        #[command(flatten)]
        viewer: ViewerArgs,
    },
    /// Run a grid over scenario keys in parallel and picture a metric over it.
    Sweep {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        args: args::SweepArgs,
    },
    /// Seeded random mismatch and disturbance draws, run in parallel, with statistics and histograms.
    Montecarlo {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        args: args::MonteCarloArgs,
    },
    /// Tune gains with Nelder–Mead against a weighted sum of metrics.
    Tune {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        args: args::TuneArgs,
    },
    /// Regenerate the paper's Figures 3–10 and a reproduction report.
    Report {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        args: args::ReportArgs,
    },
    /// Frequency response of disturbance rejection, ESO against IESO, with the linear predictions.
    Freqresp {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        args: args::FreqRespArgs,
    },
    /// Merge the shards of a `montecarlo` or `sweep` run with `--shard K/N` into the files the unsharded
    /// run writes.
    Merge {
        /// Folder for the merged results.csv, results.json and pictures.
        out: PathBuf,
        /// The shards' folders (their --out) or shard files; all N of them.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Also write one recording of the best and worst runs (re-flown from the merged table).
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
        /// How many best and how many worst runs go into the recording.
        #[arg(long, default_value_t = crate::analysis::Outputs::RRD_RUNS, value_name = "N")]
        rrd_runs: usize,
        #[command(flatten)]
        viewer: ViewerArgs,
    },
    /// Measure the simulation's speed (ns per step, ns per controller update, recording cost).
    Bench {
        /// Scenario file (default: the paper's experiment).
        scenario: Option<PathBuf>,
        /// Timed repetitions of the whole run.
        #[arg(long, default_value_t = 20)]
        repeat: usize,
    },
}

/// Runs the command line and returns the process exit code: 0 success, 1 a run diverged, 2 bad input or
/// an output that cannot be written.
pub fn main() -> ExitCode {
    main_with_args(std::env::args_os())
}

/// [`main`] on `args` (the program's name first): the command line of a program that links quadsim, say
/// one that registers a plug-in controller first ([`crate::control::plugins::register`]).
pub fn main_with_args(args: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    let args: Vec<std::ffi::OsString> = args.into_iter().collect();
    let cli = Cli::parse_from(&args);
    let activity: Vec<String> = args.iter().skip(1).map(|a| a.to_string_lossy().into_owned()).collect();
    crate::support::output::set_activity(if activity.is_empty() { "gui".to_string() } else { activity.join(" ") });
    if let Err(err) = crate::support::output::install_signal_handlers() {
        tell!("warning: {err:#}; Ctrl-C may leave partial files behind");
    }
    let result = match cli.command {
        Some(command) => dispatch(command),
        None => run::default_command(),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            tell!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}

fn dispatch(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Run { scenario, controller, rrd, rrd_rate, viewer, metrics, csv } => {
            let paths = run::OutputPaths {
                rrd: rrd.as_deref(),
                viewer: viewer.request().viewer_or_warn(),
                rrd_rate,
                metrics: metrics.as_deref(),
                csv: csv.as_deref(),
            };
            run::run(&scenario, controller, paths)
        }
        Command::Compare { scenario, controllers, rrd, rrd_rate, viewer, metrics } => {
            let paths = run::OutputPaths {
                rrd: rrd.as_deref(),
                viewer: viewer.request().viewer_or_warn(),
                rrd_rate,
                metrics: metrics.as_deref(),
                csv: None,
            };
            run::compare(&scenario, &controllers, paths)
        }
        Command::Show { scenario, controller } => run::show(&scenario, controller),
        Command::Margins { scenario, controller, json } => margins::margins(&scenario, controller, json.as_deref()),
        Command::Design { scenario, controller, out } => design::design(&scenario, controller, &out),
        Command::Export { scenario, lang, format, controller, replay_seconds, out } => match (lang, format) {
            (Some(lang), _) => codegen::export(&scenario, lang, controller, replay_seconds, &out),
            (None, Some(format)) => {
                if controller.is_some() || replay_seconds.is_some() {
                    console::tell!("warning: --controller and --replay-seconds act only with --lang; ignored");
                }
                px4::export(&scenario, &format, &out)
            }
            (None, None) => unreachable!("clap requires --lang or --format"),
        },
        Command::Import { scenario, px4_params, out } => px4::import(&scenario, &px4_params, &out),
        Command::Bench { scenario, repeat } => bench::bench(scenario.as_deref(), repeat),
        Command::Sweep { scenario, args } => analysis::run_sweep(&scenario, &args),
        Command::Montecarlo { scenario, args } => analysis::run_montecarlo(&scenario, &args),
        Command::Tune { scenario, args } => analysis::run_tune(&scenario, &args),
        Command::Report { scenario, args } => analysis::run_report(&scenario, &args),
        Command::Freqresp { scenario, args } => analysis::run_freqresp(&scenario, &args),
        Command::Merge { out, shards, rrd, rrd_runs, viewer } => {
            analysis::run_merge(&shards, crate::analysis::Outputs { dir: out, rrd, rrd_runs, viewer: viewer.request() })
        }
        #[cfg(feature = "gui")]
        Command::Gui { scenario, overrides, screenshot, at, size, viewer } => {
            let (viewer, viewer_error) = match viewer.request().viewer() {
                Ok(v) => (v, None),
                Err(e) => {
                    tell!(
                        "warning: {}; the app opens with Stream to Rerun off",
                        crate::record::ViewerRequest::explain(&e)
                    );
                    (None, Some(e.to_string()))
                }
            };
            crate::gui::launch(crate::gui::GuiArgs {
                scenario,
                overrides,
                screenshot,
                at,
                size: size.as_deref().map(crate::gui::parse_size).transpose()?,
                viewer,
                viewer_error,
            })
        }
    }
}
