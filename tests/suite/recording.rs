//! Recordings read back with Rerun's own decoder and compared value by value with the run.

use std::collections::BTreeMap;
use std::io::BufReader;
use std::path::Path;

use quadsim::record::{Recorder, paths};
use quadsim::sim::Trace;
use quadsim::{Scenario, Simulation};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use rerun::{StoreKind, TimelineName};

use crate::common::paper_with;

/// What a recording holds: scalar rows per entity (time in s, values), static texts, and store kinds.
#[derive(Default)]
pub struct Contents {
    pub scalars: BTreeMap<String, Vec<(f64, Vec<f64>)>>,
    pub texts: BTreeMap<String, String>,
    pub has_footer: bool,
    pub has_blueprint: bool,
    pub entities: Vec<String>,
    /// Each series' line colours (RGBA as u32), as logged with its names.
    pub colors: BTreeMap<String, Vec<u32>>,
}

/// Decodes a whole `.rrd` file.
pub fn read(path: &Path) -> Contents {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut decoder = DecoderApp::decode_eager(BufReader::new(file)).expect("an rrd file");
    let timeline = TimelineName::from("sim_time");
    let scalars = rerun::Scalars::descriptor_scalars().component;
    let text = rerun::TextDocument::descriptor_text().component;
    let log_text = rerun::TextLog::descriptor_text().component;
    let colors = rerun::SeriesLines::descriptor_colors().component;
    let mut out = Contents::default();
    for msg in &mut decoder {
        let LogMsg::ArrowMsg(store, arrow) = msg.expect("a valid message") else { continue };
        if store.kind() == StoreKind::Blueprint {
            out.has_blueprint = true;
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).expect("a chunk");
        let entity = chunk.entity_path().to_string();
        let entity = entity.trim_start_matches('/').to_string();
        if !out.entities.contains(&entity) {
            out.entities.push(entity.clone());
        }
        for (t, values) in chunk.iter_component_indices(timeline, scalars).zip(chunk.iter_slices::<f64>(scalars)) {
            out.scalars.entry(entity.clone()).or_default().push((t.0.as_i64() as f64 * 1e-9, values.to_vec()));
        }
        for c in chunk.iter_slices::<u32>(colors) {
            out.colors.insert(entity.clone(), c.to_vec());
        }
        for component in [text, log_text] {
            for s in chunk.iter_slices::<String>(component) {
                if let Some(first) = s.first() {
                    out.texts.insert(entity.clone(), first.as_str().to_string());
                }
            }
        }
    }
    out.has_footer =
        decoder.rrd_manifests().expect("readable manifests").iter().any(|m| m.store_id.kind() == StoreKind::Recording);
    for rows in out.scalars.values_mut() {
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

fn record(scenario: &Scenario, path: &Path) -> (quadsim::Metrics, Trace) {
    let kind = scenario.controller.kind;
    let output = quadsim::support::output::Output::create_binary("--rrd", path).unwrap();
    let recorder = Recorder::create(quadsim::record::Destination::file(output), scenario, &[kind.name()]).unwrap();
    let mut sim = Simulation::new(scenario);
    let mut trace = Trace::new(1, sim.total_steps());
    let mut sink = recorder.run_sink(kind.name(), scenario.sim.dt);
    let metrics = sim.run(&mut (&mut trace, &mut sink));
    sink.finish(&metrics).unwrap();
    recorder.finish().unwrap();
    (metrics, trace)
}

#[test]
fn a_recording_holds_the_run_value_by_value() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    let scenario = paper_with(&["sim.duration=3"]);
    let (_, trace) = record(&scenario, &path);
    let contents = read(&path);
    assert!(contents.has_footer, "footer written");
    assert!(contents.has_blueprint, "blueprint embedded");

    let rows = &contents.scalars[paths::POSITION_ERROR];
    assert_eq!(rows.len(), trace.records.len(), "position/error at every step");
    for (row, r) in rows.iter().zip(&trace.records) {
        assert!((row.0 - r.t).abs() < 1e-9, "time {} vs {}", row.0, r.t);
        let e = r.state.position - r.reference.position;
        assert_eq!(row.1, e.to_array().to_vec(), "position error at t = {}", r.t);
    }
    let thrust = &contents.scalars[paths::THRUST];
    assert_eq!(thrust.len(), trace.records.len());
    assert_eq!(thrust[1234].1, vec![trace.records[1234].control.u[0]]);
    let estimated = &contents.scalars[paths::FORCE_ESTIMATED];
    let est = trace.records[2000].control.position_estimate.unwrap();
    assert_eq!(estimated[2000].1, est.disturbance.to_array().to_vec());
    // Smooth series are kept at 100 Hz.
    let actual = &contents.scalars[paths::POSITION_ACTUAL];
    assert_eq!(actual.len(), trace.records.len() / 10);
    assert_eq!(actual[30].1, trace.records[300].state.position.to_array().to_vec());

    // The effective scenario, loadable again, and the metrics are stored.
    let toml = &contents.texts[paths::SCENARIO];
    assert_eq!(Scenario::from_toml_str(toml, "stored", &[]).unwrap(), scenario);
    assert!(contents.texts[paths::METRICS].contains("position RMSE"));
    for entity in
        [paths::WORLD_QUADROTOR, paths::WORLD_BODY, paths::WORLD_PATH, paths::WORLD_REFERENCE, "__properties/quadsim"]
    {
        assert!(contents.entities.iter().any(|e| e == entity), "{entity} missing from {:?}", contents.entities);
    }
}

#[test]
fn a_diverged_run_leaves_a_complete_recording() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("diverged.rrd");
    let (metrics, trace) = record(&paper_with(&["controller.observer_feed=paper-eq16", "sim.duration=5"]), &path);
    assert!(metrics.diverged);
    let contents = read(&path);
    assert!(contents.has_footer);
    let rows = &contents.scalars[paths::POSITION_ERROR];
    assert_eq!(rows.len(), trace.records.len());
    // The rows end on the state found diverged, the last record.
    let last = rows.last().unwrap().0;
    assert!((last - metrics.divergence_time_s.unwrap()).abs() < 1e-9, "rows stop at the divergence: {last}");
    let event = &contents.texts[paths::EVENTS];
    assert!(event.contains("diverged at t ="), "{event}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.contains(".partial"))
        .collect();
    assert!(left.is_empty(), "no partial file left: {left:?}");
}

#[test]
fn a_recording_streamed_in_chunks_keeps_every_row_and_the_smooth_rate_phase() {
    // 40 000 steps cross two chunk boundaries of the streaming recorder; the run goes through the command
    // line, which streams the steps into the file as they are taken.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.rrd");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .current_dir(crate::common::root())
        .args(["run", "scenarios/paper_spiral.toml", "--set", "sim.duration=40", "--rrd", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let contents = read(&path);
    assert!(contents.has_footer);
    let scenario = paper_with(&["sim.duration=40"]);
    let mut sim = Simulation::new(&scenario);
    let mut trace = Trace::new(1, sim.total_steps());
    sim.run(&mut trace);
    let errors = &contents.scalars[paths::POSITION_ERROR];
    assert_eq!(errors.len(), 40_000);
    for k in [0, 16_383, 16_384, 16_385, 32_768, 39_999] {
        let r = &trace.records[k];
        assert_eq!(errors[k].1, r.position_error().to_array().to_vec(), "step {k}");
    }
    // The smooth series stay at 100 Hz on t = 0, 0.01, 0.02, ... across the chunk boundaries.
    let actual = &contents.scalars[paths::POSITION_ACTUAL];
    assert_eq!(actual.len(), 4_000);
    for (i, row) in actual.iter().enumerate() {
        assert!((row.0 - i as f64 * 0.01).abs() < 1e-9, "row {i} at t = {}", row.0);
    }
    assert_eq!(actual[1638].1, trace.records[16_380].state.position.to_array().to_vec());
    assert_eq!(actual[1639].1, trace.records[16_390].state.position.to_array().to_vec());
}

#[test]
fn a_recording_holds_the_air_the_rotors_and_each_fault() {
    // The paper's ideal world records none of the world's series; wind, drag and a fault bring them in,
    // value by value, with the fault as an event at its time.
    let dir = tempfile::tempdir().unwrap();
    let ideal = dir.path().join("ideal.rrd");
    record(&paper_with(&["sim.duration=1"]), &ideal);
    let contents = read(&ideal);
    for entity in
        [paths::AIR_VELOCITY, paths::DRAG_FORCE, paths::ROTOR_EFFECTIVENESS, paths::CONTACT_FORCE, paths::WORLD_WIND]
    {
        assert!(!contents.entities.iter().any(|e| e == entity), "{entity} in the paper's recording");
    }
    let path = dir.path().join("world.rrd");
    let scenario = paper_with(&[
        "sim.duration=3",
        "wind.mean=[2, -1, 0]",
        "vehicle.drag.linear=[0.3, 0.3, 0.1]",
        "faults.rotors=[{ rotor = 2, start = 1.5, effectiveness = 0.6 }]",
    ]);
    let (_, trace) = record(&scenario, &path);
    let contents = read(&path);
    let air = &contents.scalars[paths::AIR_VELOCITY];
    let drag = &contents.scalars[paths::DRAG_FORCE];
    let eff = &contents.scalars[paths::ROTOR_EFFECTIVENESS];
    assert_eq!(air.len(), 300, "100 Hz");
    for (i, ((a, d), e)) in air.iter().zip(drag).zip(eff).enumerate() {
        let r = &trace.records[10 * i];
        assert_eq!(a.1, vec![2.0, -1.0, 0.0]);
        assert_eq!(d.1, r.drag_force.to_array().to_vec());
        assert_eq!(e.1, r.rotor_effectiveness[..4].to_vec());
        assert_eq!(e.1[1], if r.t < 1.5 { 1.0 } else { 0.6 }, "at t = {}", r.t);
    }
    let event = &contents.texts[paths::EVENTS];
    assert!(event.contains("rotor 2 fault at t = 1.500 s: effectiveness 1 → 0.6"), "{event}");
    assert!(contents.scalars[paths::CONTACT_FORCE].iter().all(|row| row.1 == vec![0.0; 3]), "in the air");
    assert!(contents.entities.iter().any(|e| e == paths::WORLD_WIND));
    // A fault late in a run longer than one chunk: its world's series still start at t = 0.
    let late = dir.path().join("late.rrd");
    record(
        &paper_with(&["sim.duration=20", "faults.rotors=[{ rotor = 3, start = 18.0, effectiveness = 0.8 }]"]),
        &late,
    );
    let eff = &read(&late).scalars[paths::ROTOR_EFFECTIVENESS];
    assert_eq!((eff.len(), eff[0].0), (2000, 0.0), "from t = 0 at 100 Hz");
}

#[test]
fn a_recording_holds_the_samples_the_belief_and_each_outage() {
    // The paper's recording has no sensing series; a vehicle on sensors records each sensor at its own
    // sample times, the belief and its error at every step, and an outage as an event.
    let dir = tempfile::tempdir().unwrap();
    let ideal = dir.path().join("ideal.rrd");
    record(&paper_with(&["sim.duration=1"]), &ideal);
    let contents = read(&ideal);
    assert!(!contents.entities.iter().any(|e| e.starts_with("sensors/") || e.starts_with("estimate/")));
    let root = crate::common::root();
    let scenario = Scenario::load(
        &root.join("scenarios/mocap_mems.toml"),
        &[
            quadsim::scenario::Setting::parse("sim.duration=4").unwrap(),
            quadsim::scenario::Setting::parse("controller.kind=smc").unwrap(),
            quadsim::scenario::Setting::parse("sensors.accel.rate=500").unwrap(),
            quadsim::scenario::Setting::parse("sensors.position.outages=[[1.5, 1.0]]").unwrap(),
        ],
    )
    .unwrap();
    let path = dir.path().join("sensing.rrd");
    let (_, trace) = record(&scenario, &path);
    let contents = read(&path);
    let gyro = &contents.scalars[paths::SENSOR_GYRO];
    let accel = &contents.scalars[paths::SENSOR_ACCEL];
    let fixes = &contents.scalars[paths::SENSOR_POSITION];
    // The accelerometer's first sample ends its first period (t = 2 ms).
    assert_eq!((gyro.len(), accel.len(), fixes.len()), (4000, 1999, 300), "1 kHz, 500 Hz, 100 Hz less 1 s lost");
    // Times come back from the timeline's nanoseconds.
    for (row, r) in accel.iter().zip(trace.records.iter().skip(2).step_by(2)) {
        assert!((row.0 - r.t).abs() < 1e-9, "{} vs {}", row.0, r.t);
        assert_eq!(row.1, r.samples.accel.unwrap().to_array().to_vec());
    }
    let sampled: Vec<&quadsim::StepRecord> = trace.records.iter().filter(|r| r.samples.position.is_some()).collect();
    for (row, r) in fixes.iter().zip(&sampled) {
        assert!((row.0 - r.t).abs() < 1e-9, "{} vs {}", row.0, r.t);
        assert_eq!(row.1, r.samples.position.unwrap().to_array().to_vec());
    }
    assert!(fixes.iter().all(|row| !(1.5..2.5).contains(&row.0)), "no fix in the outage");
    let error = &contents.scalars[paths::BELIEF_ERROR_POSITION];
    assert_eq!(error.len(), 4000);
    for (row, r) in error.iter().zip(&trace.records).step_by(37) {
        assert_eq!(row.1, r.estimation_error().0.to_array().to_vec(), "at t = {}", r.t);
    }
    assert!(contents.entities.iter().any(|e| e == paths::BELIEF_ATTITUDE));
    assert!(contents.entities.iter().any(|e| e == paths::WORLD_BELIEF));
    let event = &contents.texts[paths::EVENTS];
    assert!(event.contains("position fixes lost from t = 1.500 s to 2.500 s (100 fixes)"), "{event}");
}

#[test]
fn a_run_diverging_under_noise_leaves_a_complete_recording_that_says_when_and_why() {
    let root = crate::common::root();
    let scenario = Scenario::load(
        &root.join("scenarios/gnss_position.toml"),
        &[quadsim::scenario::Setting::parse("sim.duration=10").unwrap()],
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gnss.rrd");
    let (metrics, trace) = record(&scenario, &path);
    assert!(metrics.diverged, "{}", metrics.status_line());
    let contents = read(&path);
    assert!(contents.has_footer);
    let t = metrics.divergence_time_s.unwrap();
    let event = &contents.texts[paths::EVENTS];
    assert!(event.contains(&format!("diverged at t = {t:.3} s")), "{event}");
    assert_eq!(contents.scalars[paths::BELIEF_ERROR_POSITION].len(), trace.records.len());
    // The state found diverged is recorded, but nothing was sensed at it.
    let sensed = trace.records.iter().filter(|r| r.samples.gyro.is_some()).count();
    assert_eq!(sensed, trace.records.len() - 1);
    assert_eq!(contents.scalars[paths::SENSOR_GYRO].len(), sensed);
}

/// In a recording of several runs each run has its own colour, its axes shades of it, so that two runs' x
/// never share one colour in a view; a run alone is coloured by axis, as the signal table says.
#[test]
fn runs_in_one_recording_have_their_own_colours() {
    let dir = tempfile::tempdir().unwrap();
    let (both, one) = (dir.path().join("both.rrd"), dir.path().join("one.rrd"));
    let quadsim = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
            .current_dir(crate::common::root())
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    };
    quadsim(&[
        "compare",
        "pitch_step",
        "--controllers",
        "smc-ieso,pid",
        "--set",
        "sim.duration=0.5",
        "--rrd",
        both.to_str().unwrap(),
    ]);
    quadsim(&["run", "pitch_step", "--set", "sim.duration=0.5", "--rrd", one.to_str().unwrap()]);
    let (both, one) = (read(&both), read(&one));
    let (a, b) = (&both.colors["smc-ieso/position/error"], &both.colors["pid/position/error"]);
    assert_eq!((a.len(), b.len()), (3, 3));
    assert!(a.iter().all(|c| !b.contains(c)), "no colour shared between the runs: {a:x?} {b:x?}");
    let rgba = |[r, g, b]: [u8; 3]| u32::from_be_bytes([r, g, b, 255]);
    let table: Vec<u32> = quadsim::sim::signals::POSITION_ERROR.colors.iter().map(|c| rgba(*c)).collect();
    assert_eq!(one.colors["position/error"], table, "a run alone keeps the table's axis colours");
}
