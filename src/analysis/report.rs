//! `quadsim report`: the paper's Figures 3–10 regenerated from our runs (PNG and SVG), and a Markdown
//! report: our Table 4 beside the paper's, the comparative claims of Section 4.3 marked reproduced or not
//! with the numbers, and what the paper-literal variants do. On a scenario that is not the paper's
//! experiment the report says what the scenario is instead (how it differs from the paper's, key by key),
//! gives quadsim's numbers without the paper's beside them, and leaves out the paper's bandwidth study.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use rayon::prelude::*;

use super::Outputs;
use super::plot::{self, Curve, Format, PALETTE};
use crate::analysis::paper;
use crate::control::{ControllerKind, ControllerParams, ObserverFeed, Switching, XyObserverInput};
use crate::figure;
use crate::metrics::{MetricDef, Metrics, format_value};
use crate::scenario::Scenario;
use crate::sim::signals::*;
use crate::sim::{Simulation, StepRecord, Trace};
use crate::support::output::Output;
use glam::DVec3;

/// What a report draws beyond its PNG figures.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ReportStudy {
    /// An SVG beside each PNG figure.
    pub svg: bool,
}

impl Default for ReportStudy {
    fn default() -> Self {
        Self { svg: true }
    }
}

/// A run of the report, with its trace at 100 Hz.
struct Run {
    kind: ControllerKind,
    metrics: Metrics,
    trace: Trace,
}

fn run(scenario: &Scenario, kind: ControllerKind) -> Run {
    let mut sim = Simulation::with_controller(scenario, kind);
    let mut trace = Trace::new(((0.01 / scenario.sim.dt).round() as usize).max(1), sim.total_steps());
    let metrics = sim.run(&mut trace);
    Run { kind, metrics, trace }
}

/// The metrics of `scenario` flown by `kind` with `edit` made to it (typed fields, checked as a file is).
fn quick(scenario: &Scenario, kind: ControllerKind, edit: impl FnOnce(&mut ControllerParams)) -> Result<Metrics> {
    let mut scenario = scenario.clone();
    scenario.controller.kind = kind;
    edit(&mut scenario.controller);
    scenario.validate("(report)")?;
    Ok(Simulation::new(&scenario).run(&mut ()))
}

/// A time series of one quantity.
fn series(records: &[StepRecord], f: impl Fn(&StepRecord) -> f64) -> Vec<(f64, f64)> {
    records.iter().map(|r| (r.t, f(r))).collect()
}

/// The columns of the report's table of controllers, from the metric registry.
const REPORT_METRICS: [&str; 4] = [
    "position_rmse_m",
    "position_rmse_after_transient_m",
    "attitude_rmse_after_transient_deg",
    "control_total_variation_after_transient_per_s",
];

const AXES: [&str; 3] = ["x", "y", "z"];
const EULER: [&str; 3] = ["φ", "θ", "ψ"];

/// What the report produced.
#[derive(Debug)]
pub struct ReportOutput {
    pub markdown: PathBuf,
    pub figures: Vec<PathBuf>,
}

