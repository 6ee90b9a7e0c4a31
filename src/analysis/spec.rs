//! The small languages of the analysis commands: grid axes (`KEY=START..END:N`), random variations
//! (`KEY=±20%`), metric selectors (`position_rmse_after_transient_m[1]`, `….max`) and objectives
//! (`position_rmse_after_transient_m.norm + 0.01*control_total_variation_after_transient_per_s.sum`).
//! Every parse error says what was expected, with an example.

use anyhow::{Context, Result, bail};

use crate::metrics::{METRICS, MetricDef, Metrics};
use crate::scenario::{Scenario, ScenarioError, Setting};
use crate::support::rng::SplitMix64;

/// One value of a scenario key: a number (also for a vector key: it sets every component), or a list.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Value {
    Scalar(f64),
    Vector(Vec<f64>),
    /// A whole number (seeds).
    Integer(i64),
}

impl From<&Value> for serde_json::Value {
    /// As a table of results holds it: a number, a list of numbers, a whole number.
    fn from(value: &Value) -> Self {
        match value {
            Value::Scalar(x) => serde_json::json!(x),
            Value::Vector(x) => serde_json::json!(x),
            Value::Integer(x) => serde_json::json!(x),
        }
    }
}

impl From<&Value> for toml::Value {
    fn from(value: &Value) -> Self {
        match value {
            Value::Scalar(v) => toml::Value::Float(*v),
            Value::Vector(v) => toml::Value::Array(v.iter().map(|x| toml::Value::Float(*x)).collect()),
            Value::Integer(i) => toml::Value::Integer(*i),
        }
    }
}

impl Value {
    /// The edit `key = self` of a scenario.
    pub fn setting(&self, key: &str) -> Result<Setting, ScenarioError> {
        Setting::new(key, self)
    }

    /// The `--set` form of `key = self`.
    pub fn assignment(&self, key: &str) -> String {
        match self {
            Value::Scalar(v) => format!("{key}={v:?}"),
            Value::Vector(v) => {
                format!("{key}=[{}]", v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "))
            }
            Value::Integer(i) => format!("{key}={i}"),
        }
    }

    /// The value as a person reads it: `1.25`, `[1.2, 1.2, 1.4]`.
    pub fn text(&self) -> String {
        match self {
            Value::Scalar(v) => short(*v),
            Value::Vector(v) => format!("[{}]", v.iter().map(|x| short(*x)).collect::<Vec<_>>().join(", ")),
            Value::Integer(i) => i.to_string(),
        }
    }

    /// A number for tables: the value, or the mean of the components.
    pub fn scalar(&self) -> f64 {
        match self {
            Value::Scalar(v) => *v,
            Value::Vector(v) => v.iter().sum::<f64>() / v.len().max(1) as f64,
            Value::Integer(i) => *i as f64,
        }
    }
}

/// `x` to at most 6 significant digits, without trailing zeros (`0.5`, `1.2346e-5`).
pub fn short(x: f64) -> String {
    format!("{}", crate::support::format::round_sig(x, 6))
}

/// The numeric value of `key` in `scenario` (a number or a list of numbers).
/// A per-component key (`controller.position.k_s[0]`) gives that component.
pub fn value_of(scenario: &Scenario, key: &str) -> Result<Value> {
    let table = scenario.to_table();
    let (name, index) = crate::scenario::split_index(key).map_err(|e| anyhow::anyhow!("`{key}`: {e}"))?;
    if index.is_some() && name.ends_with(']') {
        bail!("`{key}` has two indices at its end: a key takes one component index");
    }
    let segments: Vec<&str> = name.split('.').collect();
    let node =
        crate::scenario::current_value(&table, &segments).with_context(|| match crate::scenario::suggest(name) {
            Some(near) => format!("`{key}` is not a scenario key; did you mean `{near}`?"),
            None => format!("`{key}` is not a scenario key (see docs/src/keys.md, or `quadsim show`)"),
        })?;
    // An entry of a list of tables must exist: the template would otherwise answer for it.
    for at in (0..segments.len()).filter(|&at| segments[at].ends_with(']')) {
        if crate::scenario::lookup(&table, &segments[..=at]).is_none() {
            let (list, i) = crate::scenario::split_index(segments[at]).map_err(|e| anyhow::anyhow!("`{key}`: {e}"))?;
            let path = [&segments[..at], &[list]].concat().join(".");
            bail!("`{key}`: the scenario's `{path}` has no entry [{}]", i.unwrap_or(0));
        }
    }
    let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    if let Some(i) = index {
        let items = node.as_array().with_context(|| format!("`{name}` is not a list, so `[{i}]` selects nothing"))?;
        let item = items
            .get(i)
            .with_context(|| format!("`{name}` has {} components; index {i} is out of range", items.len()))?;
        return number(item).map(Value::Scalar).with_context(|| format!("`{key}` is not numeric"));
    }
    match &node {
        toml::Value::Array(items) => {
            let values: Option<Vec<f64>> = items.iter().map(number).collect();
            values.map(Value::Vector).with_context(|| format!("`{key}` is not numeric"))
        }
        other => number(other).map(Value::Scalar).with_context(|| format!("`{key}` is not numeric")),
    }
}

fn split_assignment<'a>(text: &'a str, flag: &str, example: &str) -> Result<(&'a str, &'a str)> {
    let (key, spec) =
        text.split_once('=').with_context(|| format!("{flag} {text}: expected KEY=SPEC, e.g. {example}"))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        bail!("{flag} {text}: `{key}` is not a dotted scenario key, e.g. {example}");
    }
    Ok((key, spec.trim()))
}

