"""The docs' Python example (docs/src/python.md) runs as a new user would run it, and its numbers are the
CLI's."""

import json
import os
import re

import pytest

from conftest import ROOT, cli, without_margins, without_wall_time


def readme_example() -> str:
    section = (ROOT / "docs" / "src" / "python.md").read_text().split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert blocks, "docs/src/python.md has no python block"
    return blocks[0]


def test_the_readme_example_runs_and_agrees_with_the_cli(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    os.symlink(ROOT / "scenarios", tmp_path / "scenarios")
    names = {}
    exec(compile(readme_example(), "docs/src/python.md", "exec"), names)
    assert (tmp_path / "sweep.png").stat().st_size > 0
    assert (tmp_path / "best.rrd").stat().st_size > 0
    k = names["best"]
    out = tmp_path / "cli.json"
    cli("run", ROOT / "scenarios" / "paper_spiral.toml", "--set", "sim.duration=20", "--set", "metrics.transient=5",
        "--set", f"controller.position.k_s=[{k!r}, {k!r}, {k!r}]", "--metrics", out)
    best = names["runs"][names["gains"].index(k)]
    assert without_wall_time(best.metrics) == without_wall_time(without_margins(json.loads(out.read_text())))
