"""What both searches share: the evaluation of one setting, its cost and claims, and
the helpers that run evaluations in worker processes and log their progress.

A setting is a dict of dotted-key overrides of the ``paper`` preset; it is applied by
:func:`hydroknee.scenario.apply_overrides`, the project's one override applier.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from ...params import CONTROLLERS, Config
from ...scenario import apply_overrides
from ...sim.batch import simulate_many
from ..claims import CONSTRAINED, UNCONSTRAINED, evaluate, final_window_max
from ..study import study_configs

#: Runs each claim compares. The searches count a claim only if every run it compares
#: completed, the rule :mod:`hydroknee.experiments.claims` states (and, since its C2
#: test was corrected, also applies; the recorded searches predate that correction and
#: keep both counts).
CLAIM_RUNS: dict[str, tuple[str, ...]] = {
    "C1": CONSTRAINED, "C2": CONSTRAINED, "C3": CONSTRAINED, "C4": UNCONSTRAINED,
}

#: Default horizon of the retune's search runs [s] (and of :func:`evaluate_setting`).
SEARCH_DURATION = 3.0
#: Horizon on which the best points are re-checked [s].
VERIFY_DURATION = 10.0


# ---------------------------------------------------------------------------------
# evaluation of one setting
# ---------------------------------------------------------------------------------

def _config(overrides: dict[str, object], duration: float) -> Config:
    return apply_overrides(Config(), {**overrides, "simulation.duration": duration})


def _run_summary(metrics: dict, final_max: float | None) -> dict:
    """Compact numbers of one run, lengths in mm."""
    event = metrics["event"]
    return {
        "rms_settled_mm": _mm(metrics["rms_z1_settled"]),
        "max_abs_z1_mm": _mm(metrics["max_abs_z1"]),
        "final_window_max_mm": _mm(final_max),
        "first_violation_s": _round(metrics["first_violation_time"]),
        "max_abs_u_V": _round(metrics["max_abs_u"]),
        "event": None if event is None else event["type"],
        "event_s": None if event is None else _round(event["time"]),
    }


def constrained_cost(metrics: dict[str, dict], duration: float) -> float:
    """Sum over the four constrained controllers of the settled RMS error [m].

    A horizon shorter than the settling time (1 s) uses the whole-run RMS. A run
    that stopped early contributes ``kb (2 - t_stop / duration)``, more than
    any completed constrained run can (its ``|z1|`` stayed below ``kb``), and less
    the longer it ran, so the sum also orders settings that fail.

    Parameters
    ----------
    metrics : dict
        Controller name to its metrics (:func:`hydroknee.sim.results.metrics_from`).
    duration : float
        Horizon of the runs [s].
    """
    total = 0.0
    for name in CONSTRAINED:
        m = metrics[name]
        if m["stopped_early"]:
            total += m["kb"] * (2.0 - m["event"]["time"] / duration)
        else:
            total += _settled_rms(m)
    return total


def _settled_rms(metrics: dict) -> float:
    """Settled RMS error [m]; the whole-run RMS when the horizon ends before settling."""
    value = metrics["rms_z1_settled"]
    return float(metrics["rms_z1"] if value is None else value)


def evaluate_setting(overrides: dict[str, object], duration: float = SEARCH_DURATION,
                     seeds: Sequence[int] = (1,)) -> dict:
    """Run the six-controller study for one setting and decide the claims.

    Parameters
    ----------
    overrides : dict
        Dotted-key overrides of the ``paper`` preset
        (:func:`~hydroknee.scenario.apply_overrides`).
    duration : float
        Simulated horizon of each run [s].
    seeds : sequence of int
        Seeds of the random disturbance; the claims count is the number of claims
        held on *every* seed and the cost is the mean over seeds.

    Returns
    -------
    dict
        ``overrides``; ``n_claims``; ``claims_held`` (held on every seed, with
        every compared run completed, see :data:`CLAIM_RUNS`); ``claims_by_seed``
        (the same per seed); ``claims_evaluate`` (what
        :func:`~hydroknee.experiments.claims.evaluate` alone decides, on every
        seed); ``cost`` (mean :func:`constrained_cost`, m); ``runs`` (seed to
        controller to :func:`_run_summary`).
    """
    config = _config(overrides, duration)
    by_seed, runs_by_seed, costs = {}, {}, []
    held_all, raw_all = set(CLAIM_RUNS), set(CLAIM_RUNS)
    for seed in seeds:
        # one thread per run: the parallelism is the pool's (at most `processes`)
        results = simulate_many(study_configs(config, seed), list(CONTROLLERS), threads=1)
        runs = dict(zip(CONTROLLERS, results))
        metrics = {name: r.metrics for name, r in runs.items()}
        final = {name: final_window_max(r.series) for name, r in runs.items()}
        raw = {k for k, v in evaluate(metrics, final).items() if v["held"]}
        held = {k for k in raw
                if not any(metrics[n]["stopped_early"] for n in CLAIM_RUNS[k])}
        held_all &= held
        raw_all &= raw
        by_seed[str(seed)] = sorted(held)
        runs_by_seed[str(seed)] = {n: _run_summary(metrics[n], final[n]) for n in runs}
        costs.append(constrained_cost(metrics, duration))
    return {
        "overrides": dict(overrides),
        "n_claims": len(held_all),
        "claims_held": sorted(held_all),
        "claims_by_seed": by_seed,
        "claims_evaluate": sorted(raw_all),
        "cost": float(np.mean(costs)),
        "runs": runs_by_seed,
    }


def _point_task(task: tuple[int, dict, float, tuple[int, ...]]) -> tuple[int, dict]:
    """:func:`evaluate_setting` of one labelled point, for a worker: ``(index, row)``."""
    index, point, duration, seeds = task
    row = evaluate_setting(point["overrides"], duration, seeds)
    row["labels"] = point["labels"]
    return index, row


# ---------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------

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

