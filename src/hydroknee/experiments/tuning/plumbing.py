"""What every search shares, the presets' own and the fair tuning alike: the search
horizon, the cost of an infeasible point, the validation gate, and the helpers that run
evaluations in worker processes and log their progress.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

#: Default horizon of a search's runs [s].
SEARCH_DURATION = 3.0
#: Horizon on which the best points are re-checked [s].
VERIFY_DURATION = 10.0

#: Cost of an infeasible point lies in ``(INFEASIBLE, 2 INFEASIBLE]``, above every
#: feasible cost (at most ``4 kb`` = 0.2 m) [m].
INFEASIBLE = 1.0


def _settled_rms(metrics: dict) -> float:
    """Settled RMS error [m]; the whole-run RMS when the horizon ends before settling."""
    value = metrics["rms_z1_settled"]
    return float(metrics["rms_z1"] if value is None else value)


def _refused(config, controllers, warnings: bool = False) -> str | None:
    """The first error (with ``warnings``, error or warning) validation finds in
    ``config`` for ``controllers`` (severity, key and reason), or ``None``."""
    from ...validation import check

    problems = [p for p in check(config, controllers)
                if warnings or p.severity == "error"]
    if not problems:
        return None
    p = problems[0]
    return f"{p.severity} {p.key}: {p.reason}"[:200]



class _Logger:
    """Append time-stamped progress lines to a file (no-op without a path)."""

    def __init__(self, path: str | os.PathLike | None, name: str):
        self.path = None if path is None else Path(path)
        self.name = name
        self.t0 = time.perf_counter()
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)

    def __call__(self, message: str) -> None:
        if self.path is None:
            return
        with open(self.path, "a") as fh:
            fh.write(f"[{self.name} {time.perf_counter() - self.t0:7.1f} s] {message}\n")


def _pool(processes: int):
    """A pool of ``processes`` workers (``None`` for 1).

    Workers are spawned, not forked: the study's batch kernel starts numba's
    OpenMP threads, after which forking the process is unsafe. A script that calls
    the searches with ``processes > 1`` therefore needs the usual
    ``if __name__ == "__main__":`` guard.
    """
    return None if processes <= 1 else multiprocessing.get_context("spawn").Pool(processes)


class RecordingMap:
    """Map-like ``workers`` for differential evolution that records every evaluation.

    It evaluates the population through the objective's ``details`` (the same cost
    that DE's own wrapper would compute) so that each point is stored with its own
    numbers, numbers each row (``evaluation``), logs ``describe(row)`` after
    ``N/budget``, and hands DE the costs.
    """

    def __init__(self, objective, processes: int, log: _Logger, budget: int,
                 describe: Callable[[dict], str]):
        self.objective = objective
        self.pool = _pool(processes)
        self.rows: list[dict] = []
        self.log = log
        self.budget = budget
        self.describe = describe
        #: ``progress(evaluations_done, budget)`` after each evaluation, or ``None``.
        self.progress: Callable[[int, int], None] | None = None

    def __call__(self, func: Callable, population: Iterable) -> list[float]:
        xs = [np.asarray(x, dtype=float) for x in population]
        mapper = map if self.pool is None else self.pool.map
        rows = list(mapper(self.objective.details, xs))
        for row in rows:
            row["evaluation"] = len(self.rows) + 1
            self.rows.append(row)
            self.log(f"{row['evaluation']}/{self.budget} {self.describe(row)}")
            if self.progress is not None:
                self.progress(min(row["evaluation"], self.budget), self.budget)
        return [row["cost"] for row in rows]

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
            self.pool.join()


def _imap(func: Callable, items: Sequence, processes: int, ordered: bool = True) -> Iterable:
    """``func`` over ``items`` in a pool of ``processes`` or in this process.

    With ``ordered=False`` results come in completion order (for progress lines).
    """
    if processes <= 1 or len(items) <= 1:
        yield from map(func, items)
        return
    with _pool(min(processes, len(items))) as pool:
        yield from (pool.imap if ordered else pool.imap_unordered)(func, items)


def _round(value: float | None, digits: int = 4) -> float | None:
    if value is None or not math.isfinite(value):
        return None if value is None else value
    return float(f"{value:.{digits}g}")


def _mm(value: float | None) -> float | None:
    return None if value is None else _round(value * 1e3)

