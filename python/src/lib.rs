//! `quadsim._native`: the simulation core for Python, through PyO3. One physics: every function here drives
//! the crate's own `Scenario`, `Simulation`, `RunSink` and Monte Carlo code, as the CLI does; nothing is
//! simulated twice or by other means. The pure-Python package (`quadsim/__init__.py`) wraps it in its
//! public API and maps Monte Carlo chunks over an executor.
//!
//! Contract: the GIL is released while simulating (threads run concurrently, and another Python thread
//! keeps running); a scenario error is a `ValueError` with the CLI's message (`--set KEY=VALUE: …`), a
//! file that cannot be read an `OSError`; every number crosses as the IEEE double the core computed
//! (metrics as the CLI's JSON text, series as numpy arrays, Monte Carlo rows as CBOR chunks).

use std::collections::BTreeSet;
use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use quadsim::analysis::montecarlo::{self, MonteCarloStudy};
use quadsim::analysis::shard::Chunk;
use quadsim::analysis::spec::{Value, Variation, value_of};
use quadsim::analysis::{Outputs, fingerprint_of, run_jobs, table_rows};
use quadsim::record::{Destination, Recorder, RunSink, SeriesTable};
use quadsim::scenario::{ScenarioError, Setting};
use quadsim::{ControllerKind, Metrics, Scenario, Simulation};

/// An error of the core as Python sees it: the CLI's message, with its causes.
fn value_error(e: impl Into<anyhow::Error>) -> PyErr {
    PyValueError::new_err(format!("{:#}", e.into()))
}

fn scenario_error(e: ScenarioError) -> PyErr {
    match e {
        ScenarioError::Read { .. } => PyOSError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn controller(name: &str) -> PyResult<ControllerKind> {
    ControllerKind::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        PyValueError::new_err(format!("controller `{name}`: not a controller; choose one of {}", names.join(", ")))
    })
}

/// A Python value as the TOML value a scenario key takes: bool, int, float, str, a sequence (list, tuple,
/// numpy array) or a dict.
fn toml_value(value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(value.extract()?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            table.insert(k.extract()?, toml_value(&v)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        return value.try_iter()?.map(|item| toml_value(&item?)).collect::<PyResult<_>>().map(toml::Value::Array);
    }
    // numpy arrays and scalars: through their Python equivalents.
    if value.hasattr("tolist")? {
        let plain = value.call_method0("tolist")?;
        if !plain.is(value) {
            return toml_value(&plain);
        }
    }
    Err(PyTypeError::new_err(format!(
        "{}: a scenario value is a bool, int, float, str, a sequence of them or a dict",
        value.get_type().name()?
    )))
}

/// A scenario: the paper's experiment, a file, or either edited key by key with the file's checks.
#[pyclass(module = "quadsim._native", name = "Scenario", from_py_object)]
#[derive(Clone)]
struct PyScenario {
    inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Reads a scenario file (TOML) and applies `settings` ("KEY=VALUE" strings, as `--set`).
    #[staticmethod]
    #[pyo3(signature = (path, settings = Vec::new()))]
    fn load(path: PathBuf, settings: Vec<String>) -> PyResult<Self> {
        let settings: Vec<Setting> =
            settings.iter().map(|s| Setting::parse(s)).collect::<Result<_, _>>().map_err(scenario_error)?;
        Ok(Self { inner: Scenario::load(&path, &settings).map_err(scenario_error)? })
    }

    /// The paper's experiment (Section 4.1, Tables 2-3).
    #[staticmethod]
    fn paper() -> Self {
        Self { inner: Scenario::paper() }
    }

    /// A scenario from TOML text (what `to_toml` and `quadsim show` write).
    #[staticmethod]
    #[pyo3(signature = (text, source = "(scenario)"))]
    fn from_toml(text: &str, source: &str) -> PyResult<Self> {
        Ok(Self { inner: Scenario::from_toml_str(text, source, &[]).map_err(scenario_error)? })
    }

    /// Sets one key (`controller.position.k_s`, `vehicle.inertia[2]`) with the checks of `--set`; on an
    /// error (a `ValueError` with `--set`'s message) the scenario is left as it was.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.set(key, toml_value(value)?).map_err(|e| {
            // The core names the command line's `--set KEY=VALUE` as the origin; here it is this call.
            let why = match &e {
                ScenarioError::Override { message, .. } => message.clone(),
                ScenarioError::Schema { key, message, .. } => format!("{key}: {message}"),
                ScenarioError::Invalid { problems } => {
                    problems.iter().map(|(_, p)| p.message.as_str()).collect::<Vec<_>>().join("; ")
                }
                _ => return scenario_error(e),
            };
            let shown = value.repr().map_or_else(|_| "…".to_string(), |r| r.to_string());
            PyValueError::new_err(format!("Scenario.set('{key}', {shown}): {why}"))
        })
    }

    /// The current value of a key: a float, an int or a list of floats.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        Ok(match value_of(&self.inner, key).map_err(value_error)? {
            Value::Scalar(x) => x.into_pyobject(py)?.into_any(),
            Value::Integer(i) => i.into_pyobject(py)?.into_any(),
            Value::Vector(v) => v.into_pyobject(py)?.into_any(),
        })
    }

    /// The effective scenario as TOML, every key explicit: `quadsim run` loads it as it is.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// What is valid but probably not what was meant, each in a sentence.
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings()
    }

    fn copy(&self) -> Self {
        self.clone()
    }

    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// The controller the scenario flies (`smc-ieso`, `pid`, ...).
    #[getter]
    fn controller(&self) -> &'static str {
        self.inner.controller.kind.name()
    }

    fn __eq__(&self, other: PyRef<'_, Self>) -> bool {
        self.inner.to_toml() == other.inner.to_toml()
    }

    /// Pickled as its TOML (Dask, multiprocessing).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        Ok((slf.get_type().getattr("from_toml")?, (slf.borrow().inner.to_toml(),)))
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?}, controller={:?})", self.inner.description, self.inner.controller.kind.name())
    }
}

