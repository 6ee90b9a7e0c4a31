//! The analysis commands' options as the command line spells them (clap), each turned into the plain
//! study and [`Outputs`] the library takes. The defaults are the studies' own constants, so a command
//! line and a library caller that leave an option out get the same study.

use std::path::PathBuf;

use crate::analysis::Outputs;
use crate::analysis::freqresp::FreqRespStudy;
use crate::analysis::montecarlo::MonteCarloStudy;
use crate::analysis::report::ReportStudy;
use crate::analysis::shard::ShardSpec;
use crate::analysis::spec::{GridAxis, MetricSelector, Objective, Variation};
use crate::analysis::sweep::SweepStudy;
use crate::analysis::tune::TuneStudy;
use crate::control::ControllerKind;
use crate::record::{DEFAULT_URL, ViewerRequest};

/// `--connect [URL]` and `--spawn`, as every command that records takes them.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ViewerArgs {
    /// Also stream the recording to a running Rerun viewer, live (default: the viewer's own address,
    /// rerun+http://127.0.0.1:9876/proxy); with --rrd, to both.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_URL)]
    pub connect: Option<String>,
    /// Start a Rerun viewer (`rerun` on the PATH) and stream to it; on the port of --connect's address
    /// when both are given.
    #[arg(long)]
    pub spawn: bool,
}

impl ViewerArgs {
    pub fn request(&self) -> ViewerRequest {
        ViewerRequest { connect: self.connect.clone(), spawn: self.spawn }
    }
}

/// Options shared by the analysis commands.
#[derive(Debug, clap::Args, Clone)]
pub struct OutputArgs {
    /// Folder for results.csv, results.json and the pictures.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also write one recording of the best and worst runs.
    #[arg(long, value_name = "PATH")]
    pub rrd: Option<PathBuf>,
    /// How many best and how many worst runs go into the recording.
    #[arg(long, default_value_t = Outputs::RRD_RUNS, value_name = "N")]
    pub rrd_runs: usize,
    #[command(flatten)]
    pub viewer: ViewerArgs,
}

impl OutputArgs {
    pub fn outputs(&self) -> Outputs {
        Outputs { dir: self.out.clone(), rrd: self.rrd.clone(), rrd_runs: self.rrd_runs, viewer: self.viewer.request() }
    }
}

/// `quadsim sweep`'s options.
#[derive(Clone, Debug, clap::Args)]
pub struct SweepArgs {
    /// A grid axis: KEY=START..END:N, KEY=START..END:N:log or KEY=[a,b,c]; repeat for more axes.
    #[arg(long = "grid", value_name = "KEY=SPEC", required = true)]
    pub axes: Vec<GridAxis>,
    /// Controllers to sweep, comma-separated (default: the scenario's).
    #[arg(long, alias = "controller", value_delimiter = ',', value_name = "NAMES")]
    pub controllers: Vec<ControllerKind>,
    /// Metrics to picture: NAME, NAME[i], NAME.max|mean|sum|norm (repeatable; the tables hold all).
    #[arg(long = "metric", value_name = "METRIC", default_values = SweepStudy::METRICS)]
    pub metrics: Vec<MetricSelector>,
    /// Run only part K of N (1 ≤ K ≤ N) and write it to --out as shard-K-of-N.cbor, for
    /// `quadsim merge` (array jobs).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<ShardSpec>,
    #[command(flatten)]
    pub output: OutputArgs,
}

impl SweepArgs {
    /// The study, with the scenario's controller where none was given.
    pub fn study(&self, scenario_kind: ControllerKind) -> SweepStudy {
        SweepStudy {
            axes: self.axes.clone(),
            controllers: kinds(&self.controllers, scenario_kind),
            metrics: self.metrics.clone(),
        }
    }
}

/// `quadsim montecarlo`'s options.
#[derive(Clone, Debug, clap::Args)]
pub struct MonteCarloArgs {
    /// Number of draws.
    #[arg(long, default_value_t = MonteCarloStudy::RUNS)]
    pub runs: usize,
    /// A varied key: KEY=±20% (or +-20%), KEY=±0.1, KEY=uniform(a,b) or KEY=normal(mean,std) (repeatable).
    #[arg(long = "vary", value_name = "KEY=DIST")]
    pub variations: Vec<Variation>,
    #[arg(long, default_value_t = MonteCarloStudy::SEED)]
    pub seed: u64,
    /// Controllers, each flown on the same draws, comma-separated (default: the scenario's).
    #[arg(long, alias = "controller", value_delimiter = ',', value_name = "NAMES")]
    pub controllers: Vec<ControllerKind>,
    /// Run only part K of N (1 ≤ K ≤ N) and write it to --out as shard-K-of-N.cbor, for
    /// `quadsim merge` (array jobs).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<ShardSpec>,
    #[command(flatten)]
    pub output: OutputArgs,
}

impl MonteCarloArgs {
    /// The study, with the scenario's controller where none was given.
    pub fn study(&self, scenario_kind: ControllerKind) -> MonteCarloStudy {
        MonteCarloStudy {
            runs: self.runs,
            variations: self.variations.clone(),
            seed: self.seed,
            controllers: kinds(&self.controllers, scenario_kind),
        }
    }
}

