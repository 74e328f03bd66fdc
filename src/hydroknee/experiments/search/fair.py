"""The fair tuning of the comparison (docs/comparison.md): every controller, the paper's
included, tuned by the same optimiser with the same budget, objective and constraints.

- optimiser: :func:`scipy.optimize.differential_evolution`, the project's search (the
  one behind the ``retuned`` and ``physical`` presets), with a population of
  :data:`POPULATION` points drawn by a Latin hypercube from a fixed seed plus the
  controller's starting point (:data:`FAIR_START`), ``budget // POPULATION``
  generations, no polishing: exactly ``budget`` evaluations for every controller;
- objective: the settled RMS error (after 1 s) over the training seeds
  (:data:`TRAINING_SEEDS`) on a 3 s horizon, mean over the seeds;
- constraints (hard, a penalty above every feasible cost): no event, ``|z1| < kb``
  over the whole run, and the command the retune searches bounded: the valve's rated
  flow ``kv max|u| <= 3e-4 m^3/s`` on the paper's plant (``retuned`` conditions; the
  paper's plant has no command limit), ``|u| <= 10 V`` after the settle time on the
  ``physical`` plant (whose valve clips the start); and every point passes
  :func:`hydroknee.validation.check` (errors).

The search spaces (:data:`FAIR_BOUNDS`, log10 of each key) are the retune's for the
backstepping laws (``sf``, ``of``, ``sf-noblf``, ``sf-dbi``) and ranges of the same
breadth for the PID and the LADRC (whose deadband inverse is on, the standard practice
with a known deadband). Run ``python -m hydroknee.experiments.search.fair`` to repeat a
search; the records are ``docs/search/fair-<plant>.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from ...params import with_controller
from ...presets import COMPARISON_PLANT, PRESET_OVERRIDES
from ...provenance import environment
from ...scenario import apply_overrides
from ...params import Config
from ...sim.simulate import simulate
from ...sim.step import StepError
from .common import SEARCH_DURATION, RecordingMap, _Logger, _round, _settled_rms
from .retune import (INFEASIBLE, PHYSICAL_BOUNDS, PHYSICAL_MAX_COMMAND, PHYSICAL_START,
                     RETUNE_BOUNDS, RETUNE_MAX_FLOW, RETUNE_START, _refused)

#: The plants of the comparison: the paper's model under the ``retuned`` conditions, and
#: the ``physical`` preset's plant.
FAIR_PLANTS = ("retuned", "physical")
#: The controllers tuned for the comparison.
FAIR_CONTROLLERS = ("sf", "of", "sf-noblf", "sf-dbi", "pid", "ladrc")
#: Seeds of the training runs (the held-out evaluation uses others).
TRAINING_SEEDS = (1, 2)
#: Points per generation of differential evolution.
POPULATION = 12

_PID_BOUNDS = {
    "controller.pid.kp": (0.0, 3.0),                        # 1 ... 1000 1/s
    "controller.pid.ki": (0.0, 5.0),                        # 1 ... 1e5 1/s^2
    "controller.pid.kd": (-3.0, 0.0),                       # 1e-3 ... 1
    "controller.pid.acceleration_feedforward": (-5.0, -1.0),  # 10 us ... 100 ms
}
_LADRC_BOUNDS = {
    "controller.ladrc.controller_bandwidth": (0.0, 3.0),      # 1 ... 1000 rad/s
    "controller.ladrc.observer_bandwidth": (1.0, 3.7),        # 10 ... 5000 rad/s
    "controller.ladrc.acceleration_feedforward": (-5.0, -1.0),  # 10 us ... 100 ms
}

#: Search box of each (plant, controller family), log10 of each dotted key.
FAIR_BOUNDS: dict[tuple[str, str], dict[str, tuple[float, float]]] = {
    ("retuned", "backstepping"): RETUNE_BOUNDS,
    ("physical", "backstepping"): PHYSICAL_BOUNDS,
    ("retuned", "pid"): _PID_BOUNDS, ("physical", "pid"): _PID_BOUNDS,
    ("retuned", "ladrc"): _LADRC_BOUNDS, ("physical", "ladrc"): _LADRC_BOUNDS,
}

#: The starting point placed in each initial population: the retune's own starting
#: points for the backstepping laws (not their results), the keys' defaults otherwise.
FAIR_START: dict[tuple[str, str], dict[str, float]] = {
    ("retuned", "backstepping"): RETUNE_START,
    ("physical", "backstepping"): PHYSICAL_START,
    ("retuned", "pid"): {"controller.pid.kp": 20.0, "controller.pid.ki": 100.0,
                         "controller.pid.kd": 0.01,
                         "controller.pid.acceleration_feedforward": 1e-3},
    ("retuned", "ladrc"): {"controller.ladrc.controller_bandwidth": 20.0,
                           "controller.ladrc.observer_bandwidth": 200.0,
                           "controller.ladrc.acceleration_feedforward": 1e-3},
}
FAIR_START[("physical", "pid")] = FAIR_START[("retuned", "pid")]
FAIR_START[("physical", "ladrc")] = FAIR_START[("retuned", "ladrc")]

#: What the PID and the LADRC hold fixed on top of the plant's preset.
BASELINE_FIXED = {"controller.deadband_inverse": True}


def family(controller: str) -> str:
    """``pid``, ``ladrc`` or ``backstepping``: which search box a controller uses."""
    return controller if controller in ("pid", "ladrc") else "backstepping"


def fixed_overrides(plant: str, controller: str) -> dict[str, object]:
    """What a search holds fixed: the plant preset's overrides (its gains are searched
    over when they are the controller's) with the comparison's conditions
    (:data:`hydroknee.presets.COMPARISON_PLANT`), and the deadband inverse for the
    baselines."""
    fixed = {**PRESET_OVERRIDES[plant], **COMPARISON_PLANT[plant]}
    if family(controller) != "backstepping":
        fixed.update(BASELINE_FIXED)
    return fixed


class FairObjective:
    """The cost of one point: mean settled RMS over the training seeds, or a penalty.

    Parameters
    ----------
    plant : str
        ``retuned`` or ``physical``.
    controller : str
        A named controller (:data:`FAIR_CONTROLLERS`).
    duration : float
        Horizon of the training runs [s].
    seeds : sequence of int
        Training seeds.
    """

    def __init__(self, plant: str, controller: str, duration: float = SEARCH_DURATION,
                 seeds: Sequence[int] = TRAINING_SEEDS):
        if plant not in FAIR_PLANTS:
            raise ValueError(f"plant {plant!r}: one of {', '.join(FAIR_PLANTS)}")
        self.plant = plant
        self.controller = controller
        self.bounds = FAIR_BOUNDS[(plant, family(controller))]
        self.keys = tuple(self.bounds)
        self.fixed = fixed_overrides(plant, controller)
        self.duration = float(duration)
        self.seeds = tuple(seeds)

    def overrides(self, x: Sequence[float]) -> dict[str, object]:
        """Dotted-key overrides of point ``x`` (gains rounded to 4 significant digits)."""
        gains = {k: float(f"{10.0 ** xi:.4g}") for k, xi in zip(self.keys, x)}
        return {**self.fixed, **gains}

    def config(self, overrides: dict[str, object]) -> Config:
        """The configuration of a point, the controller's switches set."""
        cfg = apply_overrides(Config(), {**overrides, "sim.duration": self.duration})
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
                m = simulate(config, seed=seed).metrics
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
        if self.plant == "physical":
            u = m["max_abs_u_settled"] if m["max_abs_u_settled"] is not None else m["max_abs_u"]
            if u > PHYSICAL_MAX_COMMAND:
                return "max_command", PHYSICAL_MAX_COMMAND / u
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
    start = FAIR_START[(objective.plant, family(objective.controller))]
    x0 = np.clip(np.log10([start[k] for k in objective.keys]), lo, hi)
    return np.vstack([x0, lo + lhs * (hi - lo)])


