//! Scenario files and `--set`: defaults, round trips, and every kind of bad input with its message.

use quadsim::Scenario;
use quadsim::scenario::ScenarioError;

use crate::common::root;

fn load_str(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_str(text, "test.toml", &[])
}

fn message(result: Result<Scenario, ScenarioError>) -> String {
    result.expect_err("an error").to_string()
}

#[test]
fn an_empty_file_is_the_paper_experiment_on_real_rotors() {
    // The defaults are the paper's experiment but for its one idealisation, which a scenario must name.
    let empty = load_str("").unwrap();
    assert_eq!(empty, Scenario::default());
    let mut paper = Scenario::paper();
    assert_eq!(paper.vehicle.actuation, quadsim::model::Actuation::Wrench);
    paper.vehicle.actuation = quadsim::model::Actuation::Rotors;
    assert_eq!(empty, paper);
}

#[test]
fn scenarios_round_trip_through_toml() {
    let s = Scenario::paper()
        .with_overrides(&["trajectory.kind=lemniscate".into(), "model.mass=1.0".into(), "sim.control_dt=0.002".into()])
        .unwrap();
    let back = Scenario::from_toml_str(&s.to_toml(), "round trip", &[]).unwrap();
    assert_eq!(back, s);
}

#[test]
fn malformed_toml_names_the_file_and_line() {
    let m = message(load_str("[sim]\nduration = = 3\n"));
    assert!(m.starts_with("test.toml: not valid TOML"), "{m}");
    assert!(m.contains("line 2"), "{m}");
}

#[test]
fn unknown_keys_are_rejected_with_their_path() {
    let m = message(load_str("[vehicle]\nmas = 1.2\n"));
    assert!(m.contains("test.toml") && m.contains("vehicle") && m.contains("mas"), "{m}");
    assert!(m.contains("unknown field"), "{m}");
    let m = message(load_str("[controller.position]\nks = [1, 1, 1]\n"));
    assert!(m.contains("controller.position") && m.contains("ks"), "{m}");
    // In a list of tables, named with the entry's index and the nearest key.
    let m = message(load_str("[[disturbance.force.gusts]]\nstart = 1.0\nrize = 0.1\n"));
    assert!(m.contains("disturbance.force.gusts[0].rize") && m.contains("did you mean"), "{m}");
    // Every key of a section checked, whether serde reads it into the section or a struct inside it.
    let m = message(load_str("[vehicle]\nmass = 1.2\nlift_coeficient = 1e-6\n"));
    assert!(m.contains("vehicle.lift_coeficient") && m.contains("`vehicle.lift_coefficient`"), "{m}");
}

#[test]
fn wrong_types_name_the_key() {
    let m = message(load_str("[controller]\nswitching = \"bang\"\n"));
    assert!(m.contains("controller.switching") && m.contains("sign"), "{m}");
    let m = message(load_str("[vehicle]\ninertia = [1, 2]\n"));
    assert!(m.contains("vehicle.inertia"), "{m}");
}

#[test]
fn out_of_range_values_name_key_value_and_range() {
    let m = message(load_str("[vehicle]\nmass = -1.0\n"));
    assert_eq!(m, "test.toml: vehicle.mass = -1 kg is out of range: allowed (0, 1000] kg");
    let m = message(load_str("[vehicle]\ninertia = [0.035, 0.0, 0.055]\n"));
    assert!(m.contains("vehicle.inertia[1] = 0 kg·m² is out of range: allowed (0, 1000] kg·m²"), "{m}");
    let m = message(load_str("[sim]\ndt = 0.001\ncontrol_dt = 0.0025\n"));
    assert!(m.contains("sim.control_dt") && m.contains("whole multiple"), "{m}");
    let m = message(load_str("[disturbance.force]\nfrequency = [0.6, 900.0, 0.4]\n"));
    assert!(m.contains("disturbance.force.frequency[1]") && m.contains("500"), "{m}");
    // Several problems are all reported.
    let m = message(load_str("[vehicle]\nmass = 0.0\narm_length = -2.0\n"));
    assert!(m.contains("vehicle.mass") && m.contains("vehicle.arm_length"), "{m}");
}

#[test]
fn nan_is_rejected() {
    let m = message(load_str("[controller]\nboundary_layer = nan\n"));
    assert!(m.contains("controller.boundary_layer is not a number"), "{m}");
}