fn number(text: &str, what: &str) -> Result<f64> {
    let v: f64 = text.trim().parse().with_context(|| format!("`{}` is not a number ({what})", text.trim()))?;
    if !v.is_finite() {
        bail!("`{}` is not a finite number ({what})", text.trim());
    }
    Ok(v)
}

/// One axis of a grid: a key and its values.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GridAxis {
    pub key: String,
    pub values: Vec<f64>,
    pub log: bool,
}

impl GridAxis {
    /// Parses `KEY=START..END:N`, `KEY=START..END:N:log` or `KEY=[a, b, c]`.
    pub fn parse(text: &str) -> Result<Self> {
        let example = "controller.position.k_s=0.1..2:8 or controller.boundary_layer=0.01..1:6:log";
        let (key, spec) = split_assignment(text, "--grid", example)?;
        let fail = |why: String| {
            anyhow::anyhow!("--grid {text}: {why}; expected START..END:N[:log] or [a, b, c], e.g. {example}")
        };
        if let Some(list) = spec.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
            let values: Vec<f64> = list
                .split(',')
                .map(|v| number(v, "a grid value"))
                .collect::<Result<_>>()
                .map_err(|e| fail(e.to_string()))?;
            if values.is_empty() {
                return Err(fail("the list is empty".into()));
            }
            return Ok(Self { key: key.into(), values, log: false });
        }
        let (range, rest) = spec.split_once(':').ok_or_else(|| fail("no `:N` point count".into()))?;
        let (start, end) = range.split_once("..").ok_or_else(|| fail("no `..` between START and END".into()))?;
        let (count, log) = match rest.split_once(':') {
            Some((n, "log")) => (n, true),
            Some((_, other)) => return Err(fail(format!("`{other}` is not `log`"))),
            None => (rest, false),
        };
        let start = number(start, "START").map_err(|e| fail(e.to_string()))?;
        let end = number(end, "END").map_err(|e| fail(e.to_string()))?;
        let n: usize = count.trim().parse().map_err(|_| fail(format!("`{count}` is not a whole number of points")))?;
        if !(1..=10_000).contains(&n) {
            return Err(fail(format!("N = {n} points: allowed 1 to 10000")));
        }
        if log && (start <= 0.0 || end <= 0.0) {
            return Err(fail("a log grid needs START and END above zero".into()));
        }
        // Rounded to 12 significant digits, so that 0.1..0.5:5 gives 0.5 and not 0.49999999999999994.
        let at = |i: usize| {
            let f = if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 };
            let x = if log { (start.ln() + f * (end.ln() - start.ln())).exp() } else { start + f * (end - start) };
            crate::support::format::round_sig(x, 12)
        };
        Ok(Self { key: key.into(), values: (0..n).map(at).collect(), log })
    }
}

