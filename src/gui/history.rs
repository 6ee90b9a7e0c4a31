//! Undo and redo of the settings (Ctrl+Z, Ctrl+Shift+Z, and the top bar's buttons). Each change the
//! panel makes is one step back, except that a drag (the pointer held down) is one step however many
//! values it passed through; opening a scenario is a step too. A new change clears what could be redone.

use crate::scenario::Scenario;

/// How many steps back are kept.
const DEPTH: usize = 200;

/// The settings before each change, and those undone.
#[derive(Default)]
pub struct History {
    undo: Vec<Scenario>,
    redo: Vec<Scenario>,
    /// A drag is under way and has already left its step.
    in_gesture: bool,
}

impl History {
    /// The settings were `before` until a change; `dragging` while the pointer is held down.
    pub fn changed(&mut self, before: Scenario, dragging: bool) {
        if !(dragging && self.in_gesture) {
            self.undo.push(before);
            if self.undo.len() > DEPTH {
                self.undo.remove(0);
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
        let back = self.undo.pop()?;
        self.redo.push(current.clone());
        Some(back)
    }

    /// The settings undone last, from `current`, if any.
    pub fn redo(&mut self, current: &Scenario) -> Option<Scenario> {
        let forward = self.redo.pop()?;
        self.undo.push(current.clone());
        Some(forward)
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}
