"""Which optimiser to tune with: the fair tuning's differential evolution against Optuna's
TPE, on the same objective, box, start point and budget, measured in one run.

The objective is :class:`hydroknee.experiments.tuning.fair.FairObjective` (the settled
RMS over training seeds 1 and 2, 3 s, the comparison's constraints as a penalty), the box
its log10 bounds, the first point of both the fair tuning's start point; both run by
:func:`hydroknee.experiments.tuning.fair.fair_tune` (``optimiser="de"`` and ``"tpe"``). Each optimiser
runs with several seeds of its own; the table gives the best feasible cost each found
within the budget and the median over seeds.

    python benchmarks/optimiser.py [--budget 96] [--seeds 0,1] [--write]

``--write`` replaces the "Optimiser" section of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import sys

import argparse
import os
import statistics
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
SECTION = "## Optimiser: differential evolution against Optuna TPE"
CASES = (("retuned", "pid"), ("retuned", "ladrc"), ("physical-2026a", "pid"))


def best_cost(plant, controller, budget, seed, optimiser):
    """Best feasible cost [m] (``None`` for none) and the number of feasible evaluations
    of one fair search."""
    from hydroknee.experiments.tuning.fair import fair_tune

    rec = fair_tune(plant, controller, budget=budget, optimiser=optimiser, processes=1,
                    seed=seed)
    return rec["best"]["cost"] if rec["best"] else None, rec["n_feasible"]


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
        for label, optimiser in (("differential evolution", "de"), ("Optuna TPE", "tpe")):
            t0 = time.perf_counter()
            res = [best_cost(plant, controller, args.budget, s, optimiser) for s in seeds]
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
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