impl PyScenario {
    fn flown_by(&self, controller: Option<&str>) -> PyResult<Scenario> {
        let mut scenario = self.inner.clone();
        if let Some(name) = controller {
            scenario.controller.kind = self::controller(name)?;
        }
        Ok(scenario)
    }
}

/// What a Python controller sees at a control step: the measurement (`t`, `position`, `velocity`,
/// `attitude` as ZYX Euler angles, `body_rate`, `euler_rates`; SI units, radians, numpy arrays of 3).
#[pyclass(name = "Measurement", frozen, module = "quadsim")]
struct PyMeasurement {
    #[pyo3(get)]
    t: f64,
    values: [[f64; 3]; 5],
}

impl PyMeasurement {
    fn of(m: &quadsim::sim::measurement::Measurement) -> Self {
        let values = [m.position(), m.velocity(), m.attitude(), m.body_rate(), m.euler_rates()];
        Self { t: m.time(), values: values.map(|x| x.to_array()) }
    }
}

#[pymethods]
impl PyMeasurement {
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.values[0])
    }
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.values[1])
    }
    #[getter]
    fn attitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.values[2])
    }
    #[getter]
    fn body_rate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.values[3])
    }
    #[getter]
    fn euler_rates<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.values[4])
    }
}

/// The reference at a control step: `position`, `velocity`, `acceleration` (numpy arrays of 3), `yaw`,
/// `yaw_rate`, `yaw_acceleration`.
#[pyclass(name = "Reference", frozen, module = "quadsim")]
struct PyReference {
    values: [[f64; 3]; 3],
    #[pyo3(get)]
    yaw: f64,
    #[pyo3(get)]
    yaw_rate: f64,
    #[pyo3(get)]
    yaw_acceleration: f64,
}

#[pymethods]
impl PyReference {
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.values[0])
    }
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.values[1])
    }
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.values[2])
    }
}

/// A Python object with `command(measurement, reference) -> (thrust, torque)` flown as a plug-in, called
/// at the control rate with the GIL taken for the call, and its `observe(h, measurement, applied,
/// clamped)` after each command when it has one (what was applied over the period, and whether the rotors
/// could not give what was asked: what filters and integrators advance on). An exception, a non-finite
/// command or a wrong shape ends the run there, its cause the time and what went wrong (with the
/// traceback).
struct PythonController {
    object: Py<PyAny>,
    /// It has `observe(h, measurement, applied, clamped)`, called after each command.
    observes: bool,
    failure: Option<String>,
}

