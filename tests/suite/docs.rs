//! The documentation as a reader meets it: the README a front page, the book's chapters all in its table of
//! contents, every relative link and anchor leading somewhere, and no citation of a file the repository
//! does not hold.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::common::{root, without_indices};

/// The Markdown files a reader opens: the README, CONTRIBUTING.md and the book's chapters.
fn pages() -> Vec<PathBuf> {
    let mut pages = vec![root().join("README.md"), root().join("CONTRIBUTING.md")];
    let mut chapters: Vec<PathBuf> = std::fs::read_dir(root().join("docs/src"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    chapters.sort();
    pages.extend(chapters);
    pages
}

/// A heading's anchor as GitHub and mdBook make it: lower case, spaces to hyphens, punctuation dropped.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == ' ' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The lines of `text` outside fenced code blocks.
fn prose(text: &str) -> Vec<&str> {
    let mut fenced = false;
    text.lines()
        .filter(|l| {
            if l.starts_with("```") {
                fenced = !fenced;
                return false;
            }
            !fenced
        })
        .collect()
}

fn anchors(page: &Path) -> BTreeSet<String> {
    let text = std::fs::read_to_string(page).unwrap();
    prose(&text).into_iter().filter_map(|l| l.strip_prefix('#')).map(|l| anchor(l.trim_start_matches('#'))).collect()
}

/// The relative links of a page: (target path, anchor).
fn links(text: &str) -> Vec<(String, Option<String>)> {
    let mut found = Vec::new();
    for line in prose(text) {
        let mut rest = line;
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let end = after.find(')').unwrap_or(after.len());
            let target = &after[..end];
            rest = &after[end..];
            if target.starts_with("http") || target.starts_with("mailto:") || target.contains(' ') {
                continue;
            }
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p.to_string(), Some(a.to_string())),
                None => (target.to_string(), None),
            };
            found.push((path, anchor));
        }
    }
    found
}

#[test]
fn every_relative_link_and_anchor_leads_somewhere() {
    let mut checked = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for (path, fragment) in links(&text) {
            let target = if path.is_empty() { page.clone() } else { page.parent().unwrap().join(&path) };
            assert!(target.exists(), "{}: the link {path} leads nowhere", page.display());
            if let Some(fragment) = fragment {
                assert!(
                    anchors(&target).contains(&fragment),
                    "{}: {path}#{fragment} is no heading of {}",
                    page.display(),
                    target.display()
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 40, "{checked} links checked");
}

#[test]
fn the_readme_is_a_front_page_and_the_book_lists_every_chapter() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(readme.lines().count() < 250, "the README is {} lines", readme.lines().count());
    let summary = std::fs::read_to_string(root().join("docs/src/SUMMARY.md")).unwrap();
    let listed: BTreeSet<String> = links(&summary).into_iter().map(|(p, _)| p).collect();
    for page in pages().iter().filter(|p| p.starts_with(root().join("docs/src"))) {
        let name = page.file_name().unwrap().to_string_lossy().into_owned();
        if name != "SUMMARY.md" {
            assert!(listed.contains(&name), "docs/src/{name} is not in SUMMARY.md");
        }
    }
}

/// The project's equations and decisions are its own pages; nothing cites working files it does not ship.
#[test]
fn nothing_cites_a_file_the_repository_does_not_hold() {
    let mut files = pages();
    for dir in ["src", "tests", "scenarios", "python/quadsim", "python/tests", "examples", "benches"] {
        let mut stack = vec![root().join(dir)];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    files.push(p);
                }
            }
        }
    }
    // Spelled in two halves, so that this file does not cite them itself.
    let cited = [format!("{}.md", "EQUATIONS"), format!("{}.md", "DESIGN")];
    for file in files {
        let Ok(text) = std::fs::read_to_string(&file) else { continue };
        for name in &cited {
            assert!(
                !text.contains(name.as_str()),
                "{} cites {name}, which the repository does not hold",
                file.display()
            );
        }
    }
}