def fair_tune(plant: str, controller: str, *, budget: int = 240,
              duration: float = SEARCH_DURATION, seeds: Sequence[int] = TRAINING_SEEDS,
              processes: int = 2, log: str | os.PathLike | None = None,
              seed: int = 0) -> dict:
    """Tune one controller on one plant (see the module docstring).

    Parameters
    ----------
    plant, controller : str
        A plant of :data:`FAIR_PLANTS` and a named controller.
    budget : int
        Objective evaluations, a multiple of :data:`POPULATION`.
    duration : float
        Horizon of the training runs [s].
    seeds : sequence of int
        Training seeds.
    processes : int
        Worker processes evaluating a generation.
    log : path, optional
        Progress log, one line per evaluation.
    seed : int
        Seed of the initial population and of differential evolution.

    Returns
    -------
    dict
        ``plant``, ``controller``, ``budget``, ``evaluations``, ``keys``, ``bounds``,
        ``fixed``, ``best`` (the best feasible evaluation, or ``None``), ``rows`` (every
        evaluation), ``wall_s``.
    """
    if budget % POPULATION or budget < 2 * POPULATION:
        raise ValueError(f"budget {budget}: a multiple of {POPULATION}, at least "
                         f"{2 * POPULATION}")
    objective = FairObjective(plant, controller, duration, seeds)
    logger = _Logger(log, f"{plant}/{controller}")
    rec = RecordingMap(objective, processes, logger, budget,
                       lambda row: f"cost={row['cost'] * 1e3:.4g} mm feasible={row['feasible']} "
                                   f"{row['gains']} {row['failure'] or ''}")
    t0 = time.perf_counter()
    try:
        differential_evolution(objective, [objective.bounds[k] for k in objective.keys],
                               init=initial_population(objective, seed),
                               maxiter=budget // POPULATION - 1, tol=0.0, atol=0.0,
                               polish=False, seed=seed, updating="deferred", workers=rec)
    finally:
        rec.close()
    rows = rec.rows[:budget]
    feasible = [r for r in rows if r["feasible"]]
    best = min(feasible, key=lambda r: r["cost"]) if feasible else None
    return {"plant": plant, "controller": controller, "budget": budget,
            "evaluations": len(rows), "keys": list(objective.keys),
            "bounds": {k: list(v) for k, v in objective.bounds.items()},
            "fixed": {k: v for k, v in objective.fixed.items() if k not in objective.keys},
            "duration": duration, "seeds": list(seeds), "population": POPULATION,
            "seed": seed, "best": best, "n_feasible": len(feasible), "rows": rows,
            "wall_s": round(time.perf_counter() - t0, 1)}


