//! How a scenario file and `--set` meet the defaults. One rule for both:
//! - every table merges key by key over the paper's defaults, so a file that gives one key of a table
//!   keeps the other keys' defaults (`[disturbance.force]` with only `constant` keeps the paper's
//!   sinusoids); a list of tables (`[[disturbance.force.gusts]]`) replaces the default list, and each of
//!   its entries has its own defaults;
//! - a number given for a key whose value is a list of numbers sets every component (`k_s = 1.0`).
//!
//! What a key's value looks like is read from a template: the default scenario with one entry in every
//! list of tables, every optional key present, and the controller's model spelled out as the vehicle.

use std::sync::OnceLock;

use toml::{Table, Value};

use serde::Deserialize;

use super::Scenario;
use crate::world::disturbance::{Gust, Sinusoid};

/// The default scenario as a table, every non-optional key explicit.
pub fn defaults() -> &'static Table {
    static DEFAULTS: OnceLock<Table> = OnceLock::new();
    DEFAULTS.get_or_init(|| Scenario::default().to_table())
}

/// The shape of every key: [`defaults`] with the optional keys and one entry in each list of tables.
fn template() -> &'static Table {
    static TEMPLATE: OnceLock<Table> = OnceLock::new();
    TEMPLATE.get_or_init(|| {
        let mut s = Scenario::default();
        s.model = s.vehicle.params.into();
        s.sim.control_dt = Some(s.sim.dt);
        s.vehicle.rotors.time_constant_down = Some(0.0);
        s.vehicle.rotors.thrust_curve = Some([0.0; 3]);
        s.vehicle.params.rotor_layout = crate::model::frame::RotorList::new(&[Default::default()]);
        s.vehicle.preset = Some(super::preset::Preset::Paper);
        for d in [&mut s.disturbance.force, &mut s.disturbance.torque] {
            d.sinusoids.push(Sinusoid::default());
            d.gusts.push(Gust { duration: 1.0, ..Gust::default() });
        }
        s.faults.rotors.push(crate::world::fault::RotorFault::default());
        s.wind.gusts.push(Gust { duration: 1.0, ..Gust::default() });
        let turbulence = &mut s.wind.turbulence;
        turbulence.airspeed = Some(1.0);
        turbulence.intensity = Some(turbulence.intensities());
        turbulence.scale_length = Some(turbulence.scale_lengths());
        for imu in [&mut s.sensors.gyro, &mut s.sensors.accel] {
            imu.rate = Some(1000.0);
            imu.range = Some(1.0);
        }
        for fix in [&mut s.sensors.position, &mut s.sensors.velocity] {
            fix.rate = Some(100.0);
            fix.outages.push([1.0, 1.0]);
        }
        s.sensors.heading.rate = Some(10.0);
        s.estimator.position.fix_noise = Some(glam::DVec3::ONE);
        s.estimator.position.velocity_noise = Some(glam::DVec3::ONE);
        s.controller.plugin = Some(crate::control::plugins::PluginName::TEMPLATE);
        for gains in [&mut s.controller.position, &mut s.controller.attitude] {
            gains.omega0 = Some(1.0);
            gains.switching = Some(s.controller.switching);
            gains.boundary_layer = Some(s.controller.boundary_layer);
        }
        s.to_table()
    })
}

/// The template's value at `segments` (list entries, `name[i]` or `name`, are looked up in the list's
/// first entry).
pub fn template_value(segments: &[&str]) -> Option<&'static Value> {
    let mut node = template().get(entry_name(segments.first()?))?;
    for segment in &segments[1..] {
        let key = entry_name(segment);
        node = match node {
            Value::Table(t) => t.get(key)?,
            Value::Array(items) => items.first()?.as_table()?.get(key)?,
            _ => return None,
        };
    }
    Some(node)
}

/// A segment's name without its entry index (`rotors[0]` → `rotors`).
fn entry_name(segment: &str) -> &str {
    super::split_index(segment).map_or(segment, |(name, _)| name)
}

/// The default scenario with `file` merged over it, and beneath the file the vehicle preset it names.
pub fn over_defaults(file: Table, preset: Option<super::preset::Preset>) -> Table {
    let mut table = defaults().clone();
    if let Some(preset) = preset {
        super::preset::apply(&mut table, preset);
    }
    merge(&mut table, file, Some(template()));
    table
}

