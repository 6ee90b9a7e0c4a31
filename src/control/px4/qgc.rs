//! QGroundControl's parameter files (`.params`), both ways: the text QGC saves and loads, one parameter a
//! line, tab-separated — vehicle id, component id, name, value, MAVLink type (6 for an INT32, 9 for a
//! REAL32) — with `#` comment lines above. Reading takes the parameters `[controller.px4]` holds and lists
//! the others (a vehicle's file carries hundreds quadsim does not model); writing gives every one of them,
//! so that a tuning in quadsim loads into QGC, and a file written and read back keeps every value.

use super::params::{INTEGERS, Px4Params};

/// MAVLink's parameter types as QGC writes them.
const MAV_PARAM_TYPE_INT32: u32 = 6;
const MAV_PARAM_TYPE_REAL32: u32 = 9;

/// What a `.params` file gave: the parameters over `base`, and the names quadsim does not model.
#[derive(Clone, Debug, PartialEq)]
pub struct Imported {
    pub params: Px4Params,
    /// (line, name) of every parameter quadsim does not model, in the file's order.
    pub ignored: Vec<(usize, String)>,
    /// How many parameters were taken.
    pub taken: usize,
}

/// A line of a `.params` file that cannot be read, or a value outside PX4's range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {what}")]
pub struct ParamsError {
    pub file: String,
    pub line: usize,
    pub what: String,
}

/// Reads the text of a `.params` file named `file` over `base`.
pub fn read(text: &str, file: &str, base: &Px4Params) -> Result<Imported, ParamsError> {
    let mut params = *base;
    let (mut ignored, mut taken) = (Vec::new(), 0);
    for (index, raw) in text.lines().enumerate() {
        let line = index + 1;
        let fail = |what: String| ParamsError { file: file.to_string(), line, what };
        let content = raw.trim();
        if content.is_empty() || content.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = content.split('\t').map(str::trim).collect();
        let fields: Vec<&str> = if fields.len() == 5 { fields } else { content.split_whitespace().collect() };
        if fields.len() != 5 {
            return Err(fail(format!(
                "expected 5 tab-separated fields (vehicle id, component id, name, value, type), found {}: `{content}`",
                fields.len()
            )));
        }
        for (what, field) in [("vehicle id", fields[0]), ("component id", fields[1]), ("type", fields[4])] {
            if field.parse::<u32>().is_err() {
                return Err(fail(format!("the {what} `{field}` is not a whole number")));
            }
        }
        let name = fields[2];
        let value: f64 =
            fields[3].parse().map_err(|_| fail(format!("{name}: the value `{}` is not a number", fields[3])))?;
        let Some(&(_, _, range, unit)) = Px4Params::TABLE.iter().find(|(n, ..)| *n == name) else {
            ignored.push((line, name.to_string()));
            continue;
        };
        if !range.contains(value) {
            return Err(fail(format!("{name} = {value} is outside PX4's range {} {unit}", range.text())));
        }
        params.set(name, value);
        taken += 1;
    }
    Ok(Imported { params, ignored, taken })
}

/// The `.params` text of `params`, for the vehicle `vehicle_id` (QGC's system id, 1 for a single vehicle)
/// and its autopilot component 1, sorted by name as QGC sorts them.
pub fn write(params: &Px4Params, vehicle_id: u32, source: &str) -> String {
    let mut names: Vec<&str> = Px4Params::TABLE.iter().map(|(n, ..)| *n).collect();
    names.sort_unstable();
    let mut out = format!(
        "# Onboard parameters for Vehicle {vehicle_id}\n#\n# The PX4 multicopter control parameters of {source}, written by \
         quadsim\n#\n# Vehicle-Id Component-Id Name Value Type\n"
    );
    for name in names {
        let value = params.get(name).unwrap_or(f64::NAN);
        let (text, kind) = if INTEGERS.contains(&name) {
            (format!("{}", value.round() as i64), MAV_PARAM_TYPE_INT32)
        } else {
            // Shortest text that reads back to the same f64.
            (format!("{value:?}"), MAV_PARAM_TYPE_REAL32)
        };
        out += &format!("{vehicle_id}\t1\t{name}\t{text}\t{kind}\n");
    }
    out
}
