//! Outputs that never clobber and commands that survive faults, each tried on a real `quadsim` process
//! against things made in a temporary folder: a character device made with mknod (the /dev/full of
//! this test), a FIFO, a symlink, a directory, a read-only folder, signals, two processes at once, pipes.

use std::io::Read;
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::root;

fn quadsim() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_quadsim"));
    c.current_dir(root());
    c
}

fn run(args: &[&str]) -> Output {
    quadsim().args(args).output().expect("quadsim runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn paper() -> String {
    root().join("scenarios/paper_spiral.toml").display().to_string()
}

/// Every file left in `dir` whose name marks it as partial.
fn partials(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().contains(".partial"))
        .collect()
}

/// A node like /dev/full (character device 1:7) inside `dir`, if this process may make one (root).
fn full_device(dir: &Path) -> Option<PathBuf> {
    let path = dir.join("full");
    let made = Command::new("mknod").arg(&path).args(["c", "1", "7"]).status().is_ok_and(|s| s.success());
    if !made {
        eprintln!("skipped: mknod needs root here");
    }
    made.then_some(path)
}

#[test]
fn a_full_device_is_written_through_and_enospc_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let Some(device) = full_device(dir.path()) else { return };
    let out = run(&["run", &paper(), "--set", "sim.duration=1", "--metrics", device.to_str().unwrap()]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "a failed write is an error\n{stderr}");
    assert!(stderr.contains("--metrics") && stderr.contains("No space left on device"), "{stderr}");
    let kind = std::fs::symlink_metadata(&device).unwrap().file_type();
    assert!(kind.is_char_device(), "the device node is still a device node");
    assert!(partials(dir.path()).is_empty(), "{:?}", partials(dir.path()));
}

#[test]
fn a_directory_as_target_is_an_error_before_anything_is_simulated() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    for flag in ["--metrics", "--rrd", "--csv"] {
        let start = Instant::now();
        // A long run: reported at once, not after simulating an hour.
        let out = run(&["run", &paper(), "--set", "sim.duration=3600", flag, d]);
        let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
        assert_eq!(out.status.code(), Some(2), "{flag}: {stderr}");
        assert!(stderr.contains(&format!("{flag} {d}")) && stderr.contains("is a folder"), "{stderr}");
        assert!(!stdout.contains("quadsim run:"), "{flag}: nothing was simulated\n{stdout}");
        assert!(start.elapsed() < Duration::from_secs(20), "{flag}: reported before simulating");
    }
    let out = run(&["sweep", &paper(), "--grid", "controller.position.k_s=0.5..1:2", "--out", d, "--rrd", d]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--rrd") && stderr.contains("is a folder"), "{stderr}");
    assert!(!dir.path().join("results.csv").exists(), "the sweep did not run");
}

#[test]
fn a_missing_folder_and_a_read_only_folder_are_errors_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/folder/m.json");
    let out = run(&["run", &paper(), "--metrics", missing.to_str().unwrap()]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr.contains("--metrics") && stderr.contains("does not exist"), "{stderr}");

    let ro = dir.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    let mut perms = std::fs::metadata(&ro).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o555);
    std::fs::set_permissions(&ro, perms).unwrap();
    // Root writes into a 0555 folder all the same; an immutable one it cannot.
    let probe = ro.join("probe");
    let writable = std::fs::write(&probe, b"x").is_ok();
    let _ = std::fs::remove_file(&probe);
    let immutable = writable && Command::new("chattr").arg("+i").arg(&ro).status().is_ok_and(|s| s.success());
    if writable && !immutable {
        eprintln!("skipped the read-only half: this user writes into 0555 folders and chattr +i is refused");
        return;
    }
    let target = ro.join("m.json");
    let out = run(&["run", &paper(), "--set", "sim.duration=3600", "--metrics", target.to_str().unwrap()]);
    if immutable {
        let _ = Command::new("chattr").arg("-i").arg(&ro).status();
    }
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--metrics") && stderr.contains("cannot write into"), "{stderr}");
    assert!(!text(&out.stdout).contains("quadsim run:"), "reported before simulating");
    assert!(!target.exists());
}

