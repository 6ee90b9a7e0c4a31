"""quadsim from Python: the simulator's own core (the Rust crate, through PyO3), not a second model.

    import quadsim
    s = quadsim.Scenario.paper()
    s.set("sim.duration", 10.0)
    s.set("controller.position.k_s", [1.0, 1.0, 1.0])   # the checks of --set; errors name this call
    r = quadsim.run(s)                                    # the GIL is released while it flies
    r.metrics["position_rmse_after_transient_m"]          # the keys of `quadsim run --metrics`
    r.trace["position/error"]["x"]                        # numpy, named like the recording's entities
    r.save_rrd("paper.rrd")                               # as `quadsim run --rrd`

    mc = quadsim.montecarlo(s, runs=200, vary=["vehicle.mass=±20%"], seed=7,
                            executor=client.get_executor())   # any Executor; same table as the CLI's

A Monte Carlo draw depends on (seed, run index) only, so the table is the same bit for bit whatever the
executor and the chunking: local threads, a `concurrent.futures` pool, Dask, Ray.
"""

from __future__ import annotations

import json
import math
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import Measurement, MonteCarloStudy, Reference, Scenario

__all__ = [
    "CONTROLLERS",
    "ControllerError",
    "Measurement",
    "Reference",
    "MonteCarlo",
    "MonteCarloStudy",
    "Run",
    "Scenario",
    "Series",
    "compare",
    "export_code",
    "margins",
    "montecarlo",
    "run",
]

__version__: str = _native.version()


def __dir__() -> List[str]:
    """The package's public names (``__all__``), not the helpers and imports it uses."""
    return sorted(__all__ + ["__version__"])

#: Every controller with feedback quadsim flies (the core's list, without the open-loop `none`).
CONTROLLERS: Tuple[str, ...] = tuple(c for c in _native.controllers() if c != "none")