/// The cartesian product of grid axes, the last axis fastest.
pub fn grid_points(axes: &[GridAxis]) -> Vec<Vec<f64>> {
    axes.iter().fold(vec![vec![]], |points, axis| {
        points.iter().flat_map(|p| axis.values.iter().map(move |v| [p.as_slice(), &[*v]].concat())).collect()
    })
}

/// How a Monte Carlo run draws one key. A vector key's components are drawn independently, each from the
/// same distribution (`wind.mean=uniform(0,8)` gives three different numbers); `KEY[i]` draws one component.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum Draw {
    /// ±fraction of the scenario's value, uniform.
    Relative(f64),
    /// ±amount around the scenario's value, uniform.
    Absolute(f64),
    /// Uniform in [low, high].
    Uniform(f64, f64),
    /// Normal with mean and standard deviation.
    Normal(f64, f64),
}

/// One `--vary KEY=DIST`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Variation {
    pub key: String,
    pub draw: Draw,
}

impl Variation {
    /// Parses `KEY=±20%`, `KEY=±0.1`, `KEY=uniform(a,b)` or `KEY=normal(mean,std)` (`+-` for `±`).
    pub fn parse(text: &str) -> Result<Self> {
        let example = "vehicle.mass=±20% or disturbance.force.amplitude=uniform(0,1)";
        let (key, spec) = split_assignment(text, "--vary", example)?;
        let fail = |why: String| {
            anyhow::anyhow!("--vary {text}: {why}; expected ±P%, ±A, uniform(a,b) or normal(mean,std), e.g. {example}")
        };
        let args = |body: &str| -> Result<(f64, f64)> {
            let (a, b) = body.split_once(',').ok_or_else(|| fail("two arguments are needed".into()))?;
            Ok((
                number(a, "first argument").map_err(|e| fail(e.to_string()))?,
                number(b, "second argument").map_err(|e| fail(e.to_string()))?,
            ))
        };
        let draw = if let Some(rest) = spec.strip_prefix('±').or_else(|| spec.strip_prefix("+-")) {
            match rest.strip_suffix('%') {
                Some(p) => Draw::Relative(number(p, "a percentage").map_err(|e| fail(e.to_string()))?.abs() / 100.0),
                None => Draw::Absolute(number(rest, "an amount").map_err(|e| fail(e.to_string()))?.abs()),
            }
        } else if let Some(body) = spec.strip_prefix("uniform(").and_then(|s| s.strip_suffix(')')) {
            let (a, b) = args(body)?;
            if b < a {
                return Err(fail("uniform(a, b) needs a ≤ b".into()));
            }
            Draw::Uniform(a, b)
        } else if let Some(body) = spec.strip_prefix("normal(").and_then(|s| s.strip_suffix(')')) {
            let (m, s) = args(body)?;
            if s < 0.0 {
                return Err(fail("normal(mean, std) needs std ≥ 0".into()));
            }
            Draw::Normal(m, s)
        } else {
            return Err(fail(format!("`{spec}` is no distribution")));
        };
        Ok(Self { key: key.into(), draw })
    }

    /// Draws a value of the key around `base`, each component of a vector on its own (in order, from
    /// `rng`).
    pub fn sample(&self, base: &Value, rng: &mut SplitMix64) -> Value {
        // Every component takes u first, used or not, so that a scalar key's draws (and a study's seeds)
        // are what they were before vectors were drawn per component.
        let mut one = |x: f64| {
            let u = 2.0 * rng.uniform() - 1.0;
            match self.draw {
                Draw::Relative(p) => x * (1.0 + p * u),
                Draw::Absolute(a) => x + a * u,
                Draw::Uniform(a, b) => a + (b - a) * rng.uniform(),
                Draw::Normal(m, s) => m + s * rng.normal(),
            }
        };
        match base {
            Value::Scalar(v) => Value::Scalar(one(*v)),
            Value::Integer(v) => Value::Scalar(one(*v as f64)),
            Value::Vector(v) => Value::Vector(v.iter().map(|x| one(*x)).collect()),
        }
    }
}

