"""``hydroknee/KneeExo-v0``: the exoskeleton's knee as a Gymnasium environment.

One step is one controller sample: the action sets the valve command, which passes the
scenario's delay line and is held while the simulator's compiled plant kernel integrates
to the next sample; the observation is the sensor model's measurement there and the
reference (:mod:`hydroknee.gym.kernel`, :mod:`hydroknee.gym.spaces`). ``docs/gym.md``
documents the spaces, the reward, the cost, the episodes, seeding and randomisation.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np

from ..scenario import Problem, ScenarioError, apply_overrides, canonical_key
from .. import layout as L
from . import spaces as SP
from .episode import Episode, base_scenario, checked
from .kernel import advance, observe
from .randomize import draw_values, parse_spec

#: Default weight of the command in the reward, ``lambda`` of ``-(z1/kb)^2 - lambda a^2``.
ACTION_COST = 0.01
#: Default penalty of a terminated episode per sample it did not run [-].
END_PENALTY = 1.0
#: The keys of ``reset``'s ``options``.
OPTIONS = ("set", "randomize")
_N_PLANT = L.N_PLANT


class KneeExoEnv(gymnasium.Env):
    """The knee exoskeleton's rod tracking the knee reference, one sample per step.

    Parameters
    ----------
    preset : str, optional
        A preset (default ``physical``: the sized leg plant, 1 kHz control with one
        sample of delay, +-10 V valve).
    scenario : path, optional
        A scenario file; ``preset`` is then the base of a file that names none.
    overrides : mapping, optional
        ``{"section.key": value}`` as ``--set`` takes them, applied by
        :func:`hydroknee.scenario.apply_overrides`.
    action_cost : float
        ``lambda`` of the reward ``-(z1/kb)^2 - lambda a^2`` [-].
    end_penalty : float
        Subtracted from the reward of a terminating step once per sample the episode
        did not reach [-].
    strict : bool
        Validation warnings are errors.
    render_mode : None
        No rendering.

    Raises
    ------
    ScenarioError
        A scenario, override or option that is invalid or that the environment cannot
        run (``controller.sample_period = 0``, ``plant.command_limit = 0``).

    Attributes
    ----------
    config : Scenario
        The current episode's configuration (the base scenario before the first reset).
    base : Scenario
        The validated base scenario, its plant step chosen.
    """

    metadata = {"render_modes": []}

    def __init__(self, preset: str | None = None, scenario: str | os.PathLike | None = None,
                 overrides: Mapping[str, Any] | None = None, *,
                 action_cost: float = ACTION_COST, end_penalty: float = END_PENALTY,
                 strict: bool = False, render_mode: str | None = None):
        if render_mode is not None:
            raise ValueError(f"render_mode = {render_mode!r}: the environment renders "
                             "nothing; allowed: None")
        for name, value in (("action_cost", action_cost), ("end_penalty", end_penalty)):
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r}: allowed: a finite number >= 0")
        self.base = base_scenario(preset, scenario, overrides, strict=strict)
        self.config = self.base
        self._strict = strict
        self.action_cost = float(action_cost)
        self.end_penalty = float(end_penalty)
        self.observation_space = SP.observation_space()
        self.action_space = SP.action_space()
        self._obs = np.zeros(len(SP.CHANNELS))
        self._inv = SP.INV_SCALE_ARRAY.copy()
        self._ep: Episode | None = None
        self._done = True
        self._k = 0

    # ---- episodes ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        """Start an episode; see ``docs/gym.md`` (seeding, ``options``).

        Parameters
        ----------
        seed : int, optional
            Seeds the environment's generator, from which each episode draws its
            ``simulation.seed`` (the disturbance's and the sensor noise's seed) and its
            randomised parameters.
        options : mapping, optional
            ``{"set": {key: value}}``: overrides for this episode (a
            ``simulation.seed`` here wins over the drawn one); ``{"randomize":
            {key: distribution}}``: parameters drawn per episode
            (:mod:`hydroknee.gym.randomize`); ``set`` is applied after the draws.

        Returns
        -------
        (ndarray, dict)
            The observation at t = 0 and the info (``docs/gym.md``).
        """
        super().reset(seed=seed)
        self._done = True  # until the new episode has started
        options = dict(options or {})
        unknown = [k for k in options if k not in OPTIONS]
        if unknown:
            raise ScenarioError([Problem(f"options[{k!r}]", options[k], "keys "
                                         + ", ".join(OPTIONS), "unknown reset option")
                                 for k in unknown])
        episode_seed = int(self.np_random.integers(0, 2 ** 31 - 1))
        changes: dict[str, Any] = {}
        if options.get("randomize"):
            changes.update(draw_values(parse_spec(options["randomize"], self.base),
                                       episode_seed))
        given = dict(options.get("set") or {})
        changes.update(given)
        if not any(canonical_key(str(k)) == "simulation.seed" for k in given):
            changes["simulation.seed"] = episode_seed
        config = apply_overrides(self.base, changes)
        # only a change of a parameter needs validating again; the seed changes nothing
        config = checked(config, strict=self._strict, validated=len(changes) > 1)
        self.config = config
        self._ep = ep = Episode.of(config)
        self._k = 0
        self._lim = float(config.plant.command_limit)
        self._kb = float(config.controller.kb)
        self._done = False
        t, z1 = observe(ep.X, ep.S, ep.p, ep.noise, 0, self._inv, SP.OBS_BOUND, self._obs)
        info = self._info(t, z1, 0.0, L.OK)
        info["seed"] = int(config.simulation.seed)
        return self._obs.copy(), info

    def step(self, action):
        """Apply the action for one sample period.

        Parameters
        ----------
        action : array_like, shape (1,)
            ``a`` in ``[-1, 1]`` (clipped there): the valve command ``a *
            plant.command_limit`` [V].

        Returns
        -------
        (ndarray, float, bool, bool, dict)
            Observation, reward, terminated (an end stop, the reach, a non-finite or
            diverging state: ``info["event"]``), truncated (the horizon
            ``simulation.duration``), info.
        """
        ep = self._ep
        if ep is None or self._done:
            raise RuntimeError("step() after the episode ended (or before reset()): call "
                               "reset() first")
        try:
            a = float(action[0])
        except (TypeError, IndexError):
            a = float(action)
        if not np.isfinite(a):
            raise ValueError(f"action = {a!r}: allowed: a finite number in [-1, 1]")
        a = _clip(a)
        u = a * self._lim
        k = self._k
        st = int(advance(ep.X, ep.S, ep.p, ep.rand, k, u, ep.n_steps, ep.per_draw))
        self._k = k = k + 1
        t, z1 = observe(ep.X, ep.S, ep.p, ep.noise, k, self._inv, SP.OBS_BOUND, self._obs)
        e = z1 / self._kb
        reward = -e * e - self.action_cost * a * a
        terminated = st != L.OK
        truncated = not terminated and k >= ep.n_samples
        if terminated:
            reward -= self.end_penalty * (ep.n_samples - k)
        self._done = terminated or truncated
        return self._obs.copy(), reward, terminated, truncated, self._info(t, z1, u, st)

    def _info(self, t, z1, u, st):
        ep = self._ep
        return {"t": t, "cost": 1.0 if abs(z1) >= self._kb else 0.0, "z1": z1, "u": u,
                "u_valve": float(ep.S[L.S_UVALVE]), "state": ep.X[:_N_PLANT].copy(),
                "event": L.EVENTS[st]}

    # ---- inspection -------------------------------------------------------------------
    @property
    def sample_index(self) -> int:
        """Samples applied in this episode (environment steps taken)."""
        return self._k

    @property
    def horizon(self) -> int:
        """Environment steps of a whole episode of the current configuration."""
        return (self._ep or Episode.of(self.config)).n_samples


def _clip(a: float) -> float:
    """``a`` clipped to ``[-1, 1]``."""
    return -1.0 if a < -1.0 else (1.0 if a > 1.0 else a)


__all__ = ["KneeExoEnv", "ACTION_COST", "END_PENALTY", "OPTIONS"]
