"""Python entry point of one closed-loop run, and the automatic plant step's search
(:func:`resolve_step`, which checks each candidate step by running it; the rules are
:mod:`hydroknee.sim.step`'s)."""

from __future__ import annotations

import numpy as np

from ..disturbance import random_samples, steps_per_draw
from ..params import Config, with_controller
from .. import layout as L
from .closed_loop import init_accumulators, run_closed_loop
from ..sensors import noise_samples
from .packing import initial_state, log_width, n_samples, n_steps, pack, sampler_state
from .results import RunResult, metrics_from, series_from_log
from .step import (CHECK_SAMPLES, MAX_SUBSTEPS, StepError, first_candidate,
                   memory_problem, with_step)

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


def resolve_step(config: Config) -> tuple[Config, dict | None]:
    """``config`` with its plant step chosen, and the check that chose it.

    Returns
    -------
    (Config, dict or None)
        The configuration with a number for ``simulation.dt`` and, for ``"auto"``, the
        check: ``{"dt", "substeps", "tolerance", "error_estimate", "checked_samples",
        "tried"}``; ``None`` when ``dt`` was a number.

    Raises
    ------
    StepError
        When no candidate down to ``T / MAX_SUBSTEPS`` meets the tolerance, or the first
        that would meet it is reached only through one whose run does not fit in memory,
        or the configuration is not sampled-data control.
    """
    if config.simulation.dt != "auto":
        return config, None
    T = config.controller.sample_period
    if not T > 0.0:
        raise StepError('simulation.dt = "auto" needs controller.sample_period > 0')
    tol = config.simulation.tolerance
    samples = max(1, min(CHECK_SAMPLES, int(round(config.simulation.duration / T))))
    horizon = samples * T
    N = first_candidate(config)
    tried = []
    while N <= MAX_SUBSTEPS:
        too_large = memory_problem(config, T / N)
        if too_large is not None:  # smaller steps need more: none of them fits either
            estimates = ", ".join(f"{t['error_estimate']:.3g}" for t in tried)
            before = (f" (the larger steps tried estimate {estimates} m against "
                      f"simulation.tolerance = {tol!r} m)" if tried else "")
            raise StepError(f"the plant step T/{N} = {T / N:.3g} s would not fit in memory"
                            f"{before}: {too_large}")
        coarse = _sample_positions(simulate, config, T / N, N, horizon)
        fine = _sample_positions(simulate, config, T / (2 * N), 2 * N, horizon)
        if coarse is not None and fine is not None and coarse.shape == fine.shape:
            err = 2.0 * float(np.max(np.abs(coarse - fine)))
        else:
            err = float("inf")  # an event in the check: this step is not trusted
        tried.append({"dt": T / N, "error_estimate": err})
        if err <= tol:
            report = {"dt": T / N, "substeps": N, "tolerance": tol, "error_estimate": err,
                      "checked_samples": samples, "tried": tried}
            return with_step(config, T / N), report
        N *= 2
    raise StepError(f"no plant step T/N (N up to {MAX_SUBSTEPS}) meets simulation.tolerance"
                    f" = {tol!r} m over the first {samples} samples; the smallest tried, "
                    f"{tried[-1]['dt']:.3g} s, estimates {tried[-1]['error_estimate']:.3g} m")


def _sample_positions(simulate, config: Config, dt: float, per_sample: int, horizon: float):
    check = config.model_copy(update={"simulation": config.simulation.model_copy(update={
        "dt": dt, "duration": horizon, "log_every": per_sample})})
    run = simulate(check)  # not validated: the configuration's own check is the caller's
    if run.stopped_early:
        return None
    return run.series["x1"]
