"""Python entry point of one closed-loop run."""

from __future__ import annotations

import numpy as np

from ..disturbance import random_samples, steps_per_draw
from ..params import Config, with_controller
from .. import layout as L
from .closed_loop import init_accumulators, run_closed_loop
from ..sensors import noise_samples
from .packing import initial_state, log_width, n_samples, n_steps, pack, sampler_state
from .results import RunResult, metrics_from, series_from_log
from .step import StepError, first_candidate, resolve_step

#: Steps integrated per kernel call when progress is reported.
CHUNK_STEPS = 50_000


def simulate(config: Config | None = None, controller: str | None = None, *,
             seed: int | None = None, progress=None) -> RunResult:
    """Simulate one closed-loop run of a configuration taken as valid.

    The package's :func:`hydroknee.simulate` (:func:`hydroknee.api.simulate`) validates
    the configuration first and then calls this; called directly, nothing is checked:
    for inner loops (searches, the step chooser, the runner) that validated it once,
    and for runs made on purpose where validation would refuse them.

    Parameters
    ----------
    config : Config, optional
        Complete configuration; default: the ``paper`` preset.
    controller : str, optional
        Name of a named controller (``sf``, ``of``, ..., ``pid``, ``open-loop``) whose
        switches replace those in ``config.controller``, or a user's law's import path
        ``package.module:Class`` (docs/your-controller.md); default: use
        ``config.controller`` as it is.
    seed : int, optional
        Seed of the random disturbance term; default ``config.simulation.seed``.
    progress : callable, optional
        Called as ``progress(steps_done, steps_total)`` between chunks.

    Returns
    -------
    RunResult
        The logged series (every ``config.simulation.log_every`` steps and the final state),
        the metrics and, when the run left the physical range, the event. A user's law
        adds its ``state()`` as columns ``state.<name>``; when it fails, the event is
        ``controller_error`` with the law's path and the error.

    Raises
    ------
    StepError
        ``simulation.dt = "auto"`` and no plant step meets the tolerance.

    Examples
    --------
    >>> from hydroknee import presets
    >>> from hydroknee.sim.simulate import simulate
    >>> result = simulate(presets.get("calibrated"), "sf", seed=1)  # doctest: +SKIP
    >>> result.metrics["rms_z1"]  # doctest: +SKIP
    """
    config = run_config(config, controller, seed)
    try:
        config, step_check = resolve_step(config)  # simulation.dt = "auto": choose it
    except StepError:
        failed = _user_law_failure(config, controller)
        if failed is None:
            raise
        return failed
    name = controller or "custom"
    p, X, S, rand, noise, steps, per_draw, log_every, log, acc = _run_arrays(config)
    if config.controller.kind == "python":  # a user's law: Python once per sample
        return _run_user_law(config, controller, step_check, p, X, S, rand, noise, steps,
                             per_draw, log_every, log, acc, progress)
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


def _run_user_law(config, controller, step_check, p, X, S, rand, noise, steps, per_draw,
                  log_every, log, acc, progress) -> RunResult:
    """:func:`simulate` for a user's Python law (:mod:`hydroknee.sim.python_loop`): the
    same kernel, arrays, metrics and log, with the law's ``state()`` as extra columns
    ``state.<name>`` and a failure's message in ``metrics["event"]["error"]``."""
    from .python_loop import run_python_law, state_columns

    status, row, error, states = run_python_law(config, p, X, S, rand, noise, steps,
                                                per_draw, log_every, log, acc, progress)
    series = series_from_log(log[:row], config)
    series.update(state_columns(states, series["t"], int(p[L.SAMPLE_N]),
                                config.simulation.dt))
    metrics = metrics_from(acc, status, config, X)
    if error is not None and metrics["event"] is not None:
        metrics["event"]["controller"] = config.controller.python.path
        metrics["event"]["error"] = error
    if step_check is not None:
        metrics["dt_check"] = step_check
    return RunResult(config=config, controller=controller or config.controller.python.path,
                     series=series, metrics=metrics, final_state=X.copy())


def _user_law_failure(config: Config, controller: str | None) -> RunResult | None:
    """Where the automatic step found no step for a user's law: its run at the first
    candidate step if the law failed there (the event ``controller_error``), else
    ``None``."""
    if config.controller.kind != "python" or not config.controller.sample_period > 0.0:
        return None
    from .step import with_step

    run = simulate(with_step(config, config.controller.sample_period
                             / first_candidate(config)), controller)
    event = run.metrics["event"] or {}
    return run if event.get("type") == L.EVENTS[L.CONTROLLER_ERROR] else None


def run_config(config: Config | None = None, controller: str | None = None,
               seed: int | None = None) -> Config:
    """The configuration :func:`simulate` runs: ``config`` (default: the ``paper``
    preset) with the named controller's switches and the seed, where given."""
    config = config if config is not None else Config()
    if controller is not None:
        config = with_controller(config, controller)
    if seed is not None:
        config = config.model_copy(update={"simulation": config.simulation.model_copy(update={"seed": seed})})
    return config


def _run_arrays(config: Config):
    """The kernel's inputs for a run of ``config`` (its step a number): ``(p, X, S, rand,
    noise, steps, per_draw, log_every, log, acc)``, the accumulators initialised."""
    p = pack(config)
    X = initial_state(config)
    S = sampler_state(config)
    steps = n_steps(config)
    ds = config.disturbance
    per_draw = steps_per_draw(ds, config.simulation.dt)
    rand = random_samples(ds, steps, per_draw, config.simulation.seed)
    noise = noise_samples(config.sensor, n_samples(config), config.simulation.seed)
    log_every = config.simulation.log_every
    log = np.zeros((steps // log_every + 2, log_width(config)))
    acc = np.zeros(L.N_ACC)
    init_accumulators(acc)
    return p, X, S, rand, noise, steps, per_draw, log_every, log, acc


def seconds_per_step(config: Config, controller: str | None = None, *,
                     min_steps: int = 20_000) -> float | None:
    """The compiled kernel's time per integration step on this configuration, measured
    here on one thread [s].

    The run of ``config`` (its automatic step chosen first) is timed from its initial
    state, the kernel alone (its inputs prepared beforehand, after a first call that
    loads the compiled code), and repeated until at least ``min_steps`` steps were
    taken: a run that stops early at an event is timed over the steps it took, so the
    cost is per step actually integrated. ``None`` when the run takes no step at all
    (an event at t = 0): there is nothing to time.
    """
    import time

    config = config if controller is None else with_controller(config, controller)
    config = resolve_step(config)[0]
    p, X0, S0, rand, noise, steps, per_draw, log_every, log, acc = _run_arrays(config)
    run_closed_loop(X0.copy(), S0.copy(), p, rand, noise, 0, min(steps, 10) + 1, steps,
                    per_draw, log_every, log, 0, acc)  # load the compiled code
    taken, elapsed = 0, 0.0
    while taken < min_steps:
        X, S = X0.copy(), S0.copy()
        init_accumulators(acc)
        t0 = time.perf_counter()
        run_closed_loop(X, S, p, rand, noise, 0, steps + 1, steps, per_draw, log_every, log,
                        0, acc)
        elapsed += time.perf_counter() - t0
        n = int(acc[L.A_N])  # the steps integrated (each accumulated at its start)
        if n == 0:
            return None
        taken += n
    return elapsed / taken