#[test]
fn a_symlink_is_written_through_and_stays_a_link() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("real.json");
    std::fs::write(&target, "old").unwrap();
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink("real.json", &link).unwrap();
    let dangling = dir.path().join("dangling.csv");
    std::os::unix::fs::symlink("made-by-quadsim.csv", &dangling).unwrap();
    let out = run(&[
        "run",
        &paper(),
        "--set",
        "sim.duration=1",
        "--metrics",
        link.to_str().unwrap(),
        "--csv",
        dangling.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link is still a link");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&target).unwrap()).unwrap();
    assert_eq!(json["steps"], 1000, "the link's target holds the new metrics");
    assert!(std::fs::symlink_metadata(&dangling).unwrap().file_type().is_symlink());
    assert!(dir.path().join("made-by-quadsim.csv").exists(), "a dangling link's target is created");
    assert!(partials(dir.path()).is_empty());
}

#[test]
fn a_fifo_is_written_through_to_its_reader() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("metrics.fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(&fifo).unwrap())
    };
    let out = run(&["run", &paper(), "--set", "sim.duration=1", "--metrics", fifo.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let received = reader.join().unwrap();
    let json: serde_json::Value = serde_json::from_str(&received).expect("the reader got the whole JSON");
    assert_eq!(json["steps"], 1000);
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO is still a FIFO");
    assert!(partials(dir.path()).is_empty());
}

#[test]
fn sigterm_mid_run_removes_the_partial_recording_and_exits_143() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("long.rrd");
    let metrics = dir.path().join("long.json");
    let mut child = quadsim()
        .args(["run", &paper(), "--set", "sim.duration=1800", "--rrd", rrd.to_str().unwrap()])
        .args(["--metrics", metrics.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the outputs are open (their partial files exist), then stop it mid-run (the run takes a few
    // seconds, so it is still running however late this thread wakes up).
    let start = Instant::now();
    while partials(dir.path()).len() < 2 {
        assert!(start.elapsed() < Duration::from_secs(30), "the partial files never appeared");
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    assert_eq!(status.code(), Some(143), "exit 128 + SIGTERM\n{stderr}");
    assert!(stderr.contains("SIGTERM") && stderr.contains("run"), "says what was stopped: {stderr}");
    assert!(!rrd.exists() && !metrics.exists(), "no file under a final name");
    assert!(partials(dir.path()).is_empty(), "no partial left: {:?}", partials(dir.path()));
}

#[test]
fn two_runs_write_into_one_folder_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let children: Vec<_> = ["a", "b"]
        .iter()
        .map(|name| {
            let m = dir.path().join(format!("{name}.json"));
            let r = dir.path().join(format!("{name}.rrd"));
            quadsim()
                .args(["run", &paper(), "--set", "sim.duration=5", "--controller"])
                .arg(if *name == "a" { "smc-ieso" } else { "pid" })
                .args(["--metrics", m.to_str().unwrap(), "--rrd", r.to_str().unwrap()])
                .stdout(Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    for (name, controller) in [("a", "smc-ieso"), ("b", "pid")] {
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(format!("{name}.json"))).unwrap()).unwrap();
        assert_eq!(json["controller"], controller);
        assert!(crate::recording::read(&dir.path().join(format!("{name}.rrd"))).has_footer);
    }
    assert!(partials(dir.path()).is_empty());
}

#[test]
fn metrics_to_standard_output_is_clean_json_and_the_table_goes_to_stderr() {
    let out = run(&["run", &paper(), "--set", "sim.duration=2", "--metrics", "-"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is the JSON alone");
    assert_eq!(json["steps"], 2000);
    assert!(text(&out.stderr).contains("quadsim run:"), "the table went to stderr");
    let out = run(&["run", &paper(), "--metrics", "-", "--csv", "-"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("already taken by --metrics"), "{}", text(&out.stderr));
}

#[test]
fn a_recording_to_a_pipe_decodes() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(&["run", &paper(), "--set", "sim.duration=2", "--rrd", "-"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let path = dir.path().join("piped.rrd");
    std::fs::write(&path, &out.stdout).unwrap();
    let contents = crate::recording::read(&path);
    assert!(contents.has_footer);
    assert_eq!(contents.scalars[quadsim::record::paths::POSITION_ERROR].len(), 2000);
}

#[test]
fn a_closed_pipe_ends_the_text_quietly_and_the_files_are_still_written() {
    let dir = tempfile::tempdir().unwrap();
    let metrics = dir.path().join("m.json");
    let mut child = quadsim()
        .args(["run", &paper(), "--metrics", metrics.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the reading end before the table is printed, as `| head -0` would.
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    assert!(status.success(), "{status:?}: {stderr}");
    assert!(!stderr.contains("panicked") && !stderr.contains("Broken pipe"), "{stderr}");
    assert!(metrics.exists(), "the metrics were still written");
}

#[test]
fn two_flags_naming_one_file_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a.json");
    let other = dir.path().join(".").join("a.json");
    let out = run(&["run", &paper(), "--metrics", file.to_str().unwrap(), "--csv", other.to_str().unwrap()]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--csv") && stderr.contains("is also the file of --metrics"), "{stderr}");
    assert!(!file.exists() && partials(dir.path()).is_empty());
}

#[test]
fn dev_stdout_is_written_through_to_the_pipe() {
    let out = run(&["run", &paper(), "--set", "sim.duration=0.5", "--csv", "/dev/stdout"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let header = stdout.lines().find(|l| l.starts_with("t_s,")).expect("the CSV header on the pipe");
    assert!(header.contains("dfx_total_n"));
    assert_eq!(stdout.lines().filter(|l| l.starts_with(|c: char| c.is_ascii_digit())).count(), 500);
    // /dev/stdout takes standard output as `-` does: the data alone there, the table on stderr.
    assert_eq!(stdout.lines().next(), Some(header), "the header comes first");
    assert_eq!(stdout.lines().count(), 501, "nothing but the CSV on stdout: {}", &stdout[..stdout.len().min(300)]);
    assert!(text(&out.stderr).contains("position RMSE"), "the table went to stderr");
}

#[test]
fn a_closed_stderr_costs_no_output() {
    // The short run warns (its after-transient window is empty) into a stderr nobody reads any more.
    let dir = tempfile::tempdir().unwrap();
    let metrics = dir.path().join("m.json");
    let mut child = quadsim()
        .args(["run", &paper(), "--set", "sim.duration=3", "--metrics", metrics.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    assert!(metrics.exists(), "the metrics were written");
}
