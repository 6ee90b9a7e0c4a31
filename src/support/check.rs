//! Range checks of keyed values, for every section's `check` and the scenario's cross-key rules
//! (`scenario::validate`): each problem names the key, the value, the unit and the allowed range, and the
//! other keys that may have put it out of range.

use glam::DVec3;

/// An interval of allowed values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
    pub lo_open: bool,
    pub hi_open: bool,
}

impl Range {
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self { lo, hi, lo_open: false, hi_open: false }
    }
    /// (lo, hi]
    pub const fn positive(hi: f64) -> Self {
        Self { lo: 0.0, hi, lo_open: true, hi_open: false }
    }
    pub const fn open(lo: f64, hi: f64) -> Self {
        Self { lo, hi, lo_open: true, hi_open: true }
    }
    pub fn contains(&self, x: f64) -> bool {
        let above = if self.lo_open { x > self.lo } else { x >= self.lo };
        let below = if self.hi_open { x < self.hi } else { x <= self.hi };
        x.is_finite() && above && below
    }
    pub fn text(&self) -> String {
        format!(
            "{}{}, {}{}",
            if self.lo_open { '(' } else { '[' },
            crate::support::format::format_number(self.lo),
            crate::support::format::format_number(self.hi),
            if self.hi_open { ')' } else { ']' }
        )
    }
}

/// A key's allowed values and unit: its check and its slider in the app both read them, so a slider can
/// neither show another unit nor make a value the check refuses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    pub range: Range,
    pub unit: &'static str,
}

impl Limit {
    pub const fn new(range: Range, unit: &'static str) -> Self {
        Self { range, unit }
    }

    /// The same range in another unit's name (a channel in N or N·m, a sensor in rad/s or m/s²).
    pub const fn in_unit(self, unit: &'static str) -> Self {
        Self { unit, ..self }
    }

    /// The smallest and largest allowed numbers (an open bound's nearest neighbour inside).
    fn bounds(&self) -> (f64, f64) {
        let r = self.range;
        (if r.lo_open { r.lo.next_up() } else { r.lo }, if r.hi_open { r.hi.next_down() } else { r.hi })
    }

    /// `span` (a slider's) cut to the allowed range.
    pub fn inside(&self, span: std::ops::RangeInclusive<f64>) -> std::ops::RangeInclusive<f64> {
        let (lo, hi) = self.bounds();
        let (a, b) = (span.start().clamp(lo, hi), span.end().clamp(lo, hi));
        a..=b.max(a)
    }

    /// `x` held inside the allowed range.
    pub fn clamp(&self, x: f64) -> f64 {
        let (lo, hi) = self.bounds();
        x.clamp(lo, hi)
    }
}

/// One value out of range: the key it belongs to, and the whole message (which names the key again).
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub key: String,
    /// Other keys the check depends on (`sim.dt` for a frequency's Nyquist limit): a `--set` of one of
    /// them may be what put the value out of range.
    pub also: Vec<&'static str>,
    pub message: String,
}

/// One numeric check made: the key, its allowed range and unit (what the key reference documents).
#[derive(Clone, Debug, PartialEq)]
pub struct Checked {
    pub key: String,
    pub range: Range,
    pub unit: String,
}

#[derive(Default)]
pub struct Checker {
    pub problems: Vec<Problem>,
    /// Every numeric check made, passed or not, in order, when `recording` (the key reference's tests ask;
    /// a scenario's own validation keeps none).
    pub checked: Vec<Checked>,
    recording: bool,
    /// The keys the checks being made now also depend on.
    depends: Vec<&'static str>,
}

impl Checker {
    /// A checker that also records every numeric check it makes ([`Checker::checked`]).
    pub fn recording() -> Self {
        Self { recording: true, ..Self::default() }
    }

