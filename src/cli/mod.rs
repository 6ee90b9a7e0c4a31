//! The `quadsim` command line: parsing, and one function per subcommand. `main` only calls [`main`].

mod bench;
mod csv;
mod run;
mod table;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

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
    pub overrides: Vec<String>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one scenario, print its metrics and optionally record it.
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Controller: smc-ieso, smc-eso, smc, pid or pid-eso (default: the scenario's).
        #[arg(long, value_name = "NAME")]
        controller: Option<String>,
        /// Write a Rerun recording.
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
        /// Write the metrics as JSON.
        #[arg(long, value_name = "PATH")]
        metrics: Option<PathBuf>,
        /// Write every step as CSV.
        #[arg(long, value_name = "PATH")]
        csv: Option<PathBuf>,
    },
    /// Run several controllers on one scenario and print one table.
    Compare {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Comma-separated controllers.
        #[arg(long, value_delimiter = ',', default_value = "smc-ieso,smc-eso,smc,pid,pid-eso")]
        controllers: Vec<String>,
        /// Write one Rerun recording holding every run.
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
        /// Write the metrics as JSON, keyed by controller.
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
        overrides: Vec<String>,
        /// Render the window once to this PNG and exit.
        #[arg(long, value_name = "PNG")]
        screenshot: Option<PathBuf>,
        /// Simulated time of the screenshot (s).
        #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
        at: f64,
        /// Window size, WxH pixels.
        #[arg(long, value_name = "WxH")]
        size: Option<String>,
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
    let cli = Cli::parse();
    let result = match cli.command {
        Some(command) => dispatch(command),
        None => run::default_command(),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}

fn dispatch(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Run { scenario, controller, rrd, metrics, csv } => {
            run::run(&scenario, controller.as_deref(), rrd.as_deref(), metrics.as_deref(), csv.as_deref())
        }
        Command::Compare { scenario, controllers, rrd, metrics } => {
            run::compare(&scenario, &controllers, rrd.as_deref(), metrics.as_deref())
        }
        Command::Bench { scenario, repeat } => bench::bench(scenario.as_deref(), repeat),
        #[cfg(feature = "gui")]
        Command::Gui { scenario, overrides, screenshot, at, size } => crate::gui::launch(crate::gui::GuiArgs {
            scenario,
            overrides,
            screenshot,
            at,
            size: size.as_deref().map(crate::gui::parse_size).transpose()?,
        }),
    }
}
