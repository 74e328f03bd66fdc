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
             seed: int | None = None, progress=None, validate: bool = True,
             strict: bool = False) -> RunResult:
    """Simulate one closed-loop run, validated first.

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
    validate : bool
        Check the configuration first for the controller that runs
        (:func:`hydroknee.validation.validate`): errors raise, warnings are issued as
        :class:`~hydroknee.validation.ScenarioWarning`. ``False`` trusts it: for inner
        loops (searches, the step chooser, the runner) that validated it once, and for
        runs made on purpose where validation would refuse them.
    strict : bool
        With ``validate``, treat warnings as errors.

    Returns
    -------
    RunResult
        The logged series (every ``config.sim.log_every`` steps and the final state),
        the metrics and, when the run left the physical range, the event.

    Raises
    ------
    ScenarioError
        With ``validate``: every cross-field error, each naming its key, value, range
        and reason (nothing is simulated).
    StepError
        ``simulation.dt = "auto"`` and no plant step meets the tolerance.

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
    if validate:
        _validate(config, strict)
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


def _validate(config: Config, strict: bool) -> None:
    """Validate ``config`` for its own controller: raise its errors, warn its warnings."""
    import warnings

    from ..scenario import Scenario
    from ..validation import ScenarioWarning, validate

    for problem in validate(Scenario.from_config(config), None, strict):
        warnings.warn(str(problem), ScenarioWarning, stacklevel=3)
