//! `quadsim bench`: the speed figures of the simulation core, measured here rather than asserted in tests,
//! each beside its target: the whole run and its breakdown per phase of the step, the app's preview and
//! its robustness band, sweep throughput on every core, and a run recorded to an `.rrd`.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use super::console::say;
use anyhow::Result;
use glam::DVec3;

use crate::analysis::band::{BandSpec, predict, predict_band};
use crate::analysis::{Job, run_jobs};
use crate::model::State;
use crate::record::Recorder;
use crate::scenario::Scenario;
use crate::sim::Simulation;
use crate::sim::measurement::Measurement;
use crate::sim::phase::{Phase, PhaseTimes};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the benchmark and prints its figures.
pub fn bench(path: Option<&Path>, repeat: usize) -> Result<ExitCode> {
    let scenario = match path {
        Some(p) => Scenario::load(p, &[])?,
        None => Scenario::paper(),
    };
    let repeat = repeat.max(1);
    let steps = scenario.sim.steps();
    say!("quadsim bench: {} steps of {} s, controller {}", steps, scenario.sim.dt, scenario.controller.kind.name());

    // 1. The whole run without outputs.
    Simulation::new(&scenario).run(&mut ());
    let times: Vec<f64> = (0..repeat)
        .map(|_| {
            let start = Instant::now();
            let metrics = Simulation::new(&scenario).run(&mut ());
            std::hint::black_box(&metrics);
            start.elapsed().as_secs_f64()
        })
        .collect();
    let run = median(times.clone());
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    say!(
        "whole run, no outputs:      median {:.2} ms, best {:.2} ms ({:.0} ns/step, {:.0}× real time)",
        run * 1e3,
        best * 1e3,
        run / steps as f64 * 1e9,
        scenario.sim.duration / run
    );

    // 2. Where a step's time goes: the same run with the phase clock (its marks cost a little; their
    // measured cost is taken off each phase, and the sum is printed beside the untimed run).
    let mark = PhaseTimes::mark_cost(1_000_000);
    let mut clock = PhaseTimes::new();
    let timed_runs = repeat.clamp(1, 10);
    for _ in 0..timed_runs {
        let mut sim = Simulation::new(&scenario);
        clock.restart();
        std::hint::black_box(sim.run_timed(&mut (), &mut clock));
    }
    let (ns, marks) = clock.nanoseconds();
    let per_step = |i: usize| (ns[i] - marks[i] as f64 * mark).max(0.0) / (timed_runs * steps) as f64;
    let total: f64 = (0..Phase::ALL.len()).map(per_step).sum();
    say!("per step by phase ({timed_runs} runs, a clock mark's {mark:.1} ns taken off each):");
    for (i, phase) in Phase::ALL.iter().enumerate() {
        say!("  {:<20} {:>6.0} ns  {:>4.1} %", phase.name(), per_step(i), 100.0 * per_step(i) / total);
    }
    say!("  {:<20} {:>6.0} ns  (the untimed run: {:.0} ns)", "sum", total, run / steps as f64 * 1e9);

    // 3. The app's preview: the whole run with its 50 Hz trace, then its robustness band.
    let never = || false;
    let preview = median(
        (0..repeat)
            .map(|_| {
                let start = Instant::now();
                std::hint::black_box(predict(&scenario, &never));
                start.elapsed().as_secs_f64()
            })
            .collect(),
    );
    let spec = BandSpec::default();
    let band = median(
        (0..repeat.div_ceil(4))
            .map(|_| {
                let start = Instant::now();
                let band = predict_band(&scenario, &spec, &never, &|_| {});
                if let Some(Err(e)) = &band {
                    say!("band: {e}");
                }
                std::hint::black_box(&band);
                start.elapsed().as_secs_f64()
            })
            .collect(),
    );

    // 4. Sweep throughput: the sweep's and Monte Carlo's own job runner on every core.
    let jobs: Vec<Job> = (0..8 * rayon::current_num_threads())
        .map(|_| Job { controller: scenario.controller.kind, keys: vec![] })
        .collect();
    let start = Instant::now();
    run_jobs(&scenario, &jobs, "bench")?;
    let throughput = jobs.len() as f64 / start.elapsed().as_secs_f64();

    // 5. One controller update (command + observe) on its own, on one measurement (the loop carries its
    // trigonometry from step to step, so making one is not part of an update there).
    let state = State { position: DVec3::new(0.1, -0.2, 1.0), ..State::default() };
    let model = scenario.model_params();
    let measured = Measurement::of_state(0.0, &state);
    let mut controller =
        crate::control::build(&scenario.controller, &model, &scenario.vehicle.rotors, scenario.sim.dt, &measured);
    let n = 200_000;
    let start = Instant::now();
    for i in 0..n {
        let t = i as f64 * scenario.sim.dt;
        let reference = scenario.trajectory.reference(t);
        let out = controller.command(&measured, &reference);
        controller.observe(scenario.sim.dt, &measured, out.u, false);
        std::hint::black_box(&out);
    }
    let per_update = start.elapsed().as_secs_f64() / n as f64;
    say!("controller update:          {:.0} ns (command + observe, reference included)", per_update * 1e9);

    // 6. The run streamed into an .rrd, as `quadsim run --rrd` does.
    let dir = std::env::temp_dir().join(format!("quadsim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let rrd = dir.join("bench.rrd");
    let start = Instant::now();
    let output = crate::support::output::Output::create_binary("--rrd", &rrd)?;
    let recorder =
        Recorder::create(crate::record::Destination::file(output), &scenario, &[scenario.controller.kind.name()])?;
    let mut sink = recorder.run_sink(scenario.controller.kind.name(), scenario.sim.dt);
    let metrics = Simulation::new(&scenario).run(&mut sink);
    sink.finish(&metrics)?;
    recorder.finish()?;
    let recorded = start.elapsed().as_secs_f64();
    let size = std::fs::metadata(&rrd)?.len();
    std::fs::remove_dir_all(&dir)?;
    say!("run streamed into an .rrd at 1 kHz: {:.0} ms, file {:.1} MB", recorded * 1e3, size as f64 / 1e6);

    say!("against the targets (set for the paper run; this machine has {} threads):", rayon::current_num_threads());
    let verdict = |ok: bool| if ok { "met" } else { "MISSED" };
    say!("  whole run            {:>7.1} ms   target ≤ 10 ms    {}", run * 1e3, verdict(run <= 0.010));
    say!("  app preview          {:>7.1} ms   target ≤ 16 ms    {}", preview * 1e3, verdict(preview <= 0.016));
    say!("  band (1 + {} runs)    {:>7.1} ms   target ≤ 100 ms   {}", spec.members, band * 1e3, verdict(band <= 0.100));
    say!("  sweep throughput     {:>7.1} runs/s target ≥ 150     {}", throughput, verdict(throughput >= 150.0));
    say!(
        "  .rrd run             {:>7.0} ms, {:.1} MB   target ≤ 500 ms, ≤ 25 MB   {}",
        recorded * 1e3,
        size as f64 / 1e6,
        verdict(recorded <= 0.5 && size as f64 <= 25e6)
    );
    Ok(ExitCode::SUCCESS)
}
