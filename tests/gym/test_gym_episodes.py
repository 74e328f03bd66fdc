"""hydroknee.gym episodes: termination, truncation, reward and cost, seeding, per-episode
parameters and randomisation, vector environments."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not "
                                "installed")

import hydroknee.gym  # noqa: E402,F401
from hydroknee.gym import ENV_ID, KneeExoEnv  # noqa: E402
from hydroknee.gym import spaces as SP  # noqa: E402
from hydroknee.plant.cylinder import stroke_limits  # noqa: E402
from hydroknee.plant.leg import arm_at  # noqa: E402
from hydroknee.plant.linkage import geometry, knee_angle  # noqa: E402

PAGE = Path(__file__).resolve().parents[2] / "docs" / "gym.md"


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
    # the last valid state is within 0.1 mm of the stop (5.3 um here: the kernel stops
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


def test_a_full_retraction_on_the_default_plant_ends_no_episode_the_legs_weight_holds_it():
    """-10 V held retracts the rod and flexes the knee to the linkage's dead point (the
    reach's lower end, where the arm r = dx1/dq vanishes: no rod force turns the knee
    there), and the leg's weight brings it back to rest where the actuator's torque F r
    balances gravity's (G2), by hand from the state, within the friction the seal can
    hold at rest. No end stop is reached: the horizon truncates."""
    env = KneeExoEnv(overrides={"simulation.duration": 3.0})
    steps = _rollout(env, [-1.0] * 3000, seed=0)
    assert steps[-1][3] and not steps[-1][2] and len(steps) == 3001
    assert all(s[4]["event"] is None for s in steps)
    g = geometry(env.config.kinematics)
    x_dead = g.rod_range[0]
    x1 = np.array([s[4]["state"][0] for s in steps])
    assert 0.0 <= x1.min() - x_dead < 1e-4  # it came within 0.1 mm of the dead point
    x1_end, x2_end, Pb, Ps = steps[-1][4]["state"][:4]
    pl, leg = env.config.plant, env.config.leg
    q = float(knee_angle(x1_end, g))
    r = float(arm_at(q, g))
    F = Pb * pl.area_b - Ps * pl.area_s  # the cylinder's net force, F > 0 extends
    tau_g = -leg.mass * leg.gravity * leg.com_distance * np.sin(leg.thigh_pitch + q - np.pi)
    assert abs(x2_end) < 1e-3 and F < 0 and tau_g > 0  # at rest, pulled, weight extends
    held = (pl.coulomb_friction + pl.stribeck_friction) * r + leg.passive_damping * abs(x2_end / r)
    assert abs(F * r + tau_g) <= held
    page = re.sub(r"\s+", " ", PAGE.read_text())
    assert (f"dead point at {np.degrees(g.angle_range[0]):.1f}° (`x1 = {x_dead * 1e3:.1f} mm`"
            in page)
    assert f"back to {np.degrees(q):.1f}°, where the actuator's torque" in page
    assert f"balances gravity's {tau_g:.2f} N m" in page


def test_a_full_retraction_on_the_old_plant_ends_at_the_other_stop_or_the_reach():
    env = KneeExoEnv(preset="physical-2026a", overrides={"simulation.duration": 2.0})
    steps = _rollout(env, [-1.0] * 3000, seed=0)
    assert steps[-1][2]
    assert steps[-1][4]["event"] in ("end_stop_b", "out_of_reach")


def test_reward_and_cost_step_by_step():
    """-(z1/kb)^2 - lambda a^2 with z1 from the true state and the reference, and the
    cost 1 exactly where |z1| >= kb (a small kb makes both occur)."""
    env = KneeExoEnv(overrides={"simulation.duration": 0.3, "controller.kb": 0.002,
                                "simulation.dt": 1e-3 / 32}, action_cost=0.5)
    steps = _rollout(env, [0.6] * 300, seed=1)
    costs = []
    for k, (obs, reward, term, trunc, info) in enumerate(steps[1:], start=1):
        x1d = SP.physical(obs)["x1d"]
        z1 = info["state"][0] - x1d
        assert info["z1"] == z1
        assert not term  # 6 V extends the rod to 2 mm short of its stop in 0.3 s
        assert reward == pytest.approx(-(z1 / 0.002) ** 2 - 0.5 * 0.36, rel=1e-12)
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


def test_with_one_sample_of_delay_an_action_reaches_the_valve_one_step_later():
    """The default plant's controller.delay_samples = 1: the action of step k (chosen on
    the observation at t = kT) is held at the valve over [(k+1)T, (k+2)T). So the valve
    holds 0 V in step 0 and the action of step k - 1 in step k (info["u_valve"]); and
    changing the action of one step changes nothing that step returns but its reward's
    command term, and the observation one step later (the oracle: a second episode that
    differs in that one action)."""
    env = KneeExoEnv(overrides={"simulation.duration": 0.02})
    assert env.base.controller.delay_samples == 1
    base = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    a = _rollout(env, base, seed=3)
    assert [s[4]["u_valve"] for s in a[1:]] == pytest.approx(
        [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], abs=1e-15)
    assert [s[4]["u"] for s in a[1:]] == pytest.approx([10 * x for x in base], abs=1e-15)
    changed = list(base)
    changed[3] = -0.9
    b = _rollout(env, changed, seed=3)
    for k in range(1, 4):  # steps 0-2 (a[k] is what step k - 1 returned): the same
        assert np.array_equal(a[k][0], b[k][0]) and a[k][1] == b[k][1]
        assert np.array_equal(a[k][4]["state"], b[k][4]["state"])
    # step 3, whose action changed: the same observation (at t = 4T) and state
    assert np.array_equal(a[4][0], b[4][0])
    assert np.array_equal(a[4][4]["state"], b[4][4]["state"])
    z1 = a[4][4]["z1"]
    assert b[4][1] - a[4][1] == pytest.approx(-0.01 * (0.81 - 0.16), rel=1e-12)
    assert b[4][1] == pytest.approx(-(z1 / env.config.controller.kb) ** 2 - 0.01 * 0.81)
    # the observation of step 4 (at t = 5T) is the first to differ
    assert not np.array_equal(a[5][4]["state"], b[5][4]["state"])
    assert a[5][4]["u_valve"] == 4.0 and b[5][4]["u_valve"] == -9.0
    # without the delay the action is held over its own step: step 3's observation moves
    env0 = KneeExoEnv(overrides={"simulation.duration": 0.02, "controller.delay_samples": 0})
    a0, b0 = _rollout(env0, base, seed=3), _rollout(env0, changed, seed=3)
    assert np.array_equal(a0[3][4]["state"], b0[3][4]["state"])
    assert not np.array_equal(a0[4][4]["state"], b0[4][4]["state"])
    assert b0[4][4]["u_valve"] == -9.0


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
    env.reset(seed=0, options={"set": {"leg.inertia": 0.6, "simulation.seed": 5}})
    assert env.config.leg.inertia == 0.6 and env.config.simulation.seed == 5
    heavy = _rollout(env, [1.0] * 20, seed=0, options={"set": {"leg.inertia": 0.6}})
    light = _rollout(env, [1.0] * 20, seed=0)
    assert env.config.leg.inertia == env.base.leg.inertia == 0.399
    # the same command accelerates the leg of more inertia less at first
    assert 0.0 < heavy[3][4]["state"][1] < light[3][4]["state"][1]


def test_randomize_draws_from_the_sweep_distributions_reproducibly():
    spec = {"leg.mass": {"dist": "uniform", "low": 4.0, "high": 5.0},
            "sensor.velocity": {"dist": "choice", "values": ["exact", "difference"]}}
    env = KneeExoEnv(overrides={"simulation.duration": 0.01})
    masses, modes = [], set()
    for seed in range(12):
        env.reset(seed=seed, options={"randomize": spec})
        masses.append(env.config.leg.mass)
        modes.add(env.config.sensor.velocity)
    assert all(4.0 <= m < 5.0 for m in masses) and len(set(masses)) == 12
    assert modes == {"exact", "difference"}
    env.reset(seed=3, options={"randomize": spec})
    assert env.config.leg.mass == masses[3]
    # set wins over a draw of the same key
    env.reset(seed=3, options={"randomize": spec, "set": {"leg.mass": 4.2}})
    assert env.config.leg.mass == 4.2
    # relative bounds are around the base value (4.575 kg +- 20 %)
    env.reset(seed=4, options={"randomize": {"leg.mass": {"dist": "uniform",
                                                          "relative": 0.2}}})
    assert 0.8 * 4.575 <= env.config.leg.mass <= 1.2 * 4.575
    assert env.config.leg.mass != 4.575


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

    kwargs = {"overrides": {"simulation.duration": 0.02}}  # the default plant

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
