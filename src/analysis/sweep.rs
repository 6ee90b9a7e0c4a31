//! `quadsim sweep`: a grid over any scenario keys, every point run in parallel, with a line plot (one key)
//! or heat maps (two keys) of the chosen metrics.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use super::plot::{self, Curve, Format, PALETTE};
use super::shard::ShardSpec;
use super::spec::{GridAxis, MetricSelector, Value, grid_points, value_of};
use super::{Job, Outputs, Row, best_and_worst, record, run_jobs, write_tables};
use crate::control::ControllerKind;
use crate::figure;
use crate::scenario::Scenario;

/// What to sweep: a grid over scenario keys, for each controller, and the metrics to picture.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SweepStudy {
    /// The grid's axes; the points are their cartesian product, the last axis fastest.
    pub axes: Vec<GridAxis>,
    /// The controllers, each flown on every point.
    pub controllers: Vec<ControllerKind>,
    /// The metrics pictured (the tables hold all).
    pub metrics: Vec<MetricSelector>,
}

impl SweepStudy {
    /// The metrics pictured unless told.
    pub const METRICS: [&str; 2] =
        ["position_rmse_after_transient_m.norm", "control_total_variation_after_transient_per_s.sum"];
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
pub fn sweep(base: &Scenario, study: &SweepStudy, shard: Option<ShardSpec>, out: &Outputs) -> Result<SweepOutput> {
    if study.axes.is_empty() {
        bail!("--grid: give at least one axis, e.g. --grid controller.position.k_s=0.1..2:8");
    }
    for axis in &study.axes {
        value_of(base, &axis.key).with_context(|| format!("--grid {}", axis.key))?;
        let ignoring: Vec<&str> =
            study.controllers.iter().filter(|c| c.ignores(&axis.key).is_some()).map(|c| c.name()).collect();
        if ignoring.len() == study.controllers.len() {
            let why = study.controllers[0].ignores(&axis.key).unwrap_or_default();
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
    super::shard::refuse_recording(shard, out)?;
    let rrd = out.prepare()?;
    let points = grid_points(&study.axes);
    let (part, jobs): (Vec<usize>, Vec<Job>) = study
        .controllers
        .iter()
        .flat_map(|&controller| {
            points.iter().map(move |p| Job {
                controller,
                keys: study.axes.iter().zip(p).map(|(a, v)| (a.key.clone(), Value::Scalar(*v))).collect(),
            })
        })
        .enumerate()
        .filter(|(j, _)| shard.is_none_or(|s| s.takes(*j)))
        .unzip();
    let total = study.controllers.len() * points.len();
    let rows = run_jobs(base, &jobs, "sweep")?;
    if shard.is_some() {
        let part = super::shard::Part { jobs: part, total };
        return Ok(SweepOutput { rows, files: Vec::new(), part: Some(part) });
    }
    finish(base, study, out, rows, rrd)
}

/// The sweep's outputs from its rows (every job's, in order): the tables, the pictures and the
/// recording of the best and worst runs.
pub fn finish(
    base: &Scenario,
    study: &SweepStudy,
    out: &Outputs,
    rows: Vec<Row>,
    rrd: Option<crate::record::Destination>,
) -> Result<SweepOutput> {
    let (csv, json) = write_tables(&out.dir, &rows)?;
    let mut files = vec![csv, json];
    files.extend(pictures(&out.dir, study, &rows)?);
    if let Some(rrd) = rrd {
        let metric = study.metrics.first().cloned();
        let chosen = best_and_worst(&rows, out.rrd_runs, |r| metric.as_ref().map_or(0.0, |m| m.eval(&r.metrics)));
        files.extend(record(rrd, base, &chosen)?);
    }
    Ok(SweepOutput { rows, files, part: None })
}

fn pictures(out: &Path, study: &SweepStudy, rows: &[Row]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let per_controller = |c: ControllerKind| rows.iter().filter(move |r| r.controller == c);
    match study.axes.as_slice() {
        [axis] => {
            for metric in &study.metrics {
                let curves: Vec<Curve> = study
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
            for metric in &study.metrics {
                for &c in &study.controllers {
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
                        &area,
                        &title,
                        (&x.key, &y.key, metric.unit()),
                        &x.values,
                        &y.values,
                        &values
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
