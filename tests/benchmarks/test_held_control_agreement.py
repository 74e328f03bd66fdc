"""The benchmark's reference for the sampled-data kernel: ``solve_ivp`` between samples
with the kernel's own sampler (:func:`hydroknee.sim.scipy_path.solve_ivp_sampled`). It
shows what the benchmark reports: the loop that starts at rest (on the switch of the
valve's flow branch) agrees less closely than one that starts moving, and the
``retuned`` loop (deadband, leakage, random term) agrees to 1e-7 m over 2 ms."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import closed_loop as bench  # noqa: E402

from hydroknee import simulate  # noqa: E402
from hydroknee.scenario import apply_overrides  # noqa: E402


def _retuned(horizon):
    return apply_overrides(bench._config(horizon), {"simulation.log_every": 1})


def test_sampled_data_reference_agrees_and_shows_the_start_at_rest():
    moving = bench._nominal(0.002, hold=True, x2_0=-0.01)
    assert moving.controller.sample_period == moving.simulation.dt
    _, x1 = bench.sampled_data_ivp(moving)
    assert np.abs(simulate(moving).series["x1"] - x1).max() < 1e-10
    rest = bench._nominal(0.002, hold=True)
    _, x1 = bench.sampled_data_ivp(rest)
    assert np.abs(simulate(rest).series["x1"] - x1).max() > 1e-8
    retuned = _retuned(0.002)
    kernel = simulate(retuned)
    assert kernel.metrics["max_abs_u"] > retuned.plant.deadband_upper  # the valve opens
    _, x1 = bench.sampled_data_ivp(retuned)
    assert np.abs(kernel.series["x1"] - x1).max() < 1e-7