/// Merges `over` into the `[vehicle]` table `vehicle` key by key, shaped as the template's.
pub fn merge_vehicle(vehicle: &mut Table, over: Table) {
    merge(vehicle, over, template().get("vehicle").and_then(Value::as_table));
}

/// Merges `over` into `base` key by key; `shape` is the template of this level.
fn merge(base: &mut Table, over: Table, shape: Option<&Table>) {
    for (key, value) in over {
        let key_shape = shape.and_then(|s| s.get(&key));
        match (base.get_mut(&key), value) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o, key_shape.and_then(Value::as_table)),
            (_, value) => {
                base.insert(key, shaped(value, key_shape));
            }
        }
    }
}

/// `value` as the key whose template is `shape` takes it: a number for a list of numbers becomes that
/// many copies; tables and lists of tables are shaped entry by entry.
pub fn shaped(value: Value, shape: Option<&Value>) -> Value {
    match (value, shape) {
        (v @ (Value::Float(_) | Value::Integer(_)), Some(Value::Array(items)))
            if !items.is_empty() && items.iter().all(is_number) =>
        {
            Value::Array(vec![v; items.len()])
        }
        (Value::Table(t), Some(Value::Table(s))) => Value::Table(
            t.into_iter()
                .map(|(k, v)| {
                    let child = s.get(&k);
                    (k, shaped(v, child))
                })
                .collect(),
        ),
        (Value::Array(items), Some(Value::Array(s))) if items.iter().all(Value::is_table) => {
            let entry = s.first();
            Value::Array(items.into_iter().map(|v| shaped(v, entry)).collect())
        }
        (v, _) => v,
    }
}

fn is_number(v: &Value) -> bool {
    matches!(v, Value::Float(_) | Value::Integer(_))
}

/// Keys that scenarios once had, and what took their place.
const RETIRED: &[(&str, &str)] = &[(
    "vehicle.rotors.limits",
    "the rotors are always held to [vehicle.rotors.min_speed, vehicle.rotors.max_speed] now; delete the key \
     (`true`), or write vehicle.actuation = \"wrench\" for the paper's idealisation of thrust and torques applied \
     as commanded (`false`)",
)];

/// A key of a scenario table that no scenario has: the dotted path of the table holding it (empty at the
/// top level; a list entry with its index, `disturbance.force.gusts[0]`), its name, and the names that
/// table allows.
#[derive(Clone, Debug, PartialEq)]
pub struct UnknownKey {
    pub table: String,
    pub field: String,
    pub expected: Vec<String>,
}

impl UnknownKey {
    /// The whole dotted key.
    pub fn key(&self) -> String {
        if self.table.is_empty() { self.field.clone() } else { format!("{}.{}", self.table, self.field) }
    }

    /// What is wrong, what the table allows and the nearest real key; for a key that was retired, what
    /// replaced it.
    pub fn message(&self) -> String {
        if let Some((_, replaced)) = RETIRED.iter().find(|(key, _)| *key == self.key()) {
            return format!("`{}` is no longer a key: {replaced}", self.key());
        }
        let expected: Vec<String> = self.expected.iter().map(|k| format!("`{k}`")).collect();
        let mut message = format!("unknown field `{}`, expected one of {}", self.field, expected.join(", "));
        if !self.table.is_empty() {
            // A list entry's table is named as the list.
            let list = self.table.strip_suffix(']').and_then(|t| t.rsplit_once('[')).map(|(t, _)| t);
            message = format!("{message} in `{}`", list.unwrap_or(&self.table));
        }
        if let Some(near) = suggest(&self.key()) {
            message = format!("{message}; did you mean `{near}`?");
        }
        message
    }
}

