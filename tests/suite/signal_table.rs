//! The table of signals against what it must agree with: itself (one name per signal, a unit and a colour
//! per component), the CSV (its header, and each row's values against quantities computed from other
//! columns), and the recording read back with Rerun's own decoder (each series is a signal of the table,
//! with the CSV's values at the same instants in the unit a person reads).

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use quadsim::model::MAX_ROTORS;
use quadsim::sim::signals::{MAX_COMPONENTS, Rate, SIGNALS, Signal, csv_header};

use crate::common::root;

#[test]
fn every_signal_is_well_formed_and_named_once() {
    let mut paths = BTreeSet::new();
    for s in SIGNALS {
        assert!(paths.insert(s.path), "{}: two signals with one path", s.path);
        // The most components: a per-rotor signal's, for the most rotors.
        let n = s.len(MAX_ROTORS);
        assert!((1..=MAX_COMPONENTS).contains(&n), "{}: {n} components", s.path);
        assert_eq!(s.units.len(), n, "{}: a unit per component", s.path);
        assert_eq!(s.colors.len(), n, "{}: a colour per component", s.path);
        assert_eq!(s.names.len(), n, "{}: a name per component", s.path);
        let names: BTreeSet<_> = s.names.iter().collect();
        assert_eq!(names.len(), n, "{}: its components are told apart", s.path);
        // A sensor's samples exist at its own times only: a row per step cannot hold them.
        assert_eq!(s.csv.is_empty(), s.rate == Rate::Samples, "{}: CSV columns but for samples", s.path);
        assert!(s.csv.is_empty() || s.csv.len() == n, "{}: a column per component", s.path);
        // A quadrotor's per-rotor signals have four components, a hexacopter's six.
        assert_eq!(s.len(4), if s.per_rotor { 4 } else { n }, "{}", s.path);
        assert_eq!(s.len(6), if s.per_rotor { 6 } else { n }, "{}", s.path);
        assert_eq!(Signal::find(s.path), Some(s));
    }
    for rotors in [4, 6, 8] {
        let header = csv_header(rotors);
        let unique: BTreeSet<_> = header.iter().collect();
        assert_eq!(unique.len(), header.len(), "no two CSV columns share a name: {header:?}");
        assert_eq!(header[0], "t_s");
        let speeds = header.iter().filter(|h| h.starts_with('w') && h.ends_with("_rad_s")).count();
        assert_eq!(speeds, rotors, "a speed column per rotor: {header:?}");
    }
}

/// A short run with an observer, sensors, an estimator and a world (wind on drag), written as CSV and as a
/// recording by the `quadsim` binary.
fn csv_and_recording() -> (Vec<String>, Vec<Vec<f64>>, crate::recording::Contents) {
    let dir = tempfile::tempdir().unwrap();
    let (csv, rrd) = (dir.path().join("run.csv"), dir.path().join("run.rrd"));
    let out = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .current_dir(root())
        .args(["run", "scenarios/mocap_mems.toml", "--set", "sim.duration=1.5", "--set", "wind.mean=[3, 1, 0]"])
        .args(["--set", "vehicle.drag.linear=[0.3, 0.3, 0.1]", "--csv", csv.to_str().unwrap()])
        .args(["--rrd", rrd.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    (header, rows, crate::recording::read(&rrd))
}

#[test]
fn the_csv_and_the_recording_carry_each_signal_as_the_table_says() {
    let (header, rows, recording) = csv_and_recording();
    assert_eq!(header, csv_header(4));
    let column: BTreeMap<&str, usize> = header.iter().enumerate().map(|(i, h)| (h.as_str(), i)).collect();
    let at = |row: &[f64], name: &str| row[column[name]];

    // Columns computed from others: the tracking errors, the belief's errors, the compensated estimate's
    // definition is the observer's (not checked here), the rotor effectiveness a healthy vehicle's.
    let wrap = |a: f64| (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    for row in &rows {
        for (e, x, d) in [("e_x_m", "x_m", "x_d_m"), ("e_z_m", "z_m", "z_d_m"), ("x_hat_err_m", "x_hat_m", "x_m")] {
            assert_eq!(at(row, e), at(row, x) - at(row, d), "{e} at t = {}", row[0]);
        }
        let e = wrap(at(row, "roll_rad") - at(row, "roll_d_rad"));
        assert!((at(row, "e_roll_rad") - e).abs() < 1e-12, "e_roll at t = {}", row[0]);
        assert_eq!(at(row, "eta3"), 1.0);
    }
    assert!(rows.iter().any(|r| at(r, "wind_x_m_s") != 0.0 && at(r, "drag_x_n") != 0.0), "the world is in the CSV");

    // Every series of the recording is a signal of the table, named as the table names it, and holds the
    // CSV's values at its instants (angles in degrees).
    let by_time: BTreeMap<u64, &Vec<f64>> = rows.iter().map(|r| ((r[0] * 1e9).round() as u64, r)).collect();
    let mut checked = 0;
    for (entity, samples) in &recording.scalars {
        let signal = Signal::find(entity).unwrap_or_else(|| panic!("{entity}: a series that is no signal"));
        assert!(samples.iter().all(|(_, v)| v.len() == signal.len(4)), "{entity}: one value per component");
        if signal.csv.is_empty() {
            continue;
        }
        let columns: Vec<usize> = signal.csv_columns(4).map(|c| column[c.as_str()]).collect();
        for (t, values) in samples {
            let row = by_time[&((t * 1e9).round() as u64)];
            for (k, (&c, &v)) in columns.iter().zip(values).enumerate() {
                let expected = row[c] * signal.units[k].shown().1;
                assert!(
                    (v - expected).abs() <= 1e-12 * expected.abs().max(1.0),
                    "{entity}[{k}] at {t}: {v} vs {expected}"
                );
            }
            checked += 1;
        }
    }
    for wanted in
        ["position/error", "disturbance/force/estimated", "estimate/error/attitude", "air/drag", "sensors/gyro"]
    {
        assert!(recording.scalars.contains_key(wanted), "{wanted} is recorded");
    }
    assert!(checked > 1000, "{checked} samples compared");
}

#[test]
fn the_readme_lists_the_signal_table() {
    // The docs' reference of the series (`docs/src/recordings.md`) is generated from the table: run this test with
    // QUADSIM_WRITE_DOCS=1 to write it after changing the table.
    crate::common::generated_block("docs/src/recordings.md", "signals", &quadsim::sim::signals::markdown());
}

#[test]
fn a_hatted_name_reads_without_the_combining_circumflex_on_a_plot() {
    use quadsim::sim::signals::legible;
    assert_eq!(legible("d̂x"), "d_hat_x");
    assert_eq!(legible("d̂x + k m e_o"), "d_hat_x + k m e_o");
    assert_eq!(legible("p̂_x − x"), "p_hat_x − x");
    assert_eq!(legible("φ̂ − φ"), "φ_hat − φ");
    assert_eq!(legible("d_fx"), "d_fx");
    assert_eq!(legible("η̈_φ − u/I"), "η''_φ − u/I");
    for s in SIGNALS {
        for i in 0..s.len(MAX_ROTORS) {
            let label = s.label(i);
            assert!(!label.chars().any(|c| ('\u{300}'..='\u{36f}').contains(&c)), "{}: {label}", s.path);
        }
    }
}
