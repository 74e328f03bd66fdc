"""Running a sweep: the one task function and the schedulers that call it.

:func:`run_chunk` is the unit of work: it builds the configurations of one chunk of
runs, simulates them with :func:`hydroknee.sim.batch.simulate_many` (the compiled
parallel batch, bit-identical to single runs) and returns the chunk's arrays. Every
scheduler calls it, and only it:

- ``local`` (the default): in this process, chunk after chunk, each on all the threads
  asked for (``workers``, default all cores);
- ``processes``: a :class:`distributed.LocalCluster` of ``workers`` processes (default:
  the cores) with one thread each, started and stopped by :func:`run`;
- an address (``tcp://host:8786``): the Dask scheduler already running there. Its
  workers need hydroknee installed, nothing else: the chunk's arrays come back to this
  process, which alone writes the store.

The process that calls :func:`run` writes each chunk into its region of the store as it
arrives, and marks it complete (:class:`~hydroknee.sweep.store.SweepStore`). A sweep
interrupted at any moment continues with :func:`run` on the same store: the chunks
recorded complete are skipped.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .plan import SweepPlan
from .store import SweepStore, metric_schema, metric_values, prepare, series_channels, trace_times

#: The schedulers named by a word; anything else is the address of a Dask scheduler.
SCHEDULERS = ("local", "processes")

# numba's work-queue threading layer runs one parallel region at a time in a process:
# tasks of a Dask worker with several threads take turns on the compiled batch.
_KERNEL_LOCK = threading.Lock()


@dataclass
class ChunkResult:
    """What one task returns.

    Attributes
    ----------
    chunk : int
    arrays : dict
        Variable name -> array of the chunk's region.
    seconds : float
        Wall time of the task [s].
    pid : int
        Process that ran it.
    """

    chunk: int
    arrays: dict[str, np.ndarray]
    seconds: float = 0.0
    pid: int = field(default_factory=os.getpid)


def run_chunk(plan: SweepPlan, chunk: int, threads: int | None = None) -> ChunkResult:
    """Simulate the runs of one chunk and return its arrays (the one task function).

    Parameters
    ----------
    plan : SweepPlan
    chunk : int
        Chunk number (:meth:`SweepPlan.region`).
    threads : int, optional
        Threads of the compiled batch; default all of numba's.

    Returns
    -------
    ChunkResult
    """
    from ..sim.batch import simulate_many

    start = time.perf_counter()
    configs, names = plan.chunk_configs(chunk)
    with _KERNEL_LOCK:
        results = simulate_many(configs, names, keep_series=plan.spec.traces, threads=threads)
    region = plan.region(chunk)
    shape = tuple(s.stop - s.start for s in region)
    schema = metric_schema(configs[0])
    arrays = {v.name: np.empty(len(results), dtype=v.dtype) for v in schema}
    for i, r in enumerate(results):
        for name, value in metric_values(schema, r.metrics).items():
            arrays[name][i] = value
    arrays = {k: a.reshape(shape) for k, a in arrays.items()}
    if plan.spec.traces:
        rows = trace_times(configs[0]).size
        for ch in series_channels():
            out = np.full((len(results), rows), math.nan)
            for i, r in enumerate(results):
                s = np.asarray(r.series[ch], dtype=float)[:rows]
                out[i, :s.size] = s
            arrays[f"series.{ch}"] = out.reshape(shape + (rows,))
    return ChunkResult(chunk, arrays, time.perf_counter() - start)


def _dask_task(plan: SweepPlan, chunk: int) -> ChunkResult:
    """:func:`run_chunk` in a Dask worker, on the worker's threads."""
    try:
        from distributed import get_worker

        threads = get_worker().state.nthreads
    except (ImportError, ValueError, AttributeError):
        threads = 1
    return run_chunk(plan, chunk, threads=threads)