impl PythonController {
    fn call(
        &self,
        py: Python<'_>,
        m: &quadsim::sim::measurement::Measurement,
        r: &quadsim::world::trajectory::Reference,
    ) -> Result<([f64; 4], Option<[f64; 3]>), String> {
        let measured = PyMeasurement::of(m);
        let reference = PyReference {
            values: [r.position, r.velocity, r.acceleration].map(|x| x.to_array()),
            yaw: r.yaw,
            yaw_rate: r.yaw_rate,
            yaw_acceleration: r.yaw_acceleration,
        };
        let out = self
            .object
            .call_method1(py, "command", (measured, reference))
            .map_err(|e| format!("the Python controller raised at t = {:.3} s:\n{}", m.time(), traceback(py, &e)))?;
        let shape = |why: &str| {
            format!(
                "the Python controller's command at t = {:.3} s is {why}; return (thrust, torque) with a float and \
                 three floats (N, N·m), or four floats, optionally followed by the attitude command (three angles, \
                 rad)",
                m.time()
            )
        };
        let flat: Vec<f64> = numbers(out.bind(py)).ok_or_else(|| shape("not numbers"))?;
        if !flat.iter().all(|x| x.is_finite()) {
            return Err(shape(&format!("not finite ({flat:?})")));
        }
        match flat[..] {
            [u1, u2, u3, u4] => Ok(([u1, u2, u3, u4], None)),
            [u1, u2, u3, u4, roll, pitch, yaw] => Ok(([u1, u2, u3, u4], Some([roll, pitch, yaw]))),
            _ => Err(shape(&format!("{} numbers, not 4 (or 7 with the attitude command)", flat.len()))),
        }
    }
}

/// A Python exception as Python prints it: its traceback, then the exception.
fn traceback(py: Python<'_>, e: &PyErr) -> String {
    let text = e.traceback(py).and_then(|t| t.format().ok()).unwrap_or_default();
    format!("{text}{e}")
}

/// The numbers of a Python value, flattened: a float (or anything `float()` takes, numpy's scalars
/// included), or a sequence of such (lists, tuples, numpy arrays), nested; None for anything else.
fn numbers(value: &Bound<'_, PyAny>) -> Option<Vec<f64>> {
    if value.is_instance_of::<PyString>() {
        return None;
    }
    if let Ok(x) = value.extract::<f64>() {
        return Some(vec![x]);
    }
    let mut out = Vec::new();
    for item in value.try_iter().ok()? {
        out.extend(numbers(&item.ok()?)?);
        if out.len() > 16 {
            return None;
        }
    }
    Some(out)
}

impl quadsim::control::Controller for PythonController {
    fn name(&self) -> String {
        Python::attach(|py| {
            let object = self.object.bind(py);
            object.getattr("name").ok().and_then(|n| n.extract::<String>().ok()).unwrap_or_else(|| {
                format!("python {}", object.get_type().name().map(|n| n.to_string()).unwrap_or_default())
            })
        })
    }

    fn command_into(
        &mut self,
        m: &quadsim::sim::measurement::Measurement,
        r: &quadsim::world::trajectory::Reference,
        out: &mut quadsim::control::ControlOutput,
    ) {
        *out = quadsim::control::ControlOutput { u: [f64::NAN; 4], ..Default::default() };
        if self.failure.is_some() {
            return; // the run ends on this non-finite command, its cause the failure
        }
        match Python::attach(|py| self.call(py, m, r)) {
            Ok((u, attitude)) => {
                out.u = u;
                // The attitude command, when given, is what the attitude errors are measured against.
                if let Some(eta) = attitude {
                    out.attitude_desired = glam::DVec3::from_array(eta);
                }
            }
            Err(why) => self.failure = Some(why),
        }
    }

    fn observe(&mut self, h: f64, m: &quadsim::sim::measurement::Measurement, applied: [f64; 4], clamped: bool) {
        if self.failure.is_some() || !self.observes {
            return;
        }
        let result = Python::attach(|py| {
            let measured = PyMeasurement::of(m);
            self.object.call_method1(py, "observe", (h, measured, applied.to_vec(), clamped)).map(drop).map_err(|e| {
                format!("the Python controller's observe raised at t = {:.3} s:\n{}", m.time(), traceback(py, &e))
            })
        });
        if let Err(why) = result {
            self.failure = Some(why);
        }
    }

    fn failure(&self) -> Option<String> {
        self.failure.clone()
    }
}

/// What one run hands to Python: its metrics as the CLI's JSON and its series.
type Flown = (String, Option<SeriesTable>);

