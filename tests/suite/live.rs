//! Live streaming to a real Rerun process on loopback (`rerun --save`, from `rerun-sdk==0.36.3`), read
//! back with Rerun's decoder and compared with the file the same run writes; and a viewer that is not
//! there, or not installed, costs a warning and nothing else.

use std::io::BufReader;
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use rerun::StoreKind;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

use crate::common::root;
use crate::recording::read;

/// A free loopback port (bound, read and released).
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn url(port: u16) -> String {
    format!("rerun+http://127.0.0.1:{port}/proxy")
}

/// A real `rerun` receiving on loopback and saving what arrives; stopped (SIGINT, as Ctrl-C) on drop.
struct Receiver {
    child: Child,
    saved: PathBuf,
}

impl Receiver {
    fn start(dir: &Path) -> (Self, u16) {
        let port = free_port();
        let saved = dir.join("received.rrd");
        // A process group of its own, so that SIGINT reaches the `rerun` launcher and the viewer both, as
        // Ctrl-C would.
        use std::os::unix::process::CommandExt as _;
        let child = Command::new("rerun")
            .args(["--bind", "127.0.0.1", "--port", &port.to_string(), "--save"])
            .arg(&saved)
            .process_group(0)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("the Rerun CLI (pip install rerun-sdk==0.36.3, as .ci/run does) is on the PATH");
        let start = Instant::now();
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(start.elapsed() < Duration::from_secs(30), "rerun never listened on port {port}");
            std::thread::sleep(Duration::from_millis(50));
        }
        (Self { child, saved }, port)
    }

    /// Stops the receiver, once its file has stopped growing (it writes what it has received on its own
    /// time), and returns the file.
    fn stop(mut self) -> PathBuf {
        let size = || std::fs::metadata(&self.saved).map_or(0, |m| m.len());
        let (start, mut last, mut since) = (Instant::now(), size(), Instant::now());
        while since.elapsed() < Duration::from_millis(500) && start.elapsed() < Duration::from_secs(20) {
            std::thread::sleep(Duration::from_millis(50));
            if size() != last {
                (last, since) = (size(), Instant::now());
            }
        }
        let group = format!("-{}", self.child.id());
        Command::new("kill").args(["-INT", "--", &group]).status().expect("kill runs");
        let start = Instant::now();
        while self.child.try_wait().unwrap().is_none() {
            if start.elapsed() > Duration::from_secs(20) {
                panic!("rerun did not stop on SIGINT");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        self.saved.clone()
    }
}

impl Drop for Receiver {
    /// The launcher and the viewer both (a failed test leaves no viewer behind).
    fn drop(&mut self) {
        let group = format!("-{}", self.child.id());
        let _ = Command::new("kill").args(["-KILL", "--", &group]).stderr(Stdio::null()).status();
        let _ = self.child.wait();
    }
}

/// Kills, on drop, every process whose command line names `pattern` (a viewer quadsim spawned, which
/// outlives it by design).
struct KillOnDrop(PathBuf);

impl KillOnDrop {
    fn pids(&self) -> Vec<String> {
        let out = Command::new("pgrep").arg("-f").arg(&self.0).output().unwrap().stdout;
        String::from_utf8_lossy(&out).split_whitespace().map(String::from).collect()
    }
}

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        for pid in self.pids() {
            let _ = Command::new("kill").args(["-KILL", &pid]).status();
        }
    }
}

/// Runs quadsim with `args` from the repository root, killed (and the test failed) after two minutes:
/// streaming must never hang a run.
fn quadsim(args: &[&str], path: Option<&str>) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_quadsim"));
    command.args(args).current_dir(root()).stdout(Stdio::piped()).stderr(Stdio::piped());
    if let Some(path) = path {
        command.env("PATH", path);
    }
    let mut child = command.spawn().expect("quadsim starts");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("quadsim {args:?} hung");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Each recording's name (`RecordingInfo:name`), by recording id, in the order they arrived.
