"""Many independent runs in parallel on the machine's cores, compiled once.

Every run of a batch is the same kernel :func:`~hydroknee.sim.closed_loop.run_closed_loop`
on its own parameter vector, state and random samples, so a batch run equals the
corresponding single run of :func:`~hydroknee.sim.simulate.simulate` bit for bit.
Runs are processed in chunks so that memory stays bounded (the random samples of a
chunk only) and progress can be reported.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numba
import numpy as np
from numba import prange

from .._jit import kernel
from ..disturbance import n_random_samples, random_samples, steps_per_draw
from ..params import Config
from ..scenario import with_controller_overrides
from .. import layout as L
from .closed_loop import init_accumulators, run_closed_loop
from ..sensors import has_noise, noise_samples
from .packing import (initial_state, log_width, n_samples, n_steps, pack, sampler_state,
                      stack_params)
from .results import (CSV_COLUMNS, RunResult, run_columns, metrics_before_start, metrics_from,
                      series_from_log)
from .simulate import resolve_step
from .step import StepError


@kernel(parallel=True)
def _run_many(X, n_x, S, n_s, P, rand, n_rand, noise, n_noise, steps, per_draw, log_every, logs,
              acc, status, rows):
    """Run ``X.shape[0]`` closed loops in parallel (one ``prange`` iteration each)."""
    for r in prange(X.shape[0]):
        init_accumulators(acc[r])
        st, _, row = run_closed_loop(X[r, :n_x[r]], S[r, :n_s[r]], P[r], rand[r, :n_rand[r]],
                                     noise[r, :n_noise[r]], 0, steps[r] + 1, steps[r],
                                     per_draw[r], log_every[r], logs[r], 0, acc[r])
        status[r] = st
        rows[r] = row


@dataclass(frozen=True)
class BatchRun:
    """One run of a batch.

    Attributes
    ----------
    index : int
        Position in the batch.
    seed : int
        Seed of the random disturbance.
    overrides : dict
        Dotted-key overrides applied to the base configuration.
    metrics : dict
        Metrics as for a single run (:func:`~hydroknee.sim.results.metrics_from`).
    series : dict or None
        Logged time series, only when the batch keeps them.
    """

    index: int
    seed: int
    overrides: dict
    metrics: dict
    series: dict | None = field(default=None, repr=False)


def jobs(seeds: Iterable[int] = (0,), variations: Sequence[dict] | None = None):
    """The batch's jobs: every variation (dotted-key overrides) with every seed."""
    variations = list(variations) if variations else [{}]
    return [(dict(v), int(s)) for v, s in itertools.product(variations, list(seeds))]


def simulate_many(configs: Sequence[Config], names: Sequence[str] | None = None, *,
                  keep_series: bool = True, threads: int | None = None,
                  chunk: int | None = None,
                  progress: Callable[[int, int], None] | None = None) -> list[RunResult]:
    """Simulate independent configurations in parallel, one kernel call per chunk.

    The configurations are trusted, not validated (a sweep and ``runner.batch``
    validate every point first; the ladder and the sample-rate figure run some on
    purpose where validation refuses them): :func:`hydroknee.validation.validate` checks
    one.

    Parameters
    ----------
    configs : sequence of Config
        Complete configurations (controller switches included).
    names : sequence of str, optional
        Controller labels of the results; default ``"custom"``.
    keep_series : bool
        Keep each run's decimated time series; otherwise ``series`` is ``None``.
    threads : int, optional
        Worker threads; default all of numba's (the machine's cores).
    chunk : int, optional
        Runs per parallel call; default as many as fit :data:`CHUNK_BYTES` of random
        samples and logs (at least ``threads``, at most ``16 * threads``).
    progress : callable, optional
        ``progress(runs_done, runs_total)`` after each chunk.

    Returns
    -------
    list of RunResult
        In the order of ``configs``; each equal to :func:`~hydroknee.sim.simulate.simulate`
        of the same configuration, except that a configuration with ``simulation.dt =
        "auto"`` for which no plant step meets the tolerance (where ``simulate`` raises
        :class:`~hydroknee.sim.step.StepError`) is recorded, not raised: a run stopped
        at t = 0 by the event ``no_plant_step`` (:func:`no_step_result`), so one such
        point of a sweep does not stop the others.
    """
    names = list(names) if names is not None else ["custom"] * len(configs)
    users = [i for i, c in enumerate(configs) if c.controller.kind == "python"]
    if users:  # a user's Python law cannot enter the parallel kernel: run it here
        return _with_user_laws(configs, names, users, keep_series, threads, chunk, progress)
    # simulation.dt = "auto": choose it; a run for which no step meets the tolerance is
    # recorded as stopped at t = 0 by the event "no_plant_step" (and not simulated)
    resolved, refused = [], {}
    for i, c in enumerate(configs):
        try:
            resolved.append(resolve_step(c))
        except StepError as exc:
            refused[i] = no_step_result(c, names[i], str(exc), keep_series)
    todo = [i for i in range(len(configs)) if i not in refused]
    names_all, names = names, [names[i] for i in todo]
    configs = [c for c, _ in resolved]
    checks = [check for _, check in resolved]
    n_threads = _workers(threads)
    previous = numba.get_num_threads()
    numba.set_num_threads(n_threads)
    previous_chunk = numba.get_parallel_chunksize()
    numba.set_parallel_chunksize(1)  # hand out runs one by one: they differ in length
    size = chunk or _chunk_size(configs, n_threads, keep_series)
    out: list[RunResult] = []
    try:
        for start in range(0, len(configs), size):
            out += _run_chunk(list(configs[start:start + size]), names[start:start + size],
                              keep_series)
            if progress is not None:
                progress(len(out), len(configs))
    finally:
        numba.set_num_threads(previous)
        numba.set_parallel_chunksize(previous_chunk)
    for result, check in zip(out, checks):
        if check is not None:
            result.metrics["dt_check"] = check
    if refused:
        done = iter(out)
        out = [refused[i] if i in refused else next(done) for i in range(len(names_all))]
    return out


