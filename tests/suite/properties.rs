//! Property tests of the inputs (proptest): random `--set` assignments and random mutations of the shipped
//! scenario files never panic, and always either give a scenario that runs or an error naming the key.

use proptest::prelude::*;
use quadsim::scenario::{ScenarioError, parse_value};
use quadsim::{Scenario, Simulation};

/// Runs `s` for at most 0.2 simulated seconds: it must not panic, and a run whose numbers stop being
/// finite must say that it diverged.
fn run_briefly(mut s: Scenario) {
    s.sim.duration = s.sim.duration.min(0.2).max(s.sim.dt);
    let m = Simulation::new(&s).run(&mut ());
    assert!(m.diverged || m.position_rmse_m.iter().all(|x| x.is_finite()), "non-finite without divergence: {m:?}");
}

/// A value as a user might type it after `=`: numbers of every size and sign, NaN and infinity, lists,
/// words, booleans, and broken syntax.
fn value_text() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:?}")),
        (-1e3f64..1e3).prop_map(|v| format!("{v}")),
        any::<i64>().prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        Just("inf".to_string()),
        prop::collection::vec(-1e4f64..1e4, 0..5).prop_map(|v| format!("{v:?}")),
        "[a-z_\\-]{0,12}",
        Just("true".to_string()),
        Just("[1,".to_string()),
        Just("\"sat\"".to_string()),
        Just(String::new()),
        Just("{ a = 1 }".to_string()),
    ]
}

/// A key: a real one (maybe with a component index), a near miss, or nonsense.
fn key_text() -> impl Strategy<Value = String> {
    let keys = quadsim::scenario::keys().to_vec();
    let n = keys.len();
    let real = keys.clone();
    prop_oneof![
        4 => (0..n).prop_map(move |i| real[i].replace("[i]", "")),
        2 => ((0..n), 0usize..5).prop_map(move |(i, c)| format!("{}[{c}]", keys[i].replace("[i]", ""))),
        1 => "[a-z]{1,8}(\\.[a-z_]{1,8}){0,3}",
        1 => Just("controller..k_s".to_string()),
        1 => Just("vehicle.mass.x".to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_set_assignments_run_or_name_the_set(key in key_text(), value in value_text()) {
        let assignment = format!("{key}={value}");
        match Scenario::paper().with_overrides(std::slice::from_ref(&assignment)) {
            Ok(s) => run_briefly(s),
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.contains(&format!("--set {assignment}")) || m.contains(&key), "{assignment}: {m}");
            }
        }
    }
}

/// True when the dotted keys `a` and `b` are one key, or one holds the other (component indices aside).
fn related(a: &str, b: &str) -> bool {
    let plain = crate::common::without_indices;
    let (a, b) = (plain(a), plain(b));
    a == b || a.starts_with(&format!("{b}.")) || b.starts_with(&format!("{a}."))
}

/// Every leaf of `table` as (dotted path, value).
fn leaves(prefix: &str, table: &toml::Table, out: &mut Vec<String>) {
    for (k, v) in table {
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => leaves(&path, t, out),
            _ => out.push(path),
        }
    }
}

fn table_at<'a>(table: &'a mut toml::Table, parents: &[&str]) -> &'a mut toml::Table {
    parents.iter().fold(table, |t, p| t.get_mut(*p).and_then(toml::Value::as_table_mut).expect("a table"))
}

/// One change to a scenario table.
#[derive(Clone, Debug)]
enum Mutation {
    Remove(usize),
    Replace(usize, String),
    Rename(usize, String),
    Insert(usize, String, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Remove),
        (any::<usize>(), value_text()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        (any::<usize>(), "[a-z_]{1,10}").prop_map(|(i, k)| Mutation::Rename(i, k)),
        (any::<usize>(), "[a-z_]{1,10}", value_text()).prop_map(|(i, k, v)| Mutation::Insert(i, k, v)),
    ]
}

impl Mutation {
    /// Which leaf it changes (modulo the number of leaves).
    fn index(&self) -> usize {
        match self {
            Mutation::Remove(i) | Mutation::Replace(i, _) | Mutation::Rename(i, _) | Mutation::Insert(i, _, _) => *i,
        }
    }
}

/// Applies `m` to `table`; returns the dotted key it touched (a rename: both, one per line).
fn apply(table: &mut toml::Table, m: &Mutation) -> Option<String> {
    let mut paths = Vec::new();
    leaves("", table, &mut paths);
    if paths.is_empty() {
        return None;
    }
    let pick = |i: usize| paths[i % paths.len()].clone();
    let split = |path: &str| {
        let segments: Vec<String> = path.split('.').map(str::to_string).collect();
        let (last, parents) = segments.split_last().map(|(l, p)| (l.clone(), p.to_vec())).unwrap();
        (parents, last)
    };
    let (path, key) = split(&pick(m.index()));
    let parents: Vec<&str> = path.iter().map(String::as_str).collect();
    let dotted =
        |name: &str| if parents.is_empty() { name.to_string() } else { format!("{}.{name}", parents.join(".")) };
    let node = table_at(table, &parents);
    match m {
        Mutation::Remove(_) => {
            node.remove(&key);
            Some(dotted(&key))
        }
        Mutation::Replace(_, v) => {
            node.insert(key.clone(), parse_value(v));
            Some(dotted(&key))
        }
        Mutation::Rename(_, new) => {
            // Both keys changed: the old one is gone (back to its default), the new one is there.
            let v = node.remove(&key)?;
            node.insert(new.clone(), v);
            Some(format!("{}\n{}", dotted(&key), dotted(new)))
        }
        Mutation::Insert(_, new, v) => {
            node.insert(new.clone(), parse_value(v));
            Some(dotted(new))
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenario_files_run_or_name_the_key(file in 0usize..64, mutations in prop::collection::vec(mutation(), 1..4)) {
        let mut files: Vec<_> = std::fs::read_dir(crate::common::root().join("scenarios"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        let path = &files[file % files.len()];
        let mut table: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
        let touched: Vec<String> =
            mutations.iter().filter_map(|m| apply(&mut table, m)).flat_map(|t| t.lines().map(str::to_string).collect::<Vec<_>>()).collect();
        let text = toml::to_string(&table).unwrap();
        match Scenario::from_toml_str(&text, "mutated.toml", &[]) {
            Ok(s) => run_briefly(s),
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.starts_with("mutated.toml: "), "{m}");
                // Each problem is at a changed key (or inside or around it), or at a key whose check depends
                // on a changed one (sim.dt moves the Nyquist limit).
                let near_touched = |key: &str| touched.iter().any(|t| related(key, t));
                match &e {
                    ScenarioError::Schema { key, .. } => {
                        prop_assert!(near_touched(key), "{key} is not a changed key ({touched:?}):\n{m}\n{text}");
                    }
                    ScenarioError::Invalid { problems } => {
                        for (_, p) in problems {
                            let ok = near_touched(&p.key) || p.also.iter().any(|k| near_touched(k));
                            prop_assert!(ok, "{} is not a changed key ({touched:?}):\n{m}\n{text}", p.key);
                        }
                    }
                    other => prop_assert!(false, "unexpected error {other:?}"),
                }
            }
        }
    }
}
