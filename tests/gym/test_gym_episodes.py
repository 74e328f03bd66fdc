"""hydroknee.gym episodes: termination, truncation, reward and cost, seeding, per-episode
parameters and randomisation, vector environments."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not "
                                "installed")

import hydroknee.gym  # noqa: E402,F401
from hydroknee.gym import ENV_ID, KneeExoEnv  # noqa: E402
from hydroknee.gym import spaces as SP  # noqa: E402
from hydroknee.plant.cylinder import stroke_limits  # noqa: E402


def _rollout(env, actions, seed=None, options=None):
    obs, info = env.reset(seed=seed, options=options)
    out = [(obs, 0.0, False, False, info)]
    for a in actions:
        step = env.step(np.array([a]))
        out.append(step)
        if step[2] or step[3]:
            break
    return out


def test_the_horizon_truncates_after_duration_over_the_sample_period():
    # 0.05 s at 1 kHz: 50 samples, the 50th step truncates
    env = KneeExoEnv(overrides={"simulation.duration": 0.05})
    steps = _rollout(env, [0.0] * 60, seed=0)
    assert len(steps) == 51 and env.horizon == 50
    assert [s[3] for s in steps[1:]] == [False] * 49 + [True]
    assert not any(s[2] for s in steps)
    assert steps[-1][4]["t"] == pytest.approx(0.05, abs=1e-15)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))


def test_a_constant_full_command_drives_the_rod_into_its_end_stop():
    """+10 V opens the valve fully towards extension: the rod runs out to the rod-side
    chamber's end stop at Vs/As (stroke_limits; the linkage's reach ends further out),
    which terminates the episode with the kernel's event end_stop_s."""
    env = KneeExoEnv(overrides={"simulation.duration": 2.0})
    steps = _rollout(env, [1.0] * 3000, seed=0)
    obs, reward, terminated, truncated, info = steps[-1]
    assert terminated and not truncated
    assert info["event"] == "end_stop_s"
    pl = env.config.plant
    x_max = stroke_limits(pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)[1]
    # the last valid state is within 0.1 mm of the stop (8.8 um here: the kernel stops
    # where the chamber's stiffness needs more halvings of the step than it allows)
    assert x_max - 1e-4 < info["state"][0] < x_max
    # the reward of the terminating step: the tracking term, the command's, and the
    # penalty for every sample the episode did not reach
    k = len(steps) - 1
    x1d = SP.physical(obs)["x1d"]
    z1 = info["state"][0] - x1d
    kb = env.config.controller.kb
    expected = -(z1 / kb) ** 2 - 0.01 * 1.0 - 1.0 * (2000 - k)
    assert reward == pytest.approx(expected, rel=1e-12)
    assert info["cost"] == (1.0 if abs(z1) >= kb else 0.0)
    # every step before it: no event
    assert all(s[4]["event"] is None for s in steps[:-1])


def test_a_full_retraction_ends_at_the_other_stop_or_the_reach():
    env = KneeExoEnv(overrides={"simulation.duration": 2.0})
    steps = _rollout(env, [-1.0] * 3000, seed=0)
    assert steps[-1][2]
    assert steps[-1][4]["event"] in ("end_stop_b", "out_of_reach")


def test_reward_and_cost_step_by_step():
    """-(z1/kb)^2 - lambda a^2 with z1 from the true state and the reference, and the
    cost 1 exactly where |z1| >= kb (a small kb makes both occur)."""
    env = KneeExoEnv(overrides={"simulation.duration": 0.3, "controller.kb": 0.002,
                                "simulation.dt": 1e-3 / 64}, action_cost=0.5)
    steps = _rollout(env, [0.6] * 300, seed=1)
    costs = []
    for k, (obs, reward, term, trunc, info) in enumerate(steps[1:], start=1):
        x1d = SP.physical(obs)["x1d"]
        z1 = info["state"][0] - x1d
        assert info["z1"] == z1
        penalty = (300 - k) if term else 0.0  # 6 V runs into the stop within 0.3 s
        assert reward == pytest.approx(-(z1 / 0.002) ** 2 - 0.5 * 0.36 - penalty, rel=1e-12)
        assert info["u"] == 6.0
        costs.append(info["cost"])
        assert info["cost"] == (1.0 if abs(z1) >= 0.002 else 0.0)
    assert 0 < sum(costs) < len(costs)


def test_actions_beyond_the_box_are_clipped():
    env = KneeExoEnv(overrides={"simulation.duration": 0.01})
    a = _rollout(env, [5.0] * 5, seed=2)
    b = _rollout(env, [1.0] * 5, seed=2)
    for s, t in zip(a[1:], b[1:]):
        assert np.array_equal(s[0], t[0]) and s[4]["u"] == t[4]["u"] == 10.0