/// Builds the report for `scenario` (its own controller is the one the figures show first).
pub fn report(scenario: &Scenario, source: &str, study: &ReportStudy, out: &Outputs) -> Result<ReportOutput> {
    let rrd = out.prepare()?;
    let main_kind = scenario.controller.kind;
    let kinds: Vec<ControllerKind> = std::iter::once(main_kind)
        .chain(ControllerKind::ALL.into_iter().filter(|k| *k != main_kind && k.is_feedback()))
        .collect();
    let runs: Vec<Run> = kinds.par_iter().map(|&k| run(scenario, k)).collect();
    let main = &runs[0];
    let find = |k: ControllerKind| runs.iter().find(|r| r.kind == k).expect("every controller ran");

    let mut figures = Vec::new();
    let formats: Vec<Format> = if !study.svg { vec![Format::Png] } else { vec![Format::Png, Format::Svg] };
    for format in formats {
        let ext = if format == Format::Png { "png" } else { "svg" };
        let path = |name: &str| out.dir.join(format!("{name}.{ext}"));
        figures.extend(draw_figures(&path, format, main, &runs)?);
    }

    // The numbers behind the claims.
    let ieso = &find(ControllerKind::SmcIeso).metrics;
    let pid = &find(ControllerKind::Pid).metrics;
    let smc = &find(ControllerKind::Smc).metrics;
    let eso = &find(ControllerKind::SmcEso).metrics;
    let eq16 = quick(scenario, ControllerKind::SmcIeso, |c| c.observer_feed = ObserverFeed::PaperEq16)?;
    let commanded = quick(scenario, ControllerKind::SmcIeso, |c| c.xy_observer_input = XyObserverInput::Commanded)?;
    let sign = quick(scenario, ControllerKind::SmcIeso, |c| c.switching = Switching::Sign)?;
    let yaw = |kind: ControllerKind, k: f64| -> Result<(f64, f64)> {
        let m = quick(scenario, kind, |c| {
            c.switching = Switching::Sign;
            c.attitude.k_s = DVec3::splat(k);
        })?;
        Ok((m.attitude_rmse_after_transient_deg[2], m.control_total_variation_after_transient_per_s[3]))
    };
    let (ieso_yaw, ieso_tv) = yaw(ControllerKind::SmcIeso, 1.0)?;
    let mut smc_needed = None;
    for k in [1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0] {
        let (rmse, tv) = yaw(ControllerKind::Smc, k)?;
        if rmse <= ieso_yaw {
            smc_needed = Some((k, rmse, tv));
            break;
        }
    }

    let markdown = markdown(
        scenario,
        source,
        &runs,
        ieso,
        pid,
        smc,
        eso,
        &eq16,
        &commanded,
        &sign,
        (ieso_yaw, ieso_tv, smc_needed),
        &figures,
    );
    let mut markdown = markdown;
    // The bandwidth study is the paper experiment's companion (on mocap_mems's sensors), not this scenario's.
    if scenario.is_paper_experiment() {
        let bandwidth = super::bandwidth::study(
            &super::bandwidth::scenario(&[])?,
            &super::bandwidth::OMEGAS,
            &super::bandwidth::NOISES,
        )?;
        for format in if !study.svg { vec![Format::Png] } else { vec![Format::Png, Format::Svg] } {
            let ext = if format == Format::Png { "png" } else { "svg" };
            let p = out.dir.join(format!("bandwidth_noise.{ext}"));
            draw_bandwidth(&p, format, &bandwidth)?;
            figures.push(p);
        }
        markdown += &bandwidth_section(&bandwidth);
    }
    let md_path = out.dir.join("report.md");
    Output::create("--out", &md_path)?.commit_bytes(markdown.as_bytes())?;
    if let Some(rrd) = rrd {
        let runs: Vec<(String, super::Job)> =
            kinds.iter().map(|&k| (k.name().to_string(), super::Job { controller: k, keys: vec![] })).collect();
        figures.extend(super::record(rrd, scenario, &runs)?);
    }
    Ok(ReportOutput { markdown: md_path, figures })
}

/// The study's figure: position RMSE after the transient over ω0, one curve per fix noise.
fn draw_bandwidth(path: &std::path::Path, format: Format, study: &super::bandwidth::BandwidthStudy) -> Result<()> {
    figure!(path, format, (1000, 620), |area| {
        let curves: Vec<Curve> = study
            .noises
            .iter()
            .enumerate()
            .map(|(n, sigma)| {
                let label = if *sigma == 0.0 {
                    "no white noise (fixes, IMU)".to_string()
                } else {
                    format!("fixes σ = {} mm", sigma * 1e3)
                };
                let points = study.omegas.iter().zip(&study.rmse[n]).map(|(w, e)| (*w, e * 1e3)).collect();
                Curve::line(label, points, PALETTE[n])
            })
            .collect();
        plot::lines(
            &area,
            "SMC-ESO on mocap_mems's sensors: position RMSE after the transient over the observer's bandwidth",
            "position observer bandwidth ω0 (rad/s)",
            "position RMSE (mm)",
            &curves,
            true,
            true,
        )
    })?;
    Ok(())
}

