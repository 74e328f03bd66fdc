"""What both searches share: the evaluation of one setting, its cost and claims, and
the helpers that run evaluations in worker processes and log their progress.

A setting is a dict of dotted-key overrides of the ``paper`` preset; it is applied by
:func:`hydroknee.scenario.apply_overrides`, the project's one override applier.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...experiments.tuning.plumbing import SEARCH_DURATION, _mm, _round, _settled_rms
from ...params import CONTROLLERS, Config
from ...scenario import apply_overrides
from ...sim.batch import simulate_many
from ..claims import CONSTRAINED, UNCONSTRAINED, evaluate, final_window_max
from ..study import study_configs

#: Runs each claim compares. The searches count a claim only if every run it compares
#: completed, the rule :mod:`hydroknee.paper.claims` states (and, since its C2
#: test was corrected, also applies; the recorded searches predate that correction and
#: keep both counts).
CLAIM_RUNS: dict[str, tuple[str, ...]] = {
    "C1": CONSTRAINED, "C2": CONSTRAINED, "C3": CONSTRAINED, "C4": UNCONSTRAINED,
}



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
        :func:`~hydroknee.paper.claims.evaluate` alone decides, on every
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
