"""The searches behind the ``retuned`` and ``physical-2026a`` presets: differential evolution
over the gains.

:func:`retune` fixes the open quantities (:data:`RETUNE_FIXED`) and re-chooses the
gains and adaptation rates (:data:`RETUNE_BOUNDS`) with
:func:`scipy.optimize.differential_evolution` (fixed seed, budget in objective
evaluations) against the settled RMS error of the four constrained controllers,
summed, on seeds other than the figures' seed 0. A run that stops early, reaches
``|z1| >= kb`` or asks the valve for more than its rated flow
(:data:`RETUNE_MAX_FLOW`) makes the point infeasible (a hard constraint, enforced by
a penalty above every feasible cost, :data:`INFEASIBLE`). The search runs on a 3 s
horizon (:data:`~hydroknee.experiments.tuning.plumbing.SEARCH_DURATION`; the settled
metrics start at 1 s) and its best points are re-checked on the full 10 s horizon.

:func:`retune_physical` is the same search on the ``physical-2026a`` preset's plant (the
orifice valve rated +-10 V, spool, clamps, friction, 1 kHz sampled-data control;
:func:`physical_fixed`), with the constraint ``|u| <= 10 V`` on the controller's command
(:data:`PHYSICAL_MAX_COMMAND`) in place of the flow limit, and every point checked by
:func:`hydroknee.validation.check` first: a point with a validation error (a sampled
loop beyond its stability bound) is infeasible.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence

import numpy as np
from scipy.optimize import differential_evolution

from ...provenance import environment
from ...sim.simulate import simulate
from ...sim.step import StepError
from ..claims import CONSTRAINED
from ...experiments.tuning.plumbing import (SEARCH_DURATION, VERIFY_DURATION, RecordingMap,
                                            _imap, _Logger, _round, _settled_rms)
from .common import _config, _point_task, _run_summary, evaluate_setting
from ...experiments.tuning.boxes import (  # noqa: F401  (re-exported)
    PHYSICAL_BOUNDS, PHYSICAL_BOUNDS_WARNING_FREE, PHYSICAL_MAX_COMMAND, PHYSICAL_START,
    RETUNE_BOUNDS, RETUNE_MAX_FLOW, RETUNE_START)
from ...experiments.tuning.plumbing import INFEASIBLE, _refused  # noqa: F401
from .record import RetuneResult

#: Open quantities fixed by :func:`retune` (the rest keep their ``paper`` values:
#: ``x1(0) = 0``, nominal leakage, RBF width 1, ``beta1 = 2``).
RETUNE_FIXED: dict[str, object] = {
    "plant.valve_gain": 3e-6,
    "controller.backstepping.direction_aware_gain": True,
}

def physical_fixed() -> dict[str, object]:
    """What :func:`retune_physical` holds fixed: the ``physical-2026a`` preset's overrides
    except the searched gains (:data:`PHYSICAL_BOUNDS`)."""
    from ...presets import PRESET_OVERRIDES

    return {k: v for k, v in PRESET_OVERRIDES["physical-2026a"].items() if k not in PHYSICAL_BOUNDS}


#: Initial rod positions at which :func:`retune` also reports the claims of the
#: chosen gains (the chosen setting keeps ``x1(0) = 0``) [m].
RETUNE_ROD_POSITIONS = (-0.005, -0.010, -0.025, 0.005, 0.008)

class RetuneObjective:
    """Cost of a gain vector for :func:`retune` (picklable, for worker processes).

    The point ``x`` holds ``log10`` of the gains in the order of ``keys``. The four
    constrained controllers are run on every seed, in order; the first run that
    stops early, reaches ``|z1| >= kb`` or asks the valve for more than
    ``max_flow`` (``kv max|u| > max_flow``) makes the point infeasible and ends
    its evaluation. Feasible cost: the mean over seeds of the summed settled RMS
    errors [m]. Infeasible cost: ``INFEASIBLE (2 - progress)``, where
    ``progress`` in [0, 1) counts the runs that passed plus, for the failing run,
    the fraction of its horizon completed (a stop) or ``max_flow / (kv max|u|)``
    (too much flow), so that DE is drawn towards the feasible region.

    Parameters
    ----------
    keys : sequence of str
        Dotted keys of the varied gains.
    fixed : dict
        Dotted-key overrides held fixed (the open quantities).
    duration : float
        Horizon of each run [s].
    seeds : sequence of int
        Disturbance seeds (not the figures' seed 0).
    max_flow : float, optional
        Largest valve flow command ``kv |u|`` allowed [m^3/s]; ``None``: no limit.
    max_command : float, optional
        Largest controller command ``max |u|`` allowed [V] (progress of a failing run
        ``max_command / max|u|``); ``None``: no limit.
    command_window : {"run", "settled"}
        Where ``max_command`` applies: the whole run, or after the settle time (the
        valve, rated ``plant.command_limit``, clips the initial transient).
    validate : bool
        Check every point with :func:`hydroknee.validation.check` for the constrained
        controllers first; a point with an error (with ``refuse_warnings``, also a
        warning) is infeasible (progress 0) and not simulated. Whatever ``validate``, a
        point for which the automatic plant step (``simulation.dt = "auto"``) finds no
        step meeting the tolerance is infeasible (progress: the runs that passed).
    refuse_warnings : bool
        See ``validate``.
    """

    def __init__(self, keys: Sequence[str], fixed: dict[str, object], duration: float,
                 seeds: Sequence[int], max_flow: float | None = None,
                 max_command: float | None = None, validate: bool = False,
                 command_window: str = "run", refuse_warnings: bool = False):
        self.keys = tuple(keys)
        self.fixed = dict(fixed)
        self.duration = float(duration)
        self.seeds = tuple(seeds)
        self.max_flow = max_flow
        self.max_command = max_command
        self.validate = validate
        self.refuse_warnings = refuse_warnings
        if command_window not in ("run", "settled"):
            raise ValueError(f"command_window {command_window!r}: 'run' or 'settled'")
        self.command_window = command_window

    def overrides(self, x: Sequence[float]) -> dict[str, object]:
        """Dotted-key overrides of point ``x`` (gains rounded to 4 significant digits)."""
        gains = {k: float(f"{10.0 ** xi:.4g}") for k, xi in zip(self.keys, x)}
        return {**self.fixed, **gains}

    def details(self, x: Sequence[float]) -> dict:
        """Evaluate ``x``: ``overrides``, ``feasible``, ``cost`` and per-run numbers."""
        overrides = self.overrides(x)
        config = _config(overrides, self.duration)
        kv = config.plant.valve_gain
        n_planned = len(self.seeds) * len(CONSTRAINED)
        sums, runs, done = [], {}, 0
        feasible, failure = True, None
        refused = _refused(config, CONSTRAINED, self.refuse_warnings) if self.validate else None
        if refused is not None:
            return {"overrides": overrides, "x": [float(v) for v in x], "feasible": False,
                    "cost": INFEASIBLE * 2.0,
                    "failure": {"seed": None, "controller": None,
                                "reason": f"validation: {refused}", "time_s": 0.0,
                                "peak_flow": None},
                    "runs": {}}
        for seed in self.seeds:
            total = 0.0
            runs[str(seed)] = {}
            for name in CONSTRAINED:
                try:
                    # validated once above (self.validate), or run on purpose without
                    # validation: the search judges a point by its runs
                    result = simulate(config, name, seed=seed)
                except StepError as exc:  # simulation.dt = "auto" found no step for it
                    feasible = False
                    failure = {"seed": seed, "controller": name,
                               "reason": f"plant step: {exc}"[:200], "time_s": 0.0,
                               "peak_flow": None}
                    progress = min(done / n_planned, 1.0 - 1e-9)
                    break
                m = result.metrics
                runs[str(seed)][name] = _run_summary(m, None)
                flow = None
                if m["stopped_early"] or m["max_abs_z1"] >= m["kb"]:
                    passed = min(m["simulated_time"] / self.duration, 1.0)
                    reason = m["event"]["type"] if m["event"] else "kb"
                elif (self.max_flow is not None
                      and (flow := kv * m["max_abs_u"]) > self.max_flow):
                    passed = self.max_flow / flow
                    reason = "max_flow"
                elif self.max_command is not None and \
                        (u_max := _command(m, self.command_window)) > self.max_command:
                    passed = self.max_command / u_max
                    reason = "max_command"
                else:
                    total += _settled_rms(m)
                    done += 1
                    continue
                feasible = False
                failure = {"seed": seed, "controller": name, "reason": reason,
                           "time_s": _round(m["simulated_time"]),
                           "peak_flow": _round(flow)}
                progress = min((done + passed) / n_planned, 1.0 - 1e-9)
                break
            if not feasible:
                break
            sums.append(total)
        cost = float(np.mean(sums)) if feasible else INFEASIBLE * (2.0 - progress)
        return {"overrides": overrides, "x": [float(v) for v in x], "feasible": feasible,
                "cost": cost, "failure": failure, "runs": runs}

    def __call__(self, x: Sequence[float]) -> float:
        return self.details(x)["cost"]


def _command(metrics: dict, window: str) -> float:
    """The largest command of a run [V]: over the whole run, or after the settle time."""
    if window == "settled" and metrics["max_abs_u_settled"] is not None:
        return metrics["max_abs_u_settled"]
    return metrics["max_abs_u"]


def retune(fixed: dict[str, object] | None = None,
           bounds: dict[str, tuple[float, float]] | None = None, *, budget: int = 800,
           duration: float = SEARCH_DURATION, seeds: Sequence[int] = (1, 2),
           popsize: int = 6, de_seed: int = 2022,
           start: dict[str, float] | None = None, verify_top: int = 5,
           verify_duration: float = VERIFY_DURATION, claims_seed: int = 0,
           rod_positions: Sequence[float] = RETUNE_ROD_POSITIONS,
           max_flow: float | None = RETUNE_MAX_FLOW,
           max_command: float | None = None, command_window: str = "run",
           validate: bool = False, refuse_warnings: bool = False,
           processes: int = 2, top: int = 30,
           log: str | os.PathLike | None = None) -> RetuneResult:
    """Re-choose gains and adaptation rates by differential evolution.

    Parameters
    ----------
    fixed : dict, optional
        Open quantities held fixed (default :data:`RETUNE_FIXED`).
    bounds : dict, optional
        Dotted key to ``(log10 lower, log10 upper)`` (default :data:`RETUNE_BOUNDS`).
    budget : int
        Approximate number of objective evaluations: DE runs
        ``max(0, budget // (popsize * dims) - 1)`` generations after its initial
        population of ``popsize * dims`` points.
    duration : float
        Horizon of each search run [s] (default 3 s; the figures use 10 s).
    seeds : sequence of int
        Disturbance seeds of the search; the figures' seed 0 is kept out.
    popsize : int
        DE population multiplier.
    de_seed : int
        Seed of differential evolution (initial Latin hypercube and mutations).
    start : dict, optional
        Gains placed in the initial population (default :data:`RETUNE_START`);
        ``None`` entries or keys outside ``bounds`` are ignored.
    verify_top : int
        The best feasible points re-run on ``verify_duration`` with ``seeds``; the
        chosen setting is the best of them that stays feasible.
    verify_duration : float
        Horizon of the re-check [s].
    claims_seed : int
        Seed on which the study's claims are reported for the chosen setting.
    rod_positions : sequence of float
        Initial rod positions ``x1(0)`` [m] at which the claims of the chosen
        gains are also reported (default :data:`RETUNE_ROD_POSITIONS`; a
        sensitivity check: ``x1(0)`` stays at its fixed value in the chosen
        setting).
    max_flow : float, optional
        Hard limit on the valve flow command ``kv max|u|`` of every constrained
        run [m^3/s] (default :data:`RETUNE_MAX_FLOW`); ``None``: no limit. Without
        it the cost is minimised by ever higher gains whose initial transient asks
        the valve for kilovolts.
    max_command : float, optional
        Hard limit on the controller's command ``max |u|`` of every constrained run [V];
        ``None``: no limit.
    command_window : {"run", "settled"}
        Whether ``max_command`` holds over the whole run or after the settle time.
    validate : bool
        Refuse (as infeasible, without running it) a point in which
        :func:`hydroknee.validation.check` finds an error (with ``refuse_warnings``, any
        problem).
    refuse_warnings : bool
        See ``validate``.
    processes : int
        Worker processes (1 runs in this process).
    top : int
        Number of ranked evaluations kept in the returned ``rows``.
    log : path, optional
        File to which one progress line per evaluation is appended.

    Returns
    -------
    RetuneResult
        ``fixed``, ``bounds_log10``, ``start``, ``settings``, ``rows`` (the ``top``
        best evaluations, ranked by cost), ``n_evaluations``, ``n_feasible``,
        ``de_best_cost``, ``verified``, ``best`` (chosen setting with its
        full-horizon numbers), ``claims`` (the study at ``claims_seed`` on
        ``verify_duration``), ``rod_position_check``, ``elapsed_s`` and
        ``environment``.
    """
    fixed = dict(RETUNE_FIXED if fixed is None else fixed)
    bounds = dict(RETUNE_BOUNDS if bounds is None else bounds)
    start = dict(RETUNE_START if start is None else start)
    keys = tuple(bounds)
    seeds = tuple(seeds)
    if claims_seed in seeds:
        raise ValueError("the claims seed must not be one of the search seeds")
    dims = len(keys)
    n_pop = popsize * dims
    maxiter = max(0, budget // n_pop - 1)
    objective = RetuneObjective(keys, fixed, duration, seeds, max_flow, max_command, validate,
                                command_window, refuse_warnings)
    say = _Logger(log, "retune")
    say(f"DE over {keys}, popsize {popsize} ({n_pop} points), {maxiter} generations, "
        f"{duration:g} s, seeds {seeds}, DE seed {de_seed}")
    x0 = None
    if all(k in start and start[k] is not None for k in keys):
        x0 = np.clip([math.log10(start[k]) for k in keys],
                     [bounds[k][0] for k in keys], [bounds[k][1] for k in keys])
    t0 = time.perf_counter()
    def describe(row):
        gains = {k.split(".", 1)[1]: row["overrides"][k] for k in objective.keys}
        return f"cost={row['cost'] * 1e3:.2f} mm feasible={row['feasible']} {gains}"

    mapper = RecordingMap(objective, processes, say, n_pop * (maxiter + 1), describe)
    try:
        result = differential_evolution(
            objective, [bounds[k] for k in keys], seed=de_seed, popsize=popsize,
            maxiter=maxiter, tol=0.0, atol=0.0, mutation=(0.5, 1.0), recombination=0.7,
            init="latinhypercube", polish=False, updating="deferred", workers=mapper,
            x0=x0)
    finally:
        mapper.close()
    search_s = time.perf_counter() - t0

    ranked = sorted(mapper.rows, key=lambda r: r["cost"])
    for rank, row in enumerate(ranked, 1):
        row["rank"] = rank
    feasible = [r for r in ranked if r["feasible"]]
    say(f"DE done in {search_s:.0f} s: {len(ranked)} evaluations, {len(feasible)} "
        f"feasible, best cost {result.fun * 1e3:.2f} mm ({result.message})")

    long_objective = RetuneObjective(keys, fixed, verify_duration, seeds, max_flow, max_command,
                                     validate, command_window, refuse_warnings)
    verified = list(_imap(long_objective.details,
                          [np.asarray(r["x"]) for r in feasible[:max(0, verify_top)]],
                          processes))
    for row, source in zip(verified, feasible):
        row["search_rank"] = source["rank"]
        row["search_cost"] = source["cost"]
        say(f"verify: search rank {source['rank']} -> {verify_duration:g} s cost "
            f"{row['cost'] * 1e3:.2f} mm feasible={row['feasible']}")
    verified.sort(key=lambda r: r["cost"])
    best = next((r for r in verified if r["feasible"]), verified[0] if verified else None)

    claims, rod_check = None, []
    if best is not None:
        claims = evaluate_setting(best["overrides"], verify_duration, (claims_seed,))
        say(f"chosen {best['overrides']}: claims on seed {claims_seed}: "
            f"{claims['claims_held']}")
        tasks = [(i, {"labels": {"x1_0_mm": x * 1e3},
                      "overrides": {**best["overrides"], "initial.rod_position": x}},
                  verify_duration, (claims_seed,)) for i, x in enumerate(rod_positions)]
        rod_check = [row for _, row in sorted(_imap(_point_task, tasks, processes),
                                              key=lambda item: item[0])]
        for row in rod_check:
            say(f"x1(0) = {row['labels']['x1_0_mm']:g} mm: claims {row['claims_held']}")
    elapsed = time.perf_counter() - t0
    say(f"done in {elapsed:.0f} s")
    return RetuneResult(
        fixed=fixed,
        bounds_log10={k: list(v) for k, v in bounds.items()},
        start=start,
        objective=_objective_text(max_flow, max_command, validate, command_window,
                                  refuse_warnings),
        settings={"method": "scipy.optimize.differential_evolution", "budget": budget,
                  "popsize": popsize, "population": n_pop, "generations": maxiter,
                  "de_seed": de_seed, "mutation": [0.5, 1.0], "recombination": 0.7,
                  "init": "latinhypercube + start point", "polish": False,
                  "duration_s": duration, "seeds": list(seeds),
                  "verify_top": verify_top, "verify_duration_s": verify_duration,
                  "claims_seed": claims_seed, "max_flow_m3_per_s": max_flow,
                  **({} if max_command is None and not validate else
                     {"max_command_V": max_command, "command_window": command_window,
                      "validate": validate, "refuse_warnings": refuse_warnings}),
                  "processes": processes},
        n_evaluations=len(ranked),
        n_feasible=len(feasible),
        de_best_cost=float(result.fun),
        rows=ranked[:top],
        verified=verified,
        best=best,
        claims=claims,
        rod_position_check=rod_check,
        elapsed_s=round(elapsed, 1),
        environment=environment(),
    )


def _objective_text(max_flow, max_command, validate, command_window="run",
                    refuse_warnings=False) -> str:
    """The objective in words, as the record keeps it."""
    limits = ["stops early", "reaches |z1| >= kb"]
    if max_flow is not None:
        limits.append("needs a valve flow kv max|u| > max_flow")
    if max_command is not None:
        limits.append("commands max|u| > max_command" + (
            " after the settle time" if command_window == "settled" else ""))
    text = ("mean over seeds of the summed settled RMS error (t >= 1 s) of sf, of, "
            "sf-nodob, of-nodob [m]; a run that " + ", ".join(limits[:-1]) + " or "
            + limits[-1] + " makes the point infeasible (cost in (1, 2])")
    if validate:
        text += ("; so does a validation " + ("problem, error or warning" if refuse_warnings
                                              else "error") + " (cost 2, not simulated)")
    return text


def retune_physical(*, budget: int = 800, duration: float = SEARCH_DURATION,
                    seeds: Sequence[int] = (1, 2), command_window: str = "run",
                    warning_free: bool = False, processes: int = 2,
                    log: str | os.PathLike | None = None, **kwargs) -> RetuneResult:
    """The retune on the ``physical-2026a`` preset's plant under ``|u| <= 10 V``.

    :func:`retune` with ``fixed = physical_fixed()``, :data:`PHYSICAL_BOUNDS`,
    :data:`PHYSICAL_START`, no flow limit, ``max_command = PHYSICAL_MAX_COMMAND`` and
    validation of every point; further keyword arguments go to :func:`retune`.

    ``command_window = "run"`` (the recorded search) bounds the command over the whole
    run, from the preset's start at the reference's initial position; ``"settled"``
    bounds it only after the settle time, letting the valve clip the start (the search
    recorded before the preset started at the reference, docs/search.md). ``warning_free``
    searches :data:`PHYSICAL_BOUNDS_WARNING_FREE` and refuses validation warnings too.
    """
    bounds = PHYSICAL_BOUNDS_WARNING_FREE if warning_free else PHYSICAL_BOUNDS
    return retune(fixed=physical_fixed(), bounds=bounds, start=PHYSICAL_START,
                  budget=budget, duration=duration, seeds=seeds, max_flow=None,
                  max_command=PHYSICAL_MAX_COMMAND, command_window=command_window,
                  validate=True, refuse_warnings=warning_free, processes=processes,
                  log=log, **kwargs)