/// The report's section on the study: its table and whether the minimum is interior and moves down.
fn bandwidth_section(study: &super::bandwidth::BandwidthStudy) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "\n## Observer bandwidth against sensor noise\n");
    let _ = writeln!(
        md,
        "`scenarios/bandwidth_noise.toml` (SMC-ESO on `mocap_mems`'s sensors), the position observer's ω0 swept: \
         the norm of the position RMSE after the transient (mm). See `bandwidth_noise.png`.\n"
    );
    let header: Vec<String> = study.omegas.iter().map(|w| format!("ω0 = {w}")).collect();
    let _ =
        writeln!(md, "| fix noise σ | {} | best ω0 |\n|---|{}---|", header.join(" | "), "---|".repeat(header.len()));
    for (n, sigma) in study.noises.iter().enumerate() {
        let cells: Vec<String> = study.rmse[n].iter().map(|e| format_value(Some(e * 1e3))).collect();
        let best = study.best(n);
        let interior = best > 0 && best + 1 < study.omegas.len();
        let _ = writeln!(
            md,
            "| {} | {} | {}{} |",
            if *sigma == 0.0 { "none".to_string() } else { format!("{} mm", sigma * 1e3) },
            cells.join(" | "),
            study.omegas[best],
            if interior { " (interior)" } else { " (at the edge)" }
        );
    }
    md
}

/// `ours` against `theirs` for an error (lower is better), in words: "31 % lower than PID's" or "3.1× PID's".
fn relative(ours: f64, theirs: f64) -> String {
    if !(ours.is_finite() && theirs.is_finite() && theirs > 0.0) {
        "n/a".into()
    } else if ours <= theirs {
        format!("{:.0} % lower than PID's", 100.0 * (1.0 - ours / theirs))
    } else {
        format!("{:.1}× PID's (higher)", ours / theirs)
    }
}

/// `a / b` as "2.3×", or "n/a" where the ratio is not a number (nothing to compare with).
fn times(a: f64, b: f64) -> String {
    let r = a / b;
    if r.is_finite() { format!("{r:.1}×") } else { "n/a".into() }
}

/// Text for a Markdown table cell: a `|` inside it (a unit such as "N/s | N·m/s") would end the cell, and
/// a line break the row.
fn cell(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}

/// What a scenario that is not the paper's experiment is: its kind of flight and world in a few lines, then
/// every key in which it differs from the paper's experiment.
fn scenario_section(scenario: &Scenario) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## The scenario\n");
    let t = &scenario.trajectory;
    let sim = &scenario.sim;
    let control_dt = sim.control_period();
    let _ = writeln!(
        md,
        "- flight: `{}` trajectory, {} s, integrated every {} s, controlled every {} s",
        t.kind.name(),
        sim.duration,
        sim.dt,
        control_dt
    );
    let rotors = &scenario.vehicle.rotors;
    let actuation = match scenario.vehicle.actuation {
        crate::model::Actuation::Rotors => format!(
            "rotors in [{}, {}] rad/s, motor time constant {} s",
            rotors.min_speed, rotors.max_speed, rotors.time_constant
        ),
        crate::model::Actuation::Wrench => "the ideal wrench (thrust and torques act as commanded)".to_string(),
    };
    let _ = writeln!(md, "- vehicle: {} kg, actuation: {actuation}", scenario.vehicle.params.mass);
    let _ = writeln!(
        md,
        "- sensing: estimator `{}`{}",
        scenario.estimator.kind.name(),
        if scenario.has_sensing() { "" } else { ", ideal sensors (the controller reads the truth)" }
    );
    let differences = crate::scenario::differences(&Scenario::paper(), scenario);
    let show = |v: &Option<toml::Value>| v.as_ref().map_or("—".to_string(), |v| cell(&v.to_string()));
    let _ = writeln!(
        md,
        "\nIt differs from the paper's experiment in {} key{}:\n\n| key | the paper's | this scenario's |\n|---|---|---|",
        differences.len(),
        if differences.len() == 1 { "" } else { "s" }
    );
    for d in &differences {
        let _ = writeln!(md, "| `{}` | {} | {} |", cell(&d.key), show(&d.from), show(&d.to));
    }
    let _ = writeln!(md);
    md
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Each controller's loop margins from the linear loop model, as `quadsim margins` prints them (one code:
/// [`super::margins::report`]).
fn margins_section(scenario: &Scenario, runs: &[Run]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "\n## Loop margins (the linear loop model, as `quadsim margins` prints them)\n");
    let _ = writeln!(
        md,
        "| controller | loop | gain margin | phase margin | at | delay margin |\n|---|---|---|---|---|---|"
    );
    let opt =
        |v: Option<f64>, unit: &str, digits: usize| v.map_or("—".to_string(), |x| format!("{x:.digits$} {unit}"));
    for r in runs {
        let mut flown = scenario.clone();
        flown.controller.kind = r.kind;
        for l in super::margins::report(&flown) {
            let row = match &l.margins {
                Some(m) => format!(
                    "{} | {} | {} | {}",
                    opt(m.gain_margin_db, "dB", 1),
                    m.phase_margin_deg.map_or("—".to_string(), |x| format!("{x:.1}°")),
                    opt(m.gain_crossover_hz, "Hz", 2),
                    opt(m.delay_margin_s.map(|d| 1e3 * d), "ms", 1)
                ),
                None => format!(
                    "not linear: {} | | |",
                    cell(&l.not_linear.as_ref().map(ToString::to_string).unwrap_or_default())
                ),
            };
            let _ = writeln!(md, "| {} | {} | {row} |", r.kind.name(), l.name);
        }
    }
    md
}