fn recording_names(path: &Path) -> Vec<(String, String)> {
    let file = std::fs::File::open(path).unwrap();
    let name = rerun::RecordingInfo::descriptor_name().component;
    let mut names: Vec<(String, String)> = Vec::new();
    for msg in DecoderApp::decode_eager(BufReader::new(file)).unwrap() {
        let LogMsg::ArrowMsg(store, arrow) = msg.unwrap() else { continue };
        if store.kind() != StoreKind::Recording {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        for s in chunk.iter_slices::<String>(name) {
            let id = store.recording_id().to_string();
            if let Some(first) = s.first()
                && !names.iter().any(|(i, _)| *i == id)
            {
                names.push((id, first.as_str().to_string()));
            }
        }
    }
    names
}

#[test]
fn a_run_streamed_to_a_real_viewer_holds_what_its_file_holds() {
    let dir = tempfile::tempdir().unwrap();
    let (receiver, port) = Receiver::start(dir.path());
    let file = dir.path().join("file.rrd");
    let out = quadsim(
        &[
            "run",
            "scenarios/mocap_mems.toml",
            "--set",
            "sim.duration=2",
            "--connect",
            &url(port),
            "--rrd",
            file.to_str().unwrap(),
        ],
        None,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains(&format!("streamed to the viewer at {}", url(port))), "{}", stderr(&out));
    let received = read(&receiver.stop());
    let written = read(&file);
    assert!(written.has_footer && written.has_blueprint);
    assert!(received.has_blueprint, "the blueprint went to the viewer too");
    assert!(written.scalars.len() > 20, "the file holds the run's series");
    assert_eq!(received.entities.len(), written.entities.len(), "the same entities");
    assert_eq!(received.scalars, written.scalars, "every series row by row, bit for bit");
    assert_eq!(received.texts, written.texts, "the scenario, the metrics, the events");
}

#[test]
fn an_analysis_streams_its_chosen_runs_without_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let (receiver, port) = Receiver::start(dir.path());
    let out_dir = dir.path().join("sweep");
    let out = quadsim(
        &[
            "sweep",
            "scenarios/paper_spiral.toml",
            "--set",
            "sim.duration=1",
            "--grid",
            "controller.position.k_s=0.5..2:3",
            "--controllers",
            "smc-ieso",
            "--rrd-runs",
            "1",
            "--out",
            out_dir.to_str().unwrap(),
            "--connect",
            &url(port),
        ],
        None,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let received = read(&receiver.stop());
    let runs: Vec<&String> = received.texts.keys().filter(|k| k.ends_with("/metrics")).collect();
    assert_eq!(runs.len(), 2, "the best and the worst run arrived: {runs:?}");
    assert!(runs.iter().all(|k| k.starts_with("smc-ieso-")), "{runs:?}");
}

#[test]
fn no_viewer_at_the_address_is_a_warning_and_the_run_writes_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file.rrd");
    let nobody = url(free_port());
    let out = quadsim(
        &[
            "run",
            "scenarios/paper_spiral.toml",
            "--set",
            "sim.duration=1",
            "--connect",
            &nobody,
            "--rrd",
            file.to_str().unwrap(),
        ],
        None,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains(&format!("no Rerun viewer answered at {nobody}")), "{err}");
    assert!(err.contains("pip install rerun-sdk==0.36.3") && err.contains("--spawn"), "says what to do: {err}");
    assert!(read(&file).has_footer, "the file is whole");
    let bad =
        quadsim(&["run", "scenarios/paper_spiral.toml", "--set", "sim.duration=1", "--connect", "http://x"], None);
    assert!(bad.status.success());
    assert!(stderr(&bad).contains("--connect http://x: not a Rerun viewer address"), "{}", stderr(&bad));
}

#[test]
fn a_viewer_that_stops_reading_costs_the_stream_not_the_run() {
    // Accepts connections and never reads from them: a suspended viewer, or one gone without a reset.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        let held: Vec<_> = listener.incoming().take(4).collect();
        std::thread::sleep(Duration::from_secs(600));
        drop(held);
    });
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file.rrd");
    // The whole paper run: 25 MB, far more than the client's queues and the socket's buffers hold.
    let out = quadsim(
        &["run", "scenarios/paper_spiral.toml", "--connect", &url(port), "--rrd", file.to_str().unwrap()],
        None,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains(&format!("warning: streaming to {}: the viewer", url(port))), "{err}");
    assert!(err.contains("the file is written regardless"), "{err}");
    let written = read(&file);
    assert!(written.has_footer && written.scalars["position/error"].len() == 60_000, "the file is whole");
}