/// The keys of the reference table (`docs/src/keys.md`): each row's first cell, `.kd` after
/// `controller.pid.position.kp` meaning `controller.pid.position.kd`, `table.*` the whole table; list
/// indices dropped.
fn documented_keys() -> BTreeSet<String> {
    let page = std::fs::read_to_string(root().join("docs/src/keys.md")).unwrap();
    let mut keys = BTreeSet::new();
    for line in prose(&page).into_iter().filter(|l| l.starts_with("| `")) {
        let first_cell = line.trim_start_matches('|').split(" | ").next().unwrap();
        let mut previous = String::new();
        for token in first_cell.split('`').skip(1).step_by(2) {
            let key = match token.strip_prefix('.') {
                Some(field) => format!("{}.{field}", previous.rsplit_once('.').map_or("", |(p, _)| p)),
                None => token.to_string(),
            };
            // `table.*` documents every key of the table (`controller.px4.*`, `disturbance.torque.*`).
            let key = key.strip_suffix(".*").map_or(key.clone(), str::to_string);
            keys.insert(without_indices(&key));
            previous = key;
        }
    }
    keys
}

/// The key reference is the scenario's keys: every key a scenario has is documented (itself, or the table
/// or list it belongs to), and every documented key is one a scenario has.
#[test]
fn the_key_reference_documents_every_key_and_only_keys() {
    let documented = documented_keys();
    let real: BTreeSet<String> = quadsim::scenario::keys().iter().map(|k| without_indices(k)).collect();
    let covered = |key: &str| {
        let mut prefix = key.to_string();
        loop {
            if documented.contains(&prefix) {
                return true;
            }
            match prefix.rsplit_once('.') {
                Some((p, _)) => prefix = p.to_string(),
                None => return false,
            }
        }
    };
    let undocumented: Vec<&String> = real.iter().filter(|k| !covered(k)).collect();
    assert!(undocumented.is_empty(), "keys missing from docs/src/keys.md: {undocumented:?}");
    let unknown: Vec<&String> =
        documented.iter().filter(|d| !real.iter().any(|k| k == *d || k.starts_with(&format!("{d}.")))).collect();
    assert!(unknown.is_empty(), "docs/src/keys.md documents what is no scenario key: {unknown:?}");
    assert!(documented.len() > 100, "{} keys documented", documented.len());
}

/// The rows of the key reference (`docs/src/keys.md`) that document a single key: the key and the row's
/// cells (key, unit, default, allowed, meaning).
fn single_key_rows() -> Vec<(String, Vec<String>)> {
    let page = std::fs::read_to_string(root().join("docs/src/keys.md")).unwrap();
    prose(&page)
        .into_iter()
        .filter(|l| l.starts_with("| `"))
        .filter_map(|line| {
            let cells: Vec<String> = line.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect();
            let keys: Vec<&str> = cells[0].split('`').skip(1).step_by(2).collect();
            let [key] = keys.as_slice() else { return None };
            Some((key.to_string(), cells.clone()))
        })
        .collect()
}

/// A documented default that is a number or a list of numbers (`60`, `1.2e-6`, `[0, 0, 0.5]`) as numbers.
fn numbers(cell: &str) -> Option<Vec<f64>> {
    let cell = cell.trim();
    let inner = cell.strip_prefix('[').and_then(|c| c.strip_suffix(']')).unwrap_or(cell);
    if inner.is_empty() {
        return None;
    }
    inner.split(',').map(|v| v.trim().parse::<f64>().ok()).collect()
}

