"""Disturbance fd and interaction force fe of section 4, per unit mass [m/s^2]."""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from .params import DisturbanceParams


@kernel
def periodic_disturbances(t, scale, freq, fd_sin, fd_cos, fd_const, fe_sin, fe_cos, fe_const):
    """Deterministic parts ``(fd - random term, fe)`` at time ``t`` [m/s^2], section 4.

    ``fd = 1.2 sin(2 pi t) + 2 cos(2 pi t) + 3 rand + 0.5`` and
    ``fe = 2 sin(2 pi t) + 8 cos(2 pi t) + 1`` with the paper's coefficients; this
    returns fd without its ``3 rand`` term (:func:`random_disturbance`).
    """
    w = 2.0 * np.pi * freq
    return periodic_disturbances_phase(np.sin(w * t), np.cos(w * t), scale, fd_sin, fd_cos,
                                       fd_const, fe_sin, fe_cos, fe_const)


@kernel
def periodic_disturbances_phase(s, c, scale, fd_sin, fd_cos, fd_const, fe_sin, fe_cos, fe_const):
    """:func:`periodic_disturbances` from the phase ``s = sin(w t)``, ``c = cos(w t)``."""
    return scale * (fd_sin * s + fd_cos * c + fd_const), scale * (fe_sin * s + fe_cos * c + fe_const)


@kernel
def random_disturbance(rand, scale, fd_rand):
    """Random term of fd for the held sample ``rand`` in [0, 1) [m/s^2]."""
    return scale * fd_rand * rand


@kernel
def disturbances(t, rand, scale, freq, fd_sin, fd_cos, fd_rand, fd_const, fe_sin, fe_cos, fe_const):
    """``(fd, fe)`` at time ``t`` with the held random sample ``rand``, eq (6) [m/s^2]."""
    fd, fe = periodic_disturbances(t, scale, freq, fd_sin, fd_cos, fd_const, fe_sin, fe_cos,
                                   fe_const)
    return fd + random_disturbance(rand, scale, fd_rand), fe


def n_random_samples(params: DisturbanceParams, n_steps: int) -> int:
    """Number of random samples of a run of ``n_steps`` steps, one per ``hold_steps``."""
    return max(1, -(-n_steps // params.hold_steps))


def random_samples(params: DisturbanceParams, n_steps: int, seed: int) -> np.ndarray:
    """The random term's samples, one per ``hold_steps`` integration steps.

    Parameters
    ----------
    params : DisturbanceParams
        ``random`` false gives the constant mean 0.5.
    n_steps : int
        Number of integration steps of the run.
    seed : int
        Seed of :func:`numpy.random.default_rng` (PCG64); same seed, same samples.

    Returns
    -------
    ndarray
        ``ceil(n_steps / hold_steps)`` samples in [0, 1) (at least one).
    """
    n = n_random_samples(params, n_steps)
    if not params.random:
        return np.full(n, 0.5)
    return np.random.default_rng(seed).random(n)
