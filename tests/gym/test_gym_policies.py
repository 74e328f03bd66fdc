"""hydroknee.gym.policies: the paper's sf and the PID, driven through the environment,
reproduce their hydroknee.simulate runs (the oracle: the simulator's own loop, which
samples the law inside the compiled kernel)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not "
                                "installed")

import hydroknee.gym  # noqa: E402,F401
from hydroknee import presets  # noqa: E402
from hydroknee.gym import ENV_ID, policies  # noqa: E402
from hydroknee.scenario import apply_overrides  # noqa: E402
from hydroknee.sim.packing import sample_steps  # noqa: E402
from hydroknee.sim.simulate import simulate  # noqa: E402

PAGE = Path(__file__).resolve().parents[2] / "docs" / "gym.md"


def _episode(preset, name, overrides, seed, misses=None):
    """The rod position at every sample time (t = 0 first) and the valve commands, with
    the law as the policy; and the episode's configuration. ``misses``, a list, gets
    one entry per command that no action gives exactly."""
    env = gymnasium.make(ENV_ID, preset=preset, overrides=overrides)
    obs, info = env.reset(seed=seed)
    config = env.unwrapped.config
    policy = policies.LawPolicy(config, name)
    x1, valve = [info["state"][0]], []
    while True:
        u = policy.command(obs)
        a = policies.action_for(u, policy.limit)
        if misses is not None and a * policy.limit != u and abs(a) <= 1.0:
            misses.append(u)
        obs, reward, terminated, truncated, info = env.step(np.array([a]))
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


@pytest.mark.parametrize("preset, name", [("physical", "sf"), ("physical-pid", "pid"),
                                          ("physical-2026a", "sf"),
                                          ("physical-2026a-pid", "pid")])
def test_a_law_as_a_policy_reproduces_simulate_bit_for_bit(preset, name):
    """With a command limit that is a power of two (8 V) every command is a * 8 for some
    action a exactly: the rod positions at the sample times and the valve's commands are
    simulate's, bit for bit, with quantised, noisy sensors (the noise drawn from the
    episode's seed) and a delay of one sample: on the default plant (the leg, 1 % air,
    the delay its own) and on the physical-2026a plant (the delay set here)."""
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
    if preset.startswith("physical-2026a"):
        return
    assert config.plant.load == "leg" and config.plant.air_fraction == 0.01
    assert presets.get(preset).controller.delay_samples == 1  # the preset's own delay


def _ten_volts(preset, name):
    misses: list[float] = []
    x1, valve, config = _episode(preset, name, {"simulation.duration": 0.4}, seed=4,
                                 misses=misses)
    ref_x1, ref_valve = _simulated(config, name)
    assert config.plant.command_limit == 10.0
    assert len(x1) == len(ref_x1) == 401
    assert np.max(np.abs(x1 - ref_x1)) < 1e-12
    assert np.max(np.abs(valve - ref_valve[:len(valve)])) < 1e-9
    assert x1[0] == ref_x1[0] and valve[0] == ref_valve[0]
    return len(misses), float(np.max(np.abs(x1 - ref_x1)))


@pytest.mark.parametrize("preset, name", [("physical-2026a", "sf"),
                                          ("physical-2026a-pid", "pid")])
def test_with_a_ten_volt_limit_the_policy_agrees_to_the_last_bits(preset, name):
    """With a 10 V limit, a * 10 reaches only some doubles: a command that none reaches
    goes to the valve one unit in the last place away, and the rod positions differ
    from simulate's in their last bits. The tolerance, 1e-12 m, is 1e10 times below the
    motion (tens of millimetres)."""
    misses, _ = _ten_volts(preset, name)
    assert 0 < misses < 400


def test_on_the_default_plant_the_ten_volt_policies_agree_as_the_page_says():
    """The default plant's 10 V: the commands no action gives and the rods' largest
    difference from simulate's, for sf and the PID, are the page's numbers."""
    (sf_misses, sf_dx), (pid_misses, pid_dx) = (_ten_volts("physical", "sf"),
                                                _ten_volts("physical-pid", "pid"))
    page = " ".join(PAGE.read_text().split())
    assert (f"that happened to {sf_misses} of `sf`'s 400 commands and {pid_misses} of "
            "the PID's") in page

    def shown(dx):
        return "0 m" if dx == 0.0 else f"{dx:.1e} m"

    assert (f"The rod positions then differ from `simulate`'s by at most {shown(sf_dx)} "
            f"(`sf`) and {shown(pid_dx)} (PID)") in page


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
