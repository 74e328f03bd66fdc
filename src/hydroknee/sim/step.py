"""The automatic plant step, ``simulation.dt = "auto"``.

Under sampled-data control the plant is integrated by RK4 sub-steps of ``dt`` between
samples, so ``dt`` is a choice of accuracy, not of the controller. ``"auto"`` picks it:

1. the candidates are the whole fractions ``T / N`` of the sample period ``T``, ``N`` a
   power of two up to :data:`MAX_SUBSTEPS`, of which the random disturbance's period
   ``disturbance.random_period`` is a whole multiple (:func:`min_substeps`; a period
   that is a whole multiple of ``T``, such as ``T`` itself, admits every candidate);
2. the largest candidate within the plant's time-scale rule (``dt <= DT_SAFETY /
   omega``, :func:`hydroknee.analysis.rates.time_scales` with ``plant_only``) is tried
   first;
3. it is checked by step doubling over the first :data:`CHECK_SAMPLES` samples (or the
   whole run, if shorter): the run at ``dt`` and at ``dt/2`` are compared at the sample
   times, and twice the largest difference in rod position must not exceed
   ``simulation.tolerance``; otherwise ``dt`` is halved and checked again. A candidate
   whose whole run would not fit in memory (:func:`memory_problem`) ends the search:
   smaller ones need more. Twice the difference is the error estimate of a first-order method, and an upper estimate for
   any higher order: RK4 is fourth order on the plant alone when its right-hand side is
   smooth (tests/sim/test_sampled.py), but the valve's flow branches switch at zero
   velocity and the deadband has corners, where the observed order drops to about one.

The chosen step and the check go into the run's metrics (``dt``, ``dt_check``) and so
into its provenance. A configuration with a number for ``dt`` is run as it is.

The search itself, :func:`hydroknee.sim.simulate.resolve_step`, runs the checks with the
simulator, so it lives beside it; this module holds its rules (the candidates, the memory
bound), which validation reads too.
"""

from __future__ import annotations

import numpy as np

from ..analysis.rates import DT_SAFETY, time_scales
from ..params import Config
from ..scenario.problems import Problem
from ..sensors import has_noise
from .. import layout as L
from .packing import log_width

#: Largest number of plant steps per sample the automatic step may choose.
MAX_SUBSTEPS = 1024
#: Samples over which the automatic step is checked.
CHECK_SAMPLES = 50
#: Largest memory the arrays of one run may need [bytes].
MAX_RUN_BYTES = 2 * 1024 ** 3


class StepError(ValueError):
    """No automatic plant step meets the tolerance."""


def with_step(config: Config, dt: float) -> Config:
    """``config`` with the plant step ``dt`` [s]."""
    return config.model_copy(update={"simulation": config.simulation.model_copy(update={"dt": float(dt)})})


def min_substeps(random_period: float, sample_period: float) -> int | None:
    """The fewest sub-steps per sample ``N`` (a power of two up to :data:`MAX_SUBSTEPS`)
    for which ``random_period`` is a whole multiple of the step ``sample_period / N``
    (:func:`hydroknee.disturbance.whole_ratio`); every larger power of two qualifies too.
    ``None`` when there is none."""
    from ..disturbance import whole_ratio

    N = 1
    while N <= MAX_SUBSTEPS:
        if whole_ratio(random_period, sample_period / N) is not None:
            return N
        N *= 2
    return None


def first_candidate(config: Config) -> int:
    """Sub-steps per sample of the largest candidate the plant's time scales allow and
    the random disturbance's period admits (:func:`min_substeps`)."""
    T = config.controller.sample_period
    rate = time_scales(config, None, plant_only=True)[0][0]
    bound = DT_SAFETY / rate if np.isfinite(rate) and rate > 0 else T
    from ..disturbance import random_term_varies

    N = min_substeps(config.disturbance.random_period, T)
    if N is None and not random_term_varies(config.disturbance):
        N = 1  # a constant random term: its period has no effect
    if N is None:
        raise StepError(
            f"disturbance.random_period = {config.disturbance.random_period!r} s is not a "
            f"whole multiple of controller.sample_period / N = {T!r} s / N for any power of "
            f"two N <= {MAX_SUBSTEPS}, so simulation.dt = \"auto\" has no candidate step; "
            f"choose a period that is a whole multiple of the sample period (e.g. {T!r} s)")
    while T / N > bound and N < MAX_SUBSTEPS:
        N *= 2
    return N