#[test]
fn typed_set_is_the_file_and_leaves_the_scenario_whole_on_error() {
    // The typed path and the file give the same scenario, component edits and broadcasts included.
    let mut typed = Scenario::default();
    typed.set("vehicle.mass", 1.4).unwrap();
    typed.set("controller.position.k_s", toml::Value::Array(vec![1.0.into(), 2.0.into(), 3.0.into()])).unwrap();
    typed.set("controller.attitude.c", 7.0).unwrap();
    typed.set("vehicle.inertia[2]", 0.06).unwrap();
    typed.set("controller.kind", "smc").unwrap();
    let file = load_str(
        "[vehicle]\nmass = 1.4\ninertia = [0.035, 0.045, 0.06]\n\
         [controller]\nkind = \"smc\"\n[controller.position]\nk_s = [1, 2, 3]\n[controller.attitude]\nc = [7, 7, 7]\n",
    )
    .unwrap();
    assert_eq!(typed, file);
    // An edit out of range is refused with the key, the value and the range, and changes nothing.
    let before = typed.clone();
    let m = typed.set("vehicle.mass", -3.0).unwrap_err().to_string();
    assert!(m.contains("vehicle.mass = -3 kg is out of range: allowed (0, 1000] kg"), "{m}");
    assert!(m.starts_with("--set vehicle.mass=-3"), "the edit is named: {m}");
    let m = typed.set("vehicle.masss", 1.0).unwrap_err().to_string();
    assert!(m.contains("did you mean `vehicle.mass`"), "{m}");
    assert!(typed.set("controller.kind", "bang").is_err());
    assert_eq!(typed, before);
}

#[test]
fn overrides_use_dotted_keys_with_the_files_checks() {
    let s = Scenario::paper()
        .with_overrides(&[
            "vehicle.mass=1.4".into(),
            "controller.position.k_s=[1, 2, 3]".into(),
            "controller.attitude.c=7".into(),
            "vehicle.inertia[2]=0.06".into(),
            "controller.kind=smc".into(),
        ])
        .unwrap();
    assert_eq!(s.vehicle.params.mass, 1.4);
    assert_eq!(s.controller.position.k_s.to_array(), [1.0, 2.0, 3.0]);
    assert_eq!(s.controller.attitude.c.to_array(), [7.0; 3], "a scalar sets every component");
    assert_eq!(s.vehicle.params.inertia.z, 0.06);
    assert_eq!(s.controller.kind, quadsim::ControllerKind::Smc);
    let m = Scenario::paper().with_overrides(&["vehicle.mass=-3".into()]).unwrap_err().to_string();
    assert!(m.contains("vehicle.mass = -3 kg is out of range"), "{m}");
    let m = Scenario::paper().with_overrides(&["vehicle.mass".into()]).unwrap_err().to_string();
    assert!(m.starts_with("--set vehicle.mass: expected KEY=VALUE"), "{m}");
    let m = Scenario::paper().with_overrides(&["vehicle.mass.x=1".into()]).unwrap_err().to_string();
    assert!(m.contains("`vehicle.mass` is a value, not a table"), "{m}");
    let m = Scenario::paper().with_overrides(&["vehicle.inertia[3]=1".into()]).unwrap_err().to_string();
    assert!(m.contains("index 3 is out of range"), "{m}");
    let m = Scenario::paper().with_overrides(&["vehicle.colour=red".into()]).unwrap_err().to_string();
    assert!(m.contains("colour"), "{m}");
}

#[test]
fn unstable_observer_gains_are_not_an_error() {
    let s = Scenario::paper().with_overrides(&["controller.attitude.beta=[10, 10, 1e6]".into()]).unwrap();
    let sim = quadsim::Simulation::new(&s);
    let reports = sim.observer_reports();
    let attitude = reports.iter().find(|r| r.name == "attitude").unwrap();
    assert!(!attitude.stable);
    assert!(attitude.violation().unwrap().contains("β1·β2 > β3"), "{:?}", attitude.violation());
    let m = quadsim::Simulation::new(&s).run(&mut ());
    assert!(!m.observer_stable);
    assert!(m.steps > 0, "the run went on");
}

#[test]
fn bandwidth_replaces_beta() {
    let s = Scenario::paper().with_overrides(&["controller.position.omega0=50".into()]).unwrap();
    let sim = quadsim::Simulation::new(&s);
    let position = sim.observer_reports().into_iter().find(|r| r.name == "position").unwrap();
    for p in &position.poles {
        assert!((p[0] + 50.0).abs() < 0.01 && p[1].abs() < 0.01, "poles {:?}", position.poles);
    }
}

