"""hydroknee.gym: registration, construction, refusals, spaces and the checker."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not "
                                "installed")

import hydroknee.gym  # noqa: E402  (registers the environment)
from hydroknee import presets  # noqa: E402
from hydroknee.gym import ENV_ID, KneeExoEnv  # noqa: E402
from hydroknee.gym import spaces as SP  # noqa: E402
from hydroknee.gym.episode import DEFAULT_PRESET  # noqa: E402
from hydroknee.plant.linkage import geometry  # noqa: E402
from hydroknee.scenario import ScenarioError  # noqa: E402

SHORT = {"simulation.duration": 0.05}
REPO = Path(__file__).resolve().parents[2]


def test_make_by_id_runs_the_default_physical_preset():
    """The default is the hardware's plant: the leg as the load, 1 % air, one sample of
    delay (the physical preset), with the automatic step the page states."""
    env = gymnasium.make(ENV_ID, overrides=SHORT)
    assert isinstance(env.unwrapped, KneeExoEnv)
    assert DEFAULT_PRESET == "physical"
    cfg = env.unwrapped.config
    phys = presets.get("physical")
    assert cfg.plant.load == phys.plant.load == "leg"
    assert cfg.plant.air_fraction == 0.01 and cfg.controller.delay_samples == 1
    assert cfg.plant.command_limit == phys.plant.command_limit == 10.0
    assert cfg.plant.supply_pressure == 7e6
    assert cfg.controller.sample_period == 1e-3
    assert cfg.simulation.duration == 0.05
    # the automatic step is chosen once: a number, a whole fraction of the period
    assert isinstance(cfg.simulation.dt, float)
    N = round(1e-3 / cfg.simulation.dt)
    assert N * cfg.simulation.dt == pytest.approx(1e-3)
    page = " ".join((REPO / "docs" / "gym.md").read_text().split())
    assert f"The `physical` preset's step is {cfg.simulation.dt:g} s, {N} RK4 steps per " \
        "sample" in page
    env.close()


def test_a_module_prefixed_id_imports_the_package():
    env = gymnasium.make("hydroknee.gym:" + ENV_ID, overrides=SHORT)
    assert env.unwrapped.config.plant.load == "leg"  # the default: physical


def test_a_scenario_file_and_overrides(tmp_path):
    path = tmp_path / "knee.toml"
    path.write_text('schema_version = 2\npreset = "physical"\n[leg]\nmass = 5.0\n'
                    '[simulation]\nduration = 0.1\n')
    env = KneeExoEnv(scenario=path, overrides={"controller.kb": 0.04})
    assert env.base.leg.mass == 5.0 and env.base.plant.load == "leg"
    assert env.base.simulation.duration == 0.1
    assert env.base.controller.kb == 0.04


@pytest.mark.parametrize("overrides, key", [
    ({"controller.sample_period": 0.0, "simulation.dt": 1e-5}, "controller.sample_period"),
    ({"plant.command_limit": 0.0, "plant.valve_model": "paper"}, "plant.command_limit"),
    ({"plant.masss": 12.0}, "plant.masss"),
    ({"plant.mass": -1.0}, "plant.mass"),
])
def test_bad_input_is_a_clear_error(overrides, key):
    with pytest.raises(ScenarioError) as err:
        KneeExoEnv(overrides=overrides)
    assert key in str(err.value)


def test_the_paper_preset_has_no_command_limit_and_is_refused():
    with pytest.raises(ScenarioError, match="plant.command_limit = 0.0.*action a in"):
        KneeExoEnv(preset="paper")


def test_bad_options_and_arguments_are_clear_errors():
    env = KneeExoEnv(overrides=SHORT)
    with pytest.raises(ScenarioError, match="unknown reset option"):
        env.reset(options={"sett": {}})
    with pytest.raises(ScenarioError, match="plant.mas"):
        env.reset(options={"set": {"plant.mas": 1.0}})
    with pytest.raises(ScenarioError, match="random.plant.mass.low.*below high"):
        env.reset(options={"randomize": {"plant.mass": {"dist": "uniform", "low": 2.0,
                                                        "high": 1.0}}})
    with pytest.raises(ScenarioError, match="simulation.seed"):
        env.reset(options={"randomize": {"simulation.seed": {"dist": "uniform",
                                                             "relative": 0.1}}})
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))  # the failed resets started no episode
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan]))
    env.step(np.zeros(1))
    with pytest.raises(ScenarioError):
        env.reset(options={"set": {"plant.mass": -1.0}})
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))  # a failed reset ends the episode that ran before it
    with pytest.raises(ValueError, match="action_cost"):
        KneeExoEnv(overrides=SHORT, action_cost=-1.0)
    with pytest.raises(ValueError, match="render_mode"):
        KneeExoEnv(overrides=SHORT, render_mode="human")


def test_check_env_passes_with_no_warning():
    """On the default plant, with every warning an error (the plant's validation's
    included: the sized plant has none)."""
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gymnasium.make(ENV_ID, overrides=SHORT)
        check_env(env.unwrapped)
        check_env(env.unwrapped, skip_render_check=False)


def test_spaces_and_scales():
    env = KneeExoEnv(overrides=SHORT)
    assert env.observation_space.shape == (8,) and env.observation_space.dtype == np.float64
    assert np.all(env.observation_space.high == 8.0) and np.all(env.observation_space.low == -8.0)
    assert env.action_space.shape == (1,)
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 1.0
    for c in SP.CHANNELS:  # powers of two: the mantissa of a power of two is 0.5
        mantissa, _ = np.frexp(SP.SCALES[c])
        assert mantissa == 0.5


def test_the_first_observation_is_the_reference_and_the_initial_state_by_hand():
    """No noise, no quantisation: at t = 0 the rod starts at x1d(0) = L(90 deg) - d7
    (-37.50626 mm, tests/plant/test_linkage.py), at rest, the pressures of
    [initial], and the error is 0."""
    env = KneeExoEnv(overrides={**SHORT, "sensor.pressure_noise": 0.0,
                                "sensor.position_resolution": 0.0,
                                "sensor.velocity": "exact"})
    obs, info = env.reset(seed=0)
    phys = SP.physical(obs)
    g = geometry(env.config.kinematics)
    assert phys["x1"] == pytest.approx(-0.03750626, abs=1e-8)
    assert phys["x1d"] == phys["x1"] and phys["e1"] == 0.0 and phys["x2"] == 0.0
    assert phys["Pb"] == env.config.initial.pressure_b
    assert phys["Ps"] == env.config.initial.pressure_s
    assert info["state"][0] == phys["x1"] and info["t"] == 0.0 and info["cost"] == 0.0
    assert g.d7 > 0


def test_the_observation_is_the_sensor_model():
    """Quantised position: the physical preset's 1 um encoder; the measured x1 is a
    whole number of micrometres, the true one is not."""
    env = KneeExoEnv(overrides=SHORT)
    obs, info = env.reset(seed=0)
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.array([0.3]))
    x1m = SP.physical(obs)["x1"]
    assert abs(x1m / 1e-6 - round(x1m / 1e-6)) < 1e-6
    assert abs(x1m - info["state"][0]) <= 0.5e-6 + 1e-15
    assert x1m != info["state"][0]


def test_every_public_name_of_the_gym_modules_exists():
    """Each module's __all__ names its own attributes (a star import of the package's
    modules works)."""
    import importlib

    for module in ("env", "episode", "kernel", "policies", "randomize", "spaces"):
        mod = importlib.import_module(f"hydroknee.gym.{module}")
        missing = [n for n in mod.__all__ if not hasattr(mod, n)]
        assert not missing, (module, missing)
