"""The search behind the ``calibrated`` preset: a grid over the open quantities.

:func:`calibrate` keeps every published value fixed (``k1 = 20, k2 = 60, k3 = 100,
kd = 5, kb = 0.05, Phi_h = 120, sigma_h = 0.01, epsilon = 0.002``, the 1.5 V / 1.5 V
deadband, eleven RBF nodes on [-1.5, 1.5]) and grids only the quantities the paper
leaves open (:data:`OPEN_QUANTITIES`): valve gain, RBF width, observer ``beta1``,
leakage, initial rod position and the direction-aware input gain (a named deviation
from the printed law). Objective, lexicographic (:func:`rank_key`): the number of
claims C1-C4 held (:func:`hydroknee.paper.claims.evaluate`, with every run a
claim compares completed, :data:`~hydroknee.paper.search.common.CLAIM_RUNS`),
then the lowest :func:`~hydroknee.paper.search.common.constrained_cost`. The
best rows of the screening (default horizon 5 s, :data:`CALIBRATION_DURATION`) are
re-run on the full 10 s horizon and several seeds before one is chosen.
"""
from __future__ import annotations

import itertools
import os
import time
from collections.abc import Sequence

import numpy as np

from ...params import Config
from ...provenance import environment
from ...scenario.keys import value_at
from ...experiments.tuning.plumbing import VERIFY_DURATION, _imap, _Logger, _mm
from .common import _point_task
from .record import CalibrationResult

#: Dotted keys the paper leaves open (plus the direction-aware gain, a named
#: deviation); the only keys :func:`calibrate` may vary.
OPEN_QUANTITIES = frozenset({
    "plant.valve_gain", "plant.internal_leakage", "plant.external_leakage",
    "controller.backstepping.rbf_width", "controller.backstepping.observer_beta1",
    "controller.backstepping.direction_aware_gain",
    "initial.rod_position", "initial.rod_velocity",
    "initial.pressure_b", "initial.pressure_s",
})

#: Grid of :func:`calibrate`: axis name to ``(label, overrides)`` pairs. The
#: reference starts at ``x1d(0) = -37.5 mm``, so ``x1(0) = 0`` is a 37.5 mm initial
#: error, ``-37.5 mm`` none and ``+8 mm`` 45.5 mm (still below ``kb = 50 mm``).
CALIBRATION_SPACE: dict[str, list[tuple[str, dict[str, object]]]] = {
    "kv": [(f"{kv:g}", {"plant.valve_gain": kv})
           for kv in (3e-8, 1e-7, 2e-7, 5e-7, 1e-6, 2e-6, 3e-6, 5e-6, 1e-5, 3e-5)],
    "rbf_width": [(f"{c:g}", {"controller.backstepping.rbf_width": c}) for c in (0.5, 1.0, 4.0)],
    "beta1": [(f"{b:g}", {"controller.backstepping.observer_beta1": b}) for b in (1.0, 2.0, 4.0)],
    "leakage": [
        ("nominal", {"plant.internal_leakage": 1e-13, "plant.external_leakage": 1e-14}),
        ("none", {"plant.internal_leakage": 0.0, "plant.external_leakage": 0.0}),
    ],
    "x1_0": [(f"{x * 1e3:g}mm", {"initial.rod_position": x})
             for x in (0.0, -0.005, -0.010, -0.025, -0.0375, 0.008)],
    "direction_aware": [("off", {"controller.backstepping.direction_aware_gain": False}),
                        ("on", {"controller.backstepping.direction_aware_gain": True})],
}

#: Default horizon of the calibration's screening [s] (the figures use 10 s).
CALIBRATION_DURATION = 5.0

#: Resolution at which two costs count as equal in :func:`rank_key` [m].
COST_RESOLUTION = 1e-5


