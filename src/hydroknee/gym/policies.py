"""The package's own laws as policies of the environment.

A :class:`LawPolicy` runs a named built-in controller (``sf``, the paper's state
feedback; ``pid``; any of :data:`hydroknee.params.ALL_CONTROLLERS`) through
:class:`hydroknee.realtime.Controller`, the simulator's own compiled law called once per
sample. It reads the measurement from the observation (each channel times its scale,
exact: the scales are powers of two, :mod:`hydroknee.gym.spaces`), evaluates the law at
the sample time ``k N dt`` (the simulator's own sample times) and returns the command as
a fraction of ``plant.command_limit`` (:func:`action_for`). The environment then applies
the delay line and the plant exactly as :func:`hydroknee.simulate` does. With a command
limit that is a power of two (``plant.command_limit = 8``) every command is a fraction
of it exactly, and the policy reproduces the run of ``simulate(config, name)`` bit for
bit (``tests/gym/test_gym_policies.py``), as long as no channel is clipped at the
observation's bound. With the ``physical`` preset's 10 V, ``a * 10`` reaches only some
doubles: where no action gives the law's command (``docs/gym.md`` counts them), the valve
receives one a unit in the last place away, and the rod positions differ from
``simulate``'s in the last bits at most (the test allows 1e-12 m).

Examples
--------
>>> import gymnasium, hydroknee.gym
>>> from hydroknee.gym import policies
>>> env = gymnasium.make("hydroknee/KneeExo-v0", preset="physical")  # doctest: +SKIP
>>> obs, info = env.reset(seed=0)  # doctest: +SKIP
>>> policy = policies.sf(env.unwrapped.config)  # doctest: +SKIP
>>> obs, reward, terminated, truncated, info = env.step(policy(obs))  # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np

from ..params import Config
from ..realtime import Controller
from ..sim.packing import sample_steps
from . import spaces as SP

_SX1, _SX2, _SPB, _SPS = (SP.SCALES[c] for c in ("x1", "x2", "Pb", "Ps"))
_IX1, _IX2, _IPB, _IPS = (SP.INDEX[c] for c in ("x1", "x2", "Pb", "Ps"))


def action_for(u: float, limit: float) -> float:
    """The action ``a`` whose command ``a * limit`` is closest to ``u`` among ``u /
    limit`` and its neighbours within 4 units in the last place: ``u`` exactly where one
    of them gives it (always, for a limit that is a power of two), else a command one
    unit in the last place of ``u`` away (for ``limit = 10 V``, some commands:
    ``docs/gym.md`` counts ``sf``'s on the ``physical`` preset). The environment clips
    the action to ``[-1, 1]``.

    Parameters
    ----------
    u : float
        Command [V].
    limit : float
        ``plant.command_limit`` [V], > 0.
    """
    a = u / limit
    if a * limit == u:
        return a
    best, err = a, abs(a * limit - u)
    for direction in (np.inf, -np.inf):
        b = a
        for _ in range(4):
            b = float(np.nextafter(b, direction))
            e = abs(b * limit - u)
            if e < err:
                best, err = b, e
            if e == 0.0:
                return b
    return best


class LawPolicy:
    """A built-in controller as a policy: ``policy(obs) -> action``.

    Parameters
    ----------
    config : Config
        The episode's configuration (``env.unwrapped.config`` after ``reset``): its
        sample period, step, command limit and the law's gains.
    controller : str, optional
        A named controller whose switches replace the configuration's (``sf``,
        ``pid``, ...); default the configuration's own.

    Notes
    -----
    Call :meth:`reset` at the start of each episode (a new instance per episode works
    too). The law raises :class:`hydroknee.realtime.ControllerError` where it has no
    command (``|z1| >= kb`` under the barrier law).
    """

    def __init__(self, config: Config, controller: str | None = None):
        self.controller = Controller(config, controller)
        self.name = self.controller.name
        lim = float(config.plant.command_limit)
        if not lim > 0.0:
            raise ValueError(f"plant.command_limit = {lim!r}: a policy's action is a "
                             "fraction of the command limit; allowed: > 0 V")
        self.limit = lim
        self._N = sample_steps(self.controller.config)
        self._dt = float(self.controller.config.simulation.dt)
        self.reset()

    def reset(self) -> None:
        """Restore the law's initial state; the next call is sample 0 (t = 0)."""
        self.controller.reset(0.0)
        self._k = 0

    def command(self, obs: np.ndarray) -> float:
        """The law's command at this sample [V] (advancing the law by one sample)."""
        t = (self._k * self._N) * self._dt
        u = self.controller.step(t, (float(obs[_IX1]) * _SX1, float(obs[_IX2]) * _SX2,
                                     float(obs[_IPB]) * _SPB, float(obs[_IPS]) * _SPS))
        self._k += 1
        return u

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action for the observation: the command as a fraction of the limit."""
        return np.array([action_for(self.command(obs), self.limit)])


def sf(config: Config) -> LawPolicy:
    """The paper's state-feedback controller ``sf`` (with the configuration's gains)."""
    return LawPolicy(config, "sf")


def pid(config: Config) -> LawPolicy:
    """The PID baseline with feed-forward (``controller.pid.*`` of the configuration;
    the ``physical-pid`` preset has the fair tuning's gains)."""
    return LawPolicy(config, "pid")


__all__ = ["LawPolicy", "action_for", "sf", "pid"]
