//! Undo and redo of the settings (Ctrl+Z, Ctrl+Shift+Z, and the top bar's buttons). Each change the
//! panel makes is one step back, except that a gesture is one step however many values it passed
//! through: a drag (the pointer held down) or a number being typed (its field focused); opening a scenario
//! and restoring a pinned run are steps too. A new change clears what could be redone.

use crate::scenario::Scenario;

/// How many steps back are kept.
const DEPTH: usize = 200;

/// The settings before each change, and those undone.
#[derive(Default)]
pub struct History {
    undo: std::collections::VecDeque<Scenario>,
    redo: Vec<Scenario>,
    /// A drag is under way and has already left its step.
    in_gesture: bool,
}

impl History {
    /// The settings were `before` until a change; `dragging` while the pointer is held down.
    pub fn changed(&mut self, before: Scenario, dragging: bool) {
        if !(dragging && self.in_gesture) {
            self.undo.push_back(before);
            if self.undo.len() > DEPTH {
                self.undo.pop_front();
            }
            self.redo.clear();
        }
        self.in_gesture = dragging;
    }

    /// The pointer is up: the next change is a step of its own.
    pub fn released(&mut self) {
        self.in_gesture = false;
    }

    /// The settings to go back to from `current`, if any.
    pub fn undo(&mut self, current: &Scenario) -> Option<Scenario> {
        let back = self.undo.pop_back()?;
        self.redo.push(current.clone());
        self.in_gesture = false; // what follows is a step of its own, even mid-drag
        Some(back)
    }

    /// The settings undone last, from `current`, if any.
    pub fn redo(&mut self, current: &Scenario) -> Option<Scenario> {
        let forward = self.redo.pop()?;
        self.undo.push_back(current.clone());
        self.in_gesture = false;
        Some(forward)
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}
