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


#: Largest departure of ``random_period / dt`` from a whole number that still counts as
#: one (relative): the period and the step are decimal inputs, so ``1e-3 / 1e-5`` is
#: 99.99999999999999 in binary floating point, not 100.
WHOLE_RATIO_TOLERANCE = 1e-9


class RandomPeriodError(ValueError):
    """``disturbance.random_period`` is not a whole multiple of the integration step."""


def whole_ratio(period: float, dt: float) -> int | None:
    """``period / dt`` when it is a whole number >= 1 (to :data:`WHOLE_RATIO_TOLERANCE`),
    else ``None``."""
    with np.errstate(all="ignore"):
        ratio = float(np.float64(period) / np.float64(dt))  # a denormal dt: inf, not an error
    if not np.isfinite(ratio) or ratio > 1e15:
        return None
    n = round(ratio)
    if n >= 1 and abs(ratio - n) <= WHOLE_RATIO_TOLERANCE * n:
        return int(n)
    return None


def random_term_varies(params: DisturbanceParams) -> bool:
    """Whether the random term changes with the draw: drawn (``random``) and not scaled
    to zero. Otherwise it is a constant (``fd_random scale / 2`` or 0) and its period
    has no effect."""
    return bool(params.random) and params.scale != 0.0 and params.fd_random != 0.0


def steps_per_draw(params: DisturbanceParams, dt: float) -> int:
    """Integration steps per draw of the random term: ``random_period / dt``, a whole
    number.

    The random term is piecewise constant in time: draw ``j`` holds on
    ``[j T, (j + 1) T)``, ``T = disturbance.random_period``. With ``T`` a whole multiple
    ``k`` of the step ``dt``, step ``n`` (from ``n dt`` to ``(n + 1) dt``) lies inside the
    interval of draw ``n // k``, computed from integer step counts; every RK4 stage of
    the step, the one at its end ``(n + 1) dt`` included, reads that draw (the end is the
    left limit: the next draw starts with the next step). A period that is not a whole
    multiple of ``dt`` would put a jump inside a step, which RK4 cannot integrate to its
    order, and is refused, unless the term is constant (:func:`random_term_varies`):
    then its period has no effect and every step reads a draw of its own (1).

    Raises
    ------
    RandomPeriodError
        When ``random_period / dt`` is not a whole number >= 1 and the term varies.
    """
    n = whole_ratio(params.random_period, dt)
    if n is None and not random_term_varies(params):
        return 1
    if n is None:
        raise RandomPeriodError(
            f"disturbance.random_period = {params.random_period!r} s is not a whole multiple "
            f"of simulation.dt = {dt!r} s (ratio {params.random_period / dt:.6g}): the random "
            "term changes only between integration steps; choose a period that is a whole "
            "number of steps")
    return n


def n_random_samples(n_steps: int, per_draw: int) -> int:
    """Number of draws of a run of ``n_steps`` steps, ``per_draw`` steps each (at least one)."""
    return max(1, -(-n_steps // per_draw))


def random_samples(params: DisturbanceParams, n_steps: int, per_draw: int,
                   seed: int) -> np.ndarray:
    """The random term's draws, one per ``per_draw`` integration steps
    (:func:`steps_per_draw`).

    Parameters
    ----------
    params : DisturbanceParams
        ``random`` false gives the constant mean 0.5.
    n_steps : int
        Number of integration steps of the run.
    per_draw : int
        Integration steps per draw, ``random_period / dt``.
    seed : int
        Seed of :func:`numpy.random.default_rng` (PCG64); same seed, same samples. The
        sequence of draws depends on the seed only: runs at different steps with the same
        period see the same draws at the same times.

    Returns
    -------
    ndarray
        ``ceil(n_steps / per_draw)`` samples in [0, 1) (at least one).
    """
    n = n_random_samples(n_steps, per_draw)
    if not params.random:
        return np.full(n, 0.5)
    return np.random.default_rng(seed).random(n)
