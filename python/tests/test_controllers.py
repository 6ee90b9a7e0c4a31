"""Python controllers flown through the core's loop (``quadsim.run(scenario, controller=obj)``): the same loop
as the built-in ones, and errors that stop the run with the time and the traceback."""

import json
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


def wrap(a):
    """The core's wrap_angle: a in [−π, π] as it is, else shifted by whole turns into it."""
    return a if -math.pi <= a <= math.pi else a - 2 * math.pi * math.floor((a + math.pi) / (2 * math.pi))


class PortedPid:
    """The built-in `pid` re-written in Python from its source (src/control/cascade.rs, law.rs,
    command_filter.rs) at the scenario's gains: position PID to u_v, eq. 38's thrust and tilt commands
    limited to ±max_tilt, the critically damped command filter for their derivatives (discretised exactly
    for a held input), the attitude PID with the commands' feed-forward, integrators held while the rotors
    clamp or the tilt is limited."""

    name = "pid (python port)"

    def __init__(self, s):
        self.m, self.g = s.get("vehicle.mass"), s.get("vehicle.gravity")
        self.inertia = np.array(s.get("vehicle.inertia"))
        self.kp, self.ki, self.kd = (np.array(s.get(f"controller.pid.position.{k}")) for k in ("kp", "ki", "kd"))
        self.akp, self.aki, self.akd = (np.array(s.get(f"controller.pid.attitude.{k}")) for k in ("kp", "ki", "kd"))
        self.max_tilt = math.radians(s.get("controller.max_tilt_deg"))
        w, h = s.get("controller.command_filter.natural_frequency"), s.get("sim.dt")
        assert s.get("controller.command_filter.damping") == 1.0
        self.w, x = w, math.exp(-w * h)
        # exp([[0, 1], [−ω², −2ω]] h) and its input column, ζ = 1.
        self.phi = [[x * (1 + w * h), x * h], [-w * w * h * x, x * (1 - w * h)]]
        self.gamma = [1 - x * (1 + w * h), w * w * h * x]
        self.integral, self.integral_a = np.zeros(3), np.zeros(3)
        self.value = self.rate = None

    def command(self, x, r):
        e, de = x.position - r.position, x.velocity - r.velocity
        u_v = r.acceleration - (self.kp * e + self.ki * self.integral + self.kd * de)
        phi, theta, psi = x.attitude
        thrust = self.m * (self.g + u_v[2]) / (math.cos(phi) * math.cos(theta))
        sy, cy = math.sin(psi), math.cos(psi)
        roll_arg = self.m * (u_v[0] * sy - u_v[1] * cy) / thrust if thrust != 0 else 0.0
        roll_raw = math.asin(min(max(roll_arg, -1.0), 1.0))
        pitch_raw = math.atan((u_v[0] * cy + u_v[1] * sy) / (self.g + u_v[2]))
        roll = min(max(roll_raw, -self.max_tilt), self.max_tilt)
        pitch = min(max(pitch_raw, -self.max_tilt), self.max_tilt)
        tilt = np.array([roll, pitch])
        if self.value is None:
            self.value, self.rate = tilt.copy(), np.zeros(2)
        accel = self.w * self.w * (tilt - self.value) - 2 * self.w * self.rate
        e_a = x.attitude - [roll, pitch, r.yaw]
        e_a[0], e_a[2] = wrap(e_a[0]), wrap(e_a[2])
        de_a = x.euler_rates - [self.rate[0], self.rate[1], r.yaw_rate]
        feedback = self.akp * e_a + self.aki * self.integral_a + self.akd * de_a
        torque = self.inertia * (np.array([accel[0], accel[1], r.yaw_acceleration]) - feedback)
        self.last = (tilt, e, e_a, roll != roll_raw or pitch != pitch_raw)
        # The attitude command too: the attitude metrics are measured against it, as the built-in's are.
        return thrust, torque, (roll, pitch, r.yaw)

    def observe(self, h, x, applied, clamped):
        tilt, e, e_a, limited = self.last
        x1, x2 = self.value, self.rate
        self.value = self.phi[0][0] * x1 + self.phi[0][1] * x2 + self.gamma[0] * tilt
        self.rate = self.phi[1][0] * x1 + self.phi[1][1] * x2 + self.gamma[1] * tilt
        if not (clamped or limited):
            self.integral = self.integral + h * e
        if not clamped:
            self.integral_a = self.integral_a + h * e_a


@pytest.mark.parametrize("name", ["paper_spiral", "rotor_limits"])
def test_a_python_port_of_the_built_in_pid_gives_its_metrics(name):
    # Every metric to 1e-9 (relative, 1e-12 absolute) on the paper's ideal wrench, where the two agree to
    # 3e-13: the loop hands a Python controller what it hands its own, and `observe` gives it what the
    # built-in's integrators and filter advance on. On rotors that saturate (rotor_limits: 2200 rad/s, 5 ms
    # lag) the command chatters against the limits, which amplifies the last bits of the two filters'
    # matrices (a closed form here, a matrix exponential in the core): 5e-9, and 2e-8 for the control's
    # total variation, a sum of |Δu| over those steps (measured: 2.4e-9 and 9.9e-9).
    s = quadsim.Scenario.load(str(SCENARIOS / f"{name}.toml"), ["sim.duration=10", "metrics.transient=5", "controller.kind=pid"])
    builtin = quadsim.run(s, trace=False).metrics
    ported = quadsim.run(s, PortedPid(s), trace=False).metrics
    assert ported.pop("controller") == "pid (python port)"
    compared = 0
    for key, want in builtin.items():
        if key in ("controller", "wall_time_s"):
            continue
        got = json.loads(json.dumps(ported[key]).replace("pid (python port)", "pid"))
        flat = lambda v: [v] if not isinstance(v, list) else [y for x in v for y in flat(x)]
        assert len(flat(got)) == len(flat(want)), key
        for a, b in zip(flat(got), flat(want)):
            if isinstance(b, (int, float)) and not isinstance(b, bool) and a is not None:
                rel = 1e-9 if name == "paper_spiral" else 2e-8 if "total_variation" in key else 5e-9
                assert a == pytest.approx(b, rel=rel, abs=1e-12), key
                compared += 1
            else:
                assert a == b, key
    assert compared > 40
    assert builtin["rotor_command_unrealisable_fraction"] > 0 or name == "paper_spiral"


def test_compare_flies_python_controllers_beside_the_built_in_ones():
    """``compare`` takes names and Python controllers in one list: each run is what ``run`` gives it, keyed by
    the controller's name, in the order given; two runs of one name are refused."""
    s = quadsim.Scenario.load(str(SCENARIOS / "paper_spiral.toml"), ["sim.duration=3", "controller.kind=pid"])
    runs = quadsim.compare(s, ["smc", PortedPid(s), "pid"], trace=False)
    assert list(runs) == ["smc", "pid (python port)", "pid"]
    alone = quadsim.run(s, PortedPid(s), trace=False).metrics
    assert {k: v for k, v in runs["pid (python port)"].metrics.items() if k != "wall_time_s"} == \
        {k: v for k, v in alone.items() if k != "wall_time_s"}
    assert runs["smc"].metrics == {**quadsim.run(s, "smc", trace=False).metrics, "wall_time_s": runs["smc"].metrics["wall_time_s"]}
    with pytest.raises(ValueError, match="two runs named"):
        quadsim.compare(s, [PortedPid(s), PortedPid(s)], trace=False)
