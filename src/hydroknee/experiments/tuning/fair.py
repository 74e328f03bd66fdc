"""The fair tuning of the comparison (docs/comparison.md): every controller, the paper's
included, tuned by the same optimiser with the same budget, objective and constraints.

- optimiser: Optuna's tree-structured Parzen estimator (:data:`OPTIMISER` ``"tpe"``,
  ``optuna.samplers.TPESampler`` with its defaults and a fixed seed, one trial at a
  time), which ``benchmarks/optimiser.py`` measured against the project's differential
  evolution on this objective (lower median best cost in every case measured). The
  controller's starting point (:data:`FAIR_START`) is the first trial. Every controller
  gets :data:`FAIR_BUDGET` evaluations, the budget of the presets' own searches.
  Differential evolution (``"de"``: :func:`scipy.optimize.differential_evolution`,
  :data:`POPULATION` points from a Latin hypercube plus the starting point,
  ``budget // POPULATION`` generations, no polishing) stays available, for that
  measurement;
- objective: the settled RMS error (after 1 s) over the training seeds
  (:data:`TRAINING_SEEDS`) on a 3 s horizon, mean over the seeds;
- constraints (hard, a penalty above every feasible cost): no event, ``|z1| < kb``
  over the whole run, and the command the retune searches bounded: the valve's rated
  flow ``kv max|u| <= 3e-4 m^3/s`` on the paper's plant (``retuned`` conditions; the
  paper's plant has no command limit), and on a plant with a rated input
  (``plant.command_limit``, 10 V on the ``physical-2026a`` and ``physical`` plants, whose valves
  clip the start) the command within it after the settle time; and every point passes
  :func:`hydroknee.validation.check` (errors).

The search spaces (:data:`FAIR_BOUNDS`, log10 of each key) are the retune's for the
backstepping laws (``sf``, ``of``, ``sf-noblf``, ``sf-dbi``; on the ``physical`` plant the
``physical-2026a`` plant's box, started from the ``physical`` preset's own gains) and ranges of the same
breadth for the PID, the LADRC and the sliding mode (whose deadband inverse is on, the
standard practice with a known deadband). Run
``python tools/fair_search.py`` to repeat a search; the records are
``data/search/fair-<plant>.jsonl``, and ``--presets`` writes their compact copies,
``hydroknee/data/fair/<plant>.json``, from which :data:`hydroknee.presets.FAIR_GAINS`
is read.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from ...control import registry
from ...optional import require
from ...params import ALL_CONTROLLERS, Config, with_controller
from ...presets import BASELINE_FIXED, PRESET_OVERRIDES
from ...presets import FAIR_PLANTS as _PRESET_FAIR_PLANTS
from ...presets import get as get_preset
from ...scenario.keys import key_value
from ...scenario import apply_overrides
from ...sim.simulate import simulate
from ...sim.step import StepError
from .boxes import (PHYSICAL_BOUNDS, PHYSICAL_START, RETUNE_BOUNDS,
                    RETUNE_MAX_FLOW, RETUNE_START)
from .plumbing import (INFEASIBLE, SEARCH_DURATION, RecordingMap, _Logger, _refused, _round,
                       _settled_rms)

#: The plants of the comparison (:data:`hydroknee.presets.FAIR_PLANTS`): the paper's
#: model under the ``retuned`` conditions, the ``physical-2026a`` preset's plant, and the
#: ``physical`` preset's sized leg plant with entrained air and one sample of delay.
FAIR_PLANTS = _PRESET_FAIR_PLANTS
#: The controllers tuned for the comparison (each law's ``fair``,
#: :mod:`hydroknee.control.registry`).
FAIR_CONTROLLERS = registry.FAIR_CONTROLLERS
#: Seeds of the training runs (the held-out evaluation uses others).
TRAINING_SEEDS = (1, 2)
#: Points per generation of differential evolution.
POPULATION = 12
#: The optimisers of :func:`fair_tune`, and the one the recorded searches use.
OPTIMISERS = ("tpe", "de")
OPTIMISER = "tpe"
#: Evaluations per controller and plant: the budget of the presets' own retune searches
#: (docs/search.md).
FAIR_BUDGET = 798
#: Random trials before TPE models the costs (Optuna's default, stated).
TPE_STARTUP = 10

#: Search box of each (plant, controller family), log10 of each dotted key: the law's
#: declared box, and for the backstepping law the plant presets' own search boxes.
FAIR_BOUNDS: dict[tuple[str, str], dict[str, tuple[float, float]]] = {
    **{(plant, kind): dict(law.search_box) for plant in FAIR_PLANTS
       for kind, law in registry.LAWS.items() if law.search_box is not None},
    ("retuned", "backstepping"): RETUNE_BOUNDS,
    ("physical-2026a", "backstepping"): PHYSICAL_BOUNDS,
    # the sampled law's box at 1 kHz, as on the physical-2026a plant (validation refuses what
    # the delayed loop cannot hold, a point the search then scores as infeasible)
    ("physical", "backstepping"): PHYSICAL_BOUNDS,
}

#: The starting point placed in each initial population: the retune's own starting
#: points for the backstepping laws (not their results), the law's declared start
#: otherwise.
FAIR_START: dict[tuple[str, str], dict[str, float]] = {
    **{(plant, kind): dict(law.search_start) for plant in FAIR_PLANTS
       for kind, law in registry.LAWS.items() if law.search_start is not None},
    ("retuned", "backstepping"): RETUNE_START,
    ("physical-2026a", "backstepping"): PHYSICAL_START,
}
# the physical preset's own gains (a small grid validated under its delay, docs/exoskeleton.md):
# the physical-2026a plant's start is refused there (k3 T = 1.18 with one sample of delay)
FAIR_START[("physical", "backstepping")] = {
    k: float(key_value(get_preset("physical"), k)) for k in PHYSICAL_BOUNDS}


def family(controller: str) -> str:
    """The law a named controller runs (its ``controller.kind``,
    :data:`hydroknee.control.registry.LAWS`; ``python`` for a user's law named by its
    import path): which search box it uses."""
    if registry.is_import_path(controller):
        return "python"
    return str(ALL_CONTROLLERS[controller]["kind"])


def fixed_overrides(plant: str, controller: str) -> dict[str, object]:
    """What a search holds fixed: the plant preset's overrides (its gains are searched
    over when they are the controller's), and the deadband inverse for the baselines."""
    fixed = dict(PRESET_OVERRIDES[plant])
    if family(controller) != "backstepping":
        fixed.update(BASELINE_FIXED)
    return fixed


