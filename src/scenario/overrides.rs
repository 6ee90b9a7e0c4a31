//! Settings (`--set KEY=VALUE`, a swept or drawn value): dotted keys written into the scenario's TOML
//! table, which is then deserialised and validated, so an edit meets exactly the checks a file does.
//!
//! VALUE is read as a TOML value (`1.4`, `[1, 1, 1]`, `true`, `"sat"`); a bare word that is no TOML value is
//! taken as a string (`controller.kind=smc`). A number given for a three-component key sets all three
//! components, as in a file (see `merge`), and `KEY[i]=VALUE` sets one component. An entry of a list of
//! tables is addressed by its index inside the key (`faults.rotors[0].effectiveness`,
//! `disturbance.force.gusts[1].value[2]`); the entry must exist (the file or an earlier edit makes it).

use super::{ScenarioError, merge};

/// One edit of a scenario — `KEY=VALUE` or `KEY[i]=VALUE` — parsed once where it enters (a `--set`, a
/// swept or drawn value, the GUI) and then applied through [`crate::Scenario::set`] and its kin, which meet
/// it with the file's own checks.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The dotted key, without the component index.
    key: String,
    index: Option<usize>,
    value: toml::Value,
    /// The edit as it was given, for messages.
    text: String,
}

impl Setting {
    /// Parses `KEY=VALUE`; VALUE as described in the module's documentation.
    pub fn parse(assignment: &str) -> Result<Self, ScenarioError> {
        let fail = |message: String| ScenarioError::Override { assignment: assignment.to_string(), message };
        let (key, raw) =
            assignment.split_once('=').ok_or_else(|| fail("expected KEY=VALUE, e.g. vehicle.mass=1.4".into()))?;
        let mut setting = Self::new(key.trim(), parse_value(raw.trim())).map_err(|e| match e {
            ScenarioError::Override { message, .. } => fail(message),
            other => other,
        })?;
        setting.text = assignment.to_string();
        Ok(setting)
    }

    /// The edit `key = value`; `key` may end in a component index (`vehicle.inertia[2]`).
    pub fn new(key: &str, value: impl Into<toml::Value>) -> Result<Self, ScenarioError> {
        let value = value.into();
        let text = format!("{key}={value}");
        let fail = |message: String| ScenarioError::Override { assignment: text.clone(), message };
        let (path, index) = split_index(key).map_err(fail)?;
        if index.is_some() && path.ends_with(']') {
            return Err(fail(format!("`{key}` has two indices at its end: a key takes one component index")));
        }
        for segment in path.split('.') {
            if split_index(segment).map_err(fail)?.0.is_empty() {
                return Err(fail(format!("`{key}` is not a dotted key such as controller.position.k_s")));
            }
        }
        Ok(Self { key: path.to_string(), index, value, text })
    }

    /// The edit as it was given.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Writes the value into a scenario table.
    /// The dotted key it sets (without a component index).
    pub(super) fn key(&self) -> &str {
        &self.key
    }

