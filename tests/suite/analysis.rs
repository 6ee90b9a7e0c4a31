//! The analysis commands: their tables agree with single runs, they repeat whatever the thread count, the
//! optimiser improves a bad start, the report and pictures come out and plot the right data, the frequency
//! response matches its linear prediction, and bad specifications are refused with a clear message.

use quadsim::analysis::freqresp::{FreqRespStudy, freqresp};
use quadsim::analysis::montecarlo::{MonteCarloStudy, montecarlo};
use quadsim::analysis::plot::{self, Curve, Format, PALETTE};
use quadsim::analysis::report::{ReportStudy, report};
use quadsim::analysis::spec::{GridAxis, MetricSelector, Objective, Variation};
use quadsim::analysis::sweep::{SweepStudy, sweep};
use quadsim::analysis::tune::{TuneProgress, TuneStudy, optimise, tune};
use quadsim::analysis::{Job, Outputs, Row};
use quadsim::{ControllerKind, Metrics, Scenario, Simulation};

use crate::common::paper_with;

fn without_wall_time(mut m: Metrics) -> Metrics {
    m.wall_time_s = 0.0;
    m
}

/// Every row's metrics equal a single run of the same point.
fn assert_rows_are_single_runs(base: &Scenario, rows: &[Row]) {
    for row in rows {
        let job = Job { controller: row.controller, keys: row.keys.clone() };
        let single = Simulation::new(&job.scenario(base).unwrap()).run(&mut ());
        assert_eq!(without_wall_time(row.metrics.clone()), without_wall_time(single), "{:?}", row.keys);
    }
}

#[test]
fn a_sweep_is_the_same_as_single_runs_and_pictures_its_metric() {
    let dir = tempfile::tempdir().unwrap();
    let base = paper_with(&["sim.duration=4", "metrics.transient=2"]);
    let study = SweepStudy {
        axes: vec![
            GridAxis::parse("controller.position.k_s=0.5..1.5:2").unwrap(),
            GridAxis::parse("controller.boundary_layer=[0.05, 0.2]").unwrap(),
        ],
        controllers: vec![ControllerKind::SmcIeso, ControllerKind::Smc],
        metrics: vec![MetricSelector::parse("position_rmse_after_transient_m.norm").unwrap()],
    };
    let outputs = Outputs { rrd: Some(dir.path().join("sweep.rrd")), rrd_runs: 1, ..Outputs::folder(dir.path()) };
    let out = sweep(&base, &study, None, &outputs).unwrap();
    assert_eq!(out.rows.len(), 8);
    assert_rows_are_single_runs(&base, &out.rows);
    for name in
        ["results.csv", "results.json", "heatmap_position_rmse_after_transient_m_norm_smc-ieso.png", "sweep.rrd"]
    {
        assert!(dir.path().join(name).exists(), "{name}");
    }
    let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("controller,controller.position.k_s,controller.boundary_layer,"), "{header}");
    assert!(header.contains("position_rmse_m[0]"));
    assert_eq!(csv.lines().count(), 9);
    let contents = crate::recording::read(&dir.path().join("sweep.rrd"));
    assert!(contents.has_footer);
    // The best and worst run of each controller, named with the values they were flown with.
    let names: Vec<&String> = contents.scalars.keys().collect();
    for prefix in ["smc-ieso-best1-run", "smc-ieso-worst1-run", "smc-best1-run", "smc-worst1-run"] {
        let run = names.iter().find(|k| k.starts_with(prefix)).unwrap_or_else(|| panic!("{prefix}: {names:?}"));
        assert!(run.contains("-k_s-") && run.contains("-boundary_layer-"), "{run}");
    }
}

