//! `quadsim freqresp`: disturbance rejection against frequency. A sinusoidal force disturbance on one axis
//! of a hovering vehicle is swept over frequency; the steady-state tracking error and estimation errors are
//! measured per unit of disturbance and drawn beside the linear predictions, for ESO against IESO (eq. 20
//! claims IESO improves low frequencies).
//!
//! Predictions: the estimation error of an observer fed the applied control is
//! E(s)/D(s) = s (s² + β1 s + β2 − k)/(s³ + β1 s² + β2 s + g β3) (k = 0 for d̂, k for d̂ + k m e_o); inside the
//! boundary layer the sliding loop turns the residual into a tracking error
//! e/d = E/D · 1/(m (s + k_s/Φ)(s + c)).
//!
//! The estimate is compared with everything the observer's model does not explain (`d_total`: the swept
//! force, and the drag of a mean wind, the ground, the model's errors where the scenario has them), not
//! with the swept force alone. The steady part of that, the operating point's load, is what an observer
//! removes at zero frequency (E(0) = 0); counted against the swept force alone, a 5 m/s wind's drag made a
//! relative error of 0.50 where 0.014 was predicted. Without drag or model errors the two are the same.

use std::path::PathBuf;

use anyhow::{Result, bail};
use glam::DVec3;
use num_complex::Complex64;
use serde::Serialize;

use super::plot::{self, Curve, Format, PALETTE};
use super::spec::{GridAxis, Value};
use super::{Job, Outputs, run_jobs, write_tables};
use crate::control::observer::estimation_error_response;
use crate::control::{ControllerKind, Switching};
use crate::figure;
use crate::scenario::Scenario;
use crate::world::trajectory::TrajectoryKind;

/// What to sweep: a sinusoidal force disturbance on one axis at each frequency, for each controller.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FreqRespStudy {
    /// The force's axis: 0, 1, 2 for x, y, z.
    pub axis: usize,
    /// The force's amplitude (N).
    pub amplitude: f64,
    /// The frequencies (Hz), all above zero.
    pub frequencies: GridAxis,
    pub controllers: Vec<ControllerKind>,
}

impl FreqRespStudy {
    /// The force's amplitude unless told (N).
    pub const AMPLITUDE: f64 = 0.5;
    /// The frequencies unless told.
    pub const FREQUENCIES: &str = "0.05..20:14:log";
    /// The controllers unless told.
    pub const CONTROLLERS: [ControllerKind; 2] = [ControllerKind::SmcEso, ControllerKind::SmcIeso];
}

/// One frequency of one controller: measured and predicted gains.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    pub controller: String,
    pub frequency_hz: f64,
    /// Steady-state tracking error amplitude per disturbance amplitude (m/N).
    pub tracking_gain_m_per_n: f64,
    pub tracking_gain_predicted_m_per_n: Option<f64>,
    /// |d_total − d̂| / |d|: the estimate's error against all the observer must explain, per swept force.
    pub estimation_gain: Option<f64>,
    pub estimation_gain_predicted: Option<f64>,
    /// |d_total − d̂ − k m e_o| / |d|.
    pub compensated_estimation_gain: Option<f64>,
    pub compensated_estimation_gain_predicted: Option<f64>,
}

/// The hover scenario the sweep perturbs, with no disturbance but the swept one.
pub fn hover(base: &Scenario, study: &FreqRespStudy) -> Scenario {
    let mut s = base.clone();
    let start = s.vehicle.initial_position;
    s.trajectory.kind = TrajectoryKind::Hover;
    s.trajectory.center = start;
    s.trajectory.yaw_amplitude = 0.0;
    s.trajectory.yaw_offset = s.vehicle.initial_attitude.z;
    s.disturbance.force = Default::default();
    s.disturbance.torque = Default::default();
    let mut a = DVec3::ZERO;
    a[study.axis] = study.amplitude;
    s.disturbance.force.amplitude = a;
    s.metrics.transient = 3.0;
    s
}

