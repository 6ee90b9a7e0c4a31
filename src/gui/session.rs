//! App sessions: the settings being edited, the scenario they started from (what *Reset to scenario*
//! returns to) and its file, and every pinned run's name, colour and settings, as one TOML file:
//!
//! ```toml
//! format = "quadsim session 1"
//! quadsim = "0.9.0"                              # the version that wrote it
//! scenario_path = "scenarios/pitch_step.toml"    # the file opened, if one was
//! [settings]        # the current settings: a scenario, every key explicit
//! [origin]          # the scenario as opened
//! [[pinned]]
//! name = "P1"
//! color = [255, 200, 80]
//! [pinned.settings] # that run's scenario
//! ```
//!
//! Each scenario table is read as a scenario file is (merged over the defaults, every value checked), so an
//! error names the file, the table and the key. A pinned run's trace is not stored: opening a session flies
//! each pinned run again from its settings. The app keeps its last session in eframe's storage (with the
//! window's layout) and restores it at the next start; *Save session* and *Open session* write and read
//! the same text as a file.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};

use crate::scenario::Scenario;

/// A session's `format` key.
pub const FORMAT: &str = "quadsim session 1";
/// The key of the last session in eframe's storage.
pub const STORAGE_KEY: &str = "quadsim.session";

/// One pinned run of a session.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionRun {
    pub name: String,
    pub color: [u8; 3],
    pub settings: Scenario,
}

/// An app session.
#[derive(Clone, Debug, PartialEq)]
pub struct Session {
    pub settings: Scenario,
    pub origin: Scenario,
    pub scenario_path: Option<PathBuf>,
    pub pinned: Vec<SessionRun>,
}

impl Session {
    /// The session as TOML text.
    pub fn to_toml(&self) -> String {
        use toml::Value;
        let mut table = toml::Table::new();
        table.insert("format".into(), FORMAT.into());
        table.insert("quadsim".into(), crate::VERSION.into());
        if let Some(path) = &self.scenario_path {
            table.insert("scenario_path".into(), path.display().to_string().into());
        }
        table.insert("settings".into(), Value::Table(self.settings.to_table()));
        table.insert("origin".into(), Value::Table(self.origin.to_table()));
        let pinned = self.pinned.iter().map(|p| {
            let mut run = toml::Table::new();
            run.insert("name".into(), p.name.clone().into());
            run.insert("color".into(), Value::Array(p.color.iter().map(|c| Value::Integer(i64::from(*c))).collect()));
            run.insert("settings".into(), Value::Table(p.settings.to_table()));
            Value::Table(run)
        });
        table.insert("pinned".into(), Value::Array(pinned.collect()));
        let text = toml::to_string(&table).expect("a session always serialises");
        format!("# quadsim app session: the current settings and every pinned run (quadsim gui, Open session)\n{text}")
    }

    /// Reads session text, named `source` in its errors.
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        let mut table: toml::Table = text.parse().with_context(|| format!("{source}: not TOML"))?;
        match table.get("format").and_then(toml::Value::as_str) {
            Some(FORMAT) => {}
            Some(other) => bail!("{source}: format = \"{other}\": this quadsim reads \"{FORMAT}\""),
            None => bail!("{source}: no `format = \"{FORMAT}\"`: not a quadsim session"),
        }
        unknown_keys(&table, &["format", "quadsim", "scenario_path", "settings", "origin", "pinned"], source, "")?;
        let scenario = |table: &mut toml::Table, key: &str, at: &str| -> Result<Scenario> {
            match table.remove(key) {
                Some(toml::Value::Table(t)) => Ok(Scenario::from_table(t, &format!("{source} [{at}]"))?),
                Some(_) => bail!("{source}: `{at}` must be a table (a scenario)"),
                None => bail!("{source}: `{at}` is missing"),
            }
        };
        let settings = scenario(&mut table, "settings", "settings")?;
        let origin = scenario(&mut table, "origin", "origin")?;
        let scenario_path = match table.get("scenario_path") {
            Some(toml::Value::String(p)) => Some(PathBuf::from(p)),
            Some(_) => bail!("{source}: `scenario_path` must be a string"),
            None => None,
        };
        let runs = match table.remove("pinned") {
            Some(toml::Value::Array(runs)) => runs,
            Some(_) => bail!("{source}: `pinned` must be a list of tables ([[pinned]])"),
            None => Vec::new(),
        };
        let mut pinned: Vec<SessionRun> = Vec::new();
        for (i, run) in runs.into_iter().enumerate() {
            let at = format!("pinned[{i}]");
            let toml::Value::Table(mut run) = run else { bail!("{source}: `{at}` must be a table") };
            unknown_keys(&run, &["name", "color", "settings"], source, &format!("{at}."))?;
            let name = match run.get("name").and_then(toml::Value::as_str) {
                Some(n) if is_name(n) => n.to_string(),
                Some(n) => bail!("{source}: {at}.name = \"{n}\": a name is P and a number from 1 to {MAX_NUMBER}"),
                None => bail!("{source}: {at}.name is missing"),
            };
            if pinned.iter().any(|p| p.name == name) {
                bail!("{source}: {at}.name = \"{name}\": another pinned run has this name");
            }
            let color = run
                .get("color")
                .and_then(toml::Value::as_array)
                .and_then(|c| {
                    let c: Option<Vec<u8>> =
                        c.iter().map(|v| v.as_integer().and_then(|v| u8::try_from(v).ok())).collect();
                    <[u8; 3]>::try_from(c?).ok()
                })
                .with_context(|| {
                    let value = run.get("color").map_or("missing".to_string(), ToString::to_string);
                    format!("{source}: {at}.color = {value}: three whole numbers in [0, 255] are needed")
                })?;
            let settings = scenario(&mut run, "settings", &format!("{at}.settings"))?;
            pinned.push(SessionRun { name, color, settings });
        }
        Ok(Self { settings, origin, scenario_path, pinned })
    }

    /// Reads a session file.
    pub fn load(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("{}: cannot read the session", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Writes the session to `path`, whole or not at all, never replacing what is not ours.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::support::output::Output::create("save session", path)?.commit_bytes(self.to_toml().as_bytes())?;
        Ok(())
    }
}

/// The largest number a pinned run's name may carry.
const MAX_NUMBER: usize = 1_000_000;

/// A pinned run's name: `P` and a whole number from 1 to [`MAX_NUMBER`].
pub fn is_name(name: &str) -> bool {
    number(name).is_some()
}

/// The number of pinned run `name` (`P12` → 12).
pub fn number(name: &str) -> Option<usize> {
    let digits = name.strip_prefix('P').filter(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))?;
    digits.parse().ok().filter(|n| (1..=MAX_NUMBER).contains(n))
}

/// A key of `table` not in `known`, as an error naming it (`prefix` is the table's path).
fn unknown_keys(table: &toml::Table, known: &[&str], source: &str, prefix: &str) -> Result<()> {
    match table.keys().find(|k| !known.contains(&k.as_str())) {
        Some(key) => bail!("{source}: `{prefix}{key}` is not a session key; known: {}", known.join(", ")),
        None => Ok(()),
    }
}