/// Where the key reference states a default as plain numbers, they are the scenario's default: the table
/// is written by hand beside the code, and this keeps the two from drifting.
#[test]
fn the_key_references_numeric_defaults_are_the_defaults() {
    let defaults = quadsim::scenario::defaults();
    let (mut checked, mut wrong) = (0, Vec::new());
    for (key, cells) in single_key_rows() {
        let Some(documented) = cells.get(2).and_then(|c| numbers(c)) else { continue };
        let segments: Vec<&str> = key.split('.').collect();
        let Some(value) = quadsim::scenario::lookup(defaults, &segments) else { continue };
        let actual: Option<Vec<f64>> = match value {
            toml::Value::Array(items) => {
                items.iter().map(|v| v.as_float().or(v.as_integer().map(|i| i as f64))).collect()
            }
            v => v.as_float().or(v.as_integer().map(|i| i as f64)).map(|x| vec![x]),
        };
        let Some(actual) = actual else { continue };
        // A number given for a list sets every component (`k_s = 0.5`), and so may the docs.
        let same = if documented.len() == 1 {
            actual.iter().all(|a| (a - documented[0]).abs() <= 1e-12 * a.abs().max(1.0))
        } else {
            documented.len() == actual.len()
                && documented.iter().zip(&actual).all(|(d, a)| (a - d).abs() <= 1e-12 * a.abs().max(1.0))
        };
        if !same {
            wrong.push(format!("{key}: documented {documented:?}, default {actual:?}"));
        }
        checked += 1;
    }
    assert!(wrong.is_empty(), "docs/src/keys.md states defaults that are not the defaults: {wrong:#?}");
    assert!(checked > 40, "{checked} defaults checked");
}

/// An interval the reference states as a key's allowed values: `(0, 1000]`, `[−100, 100] each`.
#[derive(Debug)]
struct Interval {
    lo: f64,
    lo_closed: bool,
    hi: f64,
    hi_closed: bool,
    /// Nothing but the interval (and "each") is stated: no further condition between keys.
    alone: bool,
}

fn interval(cell: &str) -> Option<Interval> {
    let cell = cell.trim().replace('−', "-");
    let lo_closed = match cell.chars().next()? {
        '[' => true,
        '(' => false,
        _ => return None,
    };
    let close = cell.find([']', ')'])?;
    let (lo, hi) = cell[1..close].split_once(',')?;
    let rest = cell[close + 1..].trim();
    // Two intervals (`[−1e3, 1e3] m, [−60, 60] deg`) depend on another key; they are not probed here.
    if rest.contains(['[', '(']) {
        return None;
    }
    Some(Interval {
        lo: lo.trim().parse().ok()?,
        lo_closed,
        hi: hi.trim().parse().ok()?,
        hi_closed: cell[close..].starts_with(']'),
        alone: rest.is_empty() || rest == "each",
    })
}

/// Names the reference lists as a key's only values: `` `rotors`, `wrench` ``.
fn names(cell: &str) -> Option<Vec<&str>> {
    let parts: Vec<&str> = cell.trim().split(", ").collect();
    parts
        .iter()
        .all(|p| p.len() > 2 && p.starts_with('`') && p.ends_with('`') && !p[1..p.len() - 1].contains('`'))
        .then(|| parts.iter().map(|p| &p[1..p.len() - 1]).collect())
}

