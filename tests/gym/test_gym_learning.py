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


def _law_split(env, policy, seed):
    """The return of one episode of ``policy(obs) -> action``, its tracking and command
    parts, the largest |z1| [m], and the most negative z1 [m] with its sample time [s]."""
    obs, info = env.reset(seed=seed)
    kb = env.unwrapped.config.controller.kb
    total = track = command = 0.0
    peak, low, t_low = 0.0, 0.0, 0.0
    while True:
        a = float(np.clip(policy(obs)[0], -1.0, 1.0))
        obs, reward, terminated, truncated, info = env.step(np.array([a]))
        total += reward
        track -= (info["z1"] / kb) ** 2
        command -= 0.01 * a * a
        peak = max(peak, abs(info["z1"]))
        if info["z1"] < low:
            low, t_low = info["z1"], info["t"]
        if terminated or truncated:
            assert truncated
            return total, track, command, peak, low, t_low


def test_the_pages_learning_example_on_the_default_plant():
    """docs/gym.md's numbers: the example's run at the page's arguments, the learned mean
    policy and the paper's sf on one new 0.5 s episode, the closed valve on 0.3 s, and
    the start's peak error, the same under the full command held from the first sample
    (a second policy: the valve is fully open under both until the peak)."""
    import gymnasium

    import hydroknee.gym  # noqa: F401
    from hydroknee.gym import policies

    cem = _example()
    theta, history = cem.train(iterations=8, population=24, elite=6, duration=0.5, seed=0,
                               verbose=False)
    env = gymnasium.make("hydroknee/KneeExo-v0", overrides={"simulation.duration": 0.5})
    assert env.unwrapped.config.plant.load == "leg"  # the default: physical
    w, b = theta[:-1], theta[-1]
    learned = _law_split(env, lambda o: [w @ o + b], seed=0)
    assert learned[0] == pytest.approx(cem.episode_return(env, theta, seed=0), rel=1e-12)
    env.reset(seed=0)
    sf = policies.sf(env.unwrapped.config)
    law = _law_split(env, sf, seed=0)
    # held for 0.1 s (later it runs into the end stop)
    full = _law_split(gymnasium.make("hydroknee/KneeExo-v0",
                                     overrides={"simulation.duration": 0.1}),
                      lambda o: [1.0], seed=0)
    short = gymnasium.make("hydroknee/KneeExo-v0", overrides={"simulation.duration": 0.3})
    closed = cem.episode_return(short, np.zeros_like(theta), seed=12345)
    # the start's error, the largest of the episode, is the same under all three
    assert learned[3] == law[3] == -law[4] and learned[4:] == law[4:] == full[4:]
    page = " ".join((Path(__file__).resolve().parents[2] / "docs" / "gym.md").read_text()
                    .split())
    assert (f"the population's mean return rose from {history[0]:.0f} to {history[-1]:.1f} "
            "in 8 iterations") in page
    assert (f"the learned mean policy scores {learned[0]:.2f} ({learned[1]:.2f} of tracking, "
            f"{learned[2]:.2f} of command)") in page
    assert (f"the paper's `sf` (the preset's gains) scores {law[0]:.2f} ({law[1]:.2f} and "
            f"{law[2]:.2f})") in page
    assert (f"peak at `|z1|` = {law[3] * 1e3:.2f} mm at t = {law[5] * 1e3:.0f} ms") in page
    assert f"The closed valve (`w = 0`) scores {closed:.0f} on a 0.3 s episode" in page
    from hydroknee.gym import spaces as SP

    speed = SP.physical(env.reset(seed=0)[0])["dx1d"]
    assert f"The rod starts at rest while the reference moves at {speed:.2f} m/s" in page
