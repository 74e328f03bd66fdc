"""The environment's observation and action, channel by channel, with their scales.

Every observation channel is a physical value in SI units divided by a **scale that is a
power of two** and clipped to ``[-OBS_BOUND, OBS_BOUND]``. A division by a power of two
is exact in floating point (outside the subnormal range), so a policy that multiplies a
channel back by its scale recovers the measurement bit for bit: this is how
:mod:`hydroknee.gym.policies` reproduces :func:`hydroknee.simulate`. A value beyond
``OBS_BOUND`` scales is clipped (the channel then reads the bound).

==========  =======================================================  ==========  ==========
channel     value                                                    unit        scale
==========  =======================================================  ==========  ==========
``x1``      measured rod position (noise, quantisation:                m           2^-4
            :func:`hydroknee.sensors.measure`)
``x2``      the velocity the sensor provides: the plant's with         m/s         2^-1
            ``sensor.velocity = "exact"``, the difference of the
            measured positions over the sample period with
            ``"difference"`` (0 at the first sample), 0 with
            ``"observer"`` (not measured)
``Pb``      measured bore-side chamber pressure                        Pa          2^23
``Ps``      measured rod-side chamber pressure                         Pa          2^23
``x1d``     desired rod position at the sample time                    m           2^-4
``dx1d``    desired rod velocity                                       m/s         2^-1
``ddx1d``   desired rod acceleration                                   m/s^2       2^1
``e1``      measured tracking error ``x1 - x1d``                       m           2^-7
==========  =======================================================  ==========  ==========

Each scale is the power of two nearest (in ratio) to the largest magnitude the channel took
in runs of the seven fair-tuned controllers on the default plant, the ``physical`` preset
(10 s each, seed 0; ``x1`` with ``x1d``, ``x2`` with ``dx1d`` and ``Pb`` with ``Ps`` share
one), so that every channel of those runs stays near one unit, far inside the bound.
``docs/gym.md`` ("How the scales were chosen") has the runs' table;
``tests/gym/test_gym_scales.py`` re-runs them and re-derives every scale.

The action is one number ``a`` in ``[-1, 1]``: the valve command ``a *
plant.command_limit`` [V] (:data:`ACTION_LOW`, :data:`ACTION_HIGH`).
"""

from __future__ import annotations

import numpy as np

#: Observation channels, in array order.
CHANNELS = ("x1", "x2", "Pb", "Ps", "x1d", "dx1d", "ddx1d", "e1")
#: Unit of each channel's physical value.
UNITS = {"x1": "m", "x2": "m/s", "Pb": "Pa", "Ps": "Pa", "x1d": "m", "dx1d": "m/s",
         "ddx1d": "m/s^2", "e1": "m"}
#: Scale of each channel: the physical value [unit] that reads 1.0. Powers of two.
SCALES = {"x1": 2.0 ** -4, "x2": 2.0 ** -1, "Pb": 2.0 ** 23, "Ps": 2.0 ** 23,
          "x1d": 2.0 ** -4, "dx1d": 2.0 ** -1, "ddx1d": 2.0 ** 1, "e1": 2.0 ** -7}
#: Every channel is clipped to +-OBS_BOUND scaled units.
OBS_BOUND = 8.0
#: The action's bounds (fractions of ``plant.command_limit``).
ACTION_LOW, ACTION_HIGH = -1.0, 1.0

#: The scales as an array in channel order (the compiled kernel multiplies by their
#: inverses, which are powers of two as well).
SCALE_ARRAY = np.array([SCALES[c] for c in CHANNELS])
INV_SCALE_ARRAY = 1.0 / SCALE_ARRAY
#: Index of each channel.
INDEX = {c: i for i, c in enumerate(CHANNELS)}


def observation_space():
    """The observation space: ``Box(-OBS_BOUND, OBS_BOUND, (8,), float64)``."""
    from gymnasium import spaces

    return spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(len(CHANNELS),), dtype=np.float64)


def action_space():
    """The action space: ``Box(-1, 1, (1,), float64)``, a fraction of the command limit."""
    from gymnasium import spaces

    return spaces.Box(ACTION_LOW, ACTION_HIGH, shape=(1,), dtype=np.float64)


def physical(obs: np.ndarray) -> dict[str, float]:
    """An observation's channels in SI units (the scaled values times their scales:
    exact, unless a channel was clipped at the bound)."""
    return {c: float(obs[i]) * SCALES[c] for i, c in enumerate(CHANNELS)}


__all__ = ["CHANNELS", "UNITS", "SCALES", "OBS_BOUND", "ACTION_LOW", "ACTION_HIGH",
           "SCALE_ARRAY", "INV_SCALE_ARRAY", "INDEX", "observation_space", "action_space",
           "physical"]
