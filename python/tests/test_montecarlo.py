"""Monte Carlo from Python against `quadsim montecarlo`: the same table for the same seed, whatever the
executor and the chunking, a two-worker Dask cluster on loopback included."""

import json
import math
import os
import pickle
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import quadsim
from conftest import SCENARIOS, cli, without_wall_time

# A short paper run whose metric window begins at 1 s, so that every summarised metric has values.
SETTINGS = ["sim.duration=2.5", "metrics.transient=1"]
VARY = ["vehicle.mass=±20%", "vehicle.inertia[2]=normal(0.01, 0.02)", "disturbance.force.amplitude=uniform(0.5, 2)"]
CONTROLLERS = ["smc-ieso", "pid"]
RUNS, SEED = 9, 11


@pytest.fixture(scope="module")
def scenario():
    return quadsim.Scenario.load(str(SCENARIOS / "paper_spiral.toml"), SETTINGS)


@pytest.fixture(scope="module")
def cli_table(tmp_path_factory):
    """The CLI's folder for the study."""
    out = tmp_path_factory.mktemp("cli")
    args = ["montecarlo", SCENARIOS / "paper_spiral.toml", "--runs", RUNS, "--seed", SEED,
            "--controllers", ",".join(CONTROLLERS), "--out", out]
    for s in SETTINGS:
        args += ["--set", s]
    for v in VARY:
        args += ["--vary", v]
    done = cli(*args)
    (out.parent / "cli-output.txt").write_text(done.stdout + done.stderr)
    return out


def expected(cli_table: Path):
    rows = json.loads((cli_table / "results.json").read_text())
    stats = json.loads((cli_table / "summary.json").read_text())
    return without_wall_time(rows), stats


def study(scenario, **options):
    return quadsim.montecarlo(scenario, runs=RUNS, vary=VARY, seed=SEED, controllers=CONTROLLERS, **options)


def test_local_threads_give_the_clis_table(scenario, cli_table):
    result = study(scenario)
    rows, stats = expected(cli_table)
    assert len(result.rows) == RUNS * len(CONTROLLERS)
    assert without_wall_time(result.rows) == rows
    assert result.stats == stats
    # A normal(0.01, 0.02) inertia is sometimes drawn below the key's range and drawn again: the CLI prints
    # how many, and so many the Python study counts.
    assert result.redrawn > 0
    assert f"{result.redrawn} draws fell outside" in (cli_table.parent / "cli-output.txt").read_text()
    assert result.stat("thrust_max_n", "pid")["runs"] == RUNS


def test_out_writes_the_clis_folder(scenario, cli_table, tmp_path):
    result = study(scenario, out=str(tmp_path / "py"))
    mine = tmp_path / "py"
    assert sorted(p.name for p in mine.iterdir()) == sorted(p.name for p in cli_table.iterdir())
    for path in cli_table.iterdir():
        if path.name == "results.json":
            assert without_wall_time(json.loads((mine / path.name).read_text())) == expected(cli_table)[0]
        elif path.name == "results.csv":
            strip = lambda text: [line.split(",") for line in text.splitlines()]  # noqa: E731
            theirs, ours = strip(path.read_text()), strip((mine / path.name).read_text())
            wall = theirs[0].index("wall_time_s")
            assert [r[:wall] + r[wall + 1:] for r in ours] == [r[:wall] + r[wall + 1:] for r in theirs]
        else:
            assert (mine / path.name).read_bytes() == path.read_bytes(), path.name
    assert sorted(Path(f).name for f in result.files) == sorted(p.name for p in cli_table.iterdir())


@pytest.mark.parametrize("chunk_size", [1, 4, 100])
def test_any_chunking_gives_the_same_table(scenario, cli_table, chunk_size):
    with ThreadPoolExecutor(max_workers=3) as pool:
        result = study(scenario, executor=pool, chunk_size=chunk_size)
    assert without_wall_time(result.rows) == expected(cli_table)[0]
    assert result.stats == expected(cli_table)[1]
    assert result.redrawn == study(scenario).redrawn, "each draw's redraws count once, whatever the chunks"