/// How a selector reduces a per-axis metric to one number.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Reduce {
    Scalar,
    Index(usize),
    Max,
    Mean,
    Sum,
    Norm,
}

/// A metric reduced to one number: `NAME`, `NAME[i]`, `NAME.max`, `.mean`, `.sum` or `.norm`, resolved
/// once against the metric registry.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricSelector {
    pub metric: &'static MetricDef,
    reduce: Reduce,
    text: String,
}

impl MetricSelector {
    /// Parses and checks a selector against the registry's names and shapes.
    pub fn parse(text: &str) -> Result<Self> {
        let text = text.trim();
        let (name, index) = crate::scenario::split_index(text).map_err(|e| anyhow::anyhow!("metric {text}: {e}"))?;
        let (name, reduce) = if let Some(i) = index {
            (name, Reduce::Index(i))
        } else if let Some((name, op)) = text.rsplit_once('.') {
            let reduce = match op {
                "max" => Reduce::Max,
                "mean" => Reduce::Mean,
                "sum" => Reduce::Sum,
                "norm" => Reduce::Norm,
                _ => bail!("metric {text}: `.{op}` is not one of .max, .mean, .sum, .norm"),
            };
            (name, reduce)
        } else {
            (text, Reduce::Scalar)
        };
        let Some(metric) = MetricDef::find(name) else {
            let names: Vec<&str> = METRICS.iter().filter(|d| d.is_numeric()).map(|d| d.key).collect();
            bail!("metric {text}: `{name}` is not a metric; known: {}", names.join(", "));
        };
        if !metric.is_numeric() {
            bail!("metric {text}: `{name}` is not numeric");
        }
        let n = metric.shape.components();
        match reduce {
            Reduce::Scalar if n > 1 => bail!(
                "metric {text}: `{name}` has {n} components; pick one with {name}[0] or reduce it with {name}.max, .mean, .sum or .norm"
            ),
            Reduce::Index(i) if n > 1 && i >= n => {
                bail!("metric {text}: `{name}` has {n} components, so [{i}] is out of range")
            }
            r if n == 1 && r != Reduce::Scalar => {
                bail!("metric {text}: `{name}` is a single number; write it without [i] or .max")
            }
            _ => {}
        }
        Ok(Self { metric, reduce, text: text.into() })
    }

    /// The selected number; NaN where the metric is null (no observer, empty window). Flags count as 0 or 1.
    pub fn eval(&self, m: &Metrics) -> f64 {
        let items: Vec<f64> =
            self.metric.values(m).unwrap_or_default().into_iter().map(|v| v.unwrap_or(f64::NAN)).collect();
        match self.reduce {
            Reduce::Scalar => items.first().copied().unwrap_or(f64::NAN),
            Reduce::Index(i) => items.get(i).copied().unwrap_or(f64::NAN),
            Reduce::Max => items.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Reduce::Mean => items.iter().sum::<f64>() / items.len() as f64,
            Reduce::Sum => items.iter().sum(),
            Reduce::Norm => items.iter().map(|x| x * x).sum::<f64>().sqrt(),
        }
    }

    /// The selector as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The unit of the number it selects: the component's, for `NAME[i]` (u1's N against u2's N·m), else
    /// the metric's.
    pub fn unit(&self) -> &'static str {
        match self.reduce {
            Reduce::Index(i) => self.metric.unit_of(i),
            _ => self.metric.unit,
        }
    }
}

