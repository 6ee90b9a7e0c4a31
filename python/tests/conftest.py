"""Shared helpers: the CLI these tests hold the package against, and Rerun's own reader of recordings."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"


def quadsim_cli() -> Path:
    """The CLI built from the same tree (`cargo build --release`, or the test build); QUADSIM overrides."""
    path = Path(os.environ.get("QUADSIM", ROOT / "target" / "release" / "quadsim"))
    if not path.exists():
        pytest.fail(f"{path}: no quadsim CLI to compare with; run `cargo build --release` first (or set QUADSIM)")
    return path


def cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Runs `quadsim ARGS...`; its output as text."""
    done = subprocess.run([str(quadsim_cli()), *map(str, args)], capture_output=True, text=True)
    if check and done.returncode != 0:
        raise AssertionError(f"quadsim {' '.join(map(str, args))} failed ({done.returncode}):\n{done.stderr}")
    return done


def without_wall_time(value):
    """A metrics object, or a list of rows, with the wall times taken out (they differ between runs)."""
    if isinstance(value, list):
        return [without_wall_time(v) for v in value]
    return {k: v for k, v in value.items() if k != "wall_time_s"}


def without_margins(metrics: dict) -> dict:
    """The CLI's ``--metrics`` file less its ``loop_margins`` (the loop model's margins, which Python's runs
    leave to ``quadsim.margins``)."""
    return {k: v for k, v in metrics.items() if k != "loop_margins"}


def cli_metrics(tmp_path: Path, scenario: Path, *args: str) -> dict:
    out = tmp_path / "cli-metrics.json"
    cli("run", scenario, *args, "--metrics", out)
    return without_margins(json.loads(out.read_text()))


def recorded_series(path: Path) -> dict:
    """Every time series of a recording, as Rerun's own reader (rerun-sdk) decodes it: entity path (without
    the leading /) -> (names, [(sim_time ns, values)] in time order)."""
    import pyarrow as pa
    from rerun.experimental import RrdReader

    names, rows = {}, {}
    for chunk in RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        entity = chunk.entity_path.lstrip("/")
        if "SeriesLines:names" in batch.schema.names:
            names[entity] = batch.column("SeriesLines:names").to_pylist()[0]
        if "Scalars:scalars" in batch.schema.names:
            t = batch.column("sim_time").cast(pa.int64()).to_pylist()
            rows.setdefault(entity, []).extend(zip(t, batch.column("Scalars:scalars").to_pylist()))
    return {e: (names.get(e), sorted(r, key=lambda x: x[0])) for e, r in rows.items()}