def _workers(threads: int | None) -> int:
    """Worker threads for ``threads`` (``None``: all of numba's), between 1 and numba's."""
    n_max = numba.config.NUMBA_NUM_THREADS
    return n_max if threads is None else max(1, min(int(threads), n_max))


def no_step_result(config: Config, name: str, message: str, keep_series: bool) -> RunResult:
    """The record of a run whose automatic plant step could not be chosen: the metrics of
    a run stopped at t = 0 by the event ``no_plant_step`` (no step taken; ``dt`` is
    ``None``), with the check's message as ``event["message"]``."""
    metrics, X = metrics_before_start(config, L.NO_STEP)
    metrics.update(dt=None, simulated_time=0.0)
    metrics["event"].update(time=0.0, message=message)
    series = {k: np.empty(0) for k in run_columns(config)} if keep_series else None
    return RunResult(config=config, controller=name, series=series, metrics=metrics,
                     final_state=X)


#: Memory a chunk's random samples and logs may take [bytes].
CHUNK_BYTES = 64 * 2**20


def _chunk_size(configs: Sequence[Config], threads: int, keep_series: bool) -> int:
    """Runs per parallel call: as many as fit :data:`CHUNK_BYTES`, within
    ``[threads, 16 * threads]``."""
    if not configs:
        return 1
    per_run = 0
    for c in configs:
        steps = n_steps(c)
        rows = steps // c.simulation.log_every + 2 if keep_series else 0
        noise = 3 * n_samples(c) if has_noise(c.sensor) else 3
        draws = n_random_samples(steps, steps_per_draw(c.disturbance, c.simulation.dt))
        per_run = max(per_run, 8 * (draws + noise
                                    + rows * log_width(c)))
    return int(min(16 * threads, max(threads, CHUNK_BYTES // max(per_run, 1))))


def run_batch(base: Config, controller: str | None = None, *, seeds: Iterable[int] = (0,),
              variations: Sequence[dict] | None = None, keep_series: bool = False,
              threads: int | None = None, chunk: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[BatchRun]:
    """Simulate every (variation, seed) pair of a batch in parallel.

    Parameters
    ----------
    base : Config
        Base configuration.
    controller : str, optional
        Study controller whose switches apply (see :data:`hydroknee.params.CONTROLLERS`).
    seeds : iterable of int
        Seeds of the random disturbance.
    variations : sequence of dict, optional
        Dotted-key overrides (e.g. ``{"plant.valve_gain": 1e-6}``); each is run with
        every seed. Default: the base configuration only.
    keep_series : bool
        Keep each run's decimated time series (memory grows with the batch).
    threads, chunk, progress
        As for :func:`simulate_many`.

    Returns
    -------
    list of BatchRun
        In job order: variations outer, seeds inner.
    """
    all_jobs = jobs(seeds, variations)
    configs = []
    for overrides, seed in all_jobs:
        # the controller first, so that a variation may set its law's table
        configs.append(with_controller_overrides(base, controller,
                                                 {**overrides, "simulation.seed": seed}))
    results = simulate_many(configs, [controller or "custom"] * len(configs),
                            keep_series=keep_series, threads=threads, chunk=chunk,
                            progress=progress)
    return [BatchRun(index=i, seed=seed, overrides=overrides, metrics=r.metrics, series=r.series)
            for i, ((overrides, seed), r) in enumerate(zip(all_jobs, results))]


def _with_user_laws(configs, names, users, keep_series, threads, chunk, progress):
    """:func:`simulate_many` where the runs ``users`` have a user's Python law: the
    others in the parallel kernel, then the users' runs on a pool of ``threads`` threads
    in this process (:func:`hydroknee.sim.simulate.simulate`, Python once per sample):
    the compiled plant segments release the GIL, so one run's plant integrates while
    another's law runs (``benchmarks/user_law_batch.py`` measured this against worker
    processes and one run after another); results in the order of ``configs``."""
    import dataclasses
    from concurrent.futures import ThreadPoolExecutor, as_completed

    from .simulate import simulate

    user_set = set(users)
    others = [i for i in range(len(configs)) if i not in user_set]
    total = len(configs)
    out: dict[int, RunResult] = {}
    if others:
        done = simulate_many([configs[i] for i in others], [names[i] for i in others],
                             keep_series=keep_series, threads=threads, chunk=chunk,
                             progress=None if progress is None
                             else (lambda d, n: progress(d, total)))
        out.update(zip(others, done))
    def one(i: int) -> RunResult:
        try:
            run = simulate(configs[i])
        except StepError as exc:
            run = no_step_result(configs[i], names[i], str(exc), keep_series)
        return dataclasses.replace(run, controller=names[i],
                                   series=run.series if keep_series else None)

    workers = _workers(threads)
    with ThreadPoolExecutor(max_workers=min(workers, len(users))) as pool:
        futures = {pool.submit(one, i): i for i in users}
        for j, future in enumerate(as_completed(futures)):
            out[futures[future]] = future.result()
            if progress is not None:
                progress(len(others) + j + 1, total)
    return [out[i] for i in range(total)]


def _run_chunk(configs: list[Config], names: list[str], keep_series: bool) -> list[RunResult]:
    R = len(configs)
    states = [initial_state(c) for c in configs]
    steps = np.array([n_steps(c) for c in configs], dtype=np.int64)
    X = np.zeros((R, max(s.size for s in states)))
    n_x = np.array([s.size for s in states], dtype=np.int64)
    for r, s in enumerate(states):
        X[r, :s.size] = s
    per_draw = np.array([steps_per_draw(c.disturbance, c.simulation.dt) for c in configs],
                        dtype=np.int64)
    n_rand = np.array([n_random_samples(int(s), int(k)) for s, k in zip(steps, per_draw)],
                      dtype=np.int64)
    rand = np.zeros((R, int(n_rand.max())))
    for r, (c, s) in enumerate(zip(configs, steps)):
        rand[r, :n_rand[r]] = random_samples(c.disturbance, int(s), int(per_draw[r]), c.simulation.seed)
    samplers = [sampler_state(c) for c in configs]
    S = np.zeros((R, max(s.size for s in samplers)))
    n_s = np.array([s.size for s in samplers], dtype=np.int64)
    for r, s in enumerate(samplers):
        S[r, :s.size] = s
    noises = [noise_samples(c.sensor, n_samples(c), c.simulation.seed) for c in configs]
    noise = np.zeros((R, max(z.shape[0] for z in noises), 3))
    n_noise = np.array([z.shape[0] for z in noises], dtype=np.int64)
    for r, z in enumerate(noises):
        noise[r, :z.shape[0]] = z
    P = stack_params([pack(c) for c in configs])
    log_every = np.array([c.simulation.log_every for c in configs], dtype=np.int64)
    n_rows = int(max(steps // log_every + 2)) if keep_series else 0
    logs = np.zeros((R, n_rows, max(log_width(c) for c in configs)))
    acc = np.zeros((R, L.N_ACC))
    status = np.zeros(R, dtype=np.int64)
    rows = np.zeros(R, dtype=np.int64)
    _run_many(X, n_x, S, n_s, P, rand, n_rand, noise, n_noise, steps, per_draw, log_every, logs,
              acc, status, rows)
    result = []
    for r, cfg in enumerate(configs):
        x_final = X[r, :n_x[r]].copy()
        metrics = metrics_from(acc[r], int(status[r]), cfg, x_final)
        series = series_from_log(logs[r, :rows[r]], cfg) if keep_series else None
        result.append(RunResult(config=cfg, controller=names[r], series=series,
                                metrics=metrics, final_state=x_final))
    return result
