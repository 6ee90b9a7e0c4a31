//! `--csv`: every step of a run as one CSV row, SI units (angles in rad), each column named with its unit:
//! the time and every signal of [`crate::sim::signals::SIGNALS`] that has columns, in the table's order.

use std::fmt::Write as _;
use std::io::Write as _;

use crate::sim::signals::{MAX_COMPONENTS, SIGNALS, csv_header};
use crate::sim::{StepRecord, StepSink};
use crate::support::output::Output;

/// Streams every step into an output as a CSV row, so memory stays flat in the run's length.
pub struct CsvSink {
    out: Output,
    line: String,
    error: Option<std::io::Error>,
}

impl CsvSink {
    /// Writes the header row of a run of a vehicle with `rotors` rotors.
    pub fn new(mut out: Output, rotors: usize) -> Self {
        let error = writeln!(out, "{}", csv_header(rotors).join(",")).err();
        Self { out, line: String::with_capacity(1024), error }
    }

    /// Puts the file in place; a write that failed on the way is the error.
    pub fn finish(self) -> anyhow::Result<String> {
        if let Some(e) = self.error {
            anyhow::bail!("--csv {}: cannot write: {e}", self.out.shown());
        }
        self.out.commit()
    }
}

impl StepSink for CsvSink {
    fn record(&mut self, r: &StepRecord) {
        if self.error.is_some() {
            return;
        }
        self.line.clear();
        row(r, &mut self.line);
        if let Err(e) = self.out.write_all(self.line.as_bytes()) {
            self.error = Some(e);
        }
    }
}

/// One row of the CSV, newline included, appended to `line` (written value by value: no allocation per
/// step): the time, then every signal's columns ([`SIGNALS`]), in SI units (angles in radians).
fn row(r: &StepRecord, line: &mut String) {
    let _ = write!(line, "{}", r.t);
    for signal in SIGNALS.iter().filter(|s| !s.csv.is_empty()) {
        let values = (signal.get)(r).unwrap_or([f64::NAN; MAX_COMPONENTS]);
        for v in &values[..signal.len(r.rotor_count)] {
            let _ = write!(line, ",{v}");
        }
    }
    line.push('\n');
}
