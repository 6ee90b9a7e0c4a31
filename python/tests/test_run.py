"""The package against the CLI built from the same tree: the same scenario gives the same numbers, the
same series as the recording holds, the same messages; the GIL is released while simulating."""

import json
import pickle
import subprocess
import threading
import time

import numpy as np
import pytest

import quadsim
from conftest import SCENARIOS, cli, cli_metrics, recorded_series, without_margins, without_wall_time

# Short runs keep the suite quick; the scenarios keep their worlds (wind, sensors, faults).
SHORT = ["sim.duration=3"]


@pytest.mark.parametrize(
    "name,controller",
    [("paper_spiral", None), ("paper_spiral", "pid-eso"), ("mocap_mems", None), ("rotor_fault", "smc"),
     ("tilt_recovery", "px4"), ("hover_gust", "se3-eso")],
)
def test_metrics_equal_the_cli(tmp_path, name, controller):
    path = SCENARIOS / f"{name}.toml"
    scenario = quadsim.Scenario.load(str(path), SHORT)
    run = quadsim.run(scenario, controller, trace=False)
    args = ["--set", SHORT[0]] + (["--controller", controller] if controller else [])
    assert without_wall_time(run.metrics) == without_wall_time(cli_metrics(tmp_path, path, *args))
    assert run.controller == (controller or scenario.controller)
    assert run.trace == {}


def test_edits_fly_like_set(tmp_path):
    """`Scenario.set` with Python values (a list, a numpy array, an int) flies as `--set` does."""
    scenario = quadsim.Scenario.paper()
    scenario.set("sim.duration", 2)
    scenario.set("controller.position.k_s", [1.0, 1.5, 2.0])
    scenario.set("vehicle.inertia", np.array([0.02, 0.02, 0.04]))
    assert scenario.get("controller.position.k_s") == [1.0, 1.5, 2.0]
    file = tmp_path / "edited.toml"
    file.write_text(scenario.to_toml())
    edits = ["sim.duration=2", "controller.position.k_s=[1.0, 1.5, 2.0]", "vehicle.inertia=[0.02, 0.02, 0.04]"]
    expected = cli_metrics(tmp_path, SCENARIOS / "paper_spiral.toml", *[a for e in edits for a in ("--set", e)])
    assert without_wall_time(quadsim.run(scenario, trace=False).metrics) == without_wall_time(expected)
    # The TOML it writes loads back as the same scenario, in Python and in the CLI.
    assert quadsim.Scenario.load(str(file)) == scenario
    assert without_wall_time(cli_metrics(tmp_path, file)) == without_wall_time(expected)


@pytest.mark.parametrize(
    "key,value,assignment",
    [
        ("controller.position.k_s", -1, "controller.position.k_s=-1"),
        ("controller.position.k_sx", 1.0, "controller.position.k_sx=1.0"),
        ("vehicle.mass", "heavy", 'vehicle.mass="heavy"'),
        ("sim.dt", 0.0, "sim.dt=0.0"),
    ],
)
def test_set_errors_are_the_clis(key, value, assignment):
    scenario = quadsim.Scenario.paper()
    before = scenario.to_toml()
    with pytest.raises(ValueError) as raised:
        scenario.set(key, value)
    done = cli("show", SCENARIOS / "paper_spiral.toml", "--set", assignment, check=False)
    assert done.returncode != 0
    # The same reason; each names its own call: `Scenario.set('KEY', VALUE)`, `--set KEY=VALUE`.
    ours = str(raised.value)
    assert ours.startswith(f"Scenario.set({key!r}, {value!r}): "), ours
    why = ours.split(": ", 1)[1]
    assert f"--set {assignment}: {why}" in done.stderr, f"python: {raised.value}\ncli: {done.stderr}"
    assert scenario.to_toml() == before, "a refused edit changed the scenario"