class FairObjective:
    """The cost of one point: mean settled RMS over the training seeds, or a penalty.

    Parameters
    ----------
    plant : str
        ``retuned`` or ``physical-2026a``.
    controller : str
        A named controller (:data:`FAIR_CONTROLLERS`).
    duration : float
        Horizon of the training runs [s].
    seeds : sequence of int
        Training seeds.
    space : mapping, optional
        A search box of one's own (a user's law's, :mod:`.tune`): dotted key ->
        ``(low, high, log)`` in the key's units, searched on log10 of the value where
        ``log``, else on the value; default the law's box of :data:`FAIR_BOUNDS` (log).
    start : mapping, optional
        The first trial, dotted key -> value; default :data:`FAIR_START`'s, or with a
        ``space`` the centre of its box (geometric for a log key).
    """

    def __init__(self, plant: str, controller: str, duration: float = SEARCH_DURATION,
                 seeds: Sequence[int] = TRAINING_SEEDS, space=None, start=None):
        if plant not in FAIR_PLANTS:
            raise ValueError(f"plant {plant!r}: one of {', '.join(FAIR_PLANTS)}")
        self.plant = plant
        self.controller = controller
        if space is None:
            self.bounds = FAIR_BOUNDS[(plant, family(controller))]
            self.log_keys = frozenset(self.bounds)
            start = start or FAIR_START[(plant, family(controller))]
        else:
            self.bounds = {k: (np.log10(lo), np.log10(hi)) if log else (lo, hi)
                           for k, (lo, hi, log) in space.items()}
            self.log_keys = frozenset(k for k, (_, _, log) in space.items() if log)
            centre = {k: float(10.0 ** np.mean(b)) if k in self.log_keys else float(np.mean(b))
                      for k, b in self.bounds.items()}
            start = {**centre, **(start or {})}
        self.keys = tuple(self.bounds)
        #: Whether the box is the law's declared one (:data:`FAIR_BOUNDS`).
        self.declared_box = space is None
        self.start = {k: float(start[k]) for k in self.keys}
        self.fixed = fixed_overrides(plant, controller)
        self.duration = float(duration)
        self.seeds = tuple(seeds)

    def value(self, key: str, xi: float) -> float:
        """The value of ``key`` at search coordinate ``xi``, rounded to 4 significant
        digits."""
        return float(f"{10.0 ** xi if key in self.log_keys else xi:.4g}")

    def coordinate(self, key: str, value: float) -> float:
        """The search coordinate of ``key``'s ``value`` (log10 for a log key)."""
        return float(np.log10(value)) if key in self.log_keys else float(value)

    def overrides(self, x: Sequence[float]) -> dict[str, object]:
        """Dotted-key overrides of point ``x`` (gains rounded to 4 significant digits)."""
        gains = {k: self.value(k, xi) for k, xi in zip(self.keys, x)}
        return {**self.fixed, **gains}

    def config(self, overrides: dict[str, object]) -> Config:
        """The configuration of a point, the controller's switches set."""
        # the fixed keys are the plant preset's, with its parameters for each law
        cfg = apply_overrides(Config(), {**overrides, "simulation.duration": self.duration})
        return with_controller(cfg, self.controller)

    def details(self, x: Sequence[float]) -> dict:
        """Evaluate ``x``: ``overrides`` (the searched keys), ``feasible``, ``cost`` [m],
        ``failure`` and per-seed settled RMS [mm]."""
        overrides = self.overrides(x)
        config = self.config(overrides)
        gains = {k: overrides[k] for k in self.keys}
        row = {"gains": gains, "x": [float(v) for v in x], "feasible": False,
               "cost": 2.0 * INFEASIBLE, "failure": None, "rms_mm": {}}
        refused = _refused(config, [self.controller])
        if refused is not None:
            row["failure"] = f"validation: {refused}"
            return row
        n = len(self.seeds)
        costs = []
        for i, seed in enumerate(self.seeds):
            try:
                m = simulate(config, seed=seed).metrics  # checked above
            except StepError as exc:
                row["failure"] = f"plant step: {exc}"[:200]
                row["cost"] = INFEASIBLE * (2.0 - i / n)
                return row
            reason, passed = self._violation(m, config)
            if reason is not None:
                row["failure"] = f"seed {seed}: {reason}"
                row["cost"] = INFEASIBLE * (2.0 - (i + min(passed, 1.0 - 1e-9)) / n)
                return row
            costs.append(_settled_rms(m))
            row["rms_mm"][str(seed)] = _round(costs[-1] * 1e3)
        row["feasible"] = True
        row["cost"] = float(np.mean(costs))
        return row

    def _violation(self, m: dict, config: Config) -> tuple[str | None, float]:
        """``(reason, fraction passed)`` of a run that breaks a constraint, else
        ``(None, 1)``."""
        if m["stopped_early"]:
            return m["event"]["type"], m["simulated_time"] / self.duration
        if m["max_abs_z1"] >= m["kb"]:
            t = m["first_violation_time"] or 0.0
            return "kb", t / self.duration
        limit = config.plant.command_limit
        if limit > 0.0:  # a rated input: the command within it after the settle time
            u = m["max_abs_u_settled"] if m["max_abs_u_settled"] is not None else m["max_abs_u"]
            if u > limit:
                return "max_command", limit / u
        else:
            flow = config.plant.valve_gain * m["max_abs_u"]
            if flow > RETUNE_MAX_FLOW:
                return "max_flow", RETUNE_MAX_FLOW / flow
        return None, 1.0

    def __call__(self, x: Sequence[float]) -> float:
        return self.details(x)["cost"]