/// The dotted paths of every table of the default scenario that holds two or more plain keys.
fn tables_with_keys() -> Vec<(String, Vec<(String, toml::Value)>)> {
    fn walk(prefix: &str, table: &toml::Table, out: &mut Vec<(String, Vec<(String, toml::Value)>)>) {
        let plain: Vec<(String, toml::Value)> =
            table.iter().filter(|(_, v)| !v.is_table()).map(|(k, v)| (k.clone(), v.clone())).collect();
        if !prefix.is_empty() && plain.len() >= 2 {
            out.push((prefix.to_string(), plain));
        }
        for (k, v) in table {
            if let toml::Value::Table(t) = v {
                let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                walk(&path, t, out);
            }
        }
    }
    let mut out = Vec::new();
    walk("", quadsim::scenario::defaults(), &mut out);
    out
}

#[test]
fn every_table_merges_key_by_key_over_the_defaults() {
    // Giving one key of a table (at its default value) must leave the whole scenario the paper's: before
    // the fix, the other keys of [disturbance.force], [controller.attitude], ... fell to their structs'
    // zero defaults.
    let tables = tables_with_keys();
    assert!(
        tables.iter().any(|(t, _)| t == "disturbance.force"),
        "{:?}",
        tables.iter().map(|t| &t.0).collect::<Vec<_>>()
    );
    for (table, keys) in tables {
        for (key, value) in keys {
            let mut one = toml::Table::new();
            one.insert(key.clone(), value);
            let text = format!("[{table}]\n{}", toml::to_string(&one).unwrap());
            let s = load_str(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
            assert_eq!(s, Scenario::default(), "a file giving only {table}.{key} lost the other defaults:\n{text}");
        }
    }
}

#[test]
fn a_gust_alone_keeps_the_papers_sinusoids_and_files_agree_with_set() {
    let s = load_str("[[disturbance.force.gusts]]\nstart = 10.0\nvalue = [2.0, 0.0, 0.0]\n").unwrap();
    let paper = Scenario::paper();
    assert_eq!(s.disturbance.force.amplitude, paper.disturbance.force.amplitude);
    assert_eq!(s.disturbance.force.frequency, paper.disturbance.force.frequency);
    assert_eq!(s.disturbance.force.phase, paper.disturbance.force.phase);
    assert_eq!(s.disturbance.force.gusts.len(), 1);
    assert_eq!(s.disturbance.force.gusts[0].duration, f64::INFINITY, "the gust's own defaults");
    let m = crate::common::run(&s.with_overrides(&["sim.duration=12".into()]).unwrap());
    let y = m.force_disturbance_estimation_rmse_n.unwrap()[1];
    assert!(y > 0.01, "the paper's y sinusoid is still estimated (RMSE {y} N), not zero");

    let file = load_str("[disturbance.force]\nconstant = [0.1, 0.0, 0.0]\n").unwrap();
    let set = Scenario::default().with_overrides(&["disturbance.force.constant=[0.1, 0, 0]".into()]).unwrap();
    assert_eq!(file, set, "a file and --set give the same scenario");
    assert_eq!(file.disturbance.force.amplitude, paper.disturbance.force.amplitude);
}

#[test]
fn a_number_sets_every_component_in_files_as_in_set() {
    let s = load_str(
        "[controller.position]\nk_s = 1.0\n[model]\ninertia = 0.05\n\
         [[disturbance.force.gusts]]\nstart = 1.0\nvalue = 2\n",
    )
    .unwrap();
    assert_eq!(s.controller.position.k_s.to_array(), [1.0; 3]);
    assert_eq!(s.model.inertia.map(|i| i.to_array()), Some([0.05; 3]), "model keys take the vehicle's shape");
    assert_eq!(s.disturbance.force.gusts[0].value.to_array(), [2.0; 3], "so do the entries of lists of tables");
    let set =
        Scenario::paper().with_overrides(&["controller.position.k_s=1.0".into(), "model.inertia=0.05".into()]).unwrap();
    assert_eq!(set.controller.position.k_s, s.controller.position.k_s);
    assert_eq!(set.model.inertia, s.model.inertia);
    // The controller's model takes a component of the vehicle's own value.
    let one = Scenario::paper().with_overrides(&["vehicle.inertia=0.1".into(), "model.inertia[2]=0.2".into()]).unwrap();
    assert_eq!(one.model.inertia.map(|i| i.to_array()), Some([0.1, 0.1, 0.2]));
}

#[test]
fn set_errors_name_the_set_and_file_errors_the_file() {
    let m = Scenario::from_toml_str("", "paper.toml", &["vehicle.mass=-1".parse().unwrap()]).unwrap_err().to_string();
    assert_eq!(m, "--set vehicle.mass=-1: vehicle.mass = -1 kg is out of range: allowed (0, 1000] kg");
    let m =
        Scenario::from_toml_str("[vehicle]\nmass = -1.0\n", "paper.toml", &["vehicle.inertia[1]=0".parse().unwrap()])
            .unwrap_err()
            .to_string();
    assert!(m.starts_with("paper.toml: vehicle.mass = -1 kg"), "{m}");
    assert!(m.contains("--set vehicle.inertia[1]=0: vehicle.inertia[1] = 0 kg·m²"), "{m}");
    let m =
        Scenario::from_toml_str("", "paper.toml", &["controller.kind=bang".parse().unwrap()]).unwrap_err().to_string();
    assert!(m.starts_with("--set controller.kind=bang"), "{m}");
    // A check of two keys blames the --set of either: the file's control_dt was fine until --set sim.dt.
    let m = Scenario::from_toml_str("[sim]\ncontrol_dt = 0.01\n", "slow.toml", &["sim.dt=0.003".parse().unwrap()])
        .unwrap_err()
        .to_string();
    assert!(m.starts_with("--set sim.dt=0.003: sim.control_dt = 0.01 s must be a whole multiple"), "{m}");
}

#[test]
fn typos_suggest_the_nearest_key() {
    let m = Scenario::paper().with_overrides(&["vehicle.mas=1.3".into()]).unwrap_err().to_string();
    assert!(m.contains("did you mean `vehicle.mass`?"), "{m}");
    assert!(m.starts_with("--set vehicle.mas=1.3"), "{m}");
    let m = message(load_str("[controller.position]\nks = [1, 1, 1]\n"));
    assert!(m.contains("did you mean `controller.position.k_s`?"), "{m}");
    assert_eq!(quadsim::scenario::suggest("trajectory.raduis").as_deref(), Some("trajectory.radius"));
    assert_eq!(quadsim::scenario::suggest("something.else.entirely"), None);
}

#[test]
fn toml_syntax_errors_keep_the_line_and_caret() {
    let m = message(load_str("[sim]\nduration = = 3\n"));
    assert!(m.contains('\n') && m.contains('^'), "the caret under the line is kept:\n{m}");
}

#[test]
fn a_run_no_longer_than_its_transient_warns_and_says_n_a() {
    let s = Scenario::paper().with_overrides(&["sim.duration=3".into()]).unwrap();
    let warnings = s.warnings();
    assert!(warnings.iter().any(|w| w.contains("window is empty")), "{warnings:?}");
    assert!(Scenario::paper().warnings().is_empty());
    let m = crate::common::run(&s);
    assert!(m.position_rmse_after_transient_m[0].is_nan());
    assert_eq!(quadsim::metrics::format_value(Some(f64::NAN)), "n/a");
    let json = serde_json::to_value(&m).unwrap();
    assert!(json["position_rmse_after_transient_m"][0].is_null(), "{}", json["position_rmse_after_transient_m"]);
}

#[test]
fn the_total_force_disturbance_is_the_injected_one_without_mismatch_and_what_the_observer_tracks_with_it() {
    // Without mismatch, m̂ p̈ − u1 R e3 + m̂ ĝ e3 is d_f itself, step by step.
    struct MaxGap(f64);
    impl quadsim::sim::StepSink for MaxGap {
        fn record(&mut self, r: &quadsim::StepRecord) {
            self.0 = self.0.max((r.force_disturbance_total - r.force_disturbance).abs().max_element());
        }
    }
    let paper = Scenario::paper().with_overrides(&["sim.duration=20".into()]).unwrap();
    let mut gap = MaxGap(0.0);
    let exact = quadsim::Simulation::new(&paper).run(&mut gap);
    assert!(gap.0 < 1e-9, "total − injected = {:e} N without mismatch", gap.0);
    // With a 20 % heavier plant the observer estimates the total: against it the compensated estimate is as
    // good as without mismatch, against the injected disturbance alone it is off by the unmodelled weight.
    let heavy = paper.with_overrides(&["vehicle.mass=1.44".into(), "model.mass=1.2".into()]).unwrap();
    let m = crate::common::run(&heavy);
    let injected = m.compensated_force_disturbance_estimation_rmse_after_transient_n.unwrap();
    let total = m.compensated_force_disturbance_estimation_total_rmse_after_transient_n.unwrap();
    let reference = exact.compensated_force_disturbance_estimation_rmse_after_transient_n.unwrap();
    assert!(injected[2] > 1.0, "z against the injected truth: {injected:?} N (the 0.2·m̂·g it cannot know)");
    for axis in 0..3 {
        assert!(total[axis] < 3.0 * reference[axis] + 1e-3, "axis {axis}: {total:?} vs {reference:?} without mismatch");
    }
}

#[test]
fn differences_name_exactly_the_changed_keys_with_both_values() {
    let a = Scenario::paper();
    assert!(quadsim::scenario::differences(&a, &a).is_empty());
    let b = a
        .with_overrides(&[
            "controller.position.k_s=[2, 2, 2]".into(),
            "vehicle.mass=1.5".into(),
            "vehicle.inertia[2]=0.06".into(),
        ])
        .unwrap();
    let d = quadsim::scenario::differences(&a, &b);
    let keys: Vec<&str> = d.iter().map(|d| d.key.as_str()).collect();
    assert_eq!(keys.len(), 3, "{keys:?}");
    for key in ["controller.position.k_s", "vehicle.mass", "vehicle.inertia"] {
        assert!(keys.contains(&key), "{key} in {keys:?}");
    }
    let label = |key: &str| d.iter().find(|d| d.key == key).unwrap().label();
    assert_eq!(label("vehicle.mass"), "vehicle.mass 1.2 -> 1.5");
    assert_eq!(label("controller.position.k_s"), format!("position.k_s {} -> 2", a.controller.position.k_s.x));
    assert_eq!(label("vehicle.inertia"), "vehicle.inertia [0.035, 0.045, 0.055] -> [0.035, 0.045, 0.06]");
    // Back the other way, the same keys with the values swapped.
    let back = quadsim::scenario::differences(&b, &a);
    assert_eq!(back.len(), 3);
    assert!(back.iter().all(|x| d.iter().any(|y| y.key == x.key && y.from == x.to && y.to == x.from)));
}

/// The shipped scenarios built into the binary are the folder's, each under its file stem, and a name
/// (or `scenarios/NAME.toml`) finds one from any folder, with the same run as the file's.
#[test]
fn shipped_scenarios_are_the_folders_and_load_by_name_from_anywhere() {
    use quadsim::scenario::shipped::SHIPPED;
    let mut on_disk: Vec<String> = std::fs::read_dir(root().join("scenarios"))
        .unwrap()
        .filter_map(|e| e.ok()?.path().file_stem()?.to_str().map(String::from))
        .filter(|n| root().join("scenarios").join(format!("{n}.toml")).exists())
        .collect();
    on_disk.sort();
    let built_in: Vec<String> = SHIPPED.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(built_in, on_disk, "SHIPPED lists every file of scenarios/, in order");
    for (name, text) in SHIPPED {
        let file = std::fs::read_to_string(root().join(format!("scenarios/{name}.toml"))).unwrap();
        assert_eq!(*text, file, "{name}");
    }

    let elsewhere = tempfile::tempdir().unwrap();
    let run = |scenario: &str, dir: &std::path::Path, json: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
            .current_dir(dir)
            .args(["run", scenario, "--set", "sim.duration=0.5", "--metrics", json.to_str().unwrap()])
            .output()
            .unwrap()
    };
    let read = |p: &std::path::Path| {
        let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        m.as_object_mut().unwrap().remove("wall_time_s");
        m
    };
    let file_json = elsewhere.path().join("file.json");
    assert!(run("scenarios/hover_gust.toml", &root(), &file_json).status.success());
    for name in ["hover_gust", "hover_gust.toml", "scenarios/hover_gust.toml"] {
        let json = elsewhere.path().join("named.json");
        let out = run(name, elsewhere.path(), &json);
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(read(&json), read(&file_json), "{name} flies the file's run");
    }
    // A file of that name in the folder wins over the shipped one.
    std::fs::write(elsewhere.path().join("hover_gust.toml"), "description = \"mine\"\n[sim]\nduration = 3\n").unwrap();
    let json = elsewhere.path().join("mine.json");
    assert!(run("hover_gust.toml", elsewhere.path(), &json).status.success());
    assert_ne!(read(&json), read(&file_json));
    // A name that is neither says so, with the names there are.
    let out = run("paper_spiraal", elsewhere.path(), &json);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("paper_spiraal") && err.contains("nor a shipped scenario") && err.contains("paper_spiral,"),
        "{err}"
    );
}