@dataclass
class SweepRun:
    """What :func:`run` did.

    Attributes
    ----------
    store : SweepStore
    resumed : bool
        The store existed and was continued.
    chunks_before : int
        Chunks already complete when it started.
    chunks_run : int
        Chunks simulated by this call.
    runs_run : int
    seconds : float
        Wall time of the simulation part [s].
    tasks : list of (chunk, seconds, pid)
        Each task, in the order of completion.
    """

    store: SweepStore
    resumed: bool
    chunks_before: int
    chunks_run: int = 0
    runs_run: int = 0
    seconds: float = 0.0
    tasks: list = field(default_factory=list)


def run(plan: SweepPlan, out: str | os.PathLike, *, scheduler: str = "local",
        workers: int | None = None, force: bool = False,
        progress: Callable[[int, int], None] | None = None,
        max_chunks: int | None = None) -> SweepRun:
    """Run a sweep into its store, continuing a store of the same sweep.

    Parameters
    ----------
    plan : SweepPlan
        A checked plan (:func:`hydroknee.sweep.plan.load`).
    out : path
        The Zarr store (``DIR.zarr``).
    scheduler : str
        ``local``, ``processes`` or the address of a Dask scheduler.
    workers : int, optional
        ``local``: threads; ``processes``: worker processes (default: the cores);
        ignored for an address.
    force : bool
        Replace a store of another sweep (or anything else at ``out``).
    progress : callable, optional
        ``progress(runs_done, runs_total)``: runs of this call, after each chunk.
    max_chunks : int, optional
        Stop after this many chunks (the rest stays for a later call).

    Returns
    -------
    SweepRun

    Raises
    ------
    OutputExistsError
        ``out`` holds another sweep, or something else, and not ``force``.
    """
    store, resumed = prepare(out, plan, force)
    done = store.completed()
    pending = [int(c) for c in np.flatnonzero(~done)]
    if max_chunks is not None:
        pending = pending[:max_chunks]
    result = SweepRun(store, resumed, int(done.sum()))
    total = sum(plan.chunk_runs(c) for c in pending)
    start = time.perf_counter()

    def finished(res: ChunkResult) -> None:
        store.write(res.chunk, res.arrays)
        result.chunks_run += 1
        result.runs_run += plan.chunk_runs(res.chunk)
        result.tasks.append((res.chunk, res.seconds, res.pid))
        if progress is not None:
            progress(result.runs_run, total)

    if progress is not None:
        progress(0, total)
    if pending:
        if scheduler == "local":
            for c in pending:
                finished(run_chunk(plan, c, threads=workers))
        else:
            _run_dask(plan, pending, scheduler, workers, finished)
    result.seconds = time.perf_counter() - start
    return result


