"""What the sampled-data controller measures: the rod position, quantised and with
noise, the chamber pressures with noise, and (for state feedback with
``sensor.velocity = "exact"``) the rod velocity.

The noise is Gaussian, drawn before the run from NumPy's PCG64 generator seeded with
``[simulation.seed, 1]`` (a stream independent of the disturbance's, which is seeded
with ``simulation.seed``), one row of three standard normal values per sample: same
seed, same noise, bit for bit. No noise key set: no samples are drawn.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._jit import kernel
from .plant.cylinder import chamber_pressure
from . import layout as L

if TYPE_CHECKING:  # only for the annotations: params imports the control laws, which
    from .params import SensorParams  # read this module's kernels


@kernel
def quantise(value, resolution):
    """``value`` rounded to the nearest multiple of ``resolution`` (halves upwards);
    ``resolution = 0`` returns it unchanged."""
    if resolution > 0.0:
        return resolution * np.floor(value / resolution + 0.5)
    return value


@kernel
def measure(X, noise, k, p):
    """The measurement at sample ``k``: ``(x1m [m], x2m [m/s], Pbm, Psm [Pa])``.

    The position gets ``position_noise`` times ``noise[k, 0]`` and is then quantised to
    ``position_resolution``; the pressures get ``pressure_noise`` times ``noise[k, 1]``
    and ``noise[k, 2]`` (the physical pressures,
    :func:`~hydroknee.plant.cylinder.chamber_pressure`); the velocity is the plant's.
    ``noise`` has one row per sample (or a single row of zeros when no noise is
    configured).
    """
    row = k if k < noise.shape[0] else noise.shape[0] - 1
    x1m = quantise(X[L.XP] + p[L.POS_NOISE] * noise[row, 0], p[L.POS_RES])
    Pb = chamber_pressure(X[L.PB], p[L.P_CLAMP], p[L.P_MIN], p[L.P_MAX])
    Ps = chamber_pressure(X[L.PS], p[L.P_CLAMP], p[L.P_MIN], p[L.P_MAX])
    Pbm = Pb + p[L.P_NOISE] * noise[row, 1]
    Psm = Ps + p[L.P_NOISE] * noise[row, 2]
    return x1m, X[L.VP], Pbm, Psm


@kernel
def difference_velocity(x1m, x1m_last, samples, T):
    """The rod velocity by difference of two measured positions [m/s]: ``(x1m -
    x1m_last) / T`` over the sample period ``T`` [s], or 0 at the first sample
    (``samples = 0`` taken before, no previous position); ``sensor.velocity =
    "difference"``."""
    return (x1m - x1m_last) / T if samples > 0.0 else 0.0


def has_noise(sensor: SensorParams) -> bool:
    """Whether the sensor model draws noise."""
    return sensor.position_noise > 0.0 or sensor.pressure_noise > 0.0


def noise_samples(sensor: SensorParams, n_samples: int, seed: int) -> np.ndarray:
    """The standard normal noise of a run, shape ``(n_samples, 3)``, or ``(1, 3)``
    zeros when the sensor has no noise."""
    if not has_noise(sensor):
        return np.zeros((1, 3))
    return np.random.default_rng([seed, 1]).standard_normal((max(1, n_samples), 3))


__all__ = ["quantise", "measure", "difference_velocity", "has_noise", "noise_samples"]