#[test]
fn monte_carlo_repeats_whatever_the_thread_count_and_matches_single_runs() {
    let base = paper_with(&["sim.duration=3", "metrics.transient=1"]);
    let run = |threads: usize, dir: &std::path::Path| {
        let study = MonteCarloStudy {
            runs: 6,
            variations: vec![
                Variation::parse("vehicle.mass=±20%").unwrap(),
                Variation::parse("disturbance.force.amplitude=uniform(0,1)").unwrap(),
            ],
            seed: 11,
            controllers: vec![ControllerKind::SmcIeso, ControllerKind::SmcEso],
        };
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| montecarlo(&base, &study, None, &Outputs::folder(dir)).unwrap())
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let one = run(1, a.path());
    let two = run(2, b.path());
    assert_eq!(one.rows.len(), 12);
    for (x, y) in one.rows.iter().zip(&two.rows) {
        assert_eq!(x.keys, y.keys);
        assert_eq!(without_wall_time(x.metrics.clone()), without_wall_time(y.metrics.clone()));
    }
    assert_eq!(one.stats, two.stats);
    // The plant varies, the controller's model does not: the draws are plant/model mismatch.
    let pinned = quadsim::analysis::montecarlo::pin_model(&base);
    assert_rows_are_single_runs(&pinned, &one.rows);
    let masses: Vec<f64> = one.rows.iter().map(|r| r.keys[0].1.scalar()).collect();
    assert!(masses.iter().all(|m| (0.96..=1.44).contains(m)) && masses[0] != masses[1], "{masses:?}");
    // Both controllers saw the same draws.
    assert_eq!(one.rows[0].keys, one.rows[6].keys);
    assert!(a.path().join("histogram_position_rmse_after_transient_m_norm.png").exists());
    assert!(a.path().join("summary.json").exists());
}

#[test]
fn tuning_improves_a_deliberately_bad_start() {
    let dir = tempfile::tempdir().unwrap();
    let base = Scenario::load(
        &crate::common::root().join("scenarios/hover_gust.toml"),
        &["controller.position.k_s=0.02".parse().unwrap()],
    )
    .unwrap();
    let spec = TuneStudy {
        objective: Objective::parse("position_rmse_after_transient_m.norm").unwrap(),
        params: vec!["controller.position.k_s".into()],
        budget: 20,
        robust_runs: 0,
        variations: vec![],
        seed: 1,
        controller: Some(ControllerKind::SmcIeso),
    };
    let outputs = Outputs { rrd: Some(dir.path().join("tune.rrd")), ..Outputs::folder(dir.path()) };
    let out = tune(&base, &spec, &outputs).unwrap().tuned;
    assert!(out.evaluations <= 20, "{} evaluations", out.evaluations);
    assert!(!out.stopped);
    assert!(out.best_cost < 0.5 * out.start_cost, "{} → {}", out.start_cost, out.best_cost);
    assert!(out.best[0] > 0.02);
    let tuned = Scenario::load(&dir.path().join("tuned.toml"), &[]).unwrap();
    assert_eq!(tuned.controller.position.k_s.x, out.best[0]);
    assert_eq!(tuned, out.tuned, "the file is the tuned scenario");
    let rerun = Simulation::new(&tuned).run(&mut ());
    assert_eq!(spec.objective.eval(&rerun), out.best_cost, "the tuned file reproduces the tuned cost");
    let contents = crate::recording::read(&dir.path().join("tune.rrd"));
    let names: Vec<&String> = contents.scalars.keys().collect();
    assert!(contents.scalars.contains_key("before-k_s-0.02/position/error"), "{names:?}");
    let after = format!("after-k_s-{}/position/error", quadsim::analysis::spec::short(out.best[0]));
    assert!(contents.scalars.contains_key(&after), "{after} in {names:?}");
}

