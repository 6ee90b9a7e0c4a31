"""Type stubs of quadsim's Rust core (quadsim._native). Use it through the quadsim package."""

from typing import Any, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

_Flown = Tuple[str, List[Tuple[str, List[str], npt.NDArray[np.float64], npt.NDArray[np.float64]]]]

class Scenario:
    """A scenario: the paper's experiment, a file, or either edited key by key with the file's checks."""

    @staticmethod
    def load(path: str, settings: Sequence[str] = ...) -> "Scenario":
        """Reads a TOML scenario and applies ``settings`` ("KEY=VALUE", as ``--set``). ``OSError`` when the
        file cannot be read, ``ValueError`` (the CLI's message) when it is not a valid scenario."""
    @staticmethod
    def paper() -> "Scenario":
        """The paper's experiment (Section 4.1, Tables 2-3)."""
    @staticmethod
    def from_toml(text: str, source: str = ...) -> "Scenario":
        """A scenario from TOML text (``to_toml``, ``quadsim show``)."""
    def set(self, key: str, value: Any) -> None:
        """Sets one key (``controller.position.k_s``, ``vehicle.inertia[2]``) to a bool, int, float, str,
        sequence (list, tuple, numpy array) or dict, with ``--set``'s checks; ``ValueError`` with ``--set``'s
        message, the scenario unchanged, when the value is not allowed."""
    def get(self, key: str) -> Any:
        """The current value of a key: a float, an int or a list of floats."""
    def to_toml(self) -> str:
        """The effective scenario, every key explicit; ``quadsim run`` loads it as it is."""
    def warnings(self) -> List[str]:
        """What is valid but probably not what was meant."""
    def copy(self) -> "Scenario": ...
    @property
    def description(self) -> str: ...
    @property
    def controller(self) -> str:
        """The controller it flies: smc-ieso, smc-eso, smc, pid, pid-eso, se3, se3-eso, px4 or none."""
    def __eq__(self, other: object) -> bool: ...

class MonteCarloStudy:
    """A Monte Carlo study: ``runs`` draws × controllers, whose jobs can run in any chunks anywhere."""

    def __init__(self, scenario: Scenario, runs: int, vary: Sequence[str], seed: int,
                 controllers: Optional[Sequence[str]] = ...) -> None: ...
    @property
    def jobs(self) -> int:
        """runs × controllers; job j flies draw j mod runs with controller j // runs."""
    @property
    def controllers(self) -> List[str]: ...
    def run(self, jobs: Sequence[int]) -> bytes:
        """Runs these jobs on all local cores, the GIL released; their rows, for ``finish``."""
    def draw(self, run: int) -> Tuple[Scenario, str, int]:
        """Run ``run``'s drawn scenario, its drawn keys as JSON, and its redraws."""
    def summary_of(self, name: str, metrics: Sequence[str]) -> str:
        """``summary.json``'s entries for the runs (metrics as JSON) of a controller named ``name``."""
    def check_out(self, out: str) -> None:
        """Creates the folder ``out`` and checks it is writable."""
    def finish(self, chunks: Sequence[bytes], out: Optional[str] = ...) -> Tuple[str, str, int, List[str]]:
        """(rows JSON, stats JSON, redrawn, files) from chunks holding every job once; ``out`` writes the
        CLI's folder."""

def run(scenario: Scenario, controller: Optional[str] = ..., trace: bool = ..., rate: Optional[float] = ...) -> _Flown:
    """(metrics JSON, [(entity path, names, t, values)]), the GIL released."""
def compare(scenario: Scenario, controllers: Sequence[str], trace: bool = ...,
            rate: Optional[float] = ...) -> List[_Flown]: ...
def save_rrd(scenario: Scenario, path: str, controller: Optional[str] = ...,
             rate: Optional[float] = ...) -> Tuple[str, str]:
    """Flies the scenario into a recording, as ``quadsim run --rrd``: (path written, metrics JSON)."""
def version() -> str: ...
def controllers() -> List[str]: ...
def margins(scenario: Scenario, controller: Optional[str] = ...) -> str: ...
def export_code(scenario: Scenario, lang: str, out: str, controller: Optional[str] = ...,
                replay_seconds: Optional[float] = ...) -> Tuple[List[str], int]: ...

class Measurement:
    t: float
    position: Any
    velocity: Any
    attitude: Any
    body_rate: Any
    euler_rates: Any

class Reference:
    position: Any
    velocity: Any
    acceleration: Any
    yaw: float
    yaw_rate: float
    yaw_acceleration: float

def run_python(scenario: Scenario, controller: Any, trace: bool = ...,
               rate: Optional[float] = ...) -> Tuple[str, list, Optional[str]]: ...
