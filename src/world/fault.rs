//! Scheduled faults (`[faults]`): rotors that lose effectiveness during a run.
//!
//! A rotor fault sets rotor i's effectiveness η_i ∈ [0, 1] from time `start` on: its thrust becomes
//! η_i b_i ωi² and its reaction torque η_i d_i ωi² (a damaged or partly blocked propeller; η = 0 is a
//! stopped rotor). The controller's model does not know of a fault unless the fault says `known = true`,
//! in which case its mixer allocates with the same η (which needs η > 0: a mixer cannot invert with a
//! stopped rotor).

use crate::support::check::{Checker, Limit, Range};
use serde::{Deserialize, Serialize};

/// One scheduled loss of rotor effectiveness (`[[faults.rotors]]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorFault {
    /// Which rotor, 1 to 4 (the frame's numbering).
    pub rotor: u32,
    /// When the fault happens (s).
    pub start: f64,
    /// The rotor's effectiveness η from then on: 1 healthy, 0 stopped.
    pub effectiveness: f64,
    /// Whether the controller's model learns of the fault (an ideal fault detection and isolation).
    pub known: bool,
}

impl Default for RotorFault {
    fn default() -> Self {
        Self { rotor: 1, start: 0.0, effectiveness: 1.0, known: false }
    }
}

/// Every scheduled fault (`[faults]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultsSection {
    /// Rotor faults, in any order.
    pub rotors: Vec<RotorFault>,
}

impl FaultsSection {
    pub const ROTOR: Limit = Limit::new(Range::closed(1.0, 4.0), "");
    pub const START: Limit = Limit::new(Range::closed(0.0, 1e7), "s");
    pub const EFFECTIVENESS: Limit = Limit::new(Range::closed(0.0, 1.0), "");

    /// The ranges of `faults.rotors[i].*`, and a known fault the controller's mixer could not allocate.
    pub fn check(&self, c: &mut Checker, key: &str) {
        for (i, f) in self.rotors.iter().enumerate() {
            let k = format!("{key}.rotors[{i}]");
            c.limit(&format!("{k}.rotor"), f64::from(f.rotor), Self::ROTOR);
            c.limit(&format!("{k}.start"), f.start, Self::START);
            c.limit(&format!("{k}.effectiveness"), f.effectiveness, Self::EFFECTIVENESS);
            if f.known && f.effectiveness == 0.0 {
                c.fail(
                    &format!("{k}.known"),
                    format!(
                        "{k}.known = true with effectiveness = 0: the controller's mixer cannot allocate with a \
                         stopped rotor it knows of; leave the fault unknown or give an effectiveness in (0, 1]"
                    ),
                );
            }
        }
    }
}

/// Rotor effectiveness as the plant has it and as the controller's model believes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Effectiveness {
    pub plant: [f64; 4],
    pub model: [f64; 4],
}

impl Default for Effectiveness {
    fn default() -> Self {
        Self { plant: [1.0; 4], model: [1.0; 4] }
    }
}

/// The faults of a run in time order, handed out as they fall due.
#[derive(Clone, Debug, Default)]
pub struct FaultSchedule {
    pending: Vec<RotorFault>,
    next: usize,
    now: Effectiveness,
}

impl FaultSchedule {
    /// The schedule of `section` (faults at one time apply in the file's order).
    pub fn new(section: &FaultsSection) -> Self {
        let mut pending = section.rotors.clone();
        pending.sort_by(|a, b| a.start.total_cmp(&b.start));
        Self { pending, next: 0, now: Effectiveness::default() }
    }

    /// Effectiveness now.
    pub fn effectiveness(&self) -> Effectiveness {
        self.now
    }

    /// Applies every fault due by time `t`; true when one was (almost never).
    pub fn due(&mut self, t: f64) -> bool {
        let first = self.next;
        while self.next < self.pending.len() && self.pending[self.next].start <= t {
            let f = self.pending[self.next];
            self.apply(&f);
            self.next += 1;
        }
        self.next > first
    }

    /// Applies `fault` now (a fault injected live, whatever its `start`).
    pub fn apply(&mut self, fault: &RotorFault) {
        let i = (fault.rotor.clamp(1, 4) - 1) as usize;
        self.now.plant[i] = fault.effectiveness;
        if fault.known {
            self.now.model[i] = fault.effectiveness;
        }
    }
}