def rank_key(row: dict) -> tuple[float, float, int]:
    """Sort key of :func:`calibrate`'s rows.

    Most claims first, then the lowest cost (compared to 0.01 mm, below which
    settings count as tied), then the fewest departures from the ``paper`` preset.
    """
    return (-row["n_claims"], round(row["cost"] / COST_RESOLUTION), _departures(row))


def _departures(row: dict) -> int:
    """Number of overrides whose value differs from the ``paper`` preset."""
    paper = Config().model_dump()
    n = 0
    for key, value in row["overrides"].items():
        n += value_at(paper, key.split(".")) != value  # a sub-table's key too
    return n


# ---------------------------------------------------------------------------------
# calibration: a grid over the open quantities
# ---------------------------------------------------------------------------------

def grid(space: dict[str, list[tuple[str, dict[str, object]]]]) -> list[dict]:
    """Every combination of a space's axes.

    Returns
    -------
    list of dict
        ``{"labels": {axis: label}, "overrides": merged dotted-key overrides}``.
    """
    axes = list(space)
    points = []
    for combo in itertools.product(*(space[a] for a in axes)):
        overrides: dict[str, object] = {}
        for _, o in combo:
            overrides.update(o)
        points.append({"labels": {a: lab for a, (lab, _) in zip(axes, combo)},
                       "overrides": overrides})
    return points


def calibrate(space: dict | None = None, *, budget: int | None = None,
              duration: float = CALIBRATION_DURATION, seeds: Sequence[int] = (1,),
              verify_top: int = 20, verify_duration: float = VERIFY_DURATION,
              verify_seeds: Sequence[int] = (0, 1, 2), processes: int = 2,
              sample_seed: int = 0,
              log: str | os.PathLike | None = None) -> CalibrationResult:
    """Grid search over the open quantities with the published gains fixed.

    Parameters
    ----------
    space : dict, optional
        Axes as in :data:`CALIBRATION_SPACE` (the default). Every key must be in
        :data:`OPEN_QUANTITIES`.
    budget : int, optional
        Largest number of grid points to screen; a larger grid is sub-sampled
        without replacement (``numpy.random.default_rng(sample_seed)``). Default:
        the whole grid.
    duration : float
        Screening horizon [s] (default 5 s; the figures use 10 s).
    seeds : sequence of int
        Disturbance seeds of the screening.
    verify_top : int
        Number of best screened rows re-run on ``verify_duration`` and
        ``verify_seeds``; the chosen setting is the best re-checked row.
    verify_duration : float
        Horizon of the re-check [s].
    verify_seeds : sequence of int
        Seeds of the re-check (claims must hold on every one to count).
    processes : int
        Worker processes (1 runs in this process).
    sample_seed : int
        Seed of the sub-sampling when ``budget`` is smaller than the grid.
    log : path, optional
        File to which one progress line per evaluation is appended.

    Returns
    -------
    CalibrationResult
        ``space`` (axis labels), ``fixed`` (what stays published), ``settings``
        (horizons, seeds, budget), ``rows`` (every screened point, ranked by
        :func:`rank_key`), ``verified`` (the re-checked rows, ranked), ``best``
        (the first verified row), ``elapsed_s``, ``table`` (the rows as
        :func:`calibration_table`) and ``environment``.
    """
    space = CALIBRATION_SPACE if space is None else space
    bad = {k for axis in space.values() for _, o in axis for k in o} - OPEN_QUANTITIES
    if bad:
        raise ValueError(f"calibration may vary only open quantities; not: {sorted(bad)}")
    points = grid(space)
    n_grid = len(points)
    if budget is not None and budget < n_grid:
        rng = np.random.default_rng(sample_seed)
        keep = np.sort(rng.choice(n_grid, size=budget, replace=False))
        points = [points[i] for i in keep]
    seeds = tuple(seeds)
    start = time.perf_counter()
    say = _Logger(log, "calibration")
    say(f"screening {len(points)} of {n_grid} grid points, {duration:g} s, seeds {seeds}")
    tasks = [(i, p, duration, seeds) for i, p in enumerate(points)]
    rows = [None] * len(tasks)
    results = _imap(_point_task, tasks, processes, ordered=False)
    for done, (i, row) in enumerate(results, 1):
        rows[i] = row
        say(f"{done}/{len(tasks)} {row['labels']} claims={row['claims_held']} "
            f"cost={row['cost'] * 1e3:.1f} mm")
    rows.sort(key=rank_key)
    for rank, row in enumerate(rows, 1):
        row["rank"] = rank

    top = rows[:max(0, verify_top)]
    say(f"re-checking the top {len(top)} on {verify_duration:g} s, seeds {tuple(verify_seeds)}")
    vtasks = [(i, {"labels": r["labels"], "overrides": r["overrides"]}, verify_duration,
               tuple(verify_seeds)) for i, r in enumerate(top)]
    verified = [None] * len(vtasks)
    results = _imap(_point_task, vtasks, processes, ordered=False)
    for done, (i, row) in enumerate(results, 1):
        row["screening_rank"] = top[i]["rank"]
        verified[i] = row
        say(f"verify {done}/{len(vtasks)} {row['labels']} claims={row['claims_held']} "
            f"by seed {row['claims_by_seed']} cost={row['cost'] * 1e3:.1f} mm")
    verified.sort(key=rank_key)
    for rank, row in enumerate(verified, 1):
        row["rank"] = rank
    elapsed = time.perf_counter() - start
    say(f"done in {elapsed:.0f} s")
    return CalibrationResult(
        space={axis: [lab for lab, _ in values] for axis, values in space.items()},
        fixed="published gains and deadband (paper preset defaults)",
        objective="lexicographic: claims C1-C4 held on every seed, each with all "
                  "the runs it compares completed (more first), "
                  "then mean constrained_cost (sum of settled RMS of sf, of, "
                  "sf-nodob, of-nodob; stopped runs penalised) (lower first)",
        settings={"grid_size": n_grid, "screened": len(points), "duration_s": duration,
                  "seeds": list(seeds), "verify_top": len(top),
                  "verify_duration_s": verify_duration,
                  "verify_seeds": list(verify_seeds), "processes": processes,
                  "sample_seed": sample_seed},
        rows=rows,
        verified=verified,
        best=verified[0] if verified else (rows[0] if rows else None),
        elapsed_s=round(elapsed, 1),
        table=calibration_table(rows, list(space)),
        environment=environment(),
    )