def initial_population(objective: FairObjective, seed: int = 0) -> np.ndarray:
    """:data:`POPULATION` points: the starting point and a Latin hypercube of the box."""
    lo = np.array([objective.bounds[k][0] for k in objective.keys])
    hi = np.array([objective.bounds[k][1] for k in objective.keys])
    lhs = qmc.LatinHypercube(d=len(lo), seed=seed).random(POPULATION - 1)
    return np.vstack([starting_point(objective), lo + lhs * (hi - lo)])


def fair_tune(plant: str, controller: str, *, budget: int = FAIR_BUDGET,
              optimiser: str = OPTIMISER, duration: float = SEARCH_DURATION,
              seeds: Sequence[int] = TRAINING_SEEDS, processes: int = 1,
              log: str | os.PathLike | None = None, seed: int = 0, space=None,
              start=None, progress=None) -> dict:
    """Tune one controller on one plant (see the module docstring).

    Parameters
    ----------
    plant, controller : str
        A plant of :data:`FAIR_PLANTS` and a named controller.
    budget : int
        Objective evaluations; for ``"de"`` a multiple of :data:`POPULATION`.
    optimiser : str
        ``"tpe"`` (Optuna's TPE sampler, the recorded searches') or ``"de"``
        (differential evolution).
    duration : float
        Horizon of the training runs [s].
    seeds : sequence of int
        Training seeds.
    processes : int
        Worker processes evaluating a generation of differential evolution; TPE runs
        its trials one after the other in this process (each trial is conditioned on
        all before it, which is what makes it reproducible), so it needs 1.
    log : path, optional
        Progress log, one line per evaluation.
    seed : int
        Seed of the optimiser (TPE's sampler; DE's initial population and mutation).
    space, start : mapping, optional
        A box and first trial of one's own (:class:`FairObjective`).
    progress : callable, optional
        ``progress(evaluations_done, budget)`` after each evaluation.

    Returns
    -------
    dict
        ``plant``, ``controller``, ``optimiser``, ``budget``, ``evaluations``, ``keys``,
        ``bounds``, ``fixed``, ``best`` (the best feasible evaluation, or ``None``),
        ``rows`` (every evaluation, the first the starting point), ``wall_s``.
    """
    if optimiser not in OPTIMISERS:
        raise ValueError(f"optimiser {optimiser!r}: one of {', '.join(OPTIMISERS)}")
    if optimiser == "de" and (budget % POPULATION or budget < 2 * POPULATION):
        raise ValueError(f"budget {budget}: a multiple of {POPULATION}, at least "
                         f"{2 * POPULATION} for differential evolution")
    if optimiser == "tpe" and processes != 1:
        raise ValueError(f"processes {processes}: TPE runs its trials in order, in one "
                         "process (run plants or controllers side by side instead)")
    if budget < 1:
        raise ValueError(f"budget {budget}: at least 1 evaluation")
    objective = FairObjective(plant, controller, duration, seeds, space, start)
    logger = _Logger(log, f"{plant}/{controller}")
    rec = RecordingMap(objective, processes, logger, budget,
                       lambda row: f"cost={row['cost'] * 1e3:.4g} mm feasible={row['feasible']} "
                                   f"{row['gains']} {row['failure'] or ''}")
    rec.progress = progress
    t0 = time.perf_counter()
    try:
        if optimiser == "tpe":
            settings = _tpe(objective, rec, budget, seed)
        else:
            differential_evolution(objective, [objective.bounds[k] for k in objective.keys],
                                   init=initial_population(objective, seed),
                                   maxiter=budget // POPULATION - 1, tol=0.0, atol=0.0,
                                   polish=False, seed=seed, updating="deferred", workers=rec)
            settings = {"population": POPULATION, "generations": budget // POPULATION,
                        "init": "the starting point and a Latin hypercube",
                        "polish": False, "updating": "deferred"}
    finally:
        rec.close()
    rows = rec.rows[:budget]
    feasible = [r for r in rows if r["feasible"]]
    best = min(feasible, key=lambda r: r["cost"]) if feasible else None
    return {"plant": plant, "controller": controller, "optimiser": optimiser,
            "optimiser_settings": settings, "budget": budget,
            "evaluations": len(rows), "keys": list(objective.keys),
            "bounds": {k: list(v) for k, v in objective.bounds.items()},
            "log_keys": sorted(objective.log_keys),
            "fixed": {k: v for k, v in objective.fixed.items() if k not in objective.keys},
            "duration": duration, "seeds": list(seeds), "seed": seed, "best": best,
            "n_feasible": len(feasible), "rows": rows,
            "wall_s": round(time.perf_counter() - t0, 1)}


