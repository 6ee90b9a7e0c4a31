//! Where a step's time goes: the phases of [`crate::sim::Simulation::step`] and a clock that charges the
//! time between two marks to a phase, for `quadsim bench`'s breakdown.
//!
//! The loop is generic over [`PhaseClock`]; the unit clock `()` does nothing and compiles away, so an
//! ordinary run pays nothing for the probe. [`PhaseTimes`] reads the CPU's time-stamp counter (x86-64; a
//! monotonic clock elsewhere) and converts ticks to nanoseconds against the wall clock over the whole
//! measurement. Its own cost per mark (17–24 ns measured in this project's virtual machine, where the
//! counter may be trapped) is measured and taken off each phase, so the reader can tell the probe from
//! the work.

use std::time::Instant;

/// The phases of one integration step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The reference at t_k, scheduled faults, the divergence and crash checks.
    Begin,
    /// Disturbances and wind at the stage times; sensors and estimator.
    Sense,
    /// The measurement, the controller's command and the observers' update.
    Control,
    /// The mixer: rotor speeds, saturation, what reaches the plant.
    Actuate,
    /// RK4: the four derivatives, the state update, the Euler view.
    Integrate,
    /// The step's record, the metrics and the caller's sink.
    Account,
}

impl Phase {
    pub const ALL: [Phase; 6] =
        [Phase::Begin, Phase::Sense, Phase::Control, Phase::Actuate, Phase::Integrate, Phase::Account];

    /// Its name in the benchmark's table.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Begin => "reference & checks",
            Phase::Sense => "sense",
            Phase::Control => "control",
            Phase::Actuate => "actuate",
            Phase::Integrate => "integrate",
            Phase::Account => "account",
        }
    }
}

/// Charges the time since its last mark to a phase.
pub trait PhaseClock {
    /// The time since the last mark was spent in `phase`.
    fn mark(&mut self, phase: Phase);
}

/// No clock: an ordinary run.
impl PhaseClock for () {
    #[inline(always)]
    fn mark(&mut self, _phase: Phase) {}
}

#[inline(always)]
fn ticks(origin: Instant) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        let _ = origin;
        // SAFETY: RDTSC exists on every x86-64 processor and has no preconditions.
        unsafe { core::arch::x86_64::_rdtsc() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        origin.elapsed().as_nanos() as u64
    }
}

/// Ticks per phase since the clock started.
#[derive(Clone, Debug)]
pub struct PhaseTimes {
    origin: Instant,
    start_ticks: u64,
    last: u64,
    ticks: [u64; 6],
    marks: [u64; 6],
}

impl Default for PhaseTimes {
    fn default() -> Self {
        Self::new()
    }
}

impl PhaseTimes {
    /// A clock starting now.
    pub fn new() -> Self {
        let origin = Instant::now();
        let now = ticks(origin);
        Self { origin, start_ticks: now, last: now, ticks: [0; 6], marks: [0; 6] }
    }

    /// Restarts the last mark now (after work that is not to be charged).
    pub fn restart(&mut self) {
        self.last = ticks(self.origin);
    }

    /// Nanoseconds per tick, from the wall clock since the start (at least 10 ms of it for a sound figure).
    fn ns_per_tick(&self) -> f64 {
        let elapsed = self.origin.elapsed().as_secs_f64() * 1e9;
        let spent = ticks(self.origin).wrapping_sub(self.start_ticks) as f64;
        if spent > 0.0 { elapsed / spent } else { 1.0 }
    }

    /// Nanoseconds charged to each phase of [`Phase::ALL`], and the marks that ended in each.
    pub fn nanoseconds(&self) -> ([f64; 6], [u64; 6]) {
        let scale = self.ns_per_tick();
        (self.ticks.map(|t| t as f64 * scale), self.marks)
    }

    /// The cost of one mark (ns), measured on `n` empty marks.
    pub fn mark_cost(n: u64) -> f64 {
        let start = Instant::now();
        let mut clock = PhaseTimes::new();
        for _ in 0..n {
            clock.mark(Phase::Begin);
        }
        std::hint::black_box(&clock);
        start.elapsed().as_secs_f64() * 1e9 / n as f64
    }
}

impl PhaseClock for PhaseTimes {
    #[inline(always)]
    fn mark(&mut self, phase: Phase) {
        let now = ticks(self.origin);
        self.ticks[phase as usize] += now.wrapping_sub(self.last);
        self.last = now;
        self.marks[phase as usize] += 1;
    }
}
