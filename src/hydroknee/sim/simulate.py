"""Python entry point of one closed-loop run."""

from __future__ import annotations

import numpy as np

from ..disturbance import random_samples, steps_per_draw
from ..params import Config, with_controller
from . import layout as L
from .closed_loop import init_accumulators, run_closed_loop
from ..sensors import noise_samples
from .packing import initial_state, n_samples, n_steps, pack, sampler_state
from .results import RunResult, metrics_from, series_from_log
from .step import resolve_step

#: Steps integrated per kernel call when progress is reported.
CHUNK_STEPS = 50_000


def simulate(config: Config | None = None, controller: str | None = None, *,
             seed: int | None = None, progress=None) -> RunResult:
    """Simulate one closed-loop run.

    Parameters
    ----------
    config : Config, optional
        Complete configuration; default: the ``paper`` preset.
    controller : str, optional
        Name of one of the six study controllers (``sf``, ``of``, ``sf-nodob``,
        ``of-nodob``, ``sf-noblf``, ``of-noblf``) whose switches replace those in
        ``config.controller``; default: use ``config.controller`` as it is.
    seed : int, optional
        Seed of the random disturbance term; default ``config.sim.seed``.
    progress : callable, optional
        Called as ``progress(steps_done, steps_total)`` between chunks.

    Returns
    -------
    RunResult
        The logged series (every ``config.sim.log_every`` steps and the final state),
        the metrics and, when the run left the physical range, the event.

    Examples
    --------
    >>> from hydroknee import simulate, presets
    >>> result = simulate(presets.get("calibrated"), "sf", seed=1)  # doctest: +SKIP
    >>> result.metrics["rms_z1"]  # doctest: +SKIP
    """
    config = config if config is not None else Config()
    if controller is not None:
        config = with_controller(config, controller)
    if seed is not None:
        config = config.model_copy(update={"sim": config.sim.model_copy(update={"seed": seed})})
    config, step_check = resolve_step(config)  # simulation.dt = "auto": choose it
    name = controller or "custom"
    p = pack(config)
    X = initial_state(config)
    S = sampler_state(config)
    steps = n_steps(config)
    ds = config.disturbance
    per_draw = steps_per_draw(ds, config.sim.dt)
    rand = random_samples(ds, steps, per_draw, config.sim.seed)
    noise = noise_samples(config.sensor, n_samples(config), config.sim.seed)
    log_every = config.sim.log_every
    log = np.zeros((steps // log_every + 2, L.N_CHANNELS))
    acc = np.zeros(L.N_ACC)
    init_accumulators(acc)
    chunk = steps + 1 if progress is None else CHUNK_STEPS
    step, row, status = 0, 0, L.OK
    while step <= steps:
        stop = min(step + chunk, steps + 1)
        status, step, row = run_closed_loop(X, S, p, rand, noise, step, stop, steps,
                                            per_draw, log_every, log, row, acc)
        status, step, row = int(status), int(step), int(row)
        if progress is not None:
            progress(min(step, steps), steps)
        if status != L.OK:
            break
    series = series_from_log(log[:row], config)
    metrics = metrics_from(acc, status, config, X)
    if step_check is not None:
        metrics["dt_check"] = step_check
    return RunResult(config=config, controller=name, series=series, metrics=metrics,
                     final_state=X.copy())
