"""Which optimiser to tune with: the fair tuning's differential evolution against Optuna's
TPE, on the same objective, box, start point and budget, measured in one run.

The objective is :class:`hydroknee.experiments.search.fair.FairObjective` (the settled
RMS over training seeds 1 and 2, 3 s, the comparison's constraints as a penalty), the box
its log10 bounds, the first point of both the fair tuning's start point. Each optimiser
runs with several seeds of its own; the table gives the best feasible cost each found
within the budget and the median over seeds.

    python benchmarks/optimiser.py [--budget 96] [--seeds 0,1] [--write]

``--write`` replaces the "Optimiser" section of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SECTION = "## Optimiser: differential evolution against Optuna TPE"
CASES = (("retuned", "pid"), ("retuned", "ladrc"), ("physical", "pid"))


def de_best(plant, controller, budget, seed):
    from hydroknee.experiments.search.fair import fair_tune

    rec = fair_tune(plant, controller, budget=budget, processes=1, seed=seed)
    return rec["best"]["cost"] if rec["best"] else None, rec["n_feasible"]


def tpe_best(plant, controller, budget, seed):
    import optuna

    from hydroknee.experiments.search.fair import (FAIR_START, FairObjective,
                                                   family)

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    obj = FairObjective(plant, controller)
    start = FAIR_START[(plant, family(controller))]
    best, n_feasible = None, 0

    def trial_cost(trial):
        nonlocal best, n_feasible
        x = [trial.suggest_float(k, *obj.bounds[k]) for k in obj.keys]
        row = obj.details(x)
        if row["feasible"]:
            n_feasible += 1
            best = row["cost"] if best is None else min(best, row["cost"])
        return row["cost"]

    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    lo = {k: obj.bounds[k][0] for k in obj.keys}
    hi = {k: obj.bounds[k][1] for k in obj.keys}
    study.enqueue_trial({k: float(np.clip(np.log10(start[k]), lo[k], hi[k]))
                         for k in obj.keys})
    study.optimize(trial_cost, n_trials=budget)
    return best, n_feasible


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=96, help="evaluations per run (x12)")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    out = [SECTION, "",
           f"`python benchmarks/optimiser.py --budget {args.budget} --seeds {args.seeds}` on "
           f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start. The "
           "fair tuning's objective (settled RMS over training seeds 1 and 2, 3 s, "
           "constraints as a penalty), box and start point; best feasible cost found within "
           "the budget [µm] per optimiser seed.", "",
           "| plant | controller | optimiser | " + " | ".join(f"seed {s}" for s in seeds)
           + " | median | feasible evaluations | wall [s] |",
           "|---|---|---|" + "---|" * (len(seeds) + 3)]
    verdict = []
    for plant, controller in CASES:
        medians = {}
        for label, fn in (("differential evolution", de_best), ("Optuna TPE", tpe_best)):
            t0 = time.perf_counter()
            res = [fn(plant, controller, args.budget, s) for s in seeds]
            wall = time.perf_counter() - t0
            costs = [c for c, _ in res]
            ok = [c for c in costs if c is not None]
            med = statistics.median(ok) if len(ok) == len(costs) else None
            medians[label] = med
            cells = " | ".join("none" if c is None else f"{c * 1e6:.3g}" for c in costs)
            out.append(f"| {plant} | {controller} | {label} | {cells} | "
                       f"{'–' if med is None else f'{med * 1e6:.3g}'} | "
                       f"{', '.join(str(n) for _, n in res)} | {wall:.0f} |")
        de, tpe = medians["differential evolution"], medians["Optuna TPE"]
        if de is not None and tpe is not None:
            verdict.append(f"{controller} on {plant}: the median of "
                           f"{'TPE' if tpe < de else 'differential evolution'} is lower "
                           f"({min(de, tpe) * 1e6:.3g} against {max(de, tpe) * 1e6:.3g} µm)")
    out += ["", "; ".join(verdict) + "." if verdict else "No verdict: an optimiser found "
            "no feasible point for some seed."]
    text = "\n".join(out) + "\n"
    print(text)
    if args.write:
        path = HERE / "RESULTS.md"
        old = path.read_text()
        if SECTION in old:
            head, _, rest = old.partition(SECTION)
            nxt = rest.find("\n## ")
            old = head.rstrip("\n") + "\n\n" + (rest[nxt + 1:] if nxt >= 0 else "")
        path.write_text(old.rstrip("\n") + "\n\n" + text)


if __name__ == "__main__":
    main()
