//! `--set KEY=VALUE`: dotted keys into the scenario's TOML table, before it is deserialised and validated,
//! so an override meets exactly the checks a file does.
//!
//! VALUE is read as a TOML value (`1.4`, `[1, 1, 1]`, `true`, `"sat"`); a bare word that is no TOML value is
//! taken as a string (`controller.kind=smc`). A number given for a three-component key sets all three
//! components, as in a file (see `merge`), and `KEY[i]=VALUE` sets one component.

use super::{ScenarioError, merge};

/// Applies one `KEY=VALUE` assignment to `table`.
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), ScenarioError> {
    let fail = |message: String| ScenarioError::Override { assignment: assignment.to_string(), message };
    let (key, raw) =
        assignment.split_once('=').ok_or_else(|| fail("expected KEY=VALUE, e.g. vehicle.mass=1.4".into()))?;
    let key = key.trim();
    let (path, index) = split_index(key).map_err(fail)?;
    let segments: Vec<&str> = path.split('.').collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err(fail(format!("`{key}` is not a dotted key such as controller.position.k_s")));
    }
    let mut value = parse_value(raw.trim());
    let current = current_value(table, &segments);

    if let Some(i) = index {
        let Some(toml::Value::Array(mut items)) = current else {
            return Err(fail(format!("`{path}` is not a list, so `[{i}]` cannot select a component")));
        };
        if i >= items.len() {
            return Err(fail(format!("`{path}` has {} components; index {i} is out of range", items.len())));
        }
        items[i] = value;
        value = toml::Value::Array(items);
    } else {
        value = merge::shaped(value, merge::template_value(&segments));
    }

    let (last, parents) = segments.split_last().expect("at least one segment");
    let mut node = table;
    let mut walked = Vec::new();
    for segment in parents {
        walked.push(*segment);
        let entry = node.entry(segment.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        node = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(fail(format!("`{}` is a value, not a table", walked.join("."))));
            }
        };
    }
    node.insert(last.to_string(), value);
    Ok(())
}

/// Splits `name[3]` into (`name`, Some(3)).
fn split_index(key: &str) -> Result<(&str, Option<usize>), String> {
    match key.strip_suffix(']').and_then(|k| k.split_once('[')) {
        None => Ok((key, None)),
        Some((name, index)) => index
            .parse()
            .map(|i| (name, Some(i)))
            .map_err(|_| format!("`[{index}]` is not a component index such as [0]")),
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

/// The value at the dotted path `segments` of a scenario table, if there is one.
pub fn lookup<'a>(table: &'a toml::Table, segments: &[&str]) -> Option<&'a toml::Value> {
    let (last, parents) = segments.split_last()?;
    let mut node = table;
    for segment in parents {
        node = node.get(*segment)?.as_table()?;
    }
    node.get(*last)
}