def search_table(record: dict) -> str:
    """docs/search.md's table of one plant's fair searches (Markdown): per controller the
    budget, the feasible evaluations, the starting point's cost, the best cost and the
    best gains."""
    from ..report import sig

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
    plant (Markdown, mm)."""
    from ..report import sig

    lines = ["| plant | " + " | ".join(FAIR_CONTROLLERS) + " |",
             "|---|" + "---|" * len(FAIR_CONTROLLERS)]
    for record in records:
        cells = []
        for name in FAIR_CONTROLLERS:
            best = record["searches"][name]["best"]
            cells.append("no feasible point" if best is None else f"{sig(best['cost'] * 1e3)} mm")
        lines.append(f"| {record['plant']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m hydroknee.experiments.search.fair --plant P --out FILE.json``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", choices=FAIR_PLANTS, required=True)
    ap.add_argument("--controllers", default=",".join(FAIR_CONTROLLERS))
    ap.add_argument("--budget", type=int, default=240)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--log", default=None)
    args = ap.parse_args(argv)
    out = Path(args.out)
    record = {"plant": args.plant, "objective": "mean settled RMS of z1 over the training "
              "seeds", "environment": environment(), "searches": {}}
    if out.exists():
        record = json.loads(out.read_text())
    for name in args.controllers.split(","):
        if name in record["searches"]:
            continue
        record["searches"][name] = fair_tune(args.plant, name, budget=args.budget,
                                             processes=args.processes, log=args.log)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(json.dumps(record, indent=1, default=_json_default) + "\n")
        tmp.replace(out)


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    raise TypeError(type(obj))


if __name__ == "__main__":
    main()
