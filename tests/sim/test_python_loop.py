"""A user's control law written in Python (controller.kind = "python",
hydroknee.sim.python_loop), run by hydroknee.simulate on the built-in loop.

Oracles: the built-in laws themselves, run by the compiled kernel (sf through
hydroknee.realtime.Controller; the open-loop controller); the linkage's and the
reference's own Python functions for the channels of y; a counter for the logged state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroknee import presets, simulate
from hydroknee.plant.linkage import geometry, knee_angle, rod_position
from hydroknee.realtime import Controller
from hydroknee.reference_table import knee_reference_series
from hydroknee.scenario import ScenarioError, apply_overrides
from hydroknee import layout as L
from hydroknee.sim.batch import simulate_many

HERE = __name__  # this module, importable by its name under pytest


def path(cls: str) -> str:
    return f"{HERE}:{cls}"


def physical(**changes):
    return apply_overrides(presets.get("physical-2026a"),
                           {"simulation.duration": 0.2, **changes})


class WrappedBuiltin:
    """A built-in law as a Python law, through hydroknee.realtime.Controller."""

    def __init__(self, params, sample_period):
        cfg = apply_overrides(presets.get(params["preset"]), dict(params.get("set", {})))
        self.ctrl = Controller(cfg, params["controller"])
        assert self.ctrl.sample_period == sample_period

    def reset(self, seed):
        self.ctrl.reset(0.0)

    def step(self, t, y):
        return self.ctrl.step(t, (y["x1"], y.get("x2", math.nan), y["Pb"], y["Ps"]))


class Constant:
    def __init__(self, params, sample_period):
        self.u = params["u"]

    def reset(self, seed):
        pass

    def step(self, t, y):
        return self.u


class Recorder:
    """Keeps every y and counts its samples (state() -> count)."""

    seen: list = []

    def __init__(self, params, sample_period):
        self.n = 0
        Recorder.seen = []
        self.seed = None

    def reset(self, seed):
        self.seed = seed
        Recorder.seen.append(("reset", seed))

    def step(self, t, y):
        self.n += 1
        Recorder.seen.append((t, dict(y)))
        return 0.0

    def state(self):
        return {"count": float(self.n)}


class Failing:
    """Fails as params["how"] says at the sample t >= params["at"]."""

    def __init__(self, params, sample_period):
        self.how, self.at = params["how"], params["at"]

    def reset(self, seed):
        pass

    def step(self, t, y):
        if t < self.at:
            return 0.0
        if self.how == "raise":
            raise ZeroDivisionError("division by zero in the law")
        return {"text": "five volts", "nan": math.nan, "inf": math.inf,
                "none": None}[self.how]


class NoStep:
    def __init__(self, params, sample_period):
        pass

    def reset(self, seed):
        pass


@pytest.mark.parametrize("name", ["sf", "pid"])
def test_a_builtin_law_wrapped_as_a_python_law_reproduces_simulate_bit_for_bit(name):
    """The measurement the loop gives the law is the one the kernel's sampler takes
    (the same measure() on the same state, noise row and sampler state) and the plant is
    the same kernel: the runs agree bit for bit, the physical-2026a preset's pressure noise,
    position quantisation and difference velocity included."""
    preset = "physical-2026a" if name == "sf" else "physical-2026a-pid"
    cfg = apply_overrides(presets.get(preset), {"simulation.duration": 0.2})
    ref = simulate(cfg, name)
    user = apply_overrides(cfg, {"controller.python.params": {
        "preset": preset, "controller": name,
        "set": {"simulation.duration": 0.2, "simulation.dt": ref.config.simulation.dt}}})
    run = simulate(user, path("WrappedBuiltin"))
    assert not ref.stopped_early and not run.stopped_early
    assert run.config.simulation.dt == ref.config.simulation.dt
    np.testing.assert_array_equal(run.final_state[:L.N_PLANT], ref.final_state[:L.N_PLANT])
    for column in ("x1", "x2", "Pb", "Ps", "z1", "u", "u_valve", "x1d"):
        np.testing.assert_array_equal(run.series[column], ref.series[column])
    for key in ("rms_z1", "max_abs_z1", "rms_u", "max_abs_u", "min_pressure", "steps"):
        assert run.metrics[key] == ref.metrics[key], key
    assert np.max(np.abs(ref.series["u"])) > 1.0  # the valve was driven, not idle


def test_a_python_constant_reproduces_the_open_loop_controller():
    cfg = physical(**{"input.offset": 3.0})
    ref = simulate(cfg, "open-loop")
    run = simulate(apply_overrides(cfg, {"controller.python.params": {"u": 3.0}}),
                   path("Constant"))
    np.testing.assert_array_equal(run.series["x1"], ref.series["x1"])
    np.testing.assert_array_equal(run.series["u_valve"], ref.series["u_valve"])
    assert run.metrics == {**ref.metrics, "dt_check": run.metrics["dt_check"]}
    assert np.ptp(ref.series["x1"]) > 1e-3  # the rod moved


def test_y_holds_the_sensor_channels_and_the_reference():
    cfg = physical(**{"simulation.duration": 0.01, "simulation.seed": 7})
    run = simulate(cfg, path("Recorder"))
    assert Recorder.seen[0] == ("reset", 7)
    samples = Recorder.seen[1:]
    assert len(samples) == 10  # 10 ms at 1 kHz
    t0, y0 = samples[0]
    assert t0 == 0.0
    assert set(y0) == {"x1", "Pb", "Ps", "q", "x2", "q_dot", "x1d", "dx1d", "ddx1d", "q_ref"}
    geom = geometry(cfg.kinematics)
    # the rod starts on the reference; the position sensor quantises to 1 um
    assert abs(y0["x1"] - run.series["x1"][0]) <= 0.5e-6 + 1e-15
    assert y0["x1d"] == run.series["x1d"][0]
    assert y0["x2"] == 0.0  # difference velocity: 0 at the first sample
    for t, y in samples:
        qd = float(knee_reference_series(cfg.reference, t)[0][0])
        assert y["q_ref"] == pytest.approx(qd, abs=1e-12)
        assert y["q"] == pytest.approx(float(knee_angle(y["x1"], geom)), abs=1e-12)
        # pressure noise of 10 kPa RMS on Pa-level pressures
        assert 1e5 < y["Pb"] < 2e7 and 1e5 < y["Ps"] < 2e7
    (t1, y1), (t2, y2) = samples[1], samples[2]
    assert y2["x2"] == pytest.approx((y2["x1"] - y1["x1"]) / 1e-3, rel=1e-12)
    # the knee's rate through the linkage's Jacobian: dq = dx1 / (dx1/dq)
    h = 1e-7
    J = (float(rod_position(y2["q"] + h, geom)) - float(rod_position(y2["q"] - h, geom))) / (2 * h)
    assert y2["q_dot"] == pytest.approx(y2["x2"] / J, rel=1e-6)
    # the logged state: the count of samples at or before each row
    k = np.floor(np.round(run.series["t"] / run.config.simulation.dt) / 64).astype(int)
    np.testing.assert_array_equal(run.series["state.count"], np.minimum(k, 9) + 1.0)


def test_without_a_velocity_sensor_y_has_no_velocity():
    simulate(physical(**{"simulation.duration": 0.003, "sensor.velocity": "observer"}),
             path("Recorder"))
    assert {"x2", "q_dot"}.isdisjoint(Recorder.seen[1][1])
    simulate(physical(**{"simulation.duration": 0.003, "sensor.velocity": "exact"}),
             path("Recorder"))
    assert "x2" in Recorder.seen[1][1]


@pytest.mark.parametrize("how, what", [
    ("raise", "step raised ZeroDivisionError: division by zero in the law"),
    ("text", "float() refuses"), ("none", "float() refuses"),
    ("nan", "a command is a finite number"), ("inf", "a command is a finite number")])
def test_a_failing_law_stops_the_run_with_controller_error_and_keeps_the_data(how, what):
    cfg = apply_overrides(physical(), {"controller.python.params": {"how": how,
                                                                    "at": 0.05}})
    run = simulate(cfg, path("Failing"))
    ev = run.metrics["event"]
    assert ev["type"] == "controller_error" and ev["time"] == pytest.approx(0.05)
    assert ev["controller"] == path("Failing") and what in ev["error"]
    assert "t = 0.05" in ev["error"]
    # the partial data: the series up to the failing sample, the metrics over it
    assert run.series["t"][-1] == pytest.approx(0.05)
    assert run.metrics["steps"] == round(0.05 / run.config.simulation.dt)


@pytest.mark.parametrize("cls, what", [
    ("NoStep", "lacks the method step"), ("Missing", "has no attribute Missing")])
def test_a_law_that_cannot_be_used_stops_at_t0(cls, what):
    run = simulate(physical(**{"simulation.dt": 1.5625e-5}), path(cls))
    ev = run.metrics["event"]
    assert ev["type"] == "controller_error" and ev["time"] == 0.0 and what in ev["error"]
    assert len(run.series["t"]) == 1


def test_an_import_that_fails_is_a_controller_error():
    run = simulate(physical(), "no_such_module_here.sub:Law")
    ev = run.metrics["event"]
    assert ev["type"] == "controller_error" and ev["time"] == 0.0
    assert "ModuleNotFoundError" in ev["error"]


def test_validation_refuses_continuous_control_and_a_malformed_path():
    with pytest.raises(ScenarioError, match="controller.sample_period"):
        simulate(physical(**{"controller.sample_period": 0.0, "simulation.dt": 1e-5}),
                 path("Constant"))
    cfg = apply_overrides(physical(), {"controller.kind": "python",
                                       "controller.python.path": "not a path"})
    with pytest.raises(ScenarioError, match="controller.python.path"):
        simulate(cfg)


def test_simulate_many_runs_a_user_law_beside_builtin_ones():
    cfg = physical(**{"input.offset": 3.0, "simulation.duration": 0.05})
    user = apply_overrides(cfg, {"controller.python.params": {"u": 3.0}}).with_controller(
        path("Constant"))
    ol = cfg.with_controller("open-loop")
    a, b, c = simulate_many([ol, user, ol], ["open-loop", "mine", "open-loop"])
    assert b.controller == "mine"
    np.testing.assert_array_equal(a.series["x1"], b.series["x1"])
    assert c.metrics["rms_z1"] == b.metrics["rms_z1"]


def test_users_laws_on_threads_equal_them_one_after_another():
    """simulate_many runs users' laws on a pool of threads: each run equals the same run
    alone (threads=1), bit for bit, in the order of the configurations, whatever order
    the threads finish in."""
    cfg = physical(**{"simulation.duration": 0.05})
    runs = [apply_overrides(cfg, {"controller.python.params": {"u": u},
                                  "simulation.seed": s}).with_controller(path("Constant"))
            for s, u in enumerate((1.0, -2.0, 0.5, 3.0))]
    alone = simulate_many(runs, [f"r{i}" for i in range(4)], threads=1)
    pooled = simulate_many(runs, [f"r{i}" for i in range(4)], threads=2)
    for a, b in zip(alone, pooled):
        assert a.controller == b.controller
        np.testing.assert_array_equal(a.series["x1"], b.series["x1"])
        assert a.metrics == b.metrics
    assert [r.metrics["rms_u"] for r in pooled] == pytest.approx([1.0, 2.0, 0.5, 3.0])


def test_the_user_law_batch_benchmark_runs_in_its_smoke_mode():
    """benchmarks/user_law_batch.py end to end on tiny runs (no timing is asserted): the
    three ways give the same metrics, which it checks itself."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "user_law_batch.py"
    out = subprocess.run([sys.executable, str(script), "--smoke"], capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    for how in ("one after another", "threads", "processes"):
        assert f"| {how} |" in out.stdout