def test_the_delay_line_holds_commands_back_by_whole_samples():
    """controller.delay_samples = 2: the valve receives 0 V for two samples, then each
    command two samples late."""
    env = KneeExoEnv(overrides={"simulation.duration": 0.01, "controller.delay_samples": 2})
    cmds = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    steps = _rollout(env, cmds, seed=0)
    valve = [s[4]["u_valve"] for s in steps[1:]]
    assert valve == pytest.approx([0.0, 0.0, 1.0, 2.0, 3.0, 4.0], abs=1e-15)


def test_same_seed_same_episode_bit_for_bit_and_another_seed_another_noise():
    env = KneeExoEnv(overrides={"simulation.duration": 0.05})
    rng = np.random.default_rng(7)
    actions = rng.uniform(-0.5, 0.5, 50)
    a = _rollout(env, actions, seed=11)
    b = _rollout(KneeExoEnv(overrides={"simulation.duration": 0.05}), actions, seed=11)
    c = _rollout(env, actions, seed=12)
    assert a[0][4]["seed"] == b[0][4]["seed"] != c[0][4]["seed"]
    for s, t in zip(a, b):
        assert np.array_equal(s[0], t[0]) and s[1] == t[1]
        assert np.array_equal(s[4]["state"], t[4]["state"])
    # the pressure channels carry the 10 kPa noise, drawn from the episode's seed
    assert not np.array_equal(a[1][0][2:4], c[1][0][2:4])


def test_options_set_changes_the_episode_and_the_next_reset_restores_the_base():
    env = KneeExoEnv(overrides={"simulation.duration": 0.02})
    env.reset(seed=0, options={"set": {"plant.mass": 14.0, "simulation.seed": 5}})
    assert env.config.plant.mass == 14.0 and env.config.simulation.seed == 5
    heavy = _rollout(env, [1.0] * 20, seed=0, options={"set": {"plant.mass": 14.0}})
    light = _rollout(env, [1.0] * 20, seed=0)
    assert env.config.plant.mass == env.base.plant.mass == 10.0
    # the same command accelerates the heavier rod less at first
    assert heavy[3][4]["state"][1] < light[3][4]["state"][1]


def test_randomize_draws_from_the_sweep_distributions_reproducibly():
    spec = {"plant.mass": {"dist": "uniform", "low": 8.0, "high": 12.0},
            "sensor.velocity": {"dist": "choice", "values": ["exact", "difference"]}}
    env = KneeExoEnv(overrides={"simulation.duration": 0.01})
    masses, modes = [], set()
    for seed in range(12):
        env.reset(seed=seed, options={"randomize": spec})
        masses.append(env.config.plant.mass)
        modes.add(env.config.sensor.velocity)
    assert all(8.0 <= m < 12.0 for m in masses) and len(set(masses)) == 12
    assert modes == {"exact", "difference"}
    env.reset(seed=3, options={"randomize": spec})
    assert env.config.plant.mass == masses[3]
    # set wins over a draw of the same key
    env.reset(seed=3, options={"randomize": spec, "set": {"plant.mass": 9.5}})
    assert env.config.plant.mass == 9.5
    # relative bounds are around the base value (10 kg +- 20 %)
    env.reset(seed=4, options={"randomize": {"plant.mass": {"dist": "uniform",
                                                            "relative": 0.2}}})
    assert 8.0 <= env.config.plant.mass <= 12.0


def test_an_automatic_step_the_scenarios_own_law_cannot_check_is_a_clear_error():
    """The step check runs the scenario's own law (sf): with kb = 2 mm the barrier stops
    it within the check, so no step is chosen; a number for the step is the remedy."""
    from hydroknee.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="simulation.dt = 'auto'.*no automatic step.*sf"):
        KneeExoEnv(overrides={"controller.kb": 0.002})


def test_an_episode_that_validation_refuses_is_a_clear_error():
    from hydroknee.scenario import ScenarioError

    env = KneeExoEnv(overrides={"simulation.duration": 0.01})
    with pytest.raises(ScenarioError, match="simulation.dt"):
        env.reset(options={"set": {"simulation.dt": 0.5}})  # a step longer than the run


def test_sync_and_async_vector_envs_agree_with_single_envs():
    from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

    kwargs = {"preset": "physical-2026a", "overrides": {"simulation.duration": 0.02}}

    def make():
        return gymnasium.make(ENV_ID, **kwargs)

    actions = np.array([[0.4], [-0.3]])
    results = []
    for cls in (SyncVectorEnv, AsyncVectorEnv):
        vec = cls([make, make])
        obs, info = vec.reset(seed=[5, 6])
        assert obs.shape == (2, 8)
        for _ in range(5):
            obs, rew, term, trunc, info = vec.step(actions)
        assert info["state"].shape == (2, 6) and list(info["cost"]) == [0.0, 0.0]
        results.append((obs, rew))
        vec.close()
    single = []
    for i, seed in enumerate((5, 6)):
        steps = _rollout(make(), [actions[i, 0]] * 5, seed=seed)
        single.append(steps[-1])
    for obs, rew in results:
        for i in range(2):
            assert np.array_equal(obs[i], single[i][0]) and rew[i] == single[i][1]