#[allow(clippy::too_many_arguments)] // the report's sections each need their own runs
fn markdown(
    scenario: &Scenario,
    source: &str,
    runs: &[Run],
    ieso: &Metrics,
    pid: &Metrics,
    smc: &Metrics,
    eso: &Metrics,
    eq16: &Metrics,
    commanded: &Metrics,
    sign: &Metrics,
    yaw: (f64, f64, Option<(f64, f64, f64)>),
    figures: &[PathBuf],
) -> String {
    let mut md = String::new();
    let f = |v: f64| format_value(Some(v));
    let _ = writeln!(md, "# Reproduction report\n");
    let _ = writeln!(md, "Scenario `{source}`: {}.\n", scenario.description);
    let _ = writeln!(md, "Generated by `quadsim report` (quadsim {}).\n", env!("CARGO_PKG_VERSION"));

    let none = [f64::NAN; 3];
    let rows = paper::table4_rows(ieso);
    if scenario.is_paper_experiment() {
        let _ = writeln!(md, "## Table 4, whole run (SMC-IESO)\n");
        let _ = writeln!(md, "| indicator | paper x | y | z | quadsim x | y | z |\n|---|---|---|---|---|---|---|");
        for (label, p, q) in rows {
            let _ = writeln!(
                md,
                "| {label} | {} | {} | {} | {} | {} | {} |",
                f(p[0]),
                f(p[1]),
                f(p[2]),
                f(q[0]),
                f(q[1]),
                f(q[2])
            );
        }
    } else {
        md += &scenario_section(scenario);
        let _ = writeln!(md, "## SMC-IESO on this scenario: Table 4's indicators, whole run\n");
        let _ = writeln!(md, "| indicator | x | y | z |\n|---|---|---|---|");
        for (label, _, q) in rows {
            let _ = writeln!(md, "| {label} | {} | {} | {} |", f(q[0]), f(q[1]), f(q[2]));
        }
    }

    let _ = writeln!(md, "\n## Controllers on this scenario\n");
    let columns: Vec<&MetricDef> =
        REPORT_METRICS.iter().map(|k| MetricDef::find(k).expect("a registered metric")).collect();
    let headings: Vec<String> = columns.iter().map(|d| cell(&d.heading())).collect();
    let _ =
        writeln!(md, "| controller | {} | status |\n|---|{}---|", headings.join(" | "), "---|".repeat(columns.len()));
    for r in runs {
        let m = &r.metrics;
        let cells: Vec<String> = columns
            .iter()
            .map(|d| {
                d.values(m).unwrap_or_default().iter().map(|x| f(x.unwrap_or(f64::NAN))).collect::<Vec<_>>().join(" / ")
            })
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            r.kind.name(),
            cells.join(" | "),
            m.divergence_time_s.map_or("flew".into(), |t| format!("diverged at {t:.2} s"))
        );
    }

    md += &margins_section(scenario, runs);

    let _ = writeln!(md, "\n## The paper's claims (Section 4.3)\n");
    let paper_experiment = scenario.is_paper_experiment();
    if !paper_experiment {
        let _ = writeln!(
            md,
            "_The paper's claims are about its own experiment. This scenario is not it, so each verdict below says \
             whether the claim holds **here**, not whether the paper is reproduced._\n"
        );
    }
    let verdict = |ok: bool| match (paper_experiment, ok) {
        (true, true) => "**reproduced**",
        (true, false) => "**not reproduced**",
        (false, true) => "**holds on this scenario**",
        (false, false) => "**does not hold on this scenario**",
    };
    let transient = scenario.metrics.transient;
    // One verdict per window, each with its numbers.
    let windows = |whole: bool, after: bool| {
        format!("{} on the whole run, {} after the {transient} s transient", verdict(whole), verdict(after))
    };
    let better = |ours: f64, theirs: f64| relative(ours, theirs);
    let required = |claim: f64, ours: f64, theirs: f64| 1.0 - ours / theirs >= 0.75 * claim;
    let (pos_whole, pid_pos_whole) = (norm(ieso.position_rmse_m), norm(pid.position_rmse_m));
    let (pos_after, pid_pos_after) =
        (norm(ieso.position_rmse_after_transient_m), norm(pid.position_rmse_after_transient_m));
    let (att_whole, pid_att_whole) = (norm(ieso.attitude_rmse_deg), norm(pid.attitude_rmse_deg));
    let (att_after, pid_att_after) =
        (norm(ieso.attitude_rmse_after_transient_deg), norm(pid.attitude_rmse_after_transient_deg));
    let claim = paper::IMPROVEMENT_VS_PID;
    let _ = writeln!(
        md,
        "1. *Position accuracy about 40 % better than PID* (counted as reached from 30 %): {}. Whole run: SMC-IESO's \
         position RMSE is {} ({} m against {} m, norm over x, y, z); after the transient it is {} ({} m against {} m).",
        windows(required(claim[0], pos_whole, pid_pos_whole), required(claim[0], pos_after, pid_pos_after)),
        better(pos_whole, pid_pos_whole),
        f(pos_whole),
        f(pid_pos_whole),
        better(pos_after, pid_pos_after),
        f(pos_after),
        f(pid_pos_after),
    );
    let _ = writeln!(
        md,
        "2. *Attitude accuracy about 20 % better than PID* (counted as reached from 15 %): {}. Whole run: {} ({}° \
         against {}°); after the transient: {} ({}° against {}°).",
        windows(required(claim[1], att_whole, pid_att_whole), required(claim[1], att_after, pid_att_after)),
        better(att_whole, pid_att_whole),
        f(att_whole),
        f(pid_att_whole),
        better(att_after, pid_att_after),
        f(att_after),
        f(pid_att_after),
    );
    let tv = |m: &Metrics| m.control_total_variation_after_transient_per_s[1..].iter().sum::<f64>();
    let (ieso_yaw, ieso_tv, needed) = yaw;
    let chatter = match needed {
        Some((k, rmse, smc_tv)) => format!(
            "with the sign function, SMC-IESO tracks yaw to {}° RMSE at k_s = 1 rad/s² with a u4 total variation of {} N·m/s; \
             standard SMC needs k_s = {k} for the same tracking ({}°) and its u4 varies {} N·m/s, {} as much. With the \
             default boundary layer no controller chatters: u2..u4 vary {} N·m/s (SMC-IESO) against {} N·m/s (SMC).",
            f(ieso_yaw),
            f(ieso_tv),
            f(rmse),
            f(smc_tv),
            times(smc_tv, ieso_tv),
            f(tv(ieso)),
            f(tv(smc))
        ),
        None => "standard SMC did not reach SMC-IESO's yaw tracking with k_s ≤ 8".into(),
    };
    let chatter_ok = needed.is_some_and(|(k, _, smc_tv)| k > 1.0 && smc_tv > 1.5 * ieso_tv);
    let _ =
        writeln!(md, "3. *Less chattering than standard SMC at similar tracking*: {}; {chatter}", verdict(chatter_ok));
    let settle = ieso.force_disturbance_settling_time_s.unwrap_or([None; 3]);
    // An axis without a force disturbance has nothing to settle (its band is zero), which is not "never".
    let disturbed = crate::metrics::peak_bound(&scenario.disturbance.force).to_array().map(|b| b > 0.0);
    if disturbed.iter().any(|d| *d) {
        let settled = (0..3).all(|i| !disturbed[i] || settle[i].is_some_and(|t| t <= paper::ESTIMATION_TIME_S));
        let times: Vec<String> = (0..3)
            .map(|i| match (disturbed[i], settle[i]) {
                (false, _) => format!("{}: no disturbance", AXES[i]),
                (true, Some(t)) => format!("{}: {t:.3} s", AXES[i]),
                (true, None) => format!("{}: never", AXES[i]),
            })
            .collect();
        let _ = writeln!(
            md,
            "4. *Disturbances estimated within 0.1 s*: {}; d̂ enters {:.0} % of the disturbance amplitude for good \
             after (per axis) {}.",
            verdict(settled),
            100.0 * scenario.metrics.settle_fraction,
            times.join(", ")
        );
    } else {
        let _ = writeln!(
            md,
            "4. *Disturbances estimated within 0.1 s*: not judged; this scenario has no force disturbance to estimate."
        );
    }
    let peak = ieso.peak_gyroscopic_torque_nm.iter().copied().fold(0.0, f64::max);
    let _ = writeln!(
        md,
        "5. *Gyroscopic torques up to about 0.01 N·m*: {}; the peak is {} N·m.",
        verdict((0.3..3.0).contains(&(peak / paper::GYROSCOPIC_PEAK_NM))),
        f(peak)
    );
    let _ = writeln!(
        md,
        "6. *Better estimation than a plain ESO*: {}; what SMC-IESO cancels, d̂ + k m e_o, has RMSE {} N against the \
         plain ESO's d̂ {} N (after the transient, x / y / z).",
        verdict(
            (0..3).all(|i| ieso.compensated_force_disturbance_estimation_rmse_after_transient_n.unwrap_or(none)[i]
                < eso.force_disturbance_estimation_rmse_after_transient_n.unwrap_or(none)[i])
        ),
        ieso.compensated_force_disturbance_estimation_rmse_after_transient_n.unwrap_or(none).map(f).join(" / "),
        eso.force_disturbance_estimation_rmse_after_transient_n.unwrap_or(none).map(f).join(" / "),
    );
    let _ = writeln!(
        md,
        "7. *Thrust within 10.5–13 N*: the thrust spans {}–{} N over the whole run (the start included).",
        f(ieso.thrust_min_n),
        f(ieso.thrust_max_n)
    );

    let _ = writeln!(md, "\n## The paper-literal variants\n");
    let describe = |m: &Metrics| match (m.divergence_time_s, &m.divergence_cause) {
        (Some(t), Some(c)) => format!("diverges at t = {t:.3} s ({c})"),
        _ => "flies".to_string(),
    };
    let violation = eq16.observers.iter().filter_map(|o| o.violation()).collect::<Vec<_>>().join("; ");
    let _ = writeln!(
        md,
        "- `controller.observer_feed = paper-eq16` (eq. 16's observer error matrix): {violation}; the run {}.",
        describe(eq16)
    );
    let _ = writeln!(
        md,
        "- `controller.xy_observer_input = commanded` (eq. 34 literally): the run {}.",
        describe(commanded)
    );
    let _ = writeln!(
        md,
        "- `controller.switching = sign` (eq. 9's sign function): the run {}; attitude RMSE {}° (the paper: 4.19 / 3.77 / 0.19°).",
        describe(sign),
        sign.attitude_rmse_deg.map(f).join(" / ")
    );

    let _ = writeln!(md, "\n## Figures\n");
    for p in figures.iter().filter(|p| p.extension().is_some_and(|e| e == "png")) {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let _ = writeln!(md, "![{name}]({name})");
    }
    md
}

