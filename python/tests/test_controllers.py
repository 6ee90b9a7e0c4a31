"""Python controllers flown through the core's loop (``quadsim.run(scenario, controller=obj)``): the same loop
as the built-in ones, and errors that stop the run with the time and the traceback."""

import math
import time

import numpy as np
import pytest

import quadsim
from conftest import SCENARIOS

SHORT = ["sim.duration=3"]


class OpenLoop:
    """The built-in open-loop kind ``none`` in Python: thrust = open_loop_thrust × m g, no torques."""

    name = "python open loop"

    def __init__(self, mass, gravity, factor):
        self.thrust = factor * mass * gravity

    def command(self, measurement, reference):
        return self.thrust, (0.0, 0.0, 0.0)


def test_a_python_controller_flies_the_loop_the_built_in_ones_fly():
    # The built-in `none` and its Python twin, on a scenario with sensors, an estimator and wind: every
    # metric the same, bit for bit (the name aside), so the door adds and loses nothing.
    s = quadsim.Scenario.load(str(SCENARIOS / "mocap_mems.toml"), SHORT + ["controller.open_loop_thrust=1.05"])
    builtin = quadsim.run(s, "none", trace=False).metrics
    twin = quadsim.run(s, OpenLoop(1.2, 9.81, 1.05), trace=False)
    ours = dict(twin.metrics)
    assert ours.pop("controller") == "python open loop" == twin.controller
    builtin.pop("controller")
    for key in ("wall_time_s",):
        ours.pop(key), builtin.pop(key)
    assert ours == builtin


class PdCascade:
    """A PD cascade in numpy: position PD to an acceleration, to thrust and roll/pitch, attitude PD."""

    def __init__(self, mass=1.2, gravity=9.81, inertia=(0.035, 0.045, 0.055)):
        self.m, self.g, self.inertia = mass, gravity, np.array(inertia)
        self.resets = 0

    def reset(self):
        self.resets += 1

    def command(self, x, r):
        a = r.acceleration - 4.0 * (x.position - r.position) - 3.0 * (x.velocity - r.velocity) + [0, 0, self.g]
        s, c = math.sin(r.yaw), math.cos(r.yaw)
        roll = np.clip(math.asin(np.clip((a[0] * s - a[1] * c) / np.linalg.norm(a), -1, 1)), -0.5, 0.5)
        pitch = np.clip(math.atan2(a[0] * c + a[1] * s, a[2]), -0.5, 0.5)
        error = x.attitude - [roll, pitch, r.yaw]
        torque = self.inertia * (-150.0 * error - 25.0 * (x.euler_rates - [0, 0, r.yaw_rate]))
        thrust = self.m * a[2] / max(math.cos(x.attitude[0]) * math.cos(x.attitude[1]), 0.2)
        return np.concatenate([[thrust], torque])


def test_a_numpy_pd_cascade_flies_the_sensing_spiral_on_real_rotors_and_says_what_a_call_costs():
    s = quadsim.Scenario.load(str(SCENARIOS / "mocap_mems.toml"), ["sim.duration=10"])
    pd = PdCascade()
    start = time.perf_counter()
    run = quadsim.run(s, pd, trace=True, rate=50)
    per_call = (time.perf_counter() - start) / 10_000
    assert pd.resets == 1, "reset() is called once, before the run"
    assert not run.diverged, run.metrics["divergence_cause"]
    assert run.controller == "python PdCascade"
    assert max(run.metrics["position_max_error_m"]) < 3.0, "no worse than the 2.55 m it starts off the path"
    assert "control/thrust" in run.trace, "its run is recorded as any other"
    print(f"a numpy PD cascade costs {per_call * 1e6:.1f} µs per control step, the loop included")


class Raises:
    def command(self, x, r):
        if x.t >= 0.5:
            raise ValueError("gain schedule out of range")
        return 11.772, [0, 0, 0]


@pytest.mark.parametrize(
    "controller,said",
    [
        (Raises(), ["raised at t = 0.500 s", "ValueError: gain schedule out of range", "in command"]),
        (type("Short", (), {"command": lambda self, x, r: (1.0, 2.0, 3.0)})(), ["3 numbers, not 4"]),
        (type("Nan", (), {"command": lambda self, x, r: (float("nan"), [0, 0, 0])})(), ["not finite"]),
        (type("Text", (), {"command": lambda self, x, r: "up"})(), ["not numbers"]),
    ],
)
def test_a_python_controller_that_fails_stops_the_run_saying_when_and_why(controller, said):
    s = quadsim.Scenario.load(str(SCENARIOS / "hover_gust.toml"), SHORT)
    with pytest.raises(quadsim.ControllerError) as caught:
        quadsim.run(s, controller, trace=True)
    message = str(caught.value)
    for part in said:
        assert part in message, message
    flown = caught.value.run
    assert flown.diverged and flown.metrics["divergence_cause"] == message
    assert flown.metrics["sim_time_s"] <= 0.501
    if isinstance(controller, Raises):
        # It flew half a second before raising: that half second is recorded, whole.
        assert flown.metrics["sim_time_s"] == pytest.approx(0.5)
        assert flown.trace["control/thrust"].t[-1] == pytest.approx(0.499, abs=1e-9)


def test_what_is_not_a_controller_is_refused_before_flying():
    s = quadsim.Scenario.load(str(SCENARIOS / "hover_gust.toml"), SHORT)
    with pytest.raises(TypeError, match=r"command\(measurement, reference\)"):
        quadsim.run(s, 42)
    with pytest.raises(TypeError, match="neither a controller's name"):
        quadsim.run(s, type("NoCommand", (), {"command": 3})())