    pub fn num(&mut self, key: &str, x: f64, range: Range, unit: &str) {
        self.num_because(key, x, range, unit, "");
    }
    /// [`Checker::num`] whose message ends with why the range is what it is (`why` in parentheses).
    pub fn num_because(&mut self, key: &str, x: f64, range: Range, unit: &str, why: &str) {
        if self.recording {
            self.checked.push(Checked { key: key.to_string(), range, unit: unit.to_string() });
        }
        if !range.contains(x) {
            let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
            let what = if x.is_nan() { "is not a number".to_string() } else { format!("= {x}{unit} is out of range") };
            let why = if why.is_empty() { String::new() } else { format!(" ({why})") };
            self.fail(key, format!("{key} {what}: allowed {}{unit}{why}", range.text()));
        }
    }
    /// [`Checker::num`] against a key's [`Limit`].
    pub fn limit(&mut self, key: &str, x: f64, limit: Limit) {
        self.num(key, x, limit.range, limit.unit);
    }
    /// [`Checker::vec3`] against a key's [`Limit`].
    pub fn limit3(&mut self, key: &str, v: DVec3, limit: Limit) {
        self.vec3(key, v, limit.range, limit.unit);
    }
    pub fn vec3(&mut self, key: &str, v: DVec3, range: Range, unit: &str) {
        for i in 0..3 {
            self.num(&format!("{key}[{i}]"), v[i], range, unit);
        }
    }
    pub fn fail(&mut self, key: &str, message: String) {
        self.problems.push(Problem { key: key.to_string(), also: self.depends.clone(), message });
    }

    /// Runs `check` with its problems also depending on every one of `keys`.
    pub fn depending_on_all(&mut self, keys: &[&'static str], check: impl FnOnce(&mut Self)) {
        self.depends.extend_from_slice(keys);
        check(self);
        self.depends.truncate(self.depends.len() - keys.len());
    }

    /// Runs `check` with its problems also depending on `key`.
    pub fn depending_on(&mut self, key: &'static str, check: impl FnOnce(&mut Self)) {
        self.depends.push(key);
        check(self);
        self.depends.pop();
    }

    /// Checks that `rate` (Hz), when given, divides the step rate 1/sim.dt.
    pub fn sample_rate(&mut self, key: &str, rate: Option<f64>, dt: f64) {
        let Some(rate) = rate else { return };
        self.depending_on("sim.dt", |c| {
            let top = 1.0 / dt;
            c.num(key, rate, Range { lo: 0.0, hi: top * (1.0 + 1e-9), lo_open: true, hi_open: false }, "Hz");
            let n = top / rate;
            if rate > 0.0 && n >= 1.0 && !is_whole(n) {
                let (below, above) = (top / n.ceil(), top / n.floor());
                c.fail(
                    key,
                    format!(
                        "{key} = {rate} Hz must divide the step rate 1/sim.dt = {top} Hz (one sample every whole number \
                         of steps); the nearest allowed rates are {below:.6} Hz and {above:.6} Hz"
                    ),
                );
            }
        });
    }

    /// Checks that a delay `value` (s) is a whole number of steps and shorter than the run.
    pub fn delay(&mut self, key: &str, value: f64, dt: f64, duration: f64) {
        self.limit(key, value, DELAY);
        self.depending_on_all(&["sim.dt", "sim.duration"], |c| {
            if value > 0.0 && !is_whole(value / dt) {
                c.fail(key, format!("{key} = {value} s must be a whole multiple of sim.dt = {} s", dt));
            }
            if value >= duration {
                c.fail(key, format!("{key} = {value} s is not shorter than the run (sim.duration = {} s)", duration));
            }
        });
    }
}

/// A latency (`sim.control_latency`, a fix source's `latency`).
pub const DELAY: Limit = Limit::new(Range::closed(0.0, 2.0), "s");

/// The bound of values with no physical limit but a sane one.
pub const BIG: f64 = 1e6;

/// True when `ratio` is a whole number (to 1e-9 relative), or not a number to judge (an infinite or NaN
/// ratio, whose operands' own checks fail).
pub fn is_whole(ratio: f64) -> bool {
    !ratio.is_finite() || (ratio - ratio.round()).abs() <= 1e-9 * ratio.abs().max(1.0)
}