/// The reference's allowed values are the checks the scenario makes: for every key stated with an interval,
/// a value past each end is refused with an error naming the key, and a closed end stated alone is accepted;
/// for every key stated with a list of names, another name is refused by an error that lists exactly those
/// names (some need a companion key before they fly, so they are not set alone here). The table is
/// written by hand, and this keeps it from drifting from the checks beside the defaults.
#[test]
fn the_key_references_allowed_values_are_the_checks() {
    let defaults = quadsim::scenario::defaults();
    let base = quadsim::scenario::Scenario::paper();
    let (mut probed, mut wrong) = (0, Vec::new());
    for (key, cells) in single_key_rows() {
        let key = key.as_str();
        let Some(allowed) = cells.get(3).map(String::as_str) else { continue };
        let segments: Vec<&str> = key.split('.').collect();
        let Some(default) = quadsim::scenario::lookup(defaults, &segments) else { continue };
        // A list's first component stands for all ("each").
        let (target, scalar) = match default {
            toml::Value::Array(items) if !items.is_empty() => (format!("{key}[0]"), items[0].clone()),
            toml::Value::Array(_) => continue,
            v => (key.to_string(), v.clone()),
        };
        let mut probe = |value: toml::Value, accept: bool| {
            let shown = value.to_string();
            let outcome = quadsim::scenario::Setting::new(&target, value).and_then(|s| base.with_settings(&[s]));
            probed += 1;
            match (outcome, accept) {
                (Ok(_), false) => wrong.push(format!("{target} = {shown} is accepted; the reference allows {allowed}")),
                (Err(e), true) => {
                    wrong.push(format!("{target} = {shown} is refused ({e}); the reference allows {allowed}"))
                }
                (Err(e), false) if !e.to_string().contains(key) => {
                    wrong.push(format!("{target} = {shown} is refused without naming the key: {e}"))
                }
                (Err(e), false) => return Some(e.to_string()),
                _ => {}
            }
            None
        };
        if let Some(range) = interval(allowed) {
            let integer = scalar.is_integer();
            let value = |x: f64| if integer { toml::Value::Integer(x as i64) } else { toml::Value::Float(x) };
            let step = |x: f64| if integer { 1.0 } else { (x.abs() * 1e-6).max(1e-9) };
            let below = if range.lo_closed { range.lo - step(range.lo) } else { range.lo };
            let above = if range.hi_closed { range.hi + step(range.hi) } else { range.hi };
            probe(value(below), false);
            probe(value(above), false);
            if range.alone {
                if range.lo_closed {
                    probe(value(range.lo), true);
                }
                if range.hi_closed {
                    probe(value(range.hi), true);
                }
            }
        } else if let (Some(list), toml::Value::String(_)) = (names(allowed), &scalar) {
            let Some(message) = probe(toml::Value::String("no-such-name".into()), false) else { continue };
            let offered: BTreeSet<&str> = match message.split_once("expected one of ") {
                Some((_, rest)) => rest.split(" in `").next().unwrap().split('`').skip(1).step_by(2).collect(),
                None => list.iter().copied().filter(|name| message.contains(name)).collect(),
            };
            if offered != list.iter().copied().collect() {
                wrong.push(format!("{key}: the reference lists {list:?}, the check offers {offered:?} ({message})"));
            }
        }
    }
    assert!(wrong.is_empty(), "docs/src/keys.md states allowed values the checks do not: {wrong:#?}");
    assert!(probed > 80, "{probed} values probed");
}

/// The key reference's units are the checks' own: for every key a shipped scenario checks against a range
/// with a unit, the reference's unit cell is that unit.
#[test]
fn the_key_references_units_are_the_checks() {
    // The checks every shipped scenario is given: some keys are checked only where their section acts.
    let mut checks = Vec::new();
    for entry in std::fs::read_dir(root().join("scenarios")).unwrap() {
        let scenario = quadsim::scenario::Scenario::load(&entry.unwrap().path(), &[]).unwrap();
        checks.extend(quadsim::scenario::checks(&scenario));
    }
    let (mut compared, mut wrong) = (0, Vec::new());
    for (key, cells) in single_key_rows() {
        let Some(unit) = cells.get(1) else { continue };
        // A unit that depends on another key is stated as its alternatives (`m or deg`).
        let stated: Vec<&str> = unit.split(" or ").collect();
        for check in checks.iter().filter(|c| c.key == *key || c.key == format!("{key}[0]")) {
            if !check.unit.is_empty() && !stated.contains(&check.unit.as_str()) {
                wrong.push(format!("{key}: the reference says `{unit}`, the check `{}`", check.unit));
            }
            compared += usize::from(!check.unit.is_empty());
        }
    }
    assert!(wrong.is_empty(), "docs/src/keys.md's units are not the checks': {wrong:#?}");
    assert!(compared > 70, "{compared} units compared");
}