def test_load_errors(tmp_path):
    with pytest.raises(OSError, match="cannot read the scenario"):
        quadsim.Scenario.load(str(tmp_path / "missing.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle]\nmass = -3\n")
    with pytest.raises(ValueError) as raised:
        quadsim.Scenario.load(str(bad))
    done = cli("show", bad, check=False)
    assert str(raised.value) in done.stderr
    with pytest.raises(ValueError, match="not a controller; choose one of smc-ieso"):
        quadsim.run(quadsim.Scenario.paper(), "lqr")
    with pytest.raises(TypeError):
        quadsim.Scenario.paper().set("sim.duration", object())


@pytest.mark.parametrize("name,rate", [("paper_spiral", None), ("mocap_mems", None), ("rotor_fault", 50.0)])
def test_trace_is_what_the_recording_holds(tmp_path, name, rate):
    """Every series of the trace equals the recording's entity of that path, sample by sample, as Rerun's
    reader decodes the CLI's file; and the recording has no time series the trace lacks."""
    path = SCENARIOS / f"{name}.toml"
    rrd = tmp_path / "cli.rrd"
    args = ["--set", SHORT[0], "--rrd", rrd] + (["--rrd-rate", str(rate)] if rate else [])
    cli("run", path, *args)
    recorded = recorded_series(rrd)
    run = quadsim.run(quadsim.Scenario.load(str(path), SHORT), rate=rate)
    assert set(run.trace) == set(recorded)
    for entity, series in run.trace.items():
        names, rows = recorded[entity]
        assert series.names == names, entity
        assert series.values.shape == (len(rows), len(names)), entity
        assert [round(t * 1e9) for t in series.t] == [t for t, _ in rows], entity
        assert series.values.tolist() == [v for _, v in rows], entity
    error = run.trace["position/error"]
    np.testing.assert_array_equal(error["x"], error.values[:, 0])
    assert error.t[1] - error.t[0] == pytest.approx(1 / rate if rate else 0.001)


def test_save_rrd_equals_the_clis_recording(tmp_path):
    scenario = quadsim.Scenario.load(str(SCENARIOS / "mocap_mems.toml"), SHORT)
    run = quadsim.run(scenario, "smc-eso", trace=False)
    mine = run.save_rrd(str(tmp_path / "py.rrd"))
    assert mine == str(tmp_path / "py.rrd")
    cli("run", SCENARIOS / "mocap_mems.toml", "--set", SHORT[0], "--controller", "smc-eso", "--rrd", tmp_path / "cli.rrd")
    assert recorded_series(tmp_path / "py.rrd") == recorded_series(tmp_path / "cli.rrd")
    verified = subprocess.run(["rerun", "rrd", "verify", str(tmp_path / "py.rrd")], capture_output=True, text=True)
    assert verified.returncode == 0, verified.stderr
    # An output that is not ours to replace is refused and left alone.
    folder = tmp_path / "a-folder"
    folder.mkdir()
    with pytest.raises(ValueError, match="save_rrd"):
        run.save_rrd(str(folder))
    assert folder.is_dir()


def test_compare_equals_the_cli(tmp_path):
    scenario = quadsim.Scenario.load(str(SCENARIOS / "paper_spiral.toml"), SHORT)
    runs = quadsim.compare(scenario, ["smc-ieso", "smc-eso", "pid", "px4"], trace=False)
    out = tmp_path / "compare.json"
    cli("compare", SCENARIOS / "paper_spiral.toml", "--set", SHORT[0], "--controllers", "smc-ieso,smc-eso,pid,px4",
        "--metrics", out)
    expected = json.loads(out.read_text())
    assert list(runs) == ["smc-ieso", "smc-eso", "pid", "px4"]
    assert {c: without_wall_time(r.metrics) for c, r in runs.items()} == \
        {c: without_wall_time(without_margins(m)) for c, m in expected.items()}
    # The file's loop margins, per controller, are quadsim.margins' (one code).
    for c, m in expected.items():
        assert m["loop_margins"] == quadsim.margins(scenario, c)["loops"]
    # Every loop has margins, x and y of PX4's cascade included.
    px4 = {loop["name"]: loop for loop in expected["px4"]["loop_margins"]}
    assert px4["position x"]["not_linear"] is None and px4["position x"]["stable"], px4["position x"]


def test_scenarios_pickle():
    scenario = quadsim.Scenario.paper()
    scenario.set("controller.kind", "pid")
    again = pickle.loads(pickle.dumps(scenario))
    assert again == scenario and again.controller == "pid"


def test_the_gil_is_released_while_simulating():
    """While one thread is inside the core flying a 60 s run, the main thread keeps running Python: were the
    GIL held, it would get no turn for the whole call (one gap as long as the call)."""
    scenario = quadsim.Scenario.paper()
    window = {}

    def fly():
        window["start"] = time.perf_counter()
        quadsim._native.run(scenario, None, False, None)
        window["end"] = time.perf_counter()

    worker = threading.Thread(target=fly)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    start, end = window["start"], window["end"]
    inside = [start] + [t for t in ticks if start < t < end] + [end]
    longest = max(b - a for a, b in zip(inside, inside[1:]))
    assert longest < 0.25 * (end - start), f"the main thread waited {longest:.3f} s of a {end - start:.3f} s call"


@pytest.mark.parametrize("name,controller", [("pitch_step", "pid"), ("rotor_limits", None), ("mocap_mems", None)])
def test_margins_equal_the_clis(tmp_path, name, controller):
    """``quadsim.margins`` is ``quadsim margins --json``, number for number, from the same code."""
    path = SCENARIOS / f"{name}.toml"
    ours = quadsim.margins(quadsim.Scenario.load(str(path)), controller)
    out = tmp_path / "margins.json"
    cli("margins", str(path), *(["--controller", controller] if controller else []), "--json", str(out))
    assert ours == json.loads(out.read_text())
    assert [loop["name"] for loop in ours["loops"]] == [
        "attitude φ", "attitude θ", "attitude ψ", "position z", "position x", "position y"
    ]


def test_the_package_shows_its_public_names_and_set_speaks_for_the_call():
    """``dir(quadsim)`` is the package's public names; ``Scenario.set``'s errors name the call, not ``--set``."""
    public = [n for n in dir(quadsim) if not n.startswith("__")]
    assert public == sorted(quadsim.__all__), public
    assert "np" not in dir(quadsim) and "Any" not in dir(quadsim)
    s = quadsim.Scenario.paper()
    with pytest.raises(ValueError) as raised:
        s.set("vehicle.mass", -1)
    message = str(raised.value)
    assert message.startswith("Scenario.set('vehicle.mass', -1): vehicle.mass = -1 kg is out of range"), message
    assert "--set" not in message


def test_px4_parameters_are_keys_under_pxs_names(tmp_path):
    """PX4's parameters set from Python fly as the CLI's --set of the same key does."""
    path = SCENARIOS / "hover_gust.toml"
    scenario = quadsim.Scenario.load(str(path), SHORT)
    scenario.set("controller.px4.MC_ROLLRATE_P", 0.21)
    run = quadsim.run(scenario, "px4", trace=False)
    cli = cli_metrics(tmp_path, path, "--set", SHORT[0], "--set", "controller.px4.MC_ROLLRATE_P=0.21",
                      "--controller", "px4")
    assert without_wall_time(run.metrics) == without_wall_time(cli)
    with pytest.raises(Exception, match=r"\[0\.01, 0\.5\]"):
        scenario.set("controller.px4.MC_ROLLRATE_P", 0.9)


def test_export_code_writes_what_the_cli_writes_and_the_c_replays_it(tmp_path):
    """``quadsim.export_code`` is ``quadsim export --lang``: the C it writes, compiled by the system's
    compiler, replays the run to the bit; an existing folder, an unknown language and a kind without a
    generator are errors that say so."""
    s = quadsim.Scenario.load("paper_spiral", ["sim.duration=2"])
    out = tmp_path / "c"
    files = quadsim.export_code(s, "c", out, replay_seconds=1.0)
    assert sorted(files) == ["check.c", "quadsim_config.h", "quadsim_controller.c", "quadsim_controller.h",
                             "replay.csv"]
    subprocess.run(["cc", "-std=c99", "-O2", "-ffp-contract=off", "-o", "check", "check.c",
                    "quadsim_controller.c", "-lm"], cwd=out, check=True)
    check = subprocess.run(["./check", "replay.csv"], cwd=out, capture_output=True, text=True)
    assert check.returncode == 0, check.stdout
    assert "1000 control steps" in check.stdout and "largest difference: 0.000e+00" in check.stdout
    with pytest.raises(ValueError, match="exists"):
        quadsim.export_code(s, "c", out)
    with pytest.raises(ValueError, match="the languages are c, rust"):
        quadsim.export_code(s, "fortran", tmp_path / "f")
    with pytest.raises(ValueError, match="no code generator"):
        quadsim.export_code(s, "rust", tmp_path / "p", controller="px4")
    assert not (tmp_path / "f").exists() and not (tmp_path / "p").exists()