/// `quadsim tune`'s options.
#[derive(Clone, Debug, clap::Args)]
pub struct TuneArgs {
    /// Weighted sum of metrics, e.g. "position_rmse_after_transient_m.norm + 0.01*control_total_variation_after_transient_per_s.sum".
    #[arg(long)]
    pub objective: Objective,
    /// Keys to tune, comma-separated (a vector key is tuned as one number setting all components).
    #[arg(long, value_delimiter = ',', required = true, value_parser = trimmed)]
    pub params: Vec<String>,
    /// Objective evaluations.
    #[arg(long, default_value_t = TuneStudy::BUDGET)]
    pub budget: usize,
    /// Average the objective over this many Monte Carlo draws of --vary (0: the scenario alone).
    #[arg(long = "robust", default_value_t = 0)]
    pub robust_runs: usize,
    /// A varied key of the robust draws, as for montecarlo (repeatable).
    #[arg(long = "vary", value_name = "KEY=DIST")]
    pub variations: Vec<Variation>,
    #[arg(long, default_value_t = MonteCarloStudy::SEED)]
    pub seed: u64,
    /// Controller to tune (default: the scenario's).
    #[arg(long)]
    pub controller: Option<ControllerKind>,
    /// Start from the gains `quadsim design` derives for the vehicle, not the scenario's.
    #[arg(long)]
    pub from_design: bool,
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also record the runs before and after tuning.
    #[arg(long, value_name = "PATH")]
    pub rrd: Option<PathBuf>,
    #[command(flatten)]
    pub viewer: ViewerArgs,
}

impl TuneArgs {
    pub fn study(&self) -> TuneStudy {
        TuneStudy {
            objective: self.objective.clone(),
            params: self.params.clone(),
            budget: self.budget,
            robust_runs: self.robust_runs,
            variations: self.variations.clone(),
            seed: self.seed,
            controller: self.controller,
        }
    }

    pub fn outputs(&self) -> Outputs {
        Outputs { rrd: self.rrd.clone(), viewer: self.viewer.request(), ..Outputs::folder(&self.out) }
    }
}

/// `quadsim report`'s options.
#[derive(Clone, Debug, clap::Args)]
pub struct ReportArgs {
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// PNG only (no SVG beside each figure).
    #[arg(long)]
    pub no_svg: bool,
    /// Also record every controller's run in one recording.
    #[arg(long, value_name = "PATH")]
    pub rrd: Option<PathBuf>,
    #[command(flatten)]
    pub viewer: ViewerArgs,
}

impl ReportArgs {
    pub fn study(&self) -> ReportStudy {
        ReportStudy { svg: !self.no_svg }
    }

    pub fn outputs(&self) -> Outputs {
        Outputs { rrd: self.rrd.clone(), viewer: self.viewer.request(), ..Outputs::folder(&self.out) }
    }
}

/// `quadsim freqresp`'s options.
#[derive(Clone, Debug, clap::Args)]
pub struct FreqRespArgs {
    /// Axis of the force disturbance: x, y or z (0, 1, 2 inside).
    #[arg(long, default_value = "x", value_parser = axis_index)]
    pub axis: usize,
    /// Disturbance amplitude (N).
    #[arg(long, default_value_t = FreqRespStudy::AMPLITUDE)]
    pub amplitude: f64,
    /// Frequencies (Hz) as START..END:N[:log] or [a,b,c].
    #[arg(long, default_value = FreqRespStudy::FREQUENCIES, value_parser = frequencies)]
    pub frequencies: GridAxis,
    /// Controllers, comma-separated.
    #[arg(long, alias = "controller", value_delimiter = ',', value_name = "NAMES", default_values_t = FreqRespStudy::CONTROLLERS)]
    pub controllers: Vec<ControllerKind>,
    /// Also record the runs of lowest and highest tracking gain (`--rrd-runs` of each).
    #[command(flatten)]
    pub output: OutputArgs,
}

impl FreqRespArgs {
    pub fn study(&self) -> FreqRespStudy {
        FreqRespStudy {
            axis: self.axis,
            amplitude: self.amplitude,
            frequencies: self.frequencies.clone(),
            controllers: self.controllers.clone(),
        }
    }
}

/// The controllers given, or the scenario's own.
fn kinds(given: &[ControllerKind], scenario_kind: ControllerKind) -> Vec<ControllerKind> {
    if given.is_empty() { vec![scenario_kind] } else { given.to_vec() }
}

/// A key as written, without the spaces around it.
fn trimmed(text: &str) -> Result<String, std::convert::Infallible> {
    Ok(text.trim().to_string())
}

/// `--axis x|y|z` as 0, 1, 2.
fn axis_index(text: &str) -> anyhow::Result<usize> {
    match text {
        "x" => Ok(0),
        "y" => Ok(1),
        "z" => Ok(2),
        other => anyhow::bail!("--axis {other}: expected x, y or z"),
    }
}

/// `--frequencies` as a grid axis of positive frequencies (Hz).
fn frequencies(text: &str) -> anyhow::Result<GridAxis> {
    let axis = GridAxis::parse(&format!("frequency={text}"))?;
    if axis.values.iter().any(|f| *f <= 0.0) {
        anyhow::bail!("--frequencies: every frequency must be above zero (Hz)");
    }
    Ok(axis)
}