/// Flies `scenario` once, keeping its series as the recording would (`rate` as `--rrd-rate`) when asked.
fn fly(scenario: &Scenario, trace: bool, rate: Option<f64>) -> anyhow::Result<Flown> {
    fly_sim(&mut Simulation::new(scenario), scenario, trace, rate)
}

/// [`fly`] of a prepared run (a plug-in's, which the caller asks afterwards how it ended).
fn fly_sim(sim: &mut Simulation, scenario: &Scenario, trace: bool, rate: Option<f64>) -> anyhow::Result<Flown> {
    let (metrics, table) = if trace {
        let mut sink = RunSink::table(scenario, scenario.sim.dt, rate);
        let metrics = sim.run(&mut sink);
        (metrics, Some(sink.into_table()?))
    } else {
        (sim.run(&mut ()), None)
    };
    Ok((serde_json::to_string(&metrics)?, table))
}

fn check_rate(rate: Option<f64>) -> PyResult<()> {
    match rate {
        Some(hz) if !(hz.is_finite() && hz > 0.0) => {
            Err(PyValueError::new_err(format!("rate {hz}: give a rate above zero, in Hz (e.g. 100)")))
        }
        _ => Ok(()),
    }
}

/// `(metrics_json, [(entity_path, names, t, values)])`: `t` of shape (n,), `values` (n, len(names)).
fn to_python<'py>(py: Python<'py>, (metrics, table): Flown) -> PyResult<Bound<'py, PyTuple>> {
    let series = PyList::empty(py);
    for (path, s) in table.map(|t| t.series).unwrap_or_default() {
        let (n, width) = (s.len(), s.names.len());
        let t = PyArray1::from_vec(py, s.t);
        let values = PyArray1::from_vec(py, s.values).reshape([n, width])?;
        series.append((path, s.names, t, values))?;
    }
    (metrics, series).into_pyobject(py)
}

/// Flies `scenario` (with `controller` instead of its own, if given); returns the metrics' JSON and, with
/// `trace`, every series the recording would hold.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None, trace = true, rate = None))]
fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    controller: Option<&str>,
    trace: bool,
    rate: Option<f64>,
) -> PyResult<Bound<'py, PyTuple>> {
    check_rate(rate)?;
    // Borrowed only to copy it: another thread may edit the scenario while this one flies.
    let scenario = scenario.borrow().flown_by(controller)?;
    let flown = py.detach(|| fly(&scenario, trace, rate)).map_err(value_error)?;
    to_python(py, flown)
}

/// Flies `scenario` with the Python object `controller` (`command(measurement, reference) -> (thrust,
/// torque)`, an optional `reset()` called first, an optional `name`), as `run` flies a built-in one. The
/// GIL is released between its calls. Returns `run`'s result and, when the controller failed (raised, or
/// returned what is not a command), why: the run's cause, with the time and the traceback.
#[pyfunction]
#[pyo3(signature = (scenario, controller, trace = true, rate = None))]
fn run_python<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    controller: Bound<'py, PyAny>,
    trace: bool,
    rate: Option<f64>,
) -> PyResult<Bound<'py, PyTuple>> {
    check_rate(rate)?;
    let callable = controller.getattr("command").ok().filter(|c| c.is_callable());
    if callable.is_none() {
        let kind = controller.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        return Err(PyTypeError::new_err(format!(
            "controller: a {kind} is neither a controller's name nor an object with a method \
             command(measurement, reference) -> (thrust, torque)"
        )));
    }
    if let Ok(reset) = controller.getattr("reset")
        && reset.is_callable()
    {
        reset.call0()?;
    }
    let observes = controller.getattr("observe").is_ok_and(|o| o.is_callable());
    let scenario = scenario.borrow().inner.clone();
    let object = controller.unbind();
    let (flown, failure) = py
        .detach(|| {
            let mut sim =
                Simulation::with_plugin(&scenario, |_| Box::new(PythonController { object, observes, failure: None }));
            fly_sim(&mut sim, &scenario, trace, rate).map(|flown| (flown, sim.controller_failure()))
        })
        .map_err(value_error)?;
    let (metrics, series): (Bound<'py, PyAny>, Bound<'py, PyAny>) = to_python(py, flown)?.extract()?;
    (metrics, series, failure).into_pyobject(py)
}