/// The first key of `table` (a scenario merged over the defaults) that the template does not have; lists of
/// tables are checked entry by entry. This, not serde, is what rejects unknown keys, so that a section may
/// embed another struct (`[vehicle]` holds `VehicleParams`'s keys beside its own).
pub fn unknown_key(table: &Table) -> Option<UnknownKey> {
    fn walk(path: &str, table: &Table, shape: &Table) -> Option<UnknownKey> {
        for (key, value) in table {
            let child = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
            let Some(key_shape) = shape.get(key) else {
                return Some(UnknownKey {
                    table: path.to_string(),
                    field: key.clone(),
                    expected: shape.keys().cloned().collect(),
                });
            };
            let found = match (value, key_shape) {
                (Value::Table(t), Value::Table(s)) => walk(&child, t, s),
                (Value::Array(items), Value::Array(s)) => match s.first() {
                    Some(Value::Table(entry)) => items
                        .iter()
                        .enumerate()
                        .filter_map(|(i, v)| Some((i, v.as_table()?)))
                        .find_map(|(i, t)| walk(&format!("{child}[{i}]"), t, entry)),
                    _ => None,
                },
                _ => None,
            };
            if found.is_some() {
                return found;
            }
        }
        None
    }
    walk("", table, template())
}

/// When a value of the table at `path` (a dotted path into `table`) does not deserialise, the key of that
/// table that is to blame: the first whose value alone, over the defaults, does not deserialise either.
/// None when `path` is no table of `table` or no single key is to blame.
pub fn culprit(table: &Table, path: &str) -> Option<String> {
    let segments: Vec<&str> = path.split('.').collect();
    let section = super::lookup(table, &segments)?.as_table()?;
    section.keys().find_map(|key| {
        let mut trial = defaults().clone();
        let mut node = &mut trial;
        for segment in &segments {
            node = node.get_mut(*segment)?.as_table_mut()?;
        }
        node.insert(key.clone(), section[key].clone());
        let fails = Scenario::deserialize(Value::Table(trial)).is_err();
        fails.then(|| format!("{path}.{key}"))
    })
}

/// Every dotted key a scenario has (lists of tables as `KEY[i].FIELD`).
pub fn keys() -> &'static [String] {
    static KEYS: OnceLock<Vec<String>> = OnceLock::new();
    KEYS.get_or_init(|| {
        fn walk(prefix: &str, table: &Table, out: &mut Vec<String>) {
            for (k, v) in table {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                match v {
                    Value::Table(t) => walk(&key, t, out),
                    Value::Array(items) if items.first().is_some_and(Value::is_table) => {
                        walk(&format!("{key}[i]"), items[0].as_table().expect("a table"), out);
                    }
                    _ => out.push(key),
                }
            }
        }
        let mut out = Vec::new();
        walk("", template(), &mut out);
        out
    })
}

/// The scenario key nearest to `key` by edit distance, when one is near enough to be a typo of it. The
/// indices of list entries in `key` (`faults.rotors[0].…`) are kept in the suggestion.
pub fn suggest(key: &str) -> Option<String> {
    // Entry indices are compared as the key list writes them, `[i]`, and put back afterwards; a component
    // index on the last segment stays as it is.
    let segments: Vec<&str> = key.split('.').collect();
    let (last, parents) = segments.split_last()?;
    let mut indices = Vec::new();
    let mut generic: Vec<String> = parents
        .iter()
        .map(|s| match super::split_index(s) {
            Ok((name, Some(i))) => {
                indices.push(i);
                format!("{name}[i]")
            }
            _ => s.to_string(),
        })
        .collect();
    generic.push(last.to_string());
    let near = nearest(&generic.join("."))?;
    Some(indices.iter().fold(near.to_string(), |s, i| s.replacen("[i]", &format!("[{i}]"), 1)))
}

/// The key of [`keys`] nearest to `key`, when near enough and not `key` itself.
fn nearest(key: &str) -> Option<&'static str> {
    // Among equally near keys, one that holds every letter of the typo in order (`ks` → `k_s`, not `k`).
    let subsequence = |k: &str| {
        let mut letters = k.chars();
        key.chars().all(|c| letters.any(|l| l == c))
    };
    let (best, distance, _) =
        keys().iter().map(|k| (k, edit_distance(key, k), !subsequence(k))).min_by_key(|(_, d, s)| (*d, *s))?;
    (distance > 0 && distance <= (key.chars().count() / 4).max(2)).then_some(best.as_str())
}

/// Levenshtein distance between `a` and `b`, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (row[j + 1] + 1).min(row[j] + 1).min(diagonal + usize::from(ca != *cb));
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}