def test_a_two_worker_dask_cluster_gives_the_clis_table(scenario, cli_table):
    """Two worker processes on loopback, no dashboard: each chunk is pickled, flown in a worker and sent
    back; the table equals the CLI's."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, worker_dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        pids = client.run(os.getpid)
        assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()
        assert all(address.startswith("tcp://127.0.0.1:") for address in pids)
        with distributed.get_task_stream(client) as tasks:
            result = study(scenario, executor=client.get_executor(), chunk_size=3)
        ran_on = {t["worker"] for t in tasks.data}
    assert without_wall_time(result.rows) == expected(cli_table)[0]
    assert result.stats == expected(cli_table)[1]
    assert result.redrawn == study(scenario).redrawn
    assert len(ran_on) == 2, f"both workers flew chunks: {ran_on}"


def test_studies_pickle_and_check_their_chunks(scenario):
    mc = quadsim.MonteCarloStudy(scenario, 4, VARY[:1], 3, CONTROLLERS)
    again = pickle.loads(pickle.dumps(mc))
    assert (again.jobs, again.controllers) == (8, CONTROLLERS)
    rows = lambda m: without_wall_time(json.loads(m.finish([m.run(list(range(8)))])[0]))  # noqa: E731
    assert rows(again) == rows(mc)
    with pytest.raises(ValueError, match="the chunks hold job 1 0 times"):
        mc.finish([mc.run([0]), mc.run(list(range(2, 8)))])
    with pytest.raises(ValueError, match="the chunks hold job 3 2 times"):
        mc.finish([mc.run(list(range(8))), mc.run([3])])
    with pytest.raises(ValueError, match="job 8: the study has jobs 0 to 7"):
        mc.run([8])
    with pytest.raises(ValueError, match="not a quadsim chunk"):
        mc.finish([b"not cbor"])


def test_bad_studies_are_the_clis_errors(scenario, tmp_path):
    done = cli("montecarlo", SCENARIOS / "paper_spiral.toml", "--runs", 2, "--vary", "vehicle.mas=±20%",
               "--out", tmp_path, check=False)
    with pytest.raises(ValueError) as raised:
        quadsim.montecarlo(scenario, runs=2, vary=["vehicle.mas=±20%"])
    assert done.returncode != 0
    assert "vehicle.mas" in str(raised.value)
    assert str(raised.value) in done.stderr, f"python: {raised.value}\ncli: {done.stderr}"
    with pytest.raises(ValueError, match="runs: give at least one run"):
        quadsim.montecarlo(scenario, runs=0)
    with pytest.raises(ValueError, match="vary vehicle.mass=20"):
        quadsim.montecarlo(scenario, runs=2, vary=["vehicle.mass=20"])
    with pytest.raises(ValueError, match="not a controller"):
        quadsim.montecarlo(scenario, runs=2, controllers=["lqr"])


def test_a_python_controller_flies_every_draw_as_the_built_in_it_ports(tmp_path):
    """A Python controller in ``controllers`` flies the study's draws: the Python port of the built-in PID
    gives the built-in's rows (the same drawn keys, its metrics to 1e-9) and statistics; ``out=`` with a
    Python controller is refused, nothing written."""
    from test_controllers import PortedPid

    s = quadsim.Scenario.load(str(SCENARIOS / "paper_spiral.toml"),
                              ["sim.duration=4", "metrics.transient=2", "controller.kind=pid"])

    class Port(PortedPid):
        def reset(self):  # each draw starts the controller afresh, as the built-in's is built afresh
            PortedPid.__init__(self, s)

    port = Port(s)
    vary = ["vehicle.mass=±20%", "vehicle.inertia=±10%"]
    m = quadsim.montecarlo(s, runs=3, vary=vary, seed=7, controllers=["pid", port])
    builtin = [r for r in m.rows if r["controller"] == "pid"]
    ported = [r for r in m.rows if r["controller"] == "pid (python port)"]
    assert len(builtin) == len(ported) == 3
    masses = {r["vehicle.mass"] for r in builtin}
    assert len(masses) == 3, "three different draws"
    for b, p in zip(builtin, ported):
        assert (b["vehicle.mass"], b["vehicle.inertia"], b["sim.seed"]) == (p["vehicle.mass"], p["vehicle.inertia"], p["sim.seed"])
        for key in ("position_rmse_m", "attitude_rmse_deg", "thrust_max_n"):
            assert p[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12), key
    metrics = {st["metric"] for st in m.stats}
    assert len(metrics) > 3
    for metric in metrics:
        b, p = m.stat(metric, "pid"), m.stat(metric, "pid (python port)")
        assert p["runs"] == b["runs"] == 3
        for field in ("mean", "p50", "max", "diverged_fraction"):
            if b[field] is None or (isinstance(b[field], float) and math.isnan(b[field])):
                continue
            assert p[field] == pytest.approx(b[field], rel=1e-9, abs=1e-12), (metric, field)
    with pytest.raises(ValueError, match="built-in controllers only"):
        quadsim.montecarlo(s, runs=2, vary=vary, controllers=[port], out=str(tmp_path / "mc"))
    assert not (tmp_path / "mc").exists()
