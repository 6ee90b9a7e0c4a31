//! `quadsim bench`: the speed figures of the simulation core, measured here rather than asserted in tests.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use super::console::say;
use anyhow::Result;
use glam::DVec3;

use crate::measurement::Measurement;
use crate::model::State;
use crate::record::Recorder;
use crate::scenario::Scenario;
use crate::sim::Simulation;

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

    // 2. One controller update (command + observe) on its own, on one measurement (the loop carries its
    // trigonometry from step to step, so making one is not part of an update there).
    let state = State { position: DVec3::new(0.1, -0.2, 1.0), ..State::default() };
    let model = scenario.model_params();
    let measured = Measurement::of_state(0.0, &state);
    let mut controller = crate::control::build(&scenario.controller, &model, scenario.sim.dt, &measured);
    let n = 200_000;
    let start = Instant::now();
    for i in 0..n {
        let t = i as f64 * scenario.sim.dt;
        let reference = scenario.trajectory.reference(t);
        let out = controller.command(&measured, &reference);
        controller.observe(scenario.sim.dt, &measured, out.u);
        std::hint::black_box(&out);
    }
    let per_update = start.elapsed().as_secs_f64() / n as f64;
    say!("controller update:          {:.0} ns (command + observe, reference included)", per_update * 1e9);

    // 3. The run streamed into an .rrd, as `quadsim run --rrd` does.
    let dir = std::env::temp_dir().join(format!("quadsim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let rrd = dir.join("bench.rrd");
    let start = Instant::now();
    let output = crate::output::Output::create_binary("--rrd", &rrd)?;
    let recorder = Recorder::create(output, &scenario, &[scenario.controller.kind.name()])?;
    let mut sink = recorder.run_sink(scenario.controller.kind.name(), scenario.sim.dt);
    let metrics = Simulation::new(&scenario).run(&mut sink);
    sink.finish(&metrics)?;
    recorder.finish()?;
    let total = start.elapsed().as_secs_f64();
    let size = std::fs::metadata(&rrd)?.len();
    std::fs::remove_dir_all(&dir)?;
    say!("run streamed into an .rrd at 1 kHz: {:.0} ms, file {:.1} MB", total * 1e3, size as f64 / 1e6);
    Ok(ExitCode::SUCCESS)
}