/// Splits `a + 2*b - c` into signed terms; a `+` or `-` inside a number's exponent (`1e-3`) is not a split.
fn split_terms(text: &str) -> Vec<(f64, String)> {
    let mut terms = Vec::new();
    let mut sign = 1.0;
    let mut current = String::new();
    let chars: Vec<char> = text.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        let exponent = i >= 2 && matches!(chars[i - 1], 'e' | 'E') && chars[i - 2].is_ascii_digit();
        if (c == '+' || c == '-') && !exponent {
            if !current.trim().is_empty() {
                terms.push((sign, current.trim().to_string()));
            }
            current.clear();
            sign = if c == '-' { -1.0 } else { 1.0 };
        } else {
            current.push(c);
        }
    }
    if !current.trim().is_empty() {
        terms.push((sign, current.trim().to_string()));
    }
    terms
}

/// The least cost of a diverged run or an undefined objective (the "infinite" cost, finite so that
/// optimisers can rank): every cost at or above it is no result. A diverged run costs more the sooner it
/// diverged, DIVERGED_COST (1 + 1/(1 + t_div/1 s)), so that a search started from divergence has
/// somewhere to go: towards runs that last longer, and then to runs that finish.
pub const DIVERGED_COST: f64 = 1e12;

/// The objective the tools' messages give as an example, and the app's default away from a step test.
pub const EXAMPLE_OBJECTIVE: &str =
    "position_rmse_after_transient_m.norm + 0.01*control_total_variation_after_transient_per_s.sum";

/// A weighted sum of metric selectors.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    pub terms: Vec<(f64, MetricSelector)>,
    text: String,
}

impl Objective {
    /// Parses `[w*]SELECTOR + [w*]SELECTOR - …`.
    pub fn parse(text: &str) -> Result<Self> {
        let example = EXAMPLE_OBJECTIVE;
        let mut terms = Vec::new();
        for (sign, raw) in split_terms(text) {
            let (weight, selector) = match raw.split_once('*') {
                Some((w, s)) => {
                    (number(w, "a weight").with_context(|| format!("--objective {text}: e.g. {example}"))?, s)
                }
                None => (1.0, raw.as_str()),
            };
            terms
                .push((sign * weight, MetricSelector::parse(selector).with_context(|| format!("--objective {text}"))?));
        }
        if terms.is_empty() {
            bail!("--objective {text}: no terms; e.g. {example}");
        }
        Ok(Self { terms, text: text.into() })
    }

    /// The objective of a run: the weighted sum; [`DIVERGED_COST`] for an undefined term; for a diverged
    /// run DIVERGED_COST (1 + 1/(1 + t_div)), more the sooner it diverged.
    pub fn eval(&self, m: &Metrics) -> f64 {
        if m.diverged {
            let lasted = m.divergence_time_s.unwrap_or(0.0).max(0.0);
            return DIVERGED_COST * (1.0 + 1.0 / (1.0 + lasted));
        }
        let v: f64 = self.terms.iter().map(|(w, s)| w * s.eval(m)).sum();
        if v.is_finite() { v } else { DIVERGED_COST }
    }

    /// The terms that have no value on a run that did not diverge (a step that never settles has no
    /// settling time), each with its value as the run gave it.
    pub fn undefined_terms(&self, m: &Metrics) -> Vec<String> {
        self.terms
            .iter()
            .filter(|(_, s)| !s.eval(m).is_finite())
            .map(|(_, s)| format!("{} = {}", s.text(), s.eval(m)))
            .collect()
    }

    /// The objective as written.
    pub fn text(&self) -> &str {
        &self.text
    }
}

/// `FromStr` through each spec's `parse`, with the whole chain of causes in one message: the command line
/// (clap's value parser) shows only this text.
macro_rules! from_str_by_parse {
    ($($spec:ty),*) => {$(
        impl std::str::FromStr for $spec {
            type Err = anyhow::Error;

            fn from_str(text: &str) -> Result<Self> {
                Self::parse(text).map_err(|e| anyhow::anyhow!("{e:#}"))
            }
        }
    )*};
}

from_str_by_parse!(GridAxis, Variation, Objective, MetricSelector);

/// A selector and an objective serialise as written: that text is what they parse from.
macro_rules! serialize_as_text {
    ($($spec:ty),*) => {$(
        impl serde::Serialize for $spec {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.serialize_str(self.text())
            }
        }
    )*};
}

serialize_as_text!(Objective, MetricSelector);
