"""hydroknee.gym.policies: the paper's sf and the PID, driven through the environment,
reproduce their hydroknee.simulate runs (the oracle: the simulator's own loop, which
samples the law inside the compiled kernel)."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not "
                                "installed")

import hydroknee.gym  # noqa: E402,F401
from hydroknee.gym import ENV_ID, policies  # noqa: E402
from hydroknee.scenario import apply_overrides  # noqa: E402
from hydroknee.sim.packing import sample_steps  # noqa: E402
from hydroknee.sim.simulate import simulate  # noqa: E402


def _episode(preset, name, overrides, seed):
    """The rod position at every sample time (t = 0 first) and the valve commands, with
    the law as the policy; and the episode's configuration."""
    env = gymnasium.make(ENV_ID, preset=preset, overrides=overrides)
    obs, info = env.reset(seed=seed)
    config = env.unwrapped.config
    policy = policies.LawPolicy(config, name)
    x1, valve = [info["state"][0]], []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        x1.append(info["state"][0])
        valve.append(info["u_valve"])
        if terminated or truncated:
            break
    assert not terminated
    return np.array(x1), np.array(valve), config


def _simulated(config, name):
    """``simulate``'s rod position and valve command logged at every sample."""
    run = simulate(apply_overrides(config, {"simulation.log_every": sample_steps(config)}),
                   name)
    assert not run.stopped_early
    return run.series["x1"], run.series["u_valve"]


@pytest.mark.parametrize("preset, name", [("physical-2026a", "sf"), ("physical-2026a-pid", "pid")])
def test_a_law_as_a_policy_reproduces_simulate_bit_for_bit(preset, name):
    """With a command limit that is a power of two (8 V) every command is a * 8 for some
    action a exactly: the rod positions at the sample times and the valve's commands are
    simulate's, bit for bit, on the physical-2026a plant with its quantised, noisy sensors
    (the noise drawn from the episode's seed) and, here, a delay of one sample."""
    overrides = {"simulation.duration": 0.4, "plant.command_limit": 8.0,
                 "controller.delay_samples": 1}
    x1, valve, config = _episode(preset, name, overrides, seed=4)
    ref_x1, ref_valve = _simulated(config, name)
    assert len(x1) == len(ref_x1) == 401
    np.testing.assert_array_equal(x1, ref_x1)
    np.testing.assert_array_equal(valve, ref_valve[:len(valve)])
    assert np.ptp(x1) > 0.02  # the rod tracked the reference: tens of millimetres
    assert np.max(np.abs(valve)) > 2.0  # and the valve opened beyond its overlap
    assert config.sensor.pressure_noise > 0 and config.sensor.position_resolution > 0


@pytest.mark.parametrize("preset, name", [("physical-2026a", "sf"), ("physical-2026a-pid", "pid")])
def test_with_a_ten_volt_limit_the_policy_agrees_to_the_last_bits(preset, name):
    """With the physical-2026a preset's 10 V, a * 10 reaches only some doubles: a command that
    none reaches goes to the valve one unit in the last place away (relative 1.1e-16),
    and the rod positions differ from simulate's in their last bits. The tolerance,
    1e-12 m, is 1e10 times below the motion (tens of millimetres)."""
    x1, valve, config = _episode(preset, name, {"simulation.duration": 0.4}, seed=4)
    ref_x1, ref_valve = _simulated(config, name)
    assert len(x1) == len(ref_x1)
    assert np.max(np.abs(x1 - ref_x1)) < 1e-12
    assert np.max(np.abs(valve - ref_valve[:len(valve)])) < 1e-9
    assert x1[0] == ref_x1[0] and valve[0] == ref_valve[0]


def test_action_for_finds_the_exact_fraction_where_one_exists():
    rng = np.random.default_rng(0)
    for u in rng.uniform(-8.0, 8.0, 1000):
        assert policies.action_for(u, 8.0) * 8.0 == u  # a power of two: always exact
    misses = 0
    for u in rng.uniform(-10.0, 10.0, 1000):
        a = policies.action_for(u, 10.0)
        misses += a * 10.0 != u
        assert abs(a * 10.0 - u) <= np.spacing(abs(u))  # at most one unit in the last place
    assert misses < 100


def test_a_policy_needs_a_sample_period_and_a_command_limit():
    from hydroknee import presets

    with pytest.raises(ValueError, match="continuous control"):
        policies.sf(apply_overrides(presets.get("retuned"), {"controller.sample_period": 0.0}))
    with pytest.raises(ValueError, match="plant.command_limit"):
        policies.sf(presets.get("retuned"))