def calibration_table(rows: Sequence[dict], axes: Sequence[str]) -> dict:
    """Compact ranked table of :func:`calibrate`'s rows (one list per row).

    Columns: rank, the axis labels, the claims held (``"-"`` for none), the claims
    :func:`~hydroknee.paper.claims.evaluate` alone gives, the cost [mm], the
    settled RMS error and ``max |z1|`` of each controller [mm] (of the first seed)
    and the runs that stopped early (``name@time``).
    """
    names = list(rows[0]["runs"][next(iter(rows[0]["runs"]))]) if rows else []
    columns = (["rank", *axes, "claims", "claims_evaluate", "cost_mm"]
               + [f"rms_{n}_mm" for n in names]
               + [f"max_{n}_mm" for n in names] + ["stopped"])
    table = []
    for row in rows:
        runs = row["runs"][next(iter(row["runs"]))]
        stopped = " ".join(f"{n}@{r['event_s']:g}s" for n, r in runs.items() if r["event"])
        table.append([row["rank"], *(row["labels"][a] for a in axes),
                      " ".join(row["claims_held"]) or "-",
                      " ".join(row["claims_evaluate"]) or "-", _mm(row["cost"])]
                     + [runs[n]["rms_settled_mm"] for n in names]
                     + [runs[n]["max_abs_z1_mm"] for n in names] + [stopped])
    return {"columns": columns, "rows": table}
