//! The workbench: what a tuning session is made of, without any window. The settings the panel edits,
//! the scenario they were opened from, the undo history, the pinned runs and their numbering, and the
//! session that saves them all. The app (`app.rs`) owns one and adds what a window needs around it (the
//! preview worker, the status line, the tuner); tests drive it directly.
//!
//! Contract: every change of the settings that is not part of a drag is one undo step ([`History`]);
//! a pinned run keeps its name (P1, P2, …) for as long as it is pinned, and a new pin takes the next number
//! after the highest ever given in this session (a restored session's included).

use std::path::PathBuf;

use super::history::History;
use super::pinned::{PALETTE, Pinned};
use super::preview::Preview;
use super::session::{Session, SessionRun, number};
use crate::scenario::{Scenario, describe};

/// The settings, where they came from, their history and the runs pinned beside them.
pub struct Workbench {
    /// The scenario as opened: what "Reset to scenario" returns to.
    pub origin: Scenario,
    /// The file it was opened from (None: the paper's experiment).
    pub scenario_path: Option<PathBuf>,
    /// The settings the panel edits.
    pub settings: Scenario,
    /// The undo and redo steps of the settings.
    pub history: History,
    /// Runs pinned while tuning, in the order pinned.
    pub pinned: Vec<Pinned>,
    /// The highest pin number given so far.
    pinned_count: usize,
}

impl Workbench {
    /// A workbench whose settings are `scenario`, as opened from `path`.
    pub fn new(scenario: Scenario, path: Option<PathBuf>) -> Self {
        Self {
            origin: scenario.clone(),
            scenario_path: path,
            settings: scenario,
            history: History::default(),
            pinned: Vec::new(),
            pinned_count: 0,
        }
    }

    /// Makes `to` the settings as one undo step; false (and no step) when they are equal.
    pub fn replace(&mut self, to: Scenario) -> bool {
        if to == self.settings {
            return false;
        }
        self.history.changed(std::mem::replace(&mut self.settings, to), false);
        true
    }

    /// Opens `scenario` (from `path`): it becomes the origin and the settings, one undo step.
    pub fn open(&mut self, scenario: Scenario, path: Option<PathBuf>) {
        self.history.changed(self.settings.clone(), false);
        self.origin = scenario.clone();
        self.settings = scenario;
        self.scenario_path = path;
    }

    /// Makes the origin the settings again, one undo step; false when they already were.
    pub fn reset_to_origin(&mut self) -> bool {
        self.replace(self.origin.clone())
    }

    pub fn can_undo(&self) -> bool {
        self.history.can_undo()
    }

    pub fn can_redo(&self) -> bool {
        self.history.can_redo()
    }

    /// Goes back to the settings before the last change; what that changed, or None when there is none.
    pub fn undo(&mut self) -> Option<String> {
        let back = self.history.undo(&self.settings)?;
        Some(self.step_to(back))
    }

    /// Makes the last undone change again; what it changed, or None when there is none.
    pub fn redo(&mut self) -> Option<String> {
        let forward = self.history.redo(&self.settings)?;
        Some(self.step_to(forward))
    }

    fn step_to(&mut self, to: Scenario) -> String {
        let what = describe(&self.settings, &to).unwrap_or_else(|| "nothing".into());
        self.settings = to;
        what
    }

    /// Pins `preview` under the next name and colour; returns its name.
    pub fn pin(&mut self, preview: Preview) -> String {
        self.pinned_count += 1;
        let name = format!("P{}", self.pinned_count);
        let color = PALETTE[(self.pinned_count - 1) % PALETTE.len()];
        self.pinned.push(Pinned { name: name.clone(), preview, color });
        name
    }

    /// Forgets pinned run `i`, returning it.
    pub fn unpin(&mut self, i: usize) -> Option<Pinned> {
        (i < self.pinned.len()).then(|| self.pinned.remove(i))
    }

    /// Makes pinned run `i`'s settings the current ones (one undo step); its name, or None when there is
    /// no such run.
    pub fn restore_pinned(&mut self, i: usize) -> Option<String> {
        let p = self.pinned.get(i)?;
        let (name, settings) = (p.name.clone(), p.preview.scenario.clone());
        self.replace(settings);
        Some(name)
    }

    /// The session: the settings, the scenario they came from and every pinned run's settings.
    pub fn session(&self) -> Session {
        Session {
            settings: self.settings.clone(),
            origin: self.origin.clone(),
            scenario_path: self.scenario_path.clone(),
            pinned: self
                .pinned
                .iter()
                .map(|p| SessionRun { name: p.name.clone(), color: p.color, settings: p.preview.scenario.clone() })
                .collect(),
        }
    }

    /// Makes `session` the workbench's: `pinned` (its runs, flown again by the caller, in its order)
    /// replace the pinned runs, its origin and file become these, and its settings the current ones (one
    /// undo step). New pins number on from the session's highest.
    pub fn restore(&mut self, session: Session, pinned: Vec<Pinned>) {
        self.pinned = pinned;
        self.pinned_count = self.pinned.iter().filter_map(|p| number(&p.name)).max().unwrap_or(0);
        self.origin = session.origin;
        self.scenario_path = session.scenario_path;
        self.replace(session.settings);
    }
}
