//! How large a recording will be, said before a long run starts (`run`, `compare` with `--rrd`).
//!
//! Two probe recordings of the same scenario, controllers and `--rrd-rate`, [`SHORT`] and [`LONG`]
//! simulated seconds long, are written to the temporary folder and measured. Everything a recording holds
//! beyond its fixed header grows with the run's length (the series, the reference line and the flown path),
//! so a run of D seconds is estimated at S(short) + (S(long) − S(short)) / (LONG − SHORT) · (D − SHORT).
//! Runs shorter than [`FROM`] are not estimated: they are small (a minute of the paper run is 25 MB).
//! A probe that diverges has recorded the whole run (the run is deterministic): its size is the estimate.
//! The estimate is checked against the free space of the file system the recording goes to (statvfs on
//! the folder of the path with its links resolved: the blocks an unprivileged writer may use), and a
//! recording larger than [`WARN_BYTES`] is said before the run starts.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result, bail};

use super::{Destination, Recorder};
use crate::control::ControllerKind;
use crate::scenario::Scenario;
use crate::sim::Simulation;
use crate::support::output::Output;

/// The probes' lengths (simulated s).
const SHORT: f64 = 1.0;
const LONG: f64 = 3.0;
/// Runs from this length (simulated s) on are estimated.
pub const FROM: f64 = 60.0;
/// A recording estimated above this many bytes is announced with a warning.
pub const WARN_BYTES: u64 = 1_000_000_000;

/// The estimated size (bytes) of a recording of `kinds` flying `scenario` with `--rrd-rate` `rate`, or
/// None for a run shorter than [`FROM`].
pub fn recording_size(scenario: &Scenario, kinds: &[ControllerKind], rate: Option<f64>) -> Result<Option<u64>> {
    let duration = scenario.sim.duration;
    if duration < FROM {
        return Ok(None);
    }
    let (short, stopped) = probe(scenario, kinds, rate, SHORT)?;
    if stopped {
        return Ok(Some(short));
    }
    let (long, stopped) = probe(scenario, kinds, rate, LONG)?;
    if stopped {
        return Ok(Some(long));
    }
    let (short, long) = (short as f64, long as f64);
    let per_second = ((long - short) / (LONG - SHORT)).max(0.0);
    Ok(Some((short + per_second * (duration - SHORT)).round() as u64))
}

/// Probes made by this process so far: each probe file has its own name.
static PROBES: AtomicU64 = AtomicU64::new(0);

/// The size of a recording of the first `seconds` of the run, written to a temporary file and removed,
/// and whether every run stopped (diverged) within them.
fn probe(scenario: &Scenario, kinds: &[ControllerKind], rate: Option<f64>, seconds: f64) -> Result<(u64, bool)> {
    let mut probe = scenario.clone();
    probe.sim.duration = seconds;
    let n = PROBES.fetch_add(1, Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!(".quadsim-size-probe-{}-{n}.rrd", std::process::id()));
    let labels: Vec<&str> = kinds.iter().map(|k| k.name()).collect();
    let output = Output::create_binary("(the size probe)", &path)?;
    let recorder = Recorder::create(Destination::file(output), &probe, &labels)?.with_rate(rate);
    let mut stopped = true;
    for &kind in kinds {
        let mut sink = recorder.run_sink(kind.name(), probe.sim.dt);
        let metrics = Simulation::with_controller(&probe, kind).run(&mut sink);
        stopped &= metrics.diverged;
        sink.finish(&metrics)?;
    }
    recorder.finish()?;
    let bytes = std::fs::metadata(&path).with_context(|| format!("the size probe {}", path.display()))?.len();
    let _ = std::fs::remove_file(&path);
    Ok((bytes, stopped))
}

/// The bytes free to an unprivileged writer on the file system that holds `path`'s folder, or None where
/// it cannot be read.
pub fn free_space(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    // A link is written through to its target (see `output`): its target's file system is the one.
    let resolved = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let folder = match resolved.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = std::ffi::CString::new(folder.as_os_str().as_bytes()).ok()?;
    let mut stat = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `name` is a NUL-terminated path and `stat` is written by statvfs before it is read.
    let status = unsafe { libc::statvfs(name.as_ptr(), stat.as_mut_ptr()) };
    if status != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it filled `stat`.
    let stat = unsafe { stat.assume_init() };
    // fsblkcnt_t and c_ulong are 64 bits here and 32 on some targets.
    #[allow(clippy::unnecessary_cast)]
    Some((stat.f_bavail as u64).saturating_mul(stat.f_frsize as u64))
}

/// What to say of a recording of about `bytes` to `path` (shown as `shown`) with `free` bytes free: an
/// error when it cannot fit, a warning when it is large, nothing otherwise.
pub fn judge(shown: &str, bytes: u64, free: Option<u64>) -> Result<Option<String>> {
    if let Some(free) = free
        && bytes > free
    {
        bail!(
            "--rrd {shown}: the recording would take about {} and its file system has {} free; shorten the run, \
             log less with --rrd-rate HZ, or write it elsewhere",
            size_text(bytes),
            size_text(free)
        );
    }
    Ok((bytes > WARN_BYTES).then(|| {
        let room = free.map_or_else(String::new, |f| format!(" ({} free there)", size_text(f)));
        format!(
            "--rrd {shown}: this recording will take about {}{room}; --rrd-rate HZ logs every series at most HZ \
             times per simulated second",
            size_text(bytes)
        )
    }))
}

/// Bytes in decimal units to three significant figures: `35.6 GB`, `812 MB`.
pub fn size_text(bytes: u64) -> String {
    let b = bytes as f64;
    let (value, unit) = match b {
        b if b >= 1e12 => (b / 1e12, "TB"),
        b if b >= 1e9 => (b / 1e9, "GB"),
        b if b >= 1e6 => (b / 1e6, "MB"),
        b if b >= 1e3 => (b / 1e3, "kB"),
        b => (b, "B"),
    };
    let digits = if value >= 100.0 {
        0
    } else if value >= 10.0 {
        1
    } else {
        2
    };
    format!("{value:.digits$} {unit}")
}