#[test]
fn spawn_starts_the_viewer_on_the_path_or_says_how_to_install_it() {
    let dir = tempfile::tempdir().unwrap();
    // No rerun on the PATH.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = quadsim(&["run", "scenarios/paper_spiral.toml", "--set", "sim.duration=1", "--spawn"], empty.to_str());
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("--spawn: no `rerun` on the PATH"), "{}", stderr(&out));
    assert!(stderr(&out).contains("pip install rerun-sdk==0.36.3"), "{}", stderr(&out));

    // A `rerun` on the PATH: a wrapper around the real one that saves what it receives, on the port asked.
    let real = String::from_utf8(Command::new("sh").args(["-c", "command -v rerun"]).output().unwrap().stdout).unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let saved = dir.path().join("spawned.rrd");
    let port = free_port();
    let script = format!(
        "#!/bin/sh\nif [ \"$1\" = \"--version\" ]; then exec {real} --version; fi\n\
         echo \"$@\" > {args}\nexec {real} --bind 127.0.0.1 --port {port} --save {saved}\n",
        real = real.trim(),
        args = dir.path().join("args").display(),
        saved = saved.display()
    );
    let spawned = KillOnDrop(saved.clone());
    let wrapper = bin.join("rerun");
    std::fs::write(&wrapper, script).unwrap();
    Command::new("chmod").arg("+x").arg(&wrapper).status().unwrap();
    let path = format!("{}:/usr/bin:/bin", bin.display());
    let out = quadsim(
        &["run", "scenarios/paper_spiral.toml", "--set", "sim.duration=1", "--spawn", "--connect", &url(port)],
        Some(&path),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("streamed to the viewer"), "{}", stderr(&out));
    let args = std::fs::read_to_string(dir.path().join("args")).unwrap();
    assert!(args.contains(&format!("--port {port}")), "spawned on --connect's port: {args}");
    assert!(args.contains("--bind 127.0.0.1"), "on loopback only: {args}");
    assert!(stderr(&out).contains(&format!("streamed to the viewer at {}", url(port))), "{}", stderr(&out));
    // Stop the spawned viewer (it outlives quadsim, as a viewer should) and read what it saved.
    for pid in spawned.pids() {
        Command::new("kill").args(["-INT", &pid]).status().unwrap();
    }
    let start = Instant::now();
    while !spawned.pids().is_empty() {
        assert!(start.elapsed() < Duration::from_secs(20), "the spawned viewer did not stop");
        std::thread::sleep(Duration::from_millis(50));
    }
    let received = read(&saved);
    assert!(received.texts.contains_key("metrics") && received.scalars.contains_key("position/error"));
}

#[cfg(feature = "gui")]
#[test]
fn the_app_streams_its_live_run_and_each_restart_is_a_recording_named_for_what_changed() {
    use eframe::egui;
    use quadsim::gui::{AppOptions, QuadsimApp};
    let dir = tempfile::tempdir().unwrap();
    let (receiver, port) = Receiver::start(dir.path());
    let scenario = quadsim::Scenario::paper().with_overrides(&["sim.duration=1".into()]).unwrap();
    let options = AppOptions { scenario: Some(scenario), ..AppOptions::default() };
    let mut h = egui_kittest::Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .with_max_steps(12)
        .wgpu()
        .build_eframe(move |cc| QuadsimApp::new(cc, options));
    h.run_ok();
    {
        let app = h.state_mut();
        app.stream_url = format!("rerun+http://127.0.0.1:{}/proxy", free_port());
        app.set_streaming(true);
        assert!(!app.streaming(), "no viewer there: the toggle stays off");
        app.stream_url = url(port);
        app.set_streaming(true);
        assert!(app.streaming() && app.live.streaming());
        app.playing = true;
        // Half the run as it plays, frame by frame, then new gains.
        for _ in 0..25 {
            app.advance(0.02);
        }
        app.bench.settings.controller.position.k_s = glam::DVec3::splat(2.0);
        app.restart();
        assert!(app.live.streaming(), "the restarted run streams");
        app.speed = 1000.0;
        app.playing = true;
        while app.live.running() {
            app.advance(0.02);
        }
        assert!(!app.live.streaming(), "the run's end ends its recording");
    }
    let saved = receiver.stop();
    let names = recording_names(&saved);
    assert_eq!(names.len(), 2, "{names:?}");
    assert_eq!(names[0].1, "quadsim live 1: paper experiment from t = 0.00 s");
    assert_eq!(names[1].1, "quadsim live 2: position.k_s 0.5 -> 2");
    let received = read(&saved);
    // Both recordings' series arrive under the same entity paths: the second starts again at t = 0.
    let rows = &received.scalars["position/error"];
    assert!(rows.iter().filter(|(t, _)| *t == 0.0).count() >= 2, "two runs from t = 0");
    let last = rows.iter().map(|(t, _)| *t).fold(0.0, f64::max);
    let mut tuned = quadsim::Scenario::paper().with_overrides(&["sim.duration=1".into()]).unwrap();
    tuned.controller.position.k_s = glam::DVec3::splat(2.0);
    let mut sim = quadsim::Simulation::new(&tuned);
    let mut trace = quadsim::sim::Trace::new(1, sim.total_steps());
    sim.run(&mut trace);
    let end = trace.records.last().unwrap().t;
    assert!((last - end).abs() < 1e-9, "the second run streamed to its end: {last} against {end}");
    let metrics = received.texts.get("metrics").expect("the run's metrics arrived at its end");
    assert!(metrics.contains("finished"), "{metrics}");
}