/// A robust tuning's objective at a point is the mean of the objective over its draws, each flown on its
/// own, and that is what the evaluation history (and the convergence plot) holds; a stopped tuning keeps
/// its start.
#[test]
fn a_robust_tuning_averages_its_draws_and_a_stop_keeps_the_best_so_far() {
    let base = paper_with(&["sim.duration=4"]);
    let spec = TuneStudy {
        objective: Objective::parse("position_rmse_m.norm").unwrap(),
        params: vec!["controller.position.k_s".into()],
        budget: 4,
        robust_runs: 3,
        variations: vec!["vehicle.mass=±30%".parse().unwrap()],
        seed: 7,
        controller: None,
    };
    let progress = TuneProgress::default();
    let out = optimise(&base, &spec, &progress).unwrap();
    let pinned = quadsim::analysis::montecarlo::pin_model(&base);
    let each: Vec<f64> = (0..3)
        .map(|i| {
            let draw = quadsim::analysis::montecarlo::draws(&pinned, &spec.variations, spec.seed, i).unwrap();
            let settings: Vec<_> = draw.keys.iter().map(|(k, v)| v.setting(k).unwrap()).collect();
            spec.objective.eval(&Simulation::new(&pinned.with_settings(&settings).unwrap()).run(&mut ()))
        })
        .collect();
    let mean = each.iter().sum::<f64>() / 3.0;
    assert!(each[0] != mean, "the draws differ, so the first draw alone is not the mean");
    assert!((out.history[0].1 - mean).abs() <= 1e-12 * mean, "{} against {mean}", out.history[0].1);
    assert_eq!(out.start_cost, out.history[0].1);
    assert_eq!(out.tuned.model, base.model, "the tuned scenario is the one given, its model not pinned");

    let stopped = TuneProgress::default();
    stopped.stop();
    let out = optimise(&base, &TuneStudy { budget: 40, ..spec.clone() }, &stopped).unwrap();
    assert!(out.stopped && out.evaluations == 0, "{} evaluations", out.evaluations);
    assert_eq!(out.best, out.start);
    // Stopped while the solver runs (from another thread, as the app's Stop): it ends early, having made
    // at least its initial simplex, and keeps the best point it saw.
    let alone = TuneStudy { budget: 200, robust_runs: 0, variations: vec![], ..spec.clone() };
    let progress = TuneProgress::default();
    let out = std::thread::scope(|scope| {
        scope.spawn(|| {
            while progress.costs().len() < 6 {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            progress.stop();
        });
        optimise(&base, &alone, &progress).unwrap()
    });
    assert!(out.stopped, "the stop ended it");
    assert!((2..200).contains(&out.evaluations), "{} evaluations", out.evaluations);
    let seen = out.history.iter().map(|(_, c)| *c).fold(f64::INFINITY, f64::min);
    assert_eq!(out.best_cost, seen, "the best point seen is the result");
    let refused = optimise(&base, &TuneStudy { variations: vec![], ..spec }, &TuneProgress::default());
    assert!(refused.unwrap_err().to_string().contains("--vary"));
}

#[test]
fn the_report_writes_every_figure_and_its_verdicts() {
    let dir = tempfile::tempdir().unwrap();
    // The paper's experiment itself: a shortened one is another scenario, which the report does not hold
    // against Table 4.
    let base = Scenario::paper();
    let out = report(&base, "test", &ReportStudy { svg: true }, &Outputs::folder(dir.path())).unwrap();
    let md = std::fs::read_to_string(&out.markdown).unwrap();
    for text in ["## Table 4", "| position RMSE (m) | 0.6328", "reproduced", "paper-eq16", "diverges at t ="] {
        assert!(md.contains(text), "{text} missing from the report");
    }
    for text in ["## Observer bandwidth against sensor noise", "| 0.5 mm |", "(interior)"] {
        assert!(md.contains(text), "{text} missing from the report's bandwidth study");
    }
    assert_eq!(out.figures.len(), 18, "eight figures and the bandwidth study, PNG and SVG");
    for f in out.figures.iter().filter(|f| f.extension().is_some_and(|e| e == "png")) {
        let image = image::open(f).unwrap().to_rgb8();
        assert!(image.width() >= 1000 && image.height() >= 500, "{}", f.display());
        let colored = image.pixels().filter(|p| p[0].abs_diff(p[2]) > 60).count();
        assert!(colored > 1000, "{} has almost no coloured pixels", f.display());
    }
    for f in out.figures.iter().filter(|f| f.extension().is_some_and(|e| e == "svg")) {
        assert!(std::fs::read_to_string(f).unwrap().contains("<svg"));
    }
}

#[test]
fn a_plot_axis_covers_its_data_and_no_more() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("line.png");
    let points: Vec<(f64, f64)> = (0..100).map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin() * 3.0 + 1.0)).collect();
    let curves = [Curve::line("sine", points.clone(), PALETTE[0])];
    let axes = quadsim::figure!(&path, Format::Png, (640, 400), |area| plot::lines(
        &area, "t", "x", "y", &curves, false, false
    ))
    .unwrap();
    let (ymin, ymax) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    assert!(axes.y.start <= ymin && axes.y.end >= ymax, "{:?} does not cover [{ymin}, {ymax}]", axes.y);
    assert!(axes.y.end - axes.y.start < 1.2 * (ymax - ymin), "{:?} is much wider than the data", axes.y);
    assert!(axes.x.start <= 0.0 && axes.x.end >= 9.9 && axes.x.end < 10.5);
    let image = image::open(&path).unwrap().to_rgb8();
    assert_eq!((image.width(), image.height()), (640, 400));
    let red = image.pixels().filter(|p| p[0] > 150 && p[1] < 120 && p[2] < 120).count();
    assert!(red > 300, "the curve is drawn in its colour ({red} pixels)");
}