def memory_problem(config: Config, dt: float | None = None) -> Problem | None:
    """The memory problem of a run at the plant step ``dt``, or ``None`` if it fits.

    Parameters
    ----------
    config : Config
    dt : float, optional
        The plant step [s]; default: ``simulation.dt``, and for ``"auto"`` the step the
        chooser tries first (:func:`first_candidate`), the largest it may take. Memory grows as the step shrinks, so a run that does not fit at that
        step fits at none; the chooser itself refuses a smaller step that does not fit
        (:func:`resolve_step`).

    Returns
    -------
    Problem or None
        On ``simulation.duration``: the memory the random samples, the sensor noise
        and the log of the run would take, against :data:`MAX_RUN_BYTES`.
    """
    sim, period = config.simulation, config.disturbance.random_period
    T = config.controller.sample_period
    first = dt is None and sim.dt == "auto"
    if first:
        try:
            N = first_candidate(config)
        except StepError:
            return None  # no candidate step at all: random_period_multiple reports it
        dt = T / N
        at = f"dt = {dt!r} s (T/{N}, the automatic step's largest candidate)"
    else:
        dt = sim.dt if dt is None else dt
        at = f"dt = {dt!r} s"
    ratio = np.float64(sim.duration) / np.float64(dt)
    steps = max(1.0, float(np.round(ratio))) if ratio < 1e15 else float(ratio)
    # numpy division, as for ratio: a denormal period underflows dt to 0 without raising
    noise = 3.0 / max(1.0, float(np.float64(T) / np.float64(dt))) \
        if has_noise(config.sensor) else 0.0
    draws = float(np.float64(sim.duration) / np.float64(period))  # one per random_period
    width = log_width(config)
    need = _run_bytes(steps, draws, sim.log_every, noise, width)
    if need <= MAX_RUN_BYTES:
        return None
    # need is affine in the duration: a per-run constant (the log's two extra rows and
    # the one extra sample) plus a slope per simulated second
    base = _run_bytes(0.0, 0.0, sim.log_every, noise, width)
    slope = _run_bytes(float(1.0 / np.float64(dt)), float(1.0 / np.float64(period)),
                       sim.log_every, noise, width) - base
    longest = (MAX_RUN_BYTES - base) / slope
    return Problem(
        "simulation.duration", sim.duration,
        f"<= {longest:.4g} s at {at}, log_every = "
        f"{sim.log_every}, random_period = {period!r} s",
        f"{steps:.4g} steps would need about {need / 2 ** 30:.3g} GiB for the random samples, "
        f"the sensor noise and the log (limit {MAX_RUN_BYTES / 2 ** 30:.3g} GiB); raise log_every or "
        "disturbance.random_period, or shorten the run")


def _run_bytes(steps: float, draws: float, log_every: int, noise_per_step: float = 0.0,
               width: int = L.N_CHANNELS) -> float:
    """Memory of a run's ``draws`` random samples, sensor noise, log of ``width``
    columns (:func:`hydroknee.sim.packing.log_width`) and logged series (three copies,
    with the knee angles' column) over ``steps`` steps [bytes]."""
    steps = float(steps)
    return 8.0 * (draws + 1 + noise_per_step * steps
                  + 3 * (steps / log_every + 2) * (width + 1))


__all__ = ["resolve_step", "first_candidate", "min_substeps", "with_step", "StepError",
           "memory_problem", "MAX_SUBSTEPS", "MAX_RUN_BYTES", "CHECK_SAMPLES"]