def starting_point(objective: FairObjective) -> np.ndarray:
    """The controller's starting point (:attr:`FairObjective.start`, by default
    :data:`FAIR_START`'s) in the search's coordinates (log10 of a log key), clipped to
    the box."""
    lo = np.array([objective.bounds[k][0] for k in objective.keys])
    hi = np.array([objective.bounds[k][1] for k in objective.keys])
    x = [objective.coordinate(k, objective.start[k]) for k in objective.keys]
    return np.clip(x, lo, hi)


def _tpe(objective: FairObjective, rec: RecordingMap, budget: int, seed: int) -> dict:
    """Run Optuna's TPE for ``budget`` trials, the first the starting point, each
    evaluated and recorded through ``rec``; return the sampler's settings."""
    optuna = require("optuna", "the fair tuning's TPE optimiser (hydroknee tune)")

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=TPE_STARTUP)
    study = optuna.create_study(sampler=sampler, direction="minimize")
    study.enqueue_trial(dict(zip(objective.keys, map(float, starting_point(objective)))))

    def trial_cost(trial) -> float:
        x = [trial.suggest_float(k, *objective.bounds[k]) for k in objective.keys]
        return rec(objective, [x])[0]

    study.optimize(trial_cost, n_trials=budget)
    return {"library": f"optuna {optuna.__version__}", "sampler": "TPESampler",
            "sampler_seed": seed, "n_startup_trials": TPE_STARTUP,
            "first_trial": "the starting point (FAIR_START)" if objective.declared_box
            else "the starting point (the space's [start], else the centre of its box)"}