#[test]
fn the_frequency_response_on_z_matches_the_linear_prediction() {
    let dir = tempfile::tempdir().unwrap();
    let study = FreqRespStudy {
        axis: 2,
        amplitude: 0.5,
        frequencies: GridAxis::parse("f=0.1..5:4:log").unwrap(),
        controllers: vec![ControllerKind::SmcEso, ControllerKind::SmcIeso],
    };
    let (points, files) = freqresp(&Scenario::paper(), &study, &Outputs::folder(dir.path())).unwrap();
    assert_eq!(points.len(), 8);
    let close = |a: f64, b: f64, floor: f64, what: &str| {
        assert!((a - b).abs() < 0.05 * b + floor, "{what}: simulated {a} vs predicted {b}")
    };
    for p in &points {
        close(p.tracking_gain_m_per_n, p.tracking_gain_predicted_m_per_n.unwrap(), 0.0, "tracking");
        // A sampled estimate compared at t_k can lag the continuous one by up to half a step: a relative
        // error up to ω h / 2, visible only where the predicted error itself is that small.
        let floor = std::f64::consts::TAU * p.frequency_hz * Scenario::paper().sim.dt / 2.0;
        close(p.estimation_gain.unwrap(), p.estimation_gain_predicted.unwrap(), floor, "estimation");
        if let (Some(a), Some(b)) = (p.compensated_estimation_gain, p.compensated_estimation_gain_predicted) {
            close(a, b, floor, "compensated estimation");
        }
    }
    // Eq. 20's claim: the compensation helps most at low frequency.
    let low = &points[4];
    assert!(low.compensated_estimation_gain.unwrap() * 30.0 < low.estimation_gain.unwrap(), "{low:?}");
    assert!(files.iter().any(|f| f.ends_with("freqresp.png")));
}