/// Runs the sweep, writes `results.csv`/`.json`, `freqresp.json` and `freqresp.png`.
pub fn freqresp(base: &Scenario, study: &FreqRespStudy, out: &Outputs) -> Result<(Vec<Point>, Vec<PathBuf>)> {
    if study.axis > 2 {
        bail!("--axis: x, y or z");
    }
    if study.amplitude.is_nan() || study.amplitude <= 0.0 {
        bail!("--amplitude {}: must be above zero (N)", study.amplitude);
    }
    if study.frequencies.values.iter().any(|f| f.is_nan() || *f <= 0.0) {
        bail!("--frequencies: every frequency must be above zero (Hz)");
    }
    let rrd = out.prepare()?;
    let scenario = hover(base, study);
    let axis_key = ["x", "y", "z"][study.axis];
    let jobs: Vec<Job> = study
        .controllers
        .iter()
        .flat_map(|&controller| {
            study.frequencies.values.iter().map(move |&f| {
                let mut frequency = [0.0; 3];
                frequency[study.axis] = f;
                // Ten periods of steady state after the transient, and at least five seconds.
                let duration = 3.0 + (10.0 / f).max(5.0);
                Job {
                    controller,
                    keys: vec![
                        ("disturbance.force.frequency".into(), Value::Vector(frequency.to_vec())),
                        ("sim.duration".into(), Value::Scalar(duration)),
                    ],
                }
            })
        })
        .collect();
    let rows = run_jobs(&scenario, &jobs, "freqresp")?;
    let (csv, json) = write_tables(&out.dir, &rows)?;

    let c = &scenario.controller;
    let m = scenario.model_params().mass;
    let g = 1.0 / m;
    let gains = c.position.observer_gains(g);
    let (cc, ks) = (c.position.c[study.axis], c.position.k_s[study.axis]);
    let k = c.position.k[study.axis];
    let sqrt2 = 2f64.sqrt();
    let points: Vec<Point> = rows
        .iter()
        .zip(&jobs)
        .map(|(row, job)| {
            let f = match &job.keys[0].1 {
                Value::Vector(v) => v[study.axis],
                _ => 0.0,
            };
            let w = std::f64::consts::TAU * f;
            let m_ = &row.metrics;
            let kind = row.controller;
            let residual = match kind {
                ControllerKind::SmcIeso => Some(estimation_error_response(&gains, g, k, w)),
                ControllerKind::SmcEso => Some(estimation_error_response(&gains, g, 0.0, w)),
                ControllerKind::Smc => Some(Complex64::new(1.0, 0.0)),
                _ => None,
            };
            let linear_loop = kind.is_sliding_mode() && c.switching != Switching::Sign;
            let s = Complex64::new(0.0, w);
            let tracking =
                residual.filter(|_| linear_loop).map(|r| (r / ((s + ks / c.boundary_layer) * (s + cc) * m)).norm());
            let measured = |v: Option<[f64; 3]>| v.map(|v| v[study.axis] * sqrt2 / study.amplitude);
            Point {
                controller: kind.name().into(),
                frequency_hz: f,
                tracking_gain_m_per_n: m_.position_rmse_after_transient_m[study.axis] * sqrt2 / study.amplitude,
                tracking_gain_predicted_m_per_n: tracking,
                estimation_gain: measured(m_.force_disturbance_estimation_total_rmse_after_transient_n),
                estimation_gain_predicted: kind
                    .has_observer()
                    .then(|| estimation_error_response(&gains, g, 0.0, w).norm()),
                compensated_estimation_gain: measured(
                    m_.compensated_force_disturbance_estimation_total_rmse_after_transient_n,
                )
                .filter(|_| kind == ControllerKind::SmcIeso),
                compensated_estimation_gain_predicted: (kind == ControllerKind::SmcIeso)
                    .then(|| estimation_error_response(&gains, g, k, w).norm()),
            }
        })
        .collect();
    let data = out.dir.join("freqresp.json");
    crate::support::output::Output::create("--out", &data)?
        .commit_bytes(serde_json::to_string_pretty(&points)?.as_bytes())?;

    let mut tracking = Vec::new();
    let mut estimation = Vec::new();
    for (i, &kind) in study.controllers.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let mine: Vec<&Point> = points.iter().filter(|p| p.controller == kind.name()).collect();
        let pts = |f: fn(&Point) -> Option<f64>| -> Vec<(f64, f64)> {
            mine.iter().filter_map(|p| f(p).map(|v| (p.frequency_hz, v))).collect()
        };
        tracking.push(Curve {
            markers: true,
            ..Curve::line(format!("{} simulated", kind.name()), pts(|p| Some(p.tracking_gain_m_per_n)), color)
        });
        let predicted = pts(|p| p.tracking_gain_predicted_m_per_n);
        if !predicted.is_empty() {
            tracking.push(Curve {
                dashed: true,
                ..Curve::line(format!("{} linear prediction", kind.name()), predicted, color)
            });
        }
        if kind.has_observer() {
            estimation.push(Curve {
                markers: true,
                ..Curve::line(format!("{} d estimate, simulated", kind.name()), pts(|p| p.estimation_gain), color)
            });
            estimation.push(Curve {
                dashed: true,
                ..Curve::line(
                    format!("{} d estimate, predicted", kind.name()),
                    pts(|p| p.estimation_gain_predicted),
                    color,
                )
            });
            if kind == ControllerKind::SmcIeso {
                let c2 = PALETTE[(i + 3) % PALETTE.len()];
                estimation.push(Curve {
                    markers: true,
                    ..Curve::line("smc-ieso d + k m e_o, simulated", pts(|p| p.compensated_estimation_gain), c2)
                });
                estimation.push(Curve {
                    dashed: true,
                    ..Curve::line(
                        "smc-ieso d + k m e_o, predicted",
                        pts(|p| p.compensated_estimation_gain_predicted),
                        c2,
                    )
                });
            }
        }
    }
    let picture = out.dir.join("freqresp.png");
    figure!(&picture, Format::Png, (1100, 900), |area| {
        let (top, bottom) = area.split_vertically(450);
        plot::lines(
            &top,
            &format!("Tracking error per unit force disturbance on {axis_key}"),
            "frequency (Hz)",
            "|e| / |d| (m/N)",
            &tracking,
            true,
            true,
        )?;
        plot::lines(
            &bottom,
            "Disturbance estimation error, relative",
            "frequency (Hz)",
            "|d − estimate| / |d|",
            &estimation,
            true,
            true,
        )
    })?;
    let mut files = vec![csv, json, data, picture];
    if let Some(rrd) = rrd {
        let chosen =
            super::best_and_worst(&rows, out.rrd_runs, |r| r.metrics.position_rmse_after_transient_m[study.axis]);
        files.extend(super::record(rrd, &scenario, &chosen)?);
    }
    Ok((points, files))
}