def search_table(record: dict) -> str:
    """docs/search.md's table of one plant's fair searches (Markdown): per controller the
    budget, the feasible evaluations, the starting point's cost, the best cost and the
    best gains."""
    from ...fmt import sig

    lines = ["| controller | evaluations | feasible | start [mm] | best [mm] | at evaluation | "
             "best gains |", "|---|---|---|---|---|---|---|"]
    for name, s in record["searches"].items():
        start = s["rows"][0]
        start_cost = sig(start["cost"] * 1e3) if start["feasible"] else \
            f"infeasible ({start['failure']})"
        best = s["best"]
        gains = ", ".join(f"{k.split('.', 1)[1]} = {sig(v)}" for k, v in best["gains"].items()) \
            if best else "-"
        lines.append(f"| {name} | {s['evaluations']} | {s['n_feasible']} | {start_cost} | "
                     f"{sig(best['cost'] * 1e3) if best else '-'} | "
                     f"{best['evaluation'] if best else '-'} | {gains} |")
    return "\n".join(lines) + "\n"


def training_table(records: Sequence[dict]) -> str:
    """docs/comparison.md's table of the best training cost of each controller on each
    plant (Markdown, mm).

    The columns are the controllers of :data:`FAIR_CONTROLLERS` that some record
    searched (a controller no record has yet is left out); one a record lacks is "not
    tuned" there."""
    from ...fmt import sig

    names = [n for n in FAIR_CONTROLLERS if any(n in r["searches"] for r in records)]
    lines = ["| plant | " + " | ".join(names) + " |",
             "|---|" + "---|" * len(names)]
    for record in records:
        cells = []
        for name in names:
            if name not in record["searches"]:
                cells.append("not tuned")
                continue
            best = record["searches"][name]["best"]
            cells.append("no feasible point" if best is None else f"{sig(best['cost'] * 1e3)} mm")
        lines.append(f"| {record['plant']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
