"""The scenario an environment runs, and each episode's configuration and arrays.

The environment's base scenario is a scenario file (``scenario=``) or a preset
(``preset=``, default ``physical``: the sized leg plant with one sample of delay), then
the ``--set``-style ``overrides`` applied by the package's one override applier,
:func:`hydroknee.scenario.apply_overrides`, then
validated across fields by :func:`hydroknee.validation.validate` for no built-in law
(the agent is the controller: the plant, the step, the sampling and the memory are
checked; the laws' gain conditions are not). The environment needs sampled-data control
(``controller.sample_period > 0``: one step is one sample) and a command limit
(``plant.command_limit > 0``: the action is a fraction of it).

The automatic plant step (``simulation.dt = "auto"``) is chosen once for the base
scenario (:func:`hydroknee.sim.simulate.resolve_step`, which checks it on the scenario's
own controller: the step :func:`hydroknee.simulate` would take) and kept for every
episode: it is a choice of accuracy, and an episode whose parameters change is not
searched again (an episode that sets ``simulation.dt = "auto"`` itself is). A scenario
whose own controller stops in the check (a barrier ``kb`` below the initial error, say)
gets no automatic step: give ``simulation.dt`` a number.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..disturbance import random_samples, steps_per_draw
from ..scenario import (Problem, Scenario, ScenarioError, ScenarioWarning, apply_overrides,
                        controller_name, from_preset, load)
from ..sensors import noise_samples
from ..sim.packing import initial_state, n_samples, n_steps, pack, sample_steps, sampler_state
from ..sim.simulate import resolve_step
from ..sim.step import StepError
from ..validation import validate

#: The preset an environment runs when given neither a scenario nor a preset: the
#: hardware's plant (the leg of a 75 kg wearer on the sized actuator, 1 % air, one sample
#: of computing delay; docs/exoskeleton.md).
DEFAULT_PRESET = "physical"


def base_scenario(preset: str | None = None, scenario: str | os.PathLike | None = None,
                  overrides: Mapping[str, Any] | None = None, *,
                  strict: bool = False) -> Scenario:
    """The environment's validated base scenario, its plant step chosen.

    Parameters
    ----------
    preset : str, optional
        A preset (:mod:`hydroknee.presets`); the base of a scenario file that names
        none. Default :data:`DEFAULT_PRESET`.
    scenario : path, optional
        A scenario file (``docs/scenarios.md``).
    overrides : mapping, optional
        ``{"section.key": value}``, as ``--set`` takes them.
    strict : bool
        Validation warnings are errors.

    Raises
    ------
    ScenarioError
        Every problem of the scenario, the overrides, or its use here (no sample
        period, no command limit), each naming its key, value and allowed range.
    """
    if scenario is not None:
        base = load(scenario, preset=preset)
    else:
        base = from_preset(preset or DEFAULT_PRESET)
    return checked(apply_overrides(base, dict(overrides or {})), strict=strict)


def checked(config: Scenario, *, strict: bool = False, validated: bool = True) -> Scenario:
    """``config`` refused if the environment cannot run it, validated (unless
    ``validated`` is false) and with its plant step chosen."""
    problems = use_problems(config)
    if problems:
        raise ScenarioError(problems)
    if validated:
        for problem in validate(config, (), strict):
            warnings.warn(str(problem), ScenarioWarning, stacklevel=4)
    try:
        return resolve_step(config)[0]
    except StepError as err:
        raise ScenarioError([Problem("simulation.dt", "auto", "a plant step in seconds, "
                                     "a whole fraction of controller.sample_period",
                                     f"no automatic step: {err} (checked on the "
                                     f"scenario's own controller, "
                                     f"{controller_name(config.controller)})")]) from None


def use_problems(config: Scenario) -> list[Problem]:
    """What makes ``config`` unusable as an environment (an empty list when usable)."""
    out = []
    T = config.controller.sample_period
    if not T > 0.0:
        out.append(Problem("controller.sample_period", T, "> 0 s (e.g. 1e-3 for 1 kHz)",
                           "one environment step is one controller sample: continuous "
                           "control has no sample"))
    lim = config.plant.command_limit
    if not lim > 0.0:
        out.append(Problem("plant.command_limit", lim, "> 0 V (e.g. 10.0)",
                           "the action a in [-1, 1] is the valve command a * "
                           "plant.command_limit; 0 means no limit"))
    return out


@dataclass
class Episode:
    """The kernel's arrays of one episode of ``config`` (its step a number).

    Attributes
    ----------
    config : Scenario
    p, X, S : ndarray
        Parameters, state and sampler state (:mod:`hydroknee.sim.packing`).
    rand, noise : ndarray
        The random disturbance's draws and the sensor's noise, from
        ``config.simulation.seed`` exactly as :func:`hydroknee.simulate` draws them.
    n_steps, per_draw, samples_per_step, n_samples : int
        Plant steps of the run, steps per random draw, plant steps per sample (``N``),
        samples of the run (the episode's horizon in environment steps).
    """

    config: Scenario
    p: np.ndarray
    X: np.ndarray
    S: np.ndarray
    rand: np.ndarray
    noise: np.ndarray
    n_steps: int
    per_draw: int
    samples_per_step: int
    n_samples: int

    @classmethod
    def of(cls, config: Scenario) -> Episode:
        """The arrays of a run of ``config`` from its initial state."""
        steps = n_steps(config)
        per_draw = steps_per_draw(config.disturbance, config.simulation.dt)
        return cls(config=config, p=pack(config), X=initial_state(config),
                   S=sampler_state(config),
                   rand=random_samples(config.disturbance, steps, per_draw,
                                       config.simulation.seed),
                   noise=noise_samples(config.sensor, n_samples(config),
                                       config.simulation.seed),
                   n_steps=steps, per_draw=per_draw, samples_per_step=sample_steps(config),
                   n_samples=n_samples(config))


__all__ = ["DEFAULT_PRESET", "base_scenario", "checked", "use_problems", "Episode"]
