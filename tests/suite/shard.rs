//! `--shard K/N` and `quadsim merge` end to end: the merged folder equals the unsharded run's, file by
//! file and byte by byte (the wall times aside), whatever the number of shards and the order they are
//! given in; shards that are not the N parts of one study are refused, naming what is wrong.

use std::path::Path;
use std::process::{Command, Output};

use crate::common::root;
use crate::recording::read;

fn quadsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadsim")).args(args).current_dir(root()).output().expect("quadsim runs")
}

fn ok(args: &[&str]) -> String {
    let out = quadsim(args);
    assert!(out.status.success(), "quadsim {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn refused(args: &[&str]) -> String {
    let out = quadsim(args);
    assert_eq!(out.status.code(), Some(2), "quadsim {args:?} should be refused");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A file's bytes with the wall times taken out: `"wall_time_s": …` lines of the JSON, the
/// `wall_time_s` column of the CSV.
fn without_wall_times(path: &Path) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    match path.extension().and_then(|e| e.to_str()) {
        Some("json") => {
            let text = String::from_utf8(bytes).unwrap();
            text.lines()
                .filter(|l| !l.trim_start().starts_with("\"wall_time_s\""))
                .collect::<Vec<_>>()
                .join("\n")
                .into()
        }
        Some("csv") => {
            let text = String::from_utf8(bytes).unwrap();
            let column = text.lines().next().unwrap().split(',').position(|h| h == "wall_time_s").unwrap();
            let lines: Vec<String> = text
                .lines()
                .map(|l| {
                    let cells: Vec<&str> = l.split(',').collect();
                    assert!(cells.len() > column, "a CSV row without the wall time: {l}");
                    cells
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| *i != column)
                        .map(|(_, c)| *c)
                        .collect::<Vec<_>>()
                        .join(",")
                })
                .collect();
            lines.join("\n").into()
        }
        _ => bytes,
    }
}

