//! A run's time series in memory, exactly as its recording holds them: the same entity paths
//! (`position/error`, `control/thrust`, …), the same series names, the same samples (what chatters at
//! every step, the smooth series every [`super::SLOW_PERIOD`], sensor samples at their own times, the
//! world's series once the run has a world). [`super::RunSink`] fills one through the very code that writes
//! a recording's columns, so the two cannot drift apart. It is what the Python package hands out as
//! `Run.trace`.

use std::collections::BTreeMap;

use crate::sim::signals::Values;

/// One entity's series: `names.len()` values per sample, row by row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    pub names: Vec<String>,
    /// Simulated time of each sample (s), the recording's `sim_time`.
    pub t: Vec<f64>,
    /// Row-major: sample i's values are `values[i * names.len()..(i + 1) * names.len()]`.
    pub values: Vec<f64>,
}

impl Series {
    /// The number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Column `name` (`"x"`, `"u1"`), if the series has one so named.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let width = self.names.len();
        let j = self.names.iter().position(|n| n == name)?;
        Some(self.values.iter().skip(j).step_by(width).copied().collect())
    }
}

/// Every series of a run, by entity path.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SeriesTable {
    pub series: BTreeMap<String, Series>,
}

impl SeriesTable {
    /// Appends `rows` (time, values) to the series at `path`, created with `names` on its first sample (a
    /// series that never has one, such as a sensor the scenario lacks, is not in the table).
    pub(super) fn append(&mut self, path: &str, names: Vec<String>, n: usize, rows: &[(f64, Values)]) {
        if rows.is_empty() {
            return;
        }
        let series = self.series.entry(path.to_string()).or_insert_with(|| Series { names, ..Series::default() });
        series.t.extend(rows.iter().map(|(t, _)| *t));
        series.values.extend(rows.iter().flat_map(|(_, v)| v[..n].iter().copied()));
    }
}
