//! `quadsim sweep`: a grid over any scenario keys, every point run in parallel, with a line plot (one key)
//! or heat maps (two keys) of the chosen metrics.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use super::plot::{self, Curve, Format, PALETTE};
use super::spec::{GridAxis, MetricSelector, Value, grid_points, value_of};
use super::{Job, OutputArgs, Row, best_and_worst, prepare_out, record, run_jobs, write_tables};
use crate::control::ControllerKind;
use crate::figure;
use crate::scenario::Scenario;

/// What to sweep.
#[derive(Clone, Debug, clap::Args)]
pub struct SweepArgs {
    /// A grid axis: KEY=START..END:N, KEY=START..END:N:log or KEY=[a,b,c]; repeat for more axes.
    #[arg(long = "grid", value_name = "KEY=SPEC", required = true)]
    pub axes: Vec<GridAxis>,
    /// Controllers to sweep, comma-separated (default: the scenario's).
    #[arg(long, alias = "controller", value_delimiter = ',', value_name = "NAMES")]
    pub controllers: Vec<ControllerKind>,
    /// Metrics to picture: NAME, NAME[i], NAME.max|mean|sum|norm (repeatable; the tables hold all).
    #[arg(long = "metric", value_name = "METRIC", default_values = [
        "position_rmse_after_transient_m.norm",
        "control_total_variation_after_transient_per_s.sum",
    ])]
    pub metrics: Vec<MetricSelector>,
    /// Run only part K of N (1 ≤ K ≤ N) and write it to --out as shard-K-of-N.cbor, for
    /// `quadsim merge` (array jobs).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<super::shard::ShardSpec>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// What a sweep produced.
#[derive(Debug)]
pub struct SweepOutput {
    pub rows: Vec<Row>,
    pub files: Vec<PathBuf>,
    /// For a shard, the job index (in the unsharded run) of each row; its tables are not written.
    pub part: Option<super::shard::Part>,
}

/// A file-name-safe form of a metric selector or key.
pub fn slug(text: &str) -> String {
    text.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect()
}

/// Runs the sweep and writes its outputs.
pub fn sweep(base: &Scenario, args: &SweepArgs) -> Result<SweepOutput> {
    if args.axes.is_empty() {
        bail!("--grid: give at least one axis, e.g. --grid controller.position.k_s=0.1..2:8");
    }
    for axis in &args.axes {
        value_of(base, &axis.key).with_context(|| format!("--grid {}", axis.key))?;
        let ignoring: Vec<&str> =
            args.controllers.iter().filter(|c| c.ignores(&axis.key).is_some()).map(|c| c.name()).collect();
        if ignoring.len() == args.controllers.len() {
            let why = args.controllers[0].ignores(&axis.key).unwrap_or_default();
            bail!(
                "--grid {}: {} does not use this key ({why}), so the sweep would change nothing",
                axis.key,
                ignoring.join(", ")
            );
        } else if !ignoring.is_empty() {
            let _ = writeln!(
                std::io::stderr(),
                "warning: --grid {}: {} ignore this key; their rows repeat one run",
                axis.key,
                ignoring.join(", ")
            );
        }
    }
    super::shard::refuse_recording(args.shard, &args.output)?;
    let rrd = prepare_out(&args.output.out, args.output.rrd.as_deref(), &args.output.viewer)?;
    let points = grid_points(&args.axes);
    let (part, jobs): (Vec<usize>, Vec<Job>) = args
        .controllers
        .iter()
        .flat_map(|&controller| {
            points.iter().map(move |p| Job {
                controller,
                keys: args.axes.iter().zip(p).map(|(a, v)| (a.key.clone(), Value::Scalar(*v))).collect(),
            })
        })
        .enumerate()
        .filter(|(j, _)| args.shard.is_none_or(|s| s.takes(*j)))
        .unzip();
    let total = args.controllers.len() * points.len();
    let rows = run_jobs(base, &jobs, "sweep")?;
    if args.shard.is_some() {
        let part = super::shard::Part { jobs: part, total };
        return Ok(SweepOutput { rows, files: Vec::new(), part: Some(part) });
    }
    finish(base, args, rows, rrd)
}

/// The sweep's outputs from its rows (every job's, in order): the tables, the pictures and the
/// recording of the best and worst runs.
pub fn finish(
    base: &Scenario,
    args: &SweepArgs,
    rows: Vec<Row>,
    rrd: Option<crate::record::Destination>,
) -> Result<SweepOutput> {
    let (csv, json) = write_tables(&args.output.out, &rows)?;
    let mut files = vec![csv, json];
    files.extend(pictures(&args.output.out, args, &rows)?);
    if let Some(rrd) = rrd {
        let metric = args.metrics.first().cloned();
        let chosen =
            best_and_worst(&rows, args.output.rrd_runs, |r| metric.as_ref().map_or(0.0, |m| m.eval(&r.metrics)));
        files.extend(record(rrd, base, &chosen)?);
    }
    Ok(SweepOutput { rows, files, part: None })
}

fn pictures(out: &Path, args: &SweepArgs, rows: &[Row]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let per_controller = |c: ControllerKind| rows.iter().filter(move |r| r.controller == c);
    match args.axes.as_slice() {
        [axis] => {
            for metric in &args.metrics {
                let curves: Vec<Curve> = args
                    .controllers
                    .iter()
                    .enumerate()
                    .map(|(k, &c)| {
                        let points = per_controller(c)
                            .filter(|r| !r.metrics.diverged)
                            .map(|r| (r.keys[0].1.scalar(), metric.eval(&r.metrics)))
                            .collect();
                        Curve { markers: true, ..Curve::line(c.name(), points, PALETTE[k % PALETTE.len()]) }
                    })
                    .collect();
                let path = out.join(format!("sweep_{}.png", slug(metric.text())));
                let title = format!("{} against {}", metric.text(), axis.key);
                let log_y = plot::spans_decades(&curves);
                figure!(&path, Format::Png, (900, 560), |area| plot::lines(
                    &area,
                    &title,
                    &axis.key,
                    metric.text(),
                    &curves,
                    axis.log,
                    log_y
                ))?;
                files.push(path);
            }
        }
        [x, y] => {
            for metric in &args.metrics {
                for &c in &args.controllers {
                    let values: Vec<Vec<f64>> = x
                        .values
                        .iter()
                        .map(|&xv| {
                            y.values
                                .iter()
                                .map(|&yv| {
                                    per_controller(c)
                                        .find(|r| r.keys[0].1.scalar() == xv && r.keys[1].1.scalar() == yv)
                                        .map_or(f64::NAN, |r| {
                                            if r.metrics.diverged { f64::NAN } else { metric.eval(&r.metrics) }
                                        })
                                })
                                .collect()
                        })
                        .collect();
                    let path = out.join(format!("heatmap_{}_{}.png", slug(metric.text()), c.name()));
                    let title = format!("{} ({}), grey: diverged", metric.text(), c.name());
                    figure!(&path, Format::Png, (900, 640), |area| plot::heat_map(
                        &area, &title, &x.key, &y.key, &x.values, &y.values, &values
                    ))?;
                    files.push(path);
                }
            }
        }
        axes => {
            let _ = writeln!(
                std::io::stderr(),
                "note: a sweep over {} keys draws no picture (one key gives a line plot, two a heat map); \
                 results.csv and results.json hold every run",
                axes.len()
            );
        }
    }
    Ok(files)
}