/// Flies `scenario` with each controller, in parallel; a list of `run`'s results in the controllers' order.
#[pyfunction]
#[pyo3(signature = (scenario, controllers, trace = true, rate = None))]
fn compare<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    controllers: Vec<String>,
    trace: bool,
    rate: Option<f64>,
) -> PyResult<Vec<Bound<'py, PyTuple>>> {
    check_rate(rate)?;
    let scenario = scenario.borrow();
    let scenarios: Vec<Scenario> = controllers.iter().map(|c| scenario.flown_by(Some(c))).collect::<PyResult<_>>()?;
    drop(scenario);
    let flown: anyhow::Result<Vec<Flown>> = py.detach(|| {
        use rayon::prelude::*;
        scenarios.par_iter().map(|s| fly(s, trace, rate)).collect()
    });
    flown.map_err(value_error)?.into_iter().map(|f| to_python(py, f)).collect()
}

/// Flies `scenario` again into the recording `path`, exactly as `quadsim run SCENARIO --rrd PATH` writes
/// it (runs are deterministic: the same run as the one measured); the file appears whole or not at all.
/// Returns the path written and the run's metrics JSON.
#[pyfunction]
#[pyo3(signature = (scenario, path, controller = None, rate = None))]
fn save_rrd(
    py: Python<'_>,
    scenario: &Bound<'_, PyScenario>,
    path: PathBuf,
    controller: Option<&str>,
    rate: Option<f64>,
) -> PyResult<(String, String)> {
    check_rate(rate)?;
    let scenario = scenario.borrow().flown_by(controller)?;
    py.detach(|| -> anyhow::Result<(String, String)> {
        let kind = scenario.controller.kind;
        let output = quadsim::support::output::Output::create_binary("save_rrd", &path)?;
        let recorder = Recorder::create(Destination::file(output), &scenario, &[kind.name()])?.with_rate(rate);
        let mut sink = recorder.run_sink(kind.name(), scenario.sim.dt);
        let metrics: Metrics = Simulation::new(&scenario).run(&mut sink);
        sink.finish(&metrics)?;
        let finished = recorder.finish()?;
        Ok((finished.file.unwrap_or_default(), serde_json::to_string(&metrics)?))
    })
    .map_err(value_error)
}

/// A Monte Carlo study (`quadsim montecarlo`'s): its draws depend on (seed, run index) only, so any
/// partition of its jobs into chunks, run anywhere, assembles into the same table.
#[pyclass(module = "quadsim._native", name = "MonteCarloStudy", frozen)]
struct PyMonteCarlo {
    /// The scenario as given; its model pinned for the draws (as the CLI does).
    scenario: Scenario,
    pinned: Scenario,
    study: MonteCarloStudy,
    /// The spellings given, for pickling.
    vary: Vec<String>,
    /// The fingerprint its chunks carry: the scenario and the options.
    fingerprint: u64,
}

#[pymethods]
impl PyMonteCarlo {
    #[new]
    #[pyo3(signature = (scenario, runs, vary, seed, controllers = None))]
    fn new(
        scenario: PyRef<'_, PyScenario>,
        runs: usize,
        vary: Vec<String>,
        seed: u64,
        controllers: Option<Vec<String>>,
    ) -> PyResult<Self> {
        if runs == 0 {
            return Err(PyValueError::new_err("runs: give at least one run"));
        }
        let variations: Vec<Variation> = vary
            .iter()
            .map(|v| v.parse::<Variation>().map_err(|e| PyValueError::new_err(format!("vary {v}: {e:#}"))))
            .collect::<PyResult<_>>()?;
        let controllers = match controllers {
            Some(names) if !names.is_empty() => names.iter().map(|c| controller(c)).collect::<PyResult<_>>()?,
            _ => vec![scenario.inner.controller.kind],
        };
        let study = MonteCarloStudy { runs, variations, seed, controllers };
        let pinned = montecarlo::pin_model(&scenario.inner);
        // A key that is not the scenario's, or a distribution outside its range, is an error now.
        montecarlo::draws(&pinned, &study.variations, seed, 0).map_err(value_error)?;
        let fingerprint =
            quadsim::record::fnv1a(format!("{}\n{}", pinned.to_toml(), fingerprint_of(&study)).as_bytes());
        Ok(Self { scenario: scenario.inner.clone(), pinned, study, vary, fingerprint })
    }

