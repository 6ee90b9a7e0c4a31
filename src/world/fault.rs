//! Scheduled faults (`[faults]`): rotors that lose effectiveness during a run.
//!
//! A rotor fault sets rotor i's effectiveness η_i ∈ [0, 1] from time `start` on: its thrust becomes
//! η_i b_i ωi² and its reaction torque η_i d_i ωi² (a damaged or partly blocked propeller; η = 0 is a
//! stopped rotor). The controller's model does not know of a fault unless the fault says `known = true`,
//! in which case its mixer allocates with the same η: with a stopped rotor that needs the others to make
//! the thrust and all three torques still (a hexacopter's do; a quadrotor's three cannot).

use crate::model::{MAX_ROTORS, Mixer, PerRotor, VehicleParams};
use crate::support::check::{Checker, Limit, Range};
use serde::{Deserialize, Serialize};

/// One scheduled loss of rotor effectiveness (`[[faults.rotors]]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorFault {
    /// Which rotor, 1 to the vehicle's rotor count (the frame's numbering).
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
    pub const START: Limit = Limit::new(Range::closed(0.0, 1e7), "s");
    pub const EFFECTIVENESS: Limit = Limit::new(Range::closed(0.0, 1.0), "");

    /// The ranges of `faults.rotors[i].*` (the rotor among the controller's model `params`, whose rotors
    /// are the vehicle's), and a known fault the controller's allocation could not allocate around. A
    /// layout that cannot allocate at all is its own problem, not the faults'.
    pub fn check(&self, c: &mut Checker, key: &str, params: &VehicleParams) {
        let count = params.rotor_count();
        let layout_allocates = Mixer::new(params).allocates();
        let rotor = Limit::new(Range::closed(1.0, count as f64), "");
        let mut known = [1.0; MAX_ROTORS];
        for (i, f) in self.rotors.iter().enumerate() {
            let k = format!("{key}.rotors[{i}]");
            c.limit(&format!("{k}.rotor"), f64::from(f.rotor), rotor);
            c.limit(&format!("{k}.start"), f.start, Self::START);
            c.limit(&format!("{k}.effectiveness"), f.effectiveness, Self::EFFECTIVENESS);
            let r = f.rotor as usize;
            if f.known && layout_allocates && (1..=count).contains(&r) {
                known[r - 1] = f.effectiveness;
                if !Mixer::with_rotors(params, known, known).allocates() {
                    c.fail(
                        &format!("{k}.known"),
                        format!(
                            "{k}.known = true with effectiveness = {}: the controller's allocation cannot make the \
                             thrust and all three torques with the rotors left (a {count}-rotor vehicle); leave the \
                             fault unknown or give an effectiveness in (0, 1]",
                            f.effectiveness
                        ),
                    );
                }
            }
        }
    }
}

/// Rotor effectiveness as the plant has it and as the controller's model believes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Effectiveness {
    pub plant: PerRotor,
    pub model: PerRotor,
}

impl Default for Effectiveness {
    fn default() -> Self {
        Self { plant: [1.0; MAX_ROTORS], model: [1.0; MAX_ROTORS] }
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
        let i = (fault.rotor.clamp(1, MAX_ROTORS as u32) - 1) as usize;
        self.now.plant[i] = fault.effectiveness;
        if fault.known {
            self.now.model[i] = fault.effectiveness;
        }
    }
}