class Series:
    """One entity's time series as the recording holds it.

    ``t`` has shape (n,) (simulated seconds, the recording's ``sim_time``), ``values`` (n, k), one column per
    name in ``names`` (``"x"``, ``"u1"``, ``"φ"``). ``series["x"]`` is a column by name, ``series[0]`` by
    position.
    """

    __slots__ = ("path", "names", "t", "values")

    def __init__(self, path: str, names: List[str], t: np.ndarray, values: np.ndarray) -> None:
        self.path = path
        self.names = names
        self.t = t
        self.values = values

    def __getitem__(self, column: Union[str, int]) -> np.ndarray:
        if isinstance(column, str):
            if column not in self.names:
                raise KeyError(f"{self.path} has no series {column!r}; it has {', '.join(self.names)}")
            column = self.names.index(column)
        return self.values[:, column]

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        span = f"t = {self.t[0]:g} to {self.t[-1]:g} s" if len(self.t) else "empty"
        return f"Series({self.path!r}, names={self.names}, {len(self.t)} samples, {span})"

    def to_pandas(self) -> Any:
        """A pandas DataFrame indexed by ``t`` (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.values, index=pd.Index(self.t, name="t"), columns=self.names)


def _series(flown: List[Tuple[str, List[str], np.ndarray, np.ndarray]]) -> Dict[str, Series]:
    return {path: Series(path, names, t, values) for path, names, t, values in flown}


class Run:
    """One flown run: its ``metrics`` (a dict with the keys of ``quadsim run --metrics``) and its ``trace``
    (entity path -> :class:`Series`, empty when run with ``trace=False``)."""

    def __init__(self, scenario: Scenario, metrics: Dict[str, Any], trace: Dict[str, Series],
                 rate: Optional[float]) -> None:
        self.scenario = scenario
        self.metrics = metrics
        self.trace = trace
        self._rate = rate

    @property
    def controller(self) -> str:
        """The name of the controller that flew: a built-in one's, or a Python controller's."""
        return self.metrics.get("controller", self.scenario.controller)

    @property
    def diverged(self) -> bool:
        return bool(self.metrics.get("diverged"))

    def save_rrd(self, path: str, rate: Optional[float] = None) -> str:
        """Writes the run's Rerun recording to ``path``, as ``quadsim run --rrd`` does (``rate`` as
        ``--rrd-rate``; default the run's own); returns the path written.

        The run is flown again into the file (runs are deterministic, and a Run keeps no recording in
        memory); a run that came out different would raise ``RuntimeError``.
        """
        if self.controller != self.scenario.controller:
            raise ValueError(f"{path}: a run flown by the Python controller {self.controller!r} is not flown again "
                             "into a recording; use a built-in controller's run")
        written, metrics = _native.save_rrd(self.scenario, str(path), rate=rate if rate is not None else self._rate)
        again, before = json.loads(metrics), dict(self.metrics)
        again.pop("wall_time_s", None)
        before.pop("wall_time_s", None)
        if json.dumps(again, sort_keys=True) != json.dumps(before, sort_keys=True):
            raise RuntimeError(f"{path}: the run flown again for the recording differs from this one")
        return written

    def __repr__(self) -> str:
        status = "diverged" if self.diverged else "ok"
        return f"Run({self.controller}, {self.metrics.get('sim_time_s', 0):g} s, {status}, {len(self.trace)} series)"


def _flown(scenario: Scenario, controller: Optional[str], result: Tuple[str, list], rate: Optional[float]) -> Run:
    metrics, series = result
    flown = scenario.copy()
    if controller is not None:
        flown.set("controller.kind", controller)
    return Run(flown, json.loads(metrics), _series(series), rate)


class ControllerError(RuntimeError):
    """A Python controller stopped its run: it raised, or returned what is not a command. The message says
    when and why (with the traceback); ``run`` is the run up to then, its outputs whole."""

    def __init__(self, message: str, run: "Run") -> None:
        super().__init__(message)
        self.run = run


def run(scenario: Scenario, controller: Any = None, *, trace: bool = True,
        rate: Optional[float] = None) -> Run:
    """Flies ``scenario`` with its own controller, with a built-in one named by ``controller``, or with
    ``controller`` itself: any object with ``command(measurement, reference) -> (thrust, torque)`` (numpy
    arrays or plain floats: a thrust in N and three torques in N·m, or four numbers; a third element, the
    attitude command (φ_d, θ_d, ψ_d) in rad, is what the attitude metrics and plots measure against),
    called at the control rate inside the same loop as the built-in ones (sensors, estimator, latency,
    rotors). Its ``reset()``, if it has one, is called first; its ``observe(h, measurement, applied,
    clamped)``, if it has one, after each command (the thrust and torques in effect over the period, and
    whether the rotors could not give what was asked); its ``name``, if it has one, names the run. A
    :class:`Measurement` has ``t``, ``position``, ``velocity``, ``attitude`` (ZYX Euler angles),
    ``body_rate`` and ``euler_rates``; a :class:`Reference` ``position``, ``velocity``, ``acceleration``,
    ``yaw``, ``yaw_rate`` and ``yaw_acceleration`` (SI units, radians).

    ``trace=True`` keeps every series the recording would hold (about 60 columns at every step: ~30 MB
    for the 60 s paper run); ``rate`` thins them as ``--rrd-rate`` does. The GIL is released while it
    flies (between a Python controller's calls). A Python controller that raises or returns something
    that is not a finite command raises :class:`ControllerError`.
    """
    if controller is None or isinstance(controller, str):
        return _flown(scenario, controller, _native.run(scenario, controller, trace, rate), rate)
    metrics, series, failure = _native.run_python(scenario, controller, trace, rate)
    flown = Run(scenario.copy(), json.loads(metrics), _series(series), rate)
    if failure is not None:
        raise ControllerError(failure, flown)
    return flown


def export_code(scenario: Scenario, lang: str, out: Any, *, controller: Optional[str] = None,
                replay_seconds: Optional[float] = None) -> List[str]:
    """``quadsim export --lang``: the scenario's controller (or ``controller``) as code for a flight computer,
    ``lang`` ``"c"`` (C99) or ``"rust"`` (a ``no_std`` crate), with ``replay.csv`` (the run's first
    ``replay_seconds``, default 10) and the check that replays it, written as the new folder ``out``
    (refused where it exists). Returns the files' names, relative to ``out``."""
    files, _steps = _native.export_code(scenario, lang, str(out), controller, replay_seconds)
    return files


def margins(scenario: Scenario, controller: Optional[str] = None) -> Dict[str, Any]:
    """Every loop's gain, phase and delay margins and the observers' poles, as ``quadsim margins --json``
    writes them: ``{"controller", "loops": [{"name", "gain_margin_db", ...}], "observers": [...]}``."""
    return json.loads(_native.margins(scenario, controller))


def _name_of(controller: Any) -> str:
    """A Python controller's name in tables: its ``name``, or its class's name."""
    return getattr(controller, "name", None) or type(controller).__name__


def _same_name(name: str) -> ValueError:
    return ValueError(f"controllers: two runs named {name!r}; give the Python controller a distinct name")


def compare(scenario: Scenario, controllers: Sequence[Any] = CONTROLLERS, *, trace: bool = True,
            rate: Optional[float] = None) -> Dict[str, Run]:
    """Flies ``scenario`` with each controller: controller name -> :class:`Run`, in the order given. The
    built-in ones (named) fly in parallel on all cores; a Python controller (any object ``run`` flies) flies
    after them, in this thread, keyed by its ``name`` (or its class's name). A Python controller that fails
    raises :class:`ControllerError`, as ``run`` does."""
    controllers = list(controllers)
    named = [c for c in controllers if isinstance(c, str)]
    results = _native.compare(scenario, named, trace, rate) if named else []
    flown = {c: _flown(scenario, c, r, rate) for c, r in zip(named, results)}
    out: Dict[str, Run] = {}
    for c in controllers:
        if isinstance(c, str):
            out[c] = flown[c]
            continue
        name = _name_of(c)
        if name in out or name in named:
            raise _same_name(name)
        out[name] = run(scenario, controller=c, trace=trace, rate=rate)
    return out


class MonteCarlo:
    """A Monte Carlo study's outcome: ``rows`` as ``results.json`` (one dict per run: controller, drawn keys,
    metrics), ``stats`` as ``summary.json``, ``redrawn`` (draws outside their key's range, drawn again) and
    ``files`` (written with ``out=``)."""

    def __init__(self, rows: List[Dict[str, Any]], stats: List[Dict[str, Any]], redrawn: int,
                 files: List[str]) -> None:
        self.rows = rows
        self.stats = stats
        self.redrawn = redrawn
        self.files = files

    def stat(self, metric: str, controller: str) -> Dict[str, Any]:
        """The statistics of ``metric`` (one of ``summary.json``'s) for ``controller``."""
        for s in self.stats:
            if s["metric"] == metric and s["controller"] == controller:
                return s
        raise KeyError(f"no statistics of {metric} for {controller}")

    def to_pandas(self) -> Any:
        """The rows as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.rows)

    def __repr__(self) -> str:
        return f"MonteCarlo({len(self.rows)} runs, {self.redrawn} redrawn)"


def _run_chunk(task: Tuple[MonteCarloStudy, List[int]]) -> bytes:
    """One chunk of a study, on whatever worker the executor chose (module-level: it pickles)."""
    study, jobs = task
    return study.run(jobs)


def _variations(vary: Union[Iterable[str], Mapping[str, str]]) -> List[str]:
    if isinstance(vary, str):
        return [vary]
    if isinstance(vary, Mapping):
        return [f"{key}={dist}" for key, dist in vary.items()]
    return list(vary)


def montecarlo(scenario: Scenario, runs: int = 100, vary: Union[Iterable[str], Mapping[str, str]] = (),
               seed: int = 1, *, controllers: Optional[Sequence[Any]] = None, executor: Any = None,
               chunk_size: Optional[int] = None, out: Optional[str] = None) -> MonteCarlo:
    """``quadsim montecarlo``: ``runs`` seeded draws of the ``vary`` keys (``"vehicle.mass=±20%"``,
    ``"KEY=uniform(a,b)"``, ``"KEY=normal(mean,std)"``, or a dict ``{KEY: DIST}``), each flown by every
    controller (default: the scenario's) on the same draws; the plant is drawn, the controller's model stays.

    ``controllers`` may hold Python controllers (any object ``run`` flies) beside the built-in ones' names:
    each flies every draw in this thread, after the built-in ones, keyed by its ``name`` (or its class's
    name); its rows and statistics are made as the built-in ones' are. A Python controller that fails
    raises :class:`ControllerError`, as ``run`` does. ``out`` (the CLI's folder) takes built-in ones only.

    With ``executor=None`` the built-in runs go to all local cores (the GIL released). Given any executor with
    ``map(fn, iterable)`` — a ``concurrent.futures`` pool, ``distributed.Client(...).get_executor()``,
    ``ray.util.multiprocessing.Pool`` — chunks of ``chunk_size`` run indices (default: about 32 chunks,
    at most 256 runs each) are mapped over it; the workers need this same quadsim installed. Draws depend
    on (seed, run index) only: the table is the same whatever the executor and the chunking, and the same
    as the CLI's. ``out`` writes the folder ``quadsim montecarlo --out`` writes.
    """
    given = list(controllers) if controllers is not None else []
    named = [c for c in given if isinstance(c, str)]
    python = [c for c in given if not isinstance(c, str)]
    if python and out is not None:
        raise ValueError("out: the folder quadsim montecarlo writes holds built-in controllers only; with a "
                         "Python controller, write MonteCarlo.to_pandas() (or .rows, .stats) yourself")
    names = [_name_of(c) for c in python]
    for i, name in enumerate(names):
        if name in named or name in names[:i]:
            raise _same_name(name)
    # The study draws for every controller; with Python controllers alone it flies none of its own.
    study = MonteCarloStudy(scenario, runs, _variations(vary), seed, named or None)
    if out is not None:
        study.check_out(str(out))  # before anything flies, as the CLI does
    rows: List[Dict[str, Any]] = []
    stats: List[Dict[str, Any]] = []
    redrawn, files = 0, []
    if named or not python:
        jobs = list(range(study.jobs))
        if executor is None:
            chunks = [study.run(jobs)]
        else:
            size = chunk_size if chunk_size is not None else min(256, max(1, math.ceil(len(jobs) / 32)))
            if size < 1:
                raise ValueError(f"chunk_size {size}: give at least 1")
            tasks = [(study, jobs[i:i + size]) for i in range(0, len(jobs), size)]
            chunks = list(executor.map(_run_chunk, tasks))
        table, summary, redrawn, files = study.finish(chunks, None if out is None else str(out))
        rows, stats = json.loads(table), json.loads(summary)
    if python:
        draws = [study.draw(i) for i in range(runs)]
        if not named:
            redrawn = sum(d[2] for d in draws)
        for controller, name in zip(python, names):
            flown = [run(drawn, controller=controller, trace=False).metrics for drawn, _, _ in draws]
            for (_, keys, _), metrics in zip(draws, flown):
                row: Dict[str, Any] = {"controller": name, **json.loads(keys)}
                row.update((k, v) for k, v in metrics.items() if k not in ("controller", "observers"))
                rows.append(row)
            stats.extend(json.loads(study.summary_of(name, [json.dumps(m) for m in flown])))
    return MonteCarlo(rows, stats, redrawn, files)