def _run_dask(plan: SweepPlan, pending: list[int], scheduler: str, workers: int | None,
              finished: Callable[[ChunkResult], None]) -> None:
    """Submit the pending chunks to a Dask cluster, a bounded number at a time, and
    hand each result to ``finished`` as it completes."""
    import logging

    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler == "processes":
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address="127.0.0.1:0",
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout="30s")
    try:
        nthreads = sum(client.nthreads().values()) or 1
        window = max(2, 2 * nthreads)
        tag = plan.spec.sha256()[:12]
        shared = client.scatter(plan, broadcast=True)
        queue = list(pending)
        futures = as_completed()
        for _ in range(min(window, len(queue))):
            c = queue.pop(0)
            futures.add(client.submit(_dask_task, shared, c, key=f"hydroknee-{tag}-{c}",
                                      pure=False))
        for future in futures:
            res = future.result()
            finished(res)
            future.release()
            if queue:
                c = queue.pop(0)
                futures.add(client.submit(_dask_task, shared, c, key=f"hydroknee-{tag}-{c}",
                                          pure=False))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def estimate(plan: SweepPlan, threads: int | None = None, calibrate: bool = True) -> dict:
    """Compute time and output size of a sweep on this machine.

    The time of a run is modelled as ``a + b * steps`` per controller, both measured
    here on the controller's base configuration: ``b`` (one step) by timing the compiled
    kernel alone on one thread over at least 20 000 steps actually integrated
    (:func:`hydroknee.sim.simulate.seconds_per_step`; a base run that stops early at an
    event is repeated and timed over the steps it took, so a run that stops makes no
    step look free), ``a`` (setting up a run: its configuration, random samples,
    packing) from a batch of ``2 * threads`` runs of ``min(duration, 0.02)`` s, less
    ``b`` times the steps they took. The sum over the sweep's runs, at their full
    horizons, divided by the threads, is an upper bound when runs stop early at events.
    Under ``simulation.dt = "auto"`` the steps are counted at the plant step each grid
    point's base configuration chooses (the draws may choose others).
    When a controller's base run takes no step (an event at t = 0) there is nothing to
    time: ``seconds`` is ``None`` and ``no_estimate`` says why. The size is that of the
    uncompressed arrays.

    Returns
    -------
    dict
        ``runs``, ``chunks``, ``steps``, ``threads``, ``seconds`` (``None`` without
        ``calibrate``, or without a measurement), ``seconds_per_step`` and
        ``seconds_per_run`` (``a``) per controller, ``bytes``, and ``no_estimate`` (a
        reason, or ``None``).
    """
    import itertools

    import numba

    from ..scenario import apply_overrides
    from ..sim.batch import simulate_many
    from ..sim.packing import n_steps
    from ..sim.simulate import resolve_step, seconds_per_step
    from ..sim.step import StepError

    def steps_of(cfg) -> int:
        """The steps of a run of ``cfg``, its automatic plant step chosen first (0 when
        none meets the tolerance: the sweep records such a run at t = 0)."""
        try:
            return n_steps(resolve_step(cfg)[0])
        except StepError:
            return 0

    spec = plan.spec
    threads = threads or numba.config.NUMBA_NUM_THREADS
    per_point = len(spec.seeds) * (spec.random.samples if spec.random else 1)
    work = {}
    for c in spec.controllers:
        base = plan.base_config(c)
        steps = runs = 0
        for combo in itertools.product(*spec.grid.values()):
            overrides = dict(zip(spec.grid, combo))
            cfg = apply_overrides(base, overrides) if overrides else base
            steps += steps_of(cfg) * per_point
            runs += per_point
        work[c] = (runs, steps)
    schema = metric_schema(plan.base_config(spec.controllers[0]))
    per_run = sum(np.dtype(v.dtype).itemsize for v in schema)
    if spec.traces:
        per_run += 8 * len(series_channels()) * trace_times(plan.base_config(
            spec.controllers[0])).size
    out = {"runs": plan.n_runs, "chunks": plan.n_chunks,
           "steps": int(sum(s for _, s in work.values())), "threads": threads,
           "bytes": int(per_run * plan.n_runs), "seconds": None, "seconds_per_step": {},
           "seconds_per_run": {}, "no_estimate": None}
    if not calibrate:
        return out

    def per_run_time(cfg, c) -> tuple[float, float]:
        """Wall time per run and thread of a batch, and the steps a run took."""
        configs = [cfg] * (2 * threads)
        t0 = time.perf_counter()
        done = simulate_many(configs, [c] * len(configs), keep_series=False, threads=threads)
        wall = (time.perf_counter() - t0) * threads / len(configs)
        return wall, sum(r.metrics["steps"] for r in done) / len(done)

    seconds = 0.0
    for c, (runs, steps) in work.items():
        base = plan.base_config(c)
        b = seconds_per_step(apply_overrides(
            base, {"simulation.duration": min(base.simulation.duration, 0.1)}))
        if b is None:
            out["no_estimate"] = (f"the base run of {c} stops at t = 0, so no step can be "
                                  "timed")
            out["seconds_per_step"], out["seconds_per_run"] = {}, {}
            return out
        short = apply_overrides(base, {"simulation.duration": min(base.simulation.duration, 0.02)})
        per_run_time(short, c)  # load the batch kernel, start the threads
        t_short, taken = per_run_time(short, c)
        a = max(0.0, t_short - b * taken)
        out["seconds_per_step"][c], out["seconds_per_run"][c] = b, a
        seconds += (runs * a + steps * b) / threads
    out["seconds"] = seconds
    return out


__all__ = ["run", "run_chunk", "ChunkResult", "SweepRun", "estimate", "SCHEDULERS"]
