"""A user's law compiled with numba (step_array, hydroknee.sim.compiled_law): the whole
closed loop in compiled code.

Oracles: the same law written as a Python step(t, y) (the Python loop, which
tests/sim/test_python_loop.py holds to the built-in loop), bit for bit; the built-in
open-loop controller for a compiled constant; the Python loop's Mapping y for the
channels of the array y; the failing sample's time set by the law itself.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from hydroknee import Y_CHANNELS, presets, simulate
from hydroknee.scenario import apply_overrides
from hydroknee.sim.batch import simulate_many

HERE = __name__
COMPILED = pytest.mark.skipif(numba.config.DISABLE_JIT, reason="numba's JIT is disabled")


def path(cls: str) -> str:
    return f"{HERE}:{cls}"


def physical(**changes):
    return apply_overrides(presets.get("physical-2026a"),
                           {"simulation.duration": 0.2, **changes})


@numba.njit
def constant_step(t, y, state):
    return state[0]


class CompiledConstant:
    step_array = constant_step

    def __init__(self, params, sample_period):
        self.u = params["u"]

    def reset(self, seed):
        pass

    def initial_state(self):
        return np.array([self.u])


@numba.njit
def copy_step(t, y, state):
    for i in range(y.shape[0]):
        state[i] = y[i]
    state[y.shape[0]] += 1.0
    return 0.0


class CompiledRecorder:
    """Copies y into its state array and counts its samples; all logged."""

    step_array = copy_step
    state_columns = {**{name: i for i, name in enumerate(Y_CHANNELS)},
                     "count": len(Y_CHANNELS)}

    def __init__(self, params, sample_period):
        pass

    def reset(self, seed):
        self.state = np.zeros(len(Y_CHANNELS) + 1)

    def initial_state(self):
        return self.state


class PythonRecorder:
    """The same in Python: y as the Python loop hands it, each channel logged."""

    def __init__(self, params, sample_period):
        self.y = {}
        self.n = 0

    def reset(self, seed):
        pass

    def step(self, t, y):
        self.y = dict(y)
        self.n += 1
        return 0.0

    def state(self):
        return {**self.y, "count": float(self.n)}


@numba.njit
def failing_step(t, y, state):
    if t >= state[0]:
        if state[1] == 1.0:
            raise ValueError("the law gave up")
        return math.nan if state[1] == 0.0 else math.inf
    state[2] = t
    return 0.0


class CompiledFailing:
    """NaN (how = 0), an exception (1) or +inf (2) from the sample t >= at on."""

    step_array = failing_step
    state_columns = {"t_last": 2}

    def __init__(self, params, sample_period):
        self.state = np.array([params["at"], float(params["how"]), -1.0])

    def reset(self, seed):
        pass

    def initial_state(self):
        return self.state


class PythonNaN:
    """NaN from the sample t >= at on, in Python."""

    def __init__(self, params, sample_period):
        self.at = params["at"]

    def reset(self, seed):
        pass

    def step(self, t, y):
        return math.nan if t >= self.at else 0.0


def plain_step(t, y, state):
    return 0.0


class NotCompiled(CompiledConstant):
    step_array = staticmethod(plain_step)


class NoInitialState:
    step_array = constant_step

    def __init__(self, params, sample_period):
        pass

    def reset(self, seed):
        pass


@numba.njit
def mistyped_step(t, y, state):
    return y["x1"]  # an array is indexed by integers: does not compile


class Mistyped(CompiledConstant):
    step_array = mistyped_step


class Both(CompiledConstant):
    """A Python step too: the compiled step_array is the one that runs."""

    def step(self, t, y):
        return -self.u


@COMPILED
@pytest.mark.parametrize("preset", ["physical-2026a", "physical"])
def test_the_compiled_p_feedforward_law_equals_the_python_one_bit_for_bit(preset):
    """The physical-2026a preset (pressure noise, position quantisation, difference
    velocity, the delay line) and the physical one (the leg as the load, air in the oil,
    one sample of delay; docs/your-controller.md runs the law there): the same law as
    step(t, y) in Python and as a compiled step_array gives the same run bit for bit, its
    logged error too."""
    cfg = apply_overrides(presets.get(preset), {
        "simulation.duration": 0.2,
        "controller.python.params": {"kp": 2000.0, "kff": 17.6}})
    ref = simulate(cfg, "examples.p_feedforward:PFeedForward")
    run = simulate(cfg, "examples.p_feedforward_compiled:PFeedForwardCompiled")
    assert ref.metrics["event"] is None and run.metrics["event"] is None
    assert set(run.series) == set(ref.series)
    for column in ref.series:
        np.testing.assert_array_equal(run.series[column], ref.series[column], column)
    np.testing.assert_array_equal(run.final_state, ref.final_state)
    assert run.metrics == ref.metrics
    assert np.max(np.abs(ref.series["u"])) > 0.1  # the valve was driven
    assert np.ptp(ref.series["state.error"]) > 1e-5  # and the error logged


@COMPILED
def test_a_compiled_constant_reproduces_the_open_loop_controller():
    cfg = physical(**{"input.offset": 3.0})
    ref = simulate(cfg, "open-loop")
    run = simulate(apply_overrides(cfg, {"controller.python.params": {"u": 3.0}}),
                   path("CompiledConstant"))
    np.testing.assert_array_equal(run.series["x1"], ref.series["x1"])
    np.testing.assert_array_equal(run.series["u_valve"], ref.series["u_valve"])
    assert run.metrics == {**ref.metrics, "dt_check": run.metrics["dt_check"]}
    assert np.ptp(ref.series["x1"]) > 1e-3  # the rod moved


@COMPILED
@pytest.mark.parametrize("velocity", ["difference", "exact", "observer"])
def test_the_array_y_holds_the_channels_of_the_mapping_y_in_y_channels_order(velocity):
    cfg = physical(**{"simulation.duration": 0.02, "sensor.velocity": velocity})
    ref = simulate(cfg, path("PythonRecorder"))
    run = simulate(cfg, path("CompiledRecorder"))
    np.testing.assert_array_equal(run.series["state.count"], ref.series["state.count"])
    for name in Y_CHANNELS:
        if velocity == "observer" and name in ("x2", "q_dot"):
            assert f"state.{name}" not in ref.series  # absent from the Mapping y
            assert np.isnan(run.series[f"state.{name}"]).all()  # NaN in the array
        else:
            np.testing.assert_array_equal(run.series[f"state.{name}"],
                                          ref.series[f"state.{name}"], name)


@COMPILED
@pytest.mark.parametrize("how, what", [
    (0, "step_array returned nan at t = 0.05 s; a command is a finite number"),
    (2, "step_array returned inf at t = 0.05 s"),
    (1, "step_array raised ValueError: the law gave up at t = 0.05 s")])
def test_a_failing_compiled_law_stops_with_controller_error_and_keeps_the_data(how, what):
    cfg = apply_overrides(physical(), {"controller.python.params": {"how": how,
                                                                    "at": 0.05}})
    run = simulate(cfg, path("CompiledFailing"))
    ev = run.metrics["event"]
    assert ev["type"] == "controller_error" and ev["time"] == pytest.approx(0.05)
    assert ev["controller"] == path("CompiledFailing")
    assert what in ev["error"], ev["error"]
    # the partial data: the series up to the failing sample, the metrics over it
    assert run.series["t"][-1] == pytest.approx(0.05)
    assert run.metrics["steps"] == round(0.05 / run.config.simulation.dt)
    # the law's logged state: the last successful sample's (t = 0.049 s) on the last row
    assert run.series["state.t_last"][-1] == pytest.approx(0.049)
    # the same as the Python loop's failing law up to there
    py = simulate(cfg, path("PythonNaN"))
    np.testing.assert_array_equal(run.series["x1"], py.series["x1"])
    assert run.metrics["rms_z1"] == py.metrics["rms_z1"]


@COMPILED
@pytest.mark.parametrize("cls, what", [
    ("NotCompiled", "step_array is function 'plain_step', not a numba-compiled function"),
    ("NoInitialState", "needs the method initial_state()"),
    ("Mistyped", "step_array does not compile for step_array(t: float64")])
def test_a_step_array_that_cannot_run_compiled_is_refused_at_t0(cls, what):
    cfg = apply_overrides(physical(**{"simulation.dt": 1.5625e-5}),
                          {"controller.python.params": {"u": 1.0}})
    run = simulate(cfg, path(cls))
    ev = run.metrics["event"]
    assert ev["type"] == "controller_error" and ev["time"] == 0.0
    assert what in ev["error"], ev["error"]
    assert len(run.series["t"]) == 1


@COMPILED
def test_step_array_runs_in_place_of_step_when_a_law_has_both():
    cfg = apply_overrides(physical(**{"simulation.duration": 0.02}),
                          {"controller.python.params": {"u": 2.0}})
    run = simulate(cfg, path("Both"))
    assert run.metrics["rms_u"] == pytest.approx(2.0)
    assert np.all(run.series["u"] == 2.0)


@COMPILED
def test_compiled_laws_on_threads_and_in_chunks_equal_them_alone(monkeypatch):
    """simulate_many's pool of threads (the compiled loop releases the GIL) and a run
    reported in chunks of 1000 steps give the run alone, bit for bit."""
    cfg = physical(**{"simulation.duration": 0.05})
    runs = [apply_overrides(cfg, {"controller.python.params": {"kp": kp},
                                  "simulation.seed": s}).with_controller(
        "examples.p_feedforward_compiled:PFeedForwardCompiled")
            for s, kp in enumerate((500.0, 1000.0, 2000.0))]
    alone = simulate_many(runs, [f"r{i}" for i in range(3)], threads=1)
    pooled = simulate_many(runs, [f"r{i}" for i in range(3)], threads=2)
    for a, b in zip(alone, pooled):
        np.testing.assert_array_equal(a.series["x1"], b.series["x1"])
        assert a.metrics == b.metrics
    from hydroknee.sim import compiled_law

    original = compiled_law.run_compiled_law
    monkeypatch.setattr(compiled_law, "run_compiled_law",
                        lambda *a, **k: original(*a, **{**k, "chunk": 1000}))
    calls = []
    chunked = simulate(runs[1], progress=lambda done, total: calls.append((done, total)))
    steps = chunked.metrics["steps"]
    assert len(calls) >= steps // 1000 and calls[-1] == (steps, steps)
    for column in ("x1", "u", "state.error"):
        np.testing.assert_array_equal(chunked.series[column], alone[1].series[column])
    assert chunked.metrics == alone[1].metrics


@numba.njit
def int_step(t, y, state):
    return 0


class ReturnsInt(CompiledConstant):
    step_array = int_step


@numba.njit("float64(float64, float64[:], float64[:])")
def any_layout_step(t, y, state):
    return 0.0


class DeclaredOtherTypes(CompiledConstant):
    step_array = any_layout_step


@numba.njit("float64(float64, float64[::1], float64[::1])")
def declared_step(t, y, state):
    return 0.25


class Declared(CompiledConstant):
    step_array = declared_step


@COMPILED
@pytest.mark.parametrize("cls, what", [
    ("ReturnsInt", "not float64 (step_array(t: float64, y: float64[::1], state: "
                   "float64[::1]) -> float64): return a float"),
    ("DeclaredOtherTypes", "step_array is declared for (float64, Array(float64, 1, 'A'")])
def test_a_step_array_of_other_types_is_refused_naming_the_types(cls, what):
    cfg = apply_overrides(physical(**{"simulation.dt": 1.5625e-5}),
                          {"controller.python.params": {"u": 1.0}})
    run = simulate(cfg, path(cls))
    ev = run.metrics["event"]
    assert ev["type"] == "controller_error" and ev["time"] == 0.0
    assert what in ev["error"], ev["error"]


@COMPILED
def test_a_step_array_declared_with_the_protocols_signature_runs():
    cfg = apply_overrides(physical(**{"simulation.duration": 0.01}),
                          {"controller.python.params": {"u": 1.0}})
    run = simulate(cfg, path("Declared"))
    assert run.metrics["event"] is None and np.all(run.series["u"] == 0.25)


_UNCOMPILED = """
import sys
import numpy as np
from hydroknee import presets, simulate
from hydroknee.scenario import apply_overrides
cfg = apply_overrides(presets.get("physical-2026a"), {"simulation.duration": 0.01,
                                                "simulation.dt": 1.5625e-5})