/// Every file of `a` is in `b` with the same bytes (wall times aside), and `b` holds nothing else.
fn assert_same_folder(a: &Path, b: &Path) {
    let names = |d: &Path| {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    };
    assert_eq!(names(a), names(b), "the same files");
    assert!(names(a).len() >= 4, "{:?}", names(a));
    for name in names(a) {
        assert!(
            without_wall_times(&a.join(&name)) == without_wall_times(&b.join(&name)),
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

const MONTE_CARLO: [&str; 13] = [
    "montecarlo",
    "scenarios/hover_gust.toml",
    "--set",
    "sim.duration=2",
    "--runs",
    "7",
    "--vary",
    "vehicle.mass=normal(1,1)",
    "--vary",
    "disturbance.force.amplitude=normal(0,2)",
    "--seed",
    "3",
    "--controllers=smc-ieso,pid",
];

#[test]
fn a_monte_carlo_merged_from_shards_is_the_unsharded_one_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let (out, rrd) = (d("full"), d("full.rrd"));
    let printed = ok(&[&MONTE_CARLO[..], &["--out", &out, "--rrd", &rrd, "--rrd-runs", "1"]].concat());
    // Masses drawn from normal(1, 1) fall below zero now and then: the redraw count must add up too.
    assert!(printed.contains("drawn again"), "{printed}");
    for n in [1, 3] {
        for k in 1..=n {
            let shard = format!("{k}/{n}");
            let out = d(&format!("shards{n}/{k}"));
            ok(&[&MONTE_CARLO[..], &["--shard", &shard, "--out", &out]].concat());
        }
        // Given in another order than they were made.
        let mut shards: Vec<String> = (1..=n).rev().map(|k| d(&format!("shards{n}/{k}"))).collect();
        let merged = d(&format!("merged{n}"));
        let rrd = d(&format!("merged{n}.rrd"));
        let mut args = vec!["merge", &merged];
        args.extend(shards.iter_mut().map(|s| s.as_str()));
        args.extend(["--rrd", &rrd, "--rrd-runs", "1"]);
        let printed_merged = ok(&args);
        let body = |s: &str| s.lines().filter(|l| !l.starts_with("wrote ")).collect::<Vec<_>>().join("\n");
        assert_eq!(body(&printed_merged), body(&printed), "the same summary on the terminal");
        assert_same_folder(&dir.path().join("full"), &dir.path().join(format!("merged{n}")));
        let (a, b) = (read(&dir.path().join("full.rrd")), read(Path::new(&rrd)));
        assert_eq!(a.scalars, b.scalars, "the recording re-flies the same best and worst runs");
        assert_eq!(a.texts, b.texts);
    }
}

#[test]
fn a_sweep_merged_from_shards_in_one_folder_is_the_unsharded_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let sweep = [
        "sweep",
        "scenarios/paper_spiral.toml",
        "--set",
        "sim.duration=2",
        "--grid",
        "controller.position.k_s=0.2..2:3",
        "--grid",
        "controller.boundary_layer=[0.05,0.2]",
        "--controllers",
        "smc-ieso,smc",
    ];
    ok(&[&sweep[..], &["--out", &d("full")]].concat());
    // Every shard writes into the same folder: their files have their own names.
    for k in 1..=4 {
        ok(&[&sweep[..], &["--shard", &format!("{k}/4"), "--out", &d("shards")]].concat());
    }
    ok(&["merge", &d("merged"), &d("shards")]);
    assert_same_folder(&dir.path().join("full"), &dir.path().join("merged"));
}

#[test]
fn shards_that_are_not_one_whole_study_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    for k in 1..=3 {
        ok(&[&MONTE_CARLO[..], &["--shard", &format!("{k}/3"), "--out", &d(&format!("s{k}"))]].concat());
    }
    let err = refused(&["merge", &d("m"), &d("s1"), &d("s3")]);
    assert!(err.contains("shard 2/3 missing"), "{err}");
    let err = refused(&["merge", &d("m"), &d("s1"), &d("s2"), &d("s3"), &d("s2")]);
    assert!(err.contains("shard 2/3 is given twice"), "{err}");
    let other = d("other");
    ok(&[&MONTE_CARLO[..], &["--vary", "vehicle.mass=±10%", "--shard", "2/3", "--out", &other]].concat());
    let err = refused(&["merge", &d("m"), &d("s1"), &d("other"), &d("s3")]);
    assert!(err.contains("from another study") && err.contains("its options differ"), "{err}");
    let moved = d("moved");
    ok(&[&MONTE_CARLO[..], &["--set", "sim.duration=1.5", "--shard", "2/3", "--out", &moved]].concat());
    let err = refused(&["merge", &d("m"), &d("s1"), &d("moved"), &d("s3")]);
    assert!(err.contains("from another study") && err.contains("its scenario differs"), "{err}");
    std::fs::write(dir.path().join("s3/shard-3-of-3.cbor"), b"not cbor").unwrap();
    let err = refused(&["merge", &d("m"), &d("s1"), &d("s2"), &d("s3")]);
    assert!(err.contains("shard-3-of-3.cbor: not a quadsim shard"), "{err}");
    assert!(!dir.path().join("m/results.json").exists(), "a refused merge writes nothing");
    let err = refused(&[&MONTE_CARLO[..], &["--shard", "0/3", "--out", &d("x")]].concat());
    assert!(err.contains("K counts from 1"), "{err}");
    let err = refused(&[&MONTE_CARLO[..], &["--shard", "1/3", "--out", &d("x"), "--rrd", &d("x.rrd")]].concat());
    assert!(err.contains("a shard records nothing") && err.contains("quadsim merge"), "{err}");
}

#[test]
fn more_shards_than_jobs_leave_some_empty_and_still_merge_to_the_whole() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let study = ["montecarlo", "scenarios/hover_gust.toml", "--set", "sim.duration=1", "--runs", "2", "--seed", "9"];
    ok(&[&study[..], &["--out", &d("full")]].concat());
    for k in 1..=3 {
        let printed = ok(&[&study[..], &["--shard", &format!("{k}/3"), "--out", &d("shards")]].concat());
        let expected = if k == 3 { "0 of 2 runs" } else { "1 of 2 runs" };
        assert!(printed.contains(expected), "{printed}");
    }
    ok(&["merge", &d("merged"), &d("shards")]);
    assert_same_folder(&dir.path().join("full"), &dir.path().join("merged"));
}