#[test]
fn bad_specifications_are_refused_with_an_example() {
    let err = |r: anyhow::Result<()>| format!("{:#}", r.unwrap_err());
    let grid = |s: &str| GridAxis::parse(s).map(|_| ());
    assert!(err(grid("controller.position.k_s=0.1-2:5")).contains("no `..`"));
    assert!(err(grid("controller.position.k_s=0.1..2")).contains("no `:N`"));
    assert!(err(grid("controller.position.k_s=0..2:5:log")).contains("above zero"));
    assert!(err(grid("k_s")).contains("expected KEY=SPEC"));
    let vary = |s: &str| Variation::parse(s).map(|_| ());
    assert!(err(vary("vehicle.mass=20%")).contains("is no distribution"));
    assert!(err(vary("vehicle.mass=uniform(2,1)")).contains("a ≤ b"));
    let metric = |s: &str| MetricSelector::parse(s).map(|_| ());
    assert!(err(metric("position_rmse")).contains("is not a metric"));
    assert!(err(metric("position_rmse_m")).contains("has 3 components"));
    assert!(err(metric("position_rmse_m[3]")).contains("out of range"));
    assert!(err(metric("thrust_max_n.max")).contains("single number"));
    assert!(err(Objective::parse("2*").map(|_| ())).contains("--objective"));
    let o = Objective::parse("position_rmse_after_transient_m.norm - 1e-3*thrust_max_n").unwrap();
    assert_eq!(o.terms.len(), 2);
    assert_eq!(o.terms[1].0, -1e-3);
    // A point outside the allowed ranges is named before anything runs.
    let dir = tempfile::tempdir().unwrap();
    let study = SweepStudy {
        axes: vec![GridAxis::parse("vehicle.mass=-1..1:3").unwrap()],
        controllers: vec![ControllerKind::SmcIeso],
        metrics: vec![],
    };
    let message = format!("{:#}", sweep(&Scenario::paper(), &study, None, &Outputs::folder(dir.path())).unwrap_err());
    assert!(message.contains("vehicle.mass=-1.0") && message.contains("out of range"), "{message}");
}

#[test]
fn monte_carlo_draws_meet_checks_that_join_two_keys() {
    // A disturbance frequency must stay below the Nyquist rate of the drawn step: drawn alone, each key is
    // in range; together they must be too, or the study would fail when it runs them.
    use quadsim::analysis::montecarlo::draws;
    let base = paper_with(&["sim.duration=1"]);
    let vary = [
        Variation::parse("sim.dt=uniform(0.001,0.004)").unwrap(),
        Variation::parse("disturbance.force.frequency=uniform(0,400)").unwrap(),
    ];
    let mut redrawn = 0;
    for i in 0..40 {
        let d = draws(&base, &vary, 5, i).unwrap();
        redrawn += d.redrawn;
        let job = Job { controller: ControllerKind::SmcIeso, keys: d.keys };
        job.scenario(&base).unwrap_or_else(|e| panic!("run {i}: {e:#}"));
    }
    assert!(redrawn > 0, "some combinations were out of range and drawn again");
}

/// Tick labels read at any scale: enough decimals for a tiny range around 1, powers of ten for tiny values,
/// no "-0", whole numbers for whole steps.
#[test]
fn tick_labels_tell_their_ticks_apart() {
    use quadsim::analysis::plot::tick_label;
    let near_one: Vec<String> = (0..5).map(|i| tick_label(1.0 + 2e-7 * i as f64, (1.0, 1.000001), false)).collect();
    let unique: std::collections::BTreeSet<_> = near_one.iter().collect();
    assert_eq!(unique.len(), 5, "{near_one:?}");
    assert_eq!(tick_label(8e-9, (-1e-8, 9e-8), false), "8.0e-9");
    assert_eq!(tick_label(-1.6e-27, (-1e-11, 2e-11), false), "0");
    assert_eq!(tick_label(-0.0001, (-0.5, 0.5), false), "0.0");
    assert_eq!(tick_label(4.0, (0.0, 12.0), false), "4");
    assert_eq!(tick_label(0.0025, (0.001, 1.0), true), "0.0025");
}

/// Small values in a narrow range keep the digits that tell them apart (5.42e-4, not 5.4e-4 three times).
#[test]
fn small_tick_labels_keep_their_digits() {
    use quadsim::analysis::plot::tick_label;
    let ticks: Vec<String> =
        (0..5).map(|i| tick_label(5.40e-4 + 0.05e-4 * i as f64, (5.4e-4, 5.6e-4), false)).collect();
    let unique: std::collections::BTreeSet<_> = ticks.iter().collect();
    assert_eq!(unique.len(), 5, "{ticks:?}");
}