run = simulate(cfg, "examples.p_feedforward_compiled:PFeedForwardCompiled")
np.savez(sys.argv[1], x1=run.series["x1"], u=run.series["u"],
         error=run.series["state.error"], final=run.final_state)
"""


@COMPILED
def test_the_compiled_loop_equals_its_source_run_by_the_interpreter(tmp_path):
    """NUMBA_DISABLE_JIT=1 in a fresh process: the loop and the law run as plain Python
    (a plain function is then taken as step_array) and give the compiled run bit for
    bit."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    script = tmp_path / "run.py"
    script.write_text(_UNCOMPILED)
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    root = Path(__file__).resolve().parents[2]
    subprocess.run([sys.executable, str(script), str(tmp_path / "nojit.npz")], env=env,
                   check=True, timeout=600, cwd=root)
    cfg = apply_overrides(presets.get("physical-2026a"), {"simulation.duration": 0.01,
                                                    "simulation.dt": 1.5625e-5})
    run = simulate(cfg, "examples.p_feedforward_compiled:PFeedForwardCompiled")
    with np.load(tmp_path / "nojit.npz") as data:
        np.testing.assert_array_equal(data["x1"], run.series["x1"])
        np.testing.assert_array_equal(data["u"], run.series["u"])
        np.testing.assert_array_equal(data["error"], run.series["state.error"])
        np.testing.assert_array_equal(data["final"], run.final_state)
    assert np.ptp(run.series["u"]) > 0.0
