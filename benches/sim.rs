//! Speed of the simulation core and of the desktop app's frame, measured here and never asserted in tests.
//!
//! `cargo bench --bench sim`: criterion timings of the paper run (no outputs), one controller update, the
//! whole-run preview and its robustness band; then, when a wgpu adapter is available (lavapipe is enough), the app's CPU-side
//! frame time at 1280×800 split into simulation, scene build, scene upload and UI, and the process's peak
//! memory.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group};
use glam::DVec3;
use quadsim::model::State;
use quadsim::sim::measurement::Measurement;
use quadsim::{Scenario, Simulation};

fn core(c: &mut Criterion) {
    let paper = Scenario::paper();
    let mut group = c.benchmark_group("core");
    group.sample_size(30).measurement_time(Duration::from_secs(8));
    group.bench_function("paper run, 60 000 RK4 steps, no outputs", |b| {
        b.iter(|| black_box(Simulation::new(&paper).run(&mut ())))
    });
    group.bench_function("the app's preview: paper run with its 50 Hz trace", |b| {
        b.iter(|| black_box(quadsim::analysis::band::predict(&paper, &|| false)))
    });
    group.bench_function("the app's loop margins on a change: four loop axes", |b| {
        b.iter(|| {
            for (which, axis, _) in quadsim::analysis::margins::LOOP_AXES {
                black_box(quadsim::analysis::margins::LoopModel::new(&paper, which, axis).map(|m| m.margins()).ok());
            }
        })
    });
    group.finish();

    let mut group = c.benchmark_group("band");
    group.sample_size(10).measurement_time(Duration::from_secs(10));
    let spec = quadsim::analysis::band::BandSpec::default();
    group.bench_function("robustness band: 1 + 8 paper runs on every core", |b| {
        b.iter(|| black_box(quadsim::analysis::band::predict_band(&paper, &spec, &|| false, &|_| {})))
    });
    group.finish();

    let attitude = quadsim::model::quaternion::from_euler(DVec3::new(0.02, -0.01, 0.3));
    let state = State { position: DVec3::new(0.1, -0.2, 1.0), attitude, ..State::default() };
    let measured = Measurement::of_state(3.0, &state);
    let reference = paper.trajectory.reference(3.0);
    let mut controller = quadsim::control::build(
        &paper.controller,
        &paper.model_params(),
        &paper.vehicle.rotors,
        paper.sim.dt,
        &measured,
    );
    c.bench_function("controller update (command + observe)", |b| {
        b.iter(|| {
            let out = controller.command(black_box(&measured), &reference);
            controller.observe(0.001, &measured, out.u, false);
            black_box(out)
        })
    });
}

criterion_group!(benches, core);

/// Peak resident memory of this process (MB), from /proc.
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The app's frame with the robustness band of `members` (its envelopes behind the plots, its paths in
/// the view) and without one.
#[cfg(feature = "gui")]
fn gui_frames() {
    for members in [quadsim::analysis::band::BandSpec::default().members, 0] {
        println!("-- the app with a robustness band of {members} perturbed runs");
        gui_frames_with(members);
    }
}

#[cfg(feature = "gui")]
fn gui_frames_with(members: usize) {
    use eframe::egui;
    use quadsim::gui::{AppOptions, QuadsimApp};
    let options = AppOptions { scenario: Some(Scenario::paper()), autoplay: true, ..AppOptions::default() };
    let built = std::panic::catch_unwind(|| {
        egui_kittest::Harness::builder()
            .with_size(egui::vec2(1280.0, 800.0))
            .with_step_dt(1.0 / 60.0)
            .wgpu()
            .build_eframe(move |cc| QuadsimApp::new(cc, options))
    });
    let Ok(mut harness) = built else {
        println!("gui frame: no wgpu adapter here (install mesa-vulkan-drivers), skipped");
        return;
    };
    harness.state_mut().band_spec.members = members;
    harness.state_mut().wait_for_band(Duration::from_secs(60));
    // Play the whole 60 s run at 1× with 60 frames per simulated second, as a window would.
    let frames = 3600;
    let mut sums = [Duration::ZERO; 4];
    let mut submit = Duration::ZERO;
    let mut plots = Duration::ZERO;
    let mut whole = Duration::ZERO;
    let mut worst = Duration::ZERO;
    for _ in 0..frames {
        let start = std::time::Instant::now();
        harness.step();
        whole += start.elapsed();
        let t = harness.state().frame_times;
        submit += t.scene_submit;
        plots += t.ui_plots;
        // The CPU side: the simulation and the UI pass, less the scene's submit, which a software renderer
        // turns into rasterisation on the CPU.
        let widgets = t.ui.saturating_sub(t.scene_build + t.scene_upload + t.scene_submit + t.ui_plots);
        let parts = [t.simulate, t.scene_build + t.scene_upload, t.ui_plots, widgets];
        for (s, p) in sums.iter_mut().zip(parts) {
            *s += p;
        }
        worst = worst.max(parts.iter().sum());
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3 / frames as f64;
    let total: Duration = sums.iter().sum();
    println!(
        "gui frame at 1280x800, CPU side, mean over {frames} frames: {:.3} ms (simulation {:.3}, scene build and \
         upload {:.3}, plots {:.3}, other widgets {:.3}); worst {:.2} ms",
        ms(total),
        ms(sums[0]),
        ms(sums[1]),
        ms(sums[2]),
        ms(sums[3]),
        worst.as_secs_f64() * 1e3
    );
    println!(
        "  the software renderer's share, not counted above: scene rasterisation {:.3} ms; whole harness frame \
         with egui's tessellation and software painting {:.3} ms",
        ms(submit),
        ms(whole)
    );
    let app = harness.state();
    if let Some(p) = &app.preview {
        println!("whole-run preview of the paper run on the worker thread: {:.1} ms", p.elapsed.as_secs_f64() * 1e3);
    }
    println!("live run reached t = {:.2} s", app.live.time());
}

/// Sweep throughput: paper runs per second through the sweep machinery on one thread and on all cores.
fn sweep_throughput() {
    use quadsim::analysis::spec::Value;
    use quadsim::analysis::{Job, run_jobs};
    let paper = Scenario::paper();
    let jobs: Vec<Job> = (0..48)
        .map(|i| Job {
            controller: quadsim::ControllerKind::SmcIeso,
            keys: vec![("controller.position.k_s".into(), Value::Scalar(0.3 + 0.02 * i as f64))],
        })
        .collect();
    let rate = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
        pool.install(|| run_jobs(&paper, &jobs[..4], "warm-up").expect("runs"));
        let start = std::time::Instant::now();
        pool.install(|| run_jobs(&paper, &jobs, "bench").expect("runs"));
        jobs.len() as f64 / start.elapsed().as_secs_f64()
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let one = rate(1);
    let all = rate(cores);
    println!(
        "sweep throughput, 60 s paper runs: {one:.1} runs/s on 1 thread, {all:.1} runs/s on {cores} threads \
         (parallel efficiency {:.0} %)",
        100.0 * all / (one * cores as f64)
    );
}

fn main() {
    benches();
    sweep_throughput();
    Criterion::default().configure_from_args().final_summary();
    #[cfg(feature = "gui")]
    gui_frames();
    if let Some(mb) = peak_memory_mb() {
        println!("peak memory of the benchmark process: {mb:.0} MB");
    }
}
