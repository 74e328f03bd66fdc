"""Many runs of a user's Python law: one after another, on threads, or on processes.

::

    python benchmarks/user_law_batch.py [--write] [--smoke]

``hydroknee.sim.batch.simulate_many``'s parallel kernel cannot call Python, so a batch
of a user's law runs its runs through the Python loop (Python once per sample). This
times, in one process, the same runs (the ``physical-2026a`` preset at 1 kHz control, the
P + feed-forward law of ``examples/p_feedforward.py`` over seeds):

- one after another (``threads=1``);
- on a pool of threads in this process, as ``simulate_many`` runs them (the compiled
  plant segments release the GIL, so one run's plant integrates while another's law
  runs);
- on a pool of worker processes (``concurrent.futures.ProcessPoolExecutor``, spawned:
  each imports hydroknee and loads the compiled code once, and gets its share of runs).

The results of the three are checked equal run for run. ``--write`` replaces the
"Users' laws in a batch" section of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))  # examples/ is importable
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)

SECTION = "## Users' laws in a batch: threads against processes"
LAW = "examples.p_feedforward:PFeedForward"


def _configs(duration: float, runs: int):
    from hydroknee import presets
    from hydroknee.scenario import apply_overrides
    from hydroknee.sim.simulate import resolve_step

    base = apply_overrides(presets.get("physical-2026a"), {"simulation.duration": duration})
    base = resolve_step(base.with_controller(LAW))[0]
    return [apply_overrides(base, {"simulation.seed": s}) for s in range(runs)]


def _simulate_one(cfg):
    """A worker process's task: one run's metrics."""
    from hydroknee.sim.simulate import simulate

    return simulate(cfg).metrics


def _warm():
    """A worker process's start: load hydroknee's compiled code once."""
    _simulate_one(_configs(0.01, 1)[0])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=1.0, help="simulated time per run [s]")
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--smoke", action="store_true", help="a tiny run that checks the paths")
    args = ap.parse_args(argv)
    duration, runs, repeats = (0.02, 2, 1) if args.smoke else \
        (args.duration, args.runs, args.repeats)

    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    import numba

    from hydroknee.sim.batch import simulate_many

    configs = _configs(duration, runs)
    workers = numba.config.NUMBA_NUM_THREADS
    simulate_many(configs[:1], threads=1)  # loads the compiled code
    load = os.getloadavg()[0]
    times = {"one after another": [], "threads": [], "processes": []}
    results = {}
    context = multiprocessing.get_context("spawn")
    for _ in range(repeats):
        t0 = time.perf_counter()
        results["one after another"] = [r.metrics for r in simulate_many(configs, threads=1)]
        times["one after another"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        results["threads"] = [r.metrics for r in simulate_many(configs, threads=workers)]
        times["threads"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        with ProcessPoolExecutor(workers, mp_context=context, initializer=_warm) as pool:
            results["processes"] = list(pool.map(_simulate_one, configs))
        times["processes"].append(time.perf_counter() - t0)
    keys = ("rms_z1", "max_abs_z1", "rms_u", "steps")
    for name, metrics in results.items():
        same = [{k: m[k] for k in keys} for m in metrics] == \
            [{k: m[k] for k in keys} for m in results["one after another"]]
        assert same, f"{name} differs from one after another"
    med = {n: statistics.median(v) for n, v in times.items()}
    base = med["one after another"]
    best = min(("threads", "processes"), key=med.get)
    lines = [
        SECTION,
        "",
        f"Written by `python benchmarks/user_law_batch.py --write`: {runs} runs of "
        f"`{LAW}` on the `physical-2026a` preset, {duration:g} s each at 1 kHz control, "
        f"plant step {configs[0].simulation.dt:g} s; {workers} workers; median of "
        f"{repeats} repeats, each with a fresh process pool (its start and the compiled "
        f"code's loading in every worker included); {platform.machine()}, Python "
        f"{platform.python_version()}, 2 cores shared with other jobs (load average "
        f"{load:.1f} at the start).",
        "",
        "| how | wall time [s] | speed-up over one after another |",
        "|---|---|---|",
        *[f"| {n} | {v:.2f} | {base / v:.2f} |" for n, v in med.items()],
        "",
        f"The fastest here: {best}. The three give the same metrics run for run. "
        "`simulate_many` runs users' laws on threads: they share the process's loaded "
        "code, the user's module needs no second import, and nothing is pickled.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write and not args.smoke:
        write_section(SECTION, text)


if __name__ == "__main__":
    sys.exit(main())