    /// The study's jobs: runs × controllers, controller-major (job j flies draw j mod runs).
    #[getter]
    fn jobs(&self) -> usize {
        self.study.jobs()
    }

    #[getter]
    fn controllers(&self) -> Vec<&'static str> {
        self.study.controllers.iter().map(|c| c.name()).collect()
    }

    /// Runs the jobs `jobs` (indices into the study) on all cores of this process, the GIL released;
    /// returns their rows as bytes for `finish`.
    fn run<'py>(&self, py: Python<'py>, jobs: Vec<usize>) -> PyResult<Bound<'py, PyBytes>> {
        let total = self.jobs();
        if let Some(j) = jobs.iter().find(|&&j| j >= total) {
            return Err(PyValueError::new_err(format!("job {j}: the study has jobs 0 to {}", total - 1)));
        }
        let wanted: BTreeSet<usize> = jobs.into_iter().collect();
        let bytes = py
            .detach(|| -> anyhow::Result<Vec<u8>> {
                let selected = montecarlo::select(&self.pinned, &self.study, |j| wanted.contains(&j))?;
                let rows = run_jobs(&self.pinned, &selected.jobs, "montecarlo")?;
                Chunk::new(self.fingerprint, &selected.indices, rows, selected.redrawn).encode()
            })
            .map_err(value_error)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// Assembles chunks that hold every job once into the study's table: `(rows_json, stats_json,
    /// redrawn, files)`, `rows` as `results.json`, `stats` as `summary.json`. With `out`, writes the
    /// folder `quadsim montecarlo --out` writes, through the same code.
    #[pyo3(signature = (chunks, out = None))]
    fn finish(
        &self,
        py: Python<'_>,
        chunks: Vec<Vec<u8>>,
        out: Option<PathBuf>,
    ) -> PyResult<(String, String, usize, Vec<String>)> {
        py.detach(|| -> anyhow::Result<(String, String, usize, Vec<String>)> {
            let chunks: Vec<Chunk> = chunks.iter().map(|c| Chunk::decode(c)).collect::<anyhow::Result<_>>()?;
            let (rows, redrawn) = quadsim::analysis::shard::assemble(chunks, self.fingerprint, self.jobs())?;
            let table = serde_json::to_string(&table_rows(&rows))?;
            let (stats, files) = match out {
                Some(out) => {
                    let out = Outputs::folder(out);
                    out.prepare()?;
                    let done = montecarlo::finish(&self.pinned, &self.study, &out, rows, redrawn, None)?;
                    (done.stats, done.files.iter().map(|f| f.display().to_string()).collect())
                }
                None => (montecarlo::summary(&rows, &self.study.controllers)?, Vec::new()),
            };
            Ok((table, serde_json::to_string(&stats)?, redrawn, files))
        })
        .map_err(value_error)
    }

    /// Run `run`'s draws as the scenario they give (its model pinned, as every job's), with the drawn keys
    /// as JSON (`{key: value}`) and how many draws fell outside their range and were drawn again: what a
    /// Python controller flies for that run, the same draws the built-in ones fly.
    fn draw(&self, run: usize) -> PyResult<(PyScenario, String, usize)> {
        if run >= self.study.runs {
            return Err(PyValueError::new_err(format!("run {run}: the study has runs 0 to {}", self.study.runs - 1)));
        }
        let draws =
            montecarlo::draws(&self.pinned, &self.study.variations, self.study.seed, run).map_err(value_error)?;
        let job = quadsim::analysis::Job { controller: self.pinned.controller.kind, keys: draws.keys.clone() };
        let scenario = job.scenario(&self.pinned).map_err(value_error)?;
        let keys: serde_json::Map<String, serde_json::Value> =
            draws.keys.iter().map(|(k, v)| (k.clone(), v.into())).collect();
        Ok((PyScenario { inner: scenario }, serde_json::Value::Object(keys).to_string(), draws.redrawn))
    }

    /// The study's statistics (`summary.json`'s entries) of the runs of a controller the study does not
    /// fly itself, named `name`, from their metrics as JSON.
    fn summary_of(&self, name: &str, metrics: Vec<String>) -> PyResult<String> {
        let runs: Vec<quadsim::Metrics> = metrics
            .iter()
            .map(|m| serde_json::from_str(m).map_err(|e| PyValueError::new_err(format!("metrics: {e}"))))
            .collect::<PyResult<_>>()?;
        let refs: Vec<&quadsim::Metrics> = runs.iter().collect();
        let stats = montecarlo::summary_of(name, &refs).map_err(value_error)?;
        serde_json::to_string(&stats).map_err(value_error)
    }

    /// Creates the folder `out` and checks it can be written, before any job flies (as the CLI does).
    fn check_out(&self, out: PathBuf) -> PyResult<()> {
        Outputs::folder(out).prepare().map(drop).map_err(value_error)
    }

    /// Pickled as what made it (Dask, multiprocessing): the scenario's TOML and the study's options.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let me = slf.get();
        let scenario = Bound::new(py, PyScenario { inner: me.scenario.clone() })?;
        let controllers: Vec<&str> = me.study.controllers.iter().map(|c| c.name()).collect();
        let args = (scenario, me.study.runs, me.vary.clone(), me.study.seed, controllers).into_pyobject(py)?;
        Ok((slf.get_type().into_any(), args))
    }
}

