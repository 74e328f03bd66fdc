"""The environment is learnable: the cross-entropy method of examples/gym_cem.py (numpy
only, fixed seeds) raises the mean return of a linear policy within a few iterations."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not installed")

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "gym_cem.py"


def _example():
    spec = importlib.util.spec_from_file_location("gym_cem_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_cross_entropy_method_raises_the_return_of_a_linear_policy():
    import gymnasium

    import hydroknee.gym  # noqa: F401

    cem = _example()
    theta, history = cem.train(iterations=5, population=16, elite=4, duration=0.3, seed=0,
                               verbose=False)
    # the population's mean return rises by more than a factor of ten (it is negative)
    assert history[-1] > history[0] / 10.0
    assert history[-1] > history[1] > history[0]
    # and the learned mean policy beats the closed valve (w = 0, b = 0) on a new episode
    env = gymnasium.make("hydroknee/KneeExo-v0", overrides={"simulation.duration": 0.3})
    learned = cem.episode_return(env, theta, seed=12345)
    closed = cem.episode_return(env, np.zeros_like(theta), seed=12345)
    assert learned > closed / 10.0  # returns are negative: a tenth of the loss
    # the same seeds learn the same policy, bit for bit
    theta2, history2 = cem.train(iterations=2, population=16, elite=4, duration=0.3,
                                 seed=0, verbose=False)
    assert history2 == history[:2]