/// Draws Figures 3–10 in one format.
fn draw_figures(path: &dyn Fn(&str) -> PathBuf, format: Format, main: &Run, runs: &[Run]) -> Result<Vec<PathBuf>> {
    let r = &main.trace.records;
    let name = main.kind.name();
    let mut files = Vec::new();
    let comparison: Vec<&Run> = runs
        .iter()
        .filter(|x| matches!(x.kind, ControllerKind::SmcIeso | ControllerKind::Smc | ControllerKind::Pid))
        .collect();

    let p = path("fig03_trajectory");
    let actual: Vec<[f64; 3]> = r.iter().map(|x| x.state.position.to_array()).collect();
    let desired: Vec<[f64; 3]> = r.iter().map(|x| x.reference.position.to_array()).collect();
    figure!(&p, format, (1000, 800), |area| plot::paths3d(
        &area,
        "Fig. 3: trajectory tracking",
        &[("desired".into(), desired.clone(), PALETTE[2]), (format!("{name} flown"), actual.clone(), PALETTE[0]),]
    ))?;
    files.push(p);

    // Figures 4 and 5: actual against desired, and the errors of SMC-IESO against the baselines.
    for (fig, title, actual, desired) in [
        ("fig04_position", "Fig. 4: position tracking", &POSITION, &POSITION_DESIRED),
        ("fig05_attitude", "Fig. 5: attitude tracking", &ATTITUDE, &ATTITUDE_DESIRED),
    ] {
        let (labels, unit) = (actual.names, actual.shown_unit());
        let unit = unit.as_str();
        let value = |x: &StepRecord, i: usize| actual.shown_component(x, i);
        let desired = |x: &StepRecord, i: usize| desired.shown_component(x, i);
        let p = path(fig);
        figure!(&p, format, (1300, 1000), |area| {
            let area = area.titled(title, ("sans-serif", 22)).map_err(plot::plot_error)?;
            let panels = area.split_evenly((3, 2));
            for i in 0..3 {
                let tracking = [
                    Curve::line(format!("{} desired", labels[i]), series(r, |x| desired(x, i)), PALETTE[2]),
                    Curve::line(format!("{} {name}", labels[i]), series(r, |x| value(x, i)), PALETTE[0]),
                ];
                plot::lines(
                    &panels[2 * i],
                    &format!("{} ({unit})", labels[i]),
                    "t (s)",
                    unit,
                    &tracking,
                    false,
                    false,
                )?;
                let errors: Vec<Curve> = comparison
                    .iter()
                    .map(|run| {
                        let e = series(&run.trace.records, |x| value(x, i) - desired(x, i));
                        Curve::line(run.kind.name(), e, plot::run_color(run.kind.name()))
                    })
                    .collect();
                plot::lines(
                    &panels[2 * i + 1],
                    &format!("error in {} ({unit})", labels[i]),
                    "t (s)",
                    unit,
                    &errors,
                    false,
                    false,
                )?;
            }
            Ok::<_, anyhow::Error>(())
        })?;
        files.push(p);
    }

    // Figures 6 to 8: each signal named as the recording, the app and the CSV's table name it.
    let of = |signal: &'static Signal, i: usize| move |x: &StepRecord| signal.shown_component(x, i);
    let p = path("fig06_force_disturbance");
    figure!(&p, format, (1200, 1000), |area| {
        let area = area
            .titled("Fig. 6: position-loop disturbance estimation", ("sans-serif", 22))
            .map_err(plot::plot_error)?;
        // Each axis: the signals, and beside them their errors, which the overlaid lines hide.
        let panels = area.split_evenly((3, 2));
        for i in 0..3 {
            let (truth, estimated, compensated) =
                (FORCE_TRUE.label(i), FORCE_ESTIMATED.label(i), FORCE_COMPENSATED.label(i));
            let curves = [
                Curve::line(truth.as_str(), series(r, of(&FORCE_TRUE, i)), PALETTE[2]),
                Curve::line(estimated.as_str(), series(r, of(&FORCE_ESTIMATED, i)), PALETTE[0]),
                Curve::line(compensated.as_str(), series(r, of(&FORCE_COMPENSATED, i)), PALETTE[1]),
            ];
            plot::lines(&panels[2 * i], &format!("{} (N)", AXES[i]), "t (s)", "N", &curves, false, false)?;
            let error = |estimate: &'static Signal| move |x: &StepRecord| of(&FORCE_TRUE, i)(x) - of(estimate, i)(x);
            let errors = [
                Curve::line(format!("{truth} − {estimated}"), series(r, error(&FORCE_ESTIMATED)), PALETTE[0]),
                Curve::line(format!("{truth} − ({compensated})"), series(r, error(&FORCE_COMPENSATED)), PALETTE[1]),
            ];
            plot::lines(
                &panels[2 * i + 1],
                &format!("estimation error in {} (N)", AXES[i]),
                "t (s)",
                "N",
                &errors,
                false,
                false,
            )?;
        }
        Ok::<_, anyhow::Error>(())
    })?;
    files.push(p);

    let p = path("fig07_attitude_disturbance");
    figure!(&p, format, (1200, 1000), |area| {
        let area = area
            .titled("Fig. 7: attitude-loop disturbance estimation", ("sans-serif", 22))
            .map_err(plot::plot_error)?;
        for (i, panel) in area.split_evenly((3, 1)).iter().enumerate() {
            let curves = [
                (&ATTITUDE_DISTURBANCE_TRUE, PALETTE[2]),
                (&ATTITUDE_DISTURBANCE_KINEMATIC, PALETTE[6]),
                (&ATTITUDE_DISTURBANCE_ESTIMATED, PALETTE[0]),
            ]
            .map(|(signal, color)| Curve::line(signal.label(i), series(r, of(signal, i)), color));
            plot::lines(panel, &format!("{} (rad/s²)", EULER[i]), "t (s)", "rad/s²", &curves, false, false)?;
        }
        Ok::<_, anyhow::Error>(())
    })?;
    files.push(p);

    let p = path("fig08_state_estimation");
    figure!(&p, format, (1300, 1000), |area| {
        let area = area.titled("Fig. 8: state estimation", ("sans-serif", 22)).map_err(plot::plot_error)?;
        let panels = area.split_evenly((3, 2));
        for i in 0..3 {
            for (panel, truth, estimate) in
                [(2 * i, &POSITION, &ESTIMATED_POSITION), (2 * i + 1, &ATTITUDE, &ESTIMATED_ATTITUDE)]
            {
                let curves = [
                    Curve::line(truth.label(i), series(r, of(truth, i)), PALETTE[2]),
                    Curve { dashed: true, ..Curve::line(estimate.label(i), series(r, of(estimate, i)), PALETTE[0]) },
                ];
                let unit = truth.shown_unit();
                let title = format!("{} ({unit})", truth.names[i]);
                plot::lines(&panels[panel], &title, "t (s)", &unit, &curves, false, false)?;
            }
        }
        Ok::<_, anyhow::Error>(())
    })?;
    files.push(p);

    let p = path("fig09_control");
    figure!(&p, format, (1200, 1000), |area| {
        let area = area.titled("Fig. 9: control signals", ("sans-serif", 22)).map_err(plot::plot_error)?;
        let inputs = [(&THRUST, 0), (&TORQUE, 0), (&TORQUE, 1), (&TORQUE, 2)];
        for (k, (panel, (signal, i))) in area.split_evenly((4, 1)).iter().zip(inputs).enumerate() {
            let curves = [Curve::line(name, series(r, of(signal, i)), PALETTE[k])];
            let title = format!("{} ({})", signal.names[i], signal.units[i].shown().0);
            plot::lines(panel, &title, "t (s)", signal.units[i].shown().0, &curves, false, false)?;
        }
        Ok::<_, anyhow::Error>(())
    })?;
    files.push(p);

    let p = path("fig10_gyroscopic");
    figure!(&p, format, (1200, 560), |area| {
        let curves: Vec<Curve> =
            (0..3).map(|i| Curve::line(AXES[i], series(r, of(&GYROSCOPIC_TORQUE, i)), PALETTE[i])).collect();
        plot::lines(&area, "Fig. 10: gyroscopic torques −ω × (I ω)", "t (s)", "N·m", &curves, false, false)
    })?;
    files.push(p);
    Ok(files)
}