/// Every loop's margins and the observers' reports of `scenario`'s controller (`controller` instead, if
/// given), as JSON: `quadsim margins --json`'s content, from the same code.
#[pyfunction]
#[pyo3(signature = (scenario, controller=None))]
fn margins(scenario: &PyScenario, controller: Option<&str>) -> PyResult<String> {
    let mut s = scenario.inner.clone();
    if let Some(name) = controller {
        s.controller.kind = self::controller(name)?;
    }
    let loops = quadsim::analysis::margins::report(&s);
    let observers = quadsim::sim::observer_reports(&s);
    let json = serde_json::json!({ "controller": s.controller.kind.name(), "loops": loops, "observers": observers });
    Ok(json.to_string())
}

/// `quadsim export --lang`: `scenario`'s controller (`controller` instead, if given) as code in `lang` ("c"
/// or "rust"), with the replay of its run's first `replay_seconds` and the check, written as the new folder
/// `out` (refused where it exists). Returns the files written and the replay's control steps.
#[pyfunction]
#[pyo3(signature = (scenario, lang, out, controller=None, replay_seconds=None))]
fn export_code(
    py: Python<'_>,
    scenario: &PyScenario,
    lang: &str,
    out: PathBuf,
    controller: Option<&str>,
    replay_seconds: Option<f64>,
) -> PyResult<(Vec<String>, usize)> {
    use quadsim::codegen::{self, Language};
    let language = Language::from_name(lang).ok_or_else(|| {
        let names: Vec<&str> = Language::ALL.iter().map(|l| l.name()).collect();
        PyValueError::new_err(format!("lang {lang:?}: the languages are {}", names.join(", ")))
    })?;
    let kind = match controller {
        Some(name) => self::controller(name)?,
        None => scenario.inner.controller.kind,
    };
    let seconds = replay_seconds.unwrap_or(codegen::REPLAY_SECONDS);
    if !(seconds > 0.0 && seconds.is_finite()) {
        return Err(PyValueError::new_err(format!("replay_seconds {seconds}: give a positive number of seconds")));
    }
    let s = &scenario.inner;
    py.detach(|| -> anyhow::Result<(Vec<String>, usize)> {
        quadsim::support::output::check_new_folder("out", &out)?;
        let origin = format!("Exported by quadsim {} from Python (controller {kind}).", quadsim::VERSION);
        let export = codegen::export(s, kind, language, Some(seconds), &origin)?;
        quadsim::support::output::commit_folder("out", &out, &export.files)?;
        Ok((export.files.iter().map(|(name, _)| name.clone()).collect(), export.steps))
    })
    .map_err(value_error)
}

/// The core's version: a chunk is only assembled by the build that ran it.
#[pyfunction]
fn version() -> &'static str {
    quadsim::VERSION
}

/// Every controller quadsim flies, in its menus' order.
#[pyfunction]
fn controllers() -> Vec<&'static str> {
    ControllerKind::ALL.iter().map(|k| k.name()).collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyMonteCarlo>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(save_rrd, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(controllers, m)?)?;
    m.add_function(wrap_pyfunction!(margins, m)?)?;
    m.add_function(wrap_pyfunction!(export_code, m)?)?;
    m.add_function(wrap_pyfunction!(run_python, m)?)?;
    m.add_class::<PyMeasurement>()?;
    m.add_class::<PyReference>()?;
    Ok(())
}
