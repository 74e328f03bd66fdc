"""The open-loop controller: its signals, and a run in which nothing feeds back."""

from __future__ import annotations

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.control.open_loop import input_command
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee import layout as L
from hydroknee.control.law import ZHAT


def test_constant_and_step():
    for t in (0.0, 0.3, 5.0):
        assert input_command(t, L.IN_CONSTANT, 1.5, 9.0, 1.0, 2.0, 0.2, 1.0) == 1.5
    assert input_command(0.19, L.IN_STEP, -1.0, 4.0, 1.0, 2.0, 0.2, 1.0) == -1.0
    assert input_command(0.2, L.IN_STEP, -1.0, 4.0, 1.0, 2.0, 0.2, 1.0) == 3.0


def test_sine_crosses_its_offset_twice_per_period():
    """3 Hz from t0 = 0.1 s over 2 s (six periods): 11 crossings of the offset inside the
    interval (the twelfth is at its end), and the value before t0 is the offset."""
    t = np.linspace(0.1 + 1e-7, 2.1 - 1e-7, 200001)
    u = np.array([input_command(x, L.IN_SINE, 0.5, 2.0, 3.0, 0.0, 0.1, 5.0) for x in t])
    assert np.count_nonzero(np.diff(np.sign(u - 0.5))) == 11
    assert u.max() == pytest.approx(2.5, abs=1e-6) and u.min() == pytest.approx(-1.5, abs=1e-6)
    assert input_command(0.05, L.IN_SINE, 0.5, 2.0, 3.0, 0.0, 0.1, 5.0) == 0.5


def test_chirp_instantaneous_frequency_rises_linearly():
    """A linear chirp from f0 = 5 Hz to f1 = 50 Hz over T = 2 s: the local frequency,
    read from the spacing of successive zero crossings (half a period apart), is
    f0 + (f1 - f0) t / T at their midpoint, to 0.5 %."""
    fs = 200000.0
    t = np.arange(0.0, 2.0, 1 / fs)
    u = np.array([input_command(x, L.IN_CHIRP, 0.0, 1.0, 5.0, 50.0, 0.0, 2.0) for x in t])
    i = np.flatnonzero(np.diff(np.sign(u)) != 0)
    tc = t[i] - u[i] * (t[i + 1] - t[i]) / (u[i + 1] - u[i])  # interpolated crossings
    tc = tc[tc > 1e-3]
    mid = 0.5 * (tc[1:] + tc[:-1])
    f_local = 0.5 / np.diff(tc)
    np.testing.assert_allclose(f_local, 5.0 + 45.0 * mid / 2.0, rtol=5e-3)
    # after the sweep it stays at f1
    assert input_command(2.0, L.IN_CHIRP, 0.0, 1.0, 5.0, 50.0, 0.0, 2.0) == pytest.approx(
        input_command(2.0 + 1 / 50.0, L.IN_CHIRP, 0.0, 1.0, 5.0, 50.0, 0.0, 2.0), abs=1e-9)


def test_open_loop_run_applies_the_signal_without_feedback():
    """A 3 V step at 20 ms on the paper's plant (the rod creeping up from -60 mm while
    the reference rises to +8 mm): the command logged is the signal, the
    valve receives it, the disturbance observer and the network stay at rest, and no
    barrier event stops the run although |z1| exceeds kb."""
    cfg = apply_overrides(get("paper"), {
        "controller.open_loop": True, "input.kind": "step", "input.amplitude": 3.0,
        "input.start_time": 0.02, "simulation.duration": 0.25, "simulation.log_every": 10,
        "initial.rod_position": -0.06})
    r = simulate(cfg)
    s = r.series
    expected = np.where(s["t"] < 0.02, 0.0, 3.0)
    np.testing.assert_array_equal(s["u"], expected)
    np.testing.assert_array_equal(s["u_valve"], expected)
    assert np.all(s["D_hat"] == 0.0) and np.all(s["W_norm"] == 0.0)
    assert r.final_state[ZHAT] == 0.0
    assert not r.stopped_early
    assert np.max(np.abs(s["z1"])) > cfg.controller.kb  # a barrier law would have stopped
    # the rod moves only once the valve opens past its deadband (3 V > 1.5 V)
    assert np.ptp(s["x1"][s["t"] < 0.02]) < 1e-4 < s["x1"][-1] - s["x1"][0]