    pub(super) fn apply(&self, table: &mut toml::Table) -> Result<(), ScenarioError> {
        let fail = |message: String| ScenarioError::Override { assignment: self.text.clone(), message };
        let segments: Vec<&str> = self.key.split('.').collect();
        let path = &self.key;
        let value = match self.index {
            Some(i) => {
                let Some(toml::Value::Array(mut items)) = current_value(table, &segments) else {
                    return Err(fail(format!("`{path}` is not a list, so `[{i}]` cannot select a component")));
                };
                if i >= items.len() {
                    return Err(fail(format!("`{path}` has {} components; index {i} is out of range", items.len())));
                }
                items[i] = self.value.clone();
                toml::Value::Array(items)
            }
            None => merge::shaped(self.value.clone(), merge::template_value(&segments)),
        };
        let (last, parents) = segments.split_last().expect("at least one segment");
        let mut node = table;
        let mut walked = Vec::new();
        for segment in parents {
            let (name, entry) = split_index(segment).map_err(fail)?;
            let here = if walked.is_empty() { name.to_string() } else { format!("{}.{name}", walked.join(".")) };
            walked.push(*segment);
            let value = node.entry(name.to_string()).or_insert_with(|| match entry {
                Some(_) => toml::Value::Array(Vec::new()),
                None => toml::Value::Table(toml::Table::new()),
            });
            node = match (value, entry) {
                (toml::Value::Table(t), None) => t,
                (toml::Value::Array(items), Some(i)) if items.iter().all(toml::Value::is_table) => {
                    let n = items.len();
                    let plural = if n == 1 { "entry" } else { "entries" };
                    match items.get_mut(i) {
                        Some(toml::Value::Table(t)) => t,
                        _ => {
                            return Err(fail(format!(
                                "`{here}` has {n} {plural}, so [{i}] is out of range (add entries in the file, or \
                                 set the whole list)"
                            )));
                        }
                    }
                }
                (_, Some(i)) => {
                    return Err(fail(format!("`{here}` is not a list of tables, so [{i}] selects nothing")));
                }
                _ => return Err(fail(format!("`{here}` is a value, not a table"))),
            };
        }
        node.insert(last.to_string(), value);
        Ok(())
    }

    /// True when this edit gave the value of `key`, of a table holding it, or of a key inside it.
    pub(super) fn covers(&self, key: &str) -> bool {
        let within = |inner: &str, outer: &str| {
            inner == outer
                || inner.strip_prefix(outer).is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
        };
        within(key, &self.key) || within(&self.key, key)
    }
}

impl std::str::FromStr for Setting {
    type Err = ScenarioError;

    fn from_str(assignment: &str) -> Result<Self, Self::Err> {
        Self::parse(assignment)
    }
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// Splits `name[3]` into (`name`, Some(3)); only the last index (`gusts[0].value[1]` → `gusts[0].value`, 1).
pub fn split_index(key: &str) -> Result<(&str, Option<usize>), String> {
    match key.strip_suffix(']').and_then(|k| k.rsplit_once('[')) {
        None => Ok((key, None)),
        Some((name, index)) => index.parse().map(|i| (name, Some(i))).map_err(|_| {
            format!("`[{index}]` is not an index such as [0] (entries and components are numbered from 0)")
        }),
    }
}

/// VALUE as `--set` reads it: a TOML value, or else the text as a string.
pub fn parse_value(raw: &str) -> toml::Value {
    format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

/// What `segments` holds now in a scenario table: its own value, else the value an optional key falls back
/// to (the controller's model: the vehicle's; a loop's switching or boundary layer: the shorthand's), else
/// the template's.
pub fn current_value(table: &toml::Table, segments: &[&str]) -> Option<toml::Value> {
    let fallback: Option<Vec<&str>> = match segments {
        ["model", rest @ ..] => Some([&["vehicle"], rest].concat()),
        ["controller", "position" | "attitude", field @ ("switching" | "boundary_layer")] => {
            Some(vec!["controller", field])
        }
        _ => None,
    };
    lookup(table, segments)
        .or_else(|| fallback.and_then(|f| lookup(table, &f)))
        .or_else(|| merge::template_value(segments))
        .cloned()
}

/// The value at the dotted path `segments` of a scenario table (a segment `name[i]` is entry i of the list
/// `name`), if there is one.
pub fn lookup<'a>(table: &'a toml::Table, segments: &[&str]) -> Option<&'a toml::Value> {
    let (last, parents) = segments.split_last()?;
    let mut node = table;
    for segment in parents {
        node = member(node, segment)?.as_table()?;
    }
    member(node, last)
}

/// The value a segment (`name` or `name[i]`) names in `table`.
fn member<'a>(table: &'a toml::Table, segment: &str) -> Option<&'a toml::Value> {
    match split_index(segment).ok()? {
        (name, None) => table.get(name),
        (name, Some(i)) => table.get(name)?.as_array()?.get(i),
    }
}
