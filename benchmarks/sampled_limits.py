"""Where the sampled law stops working: the sample period at which each constrained
controller of the ``retuned`` preset first stops at an event, per delay, against the
analytic bound of the sampled loop (hydroknee.validation.sampled_stability_bound).

State feedback is scanned in steps of 5 % of the bound kT = 2 sin(pi / (2 (2d + 1)))
(k = k3 = 6073 1/s, the fastest loop), output feedback on a grid of T/epsilon; each run
is 1.5 s (the instabilities show within 0.8 s), seed 0. Prints a Markdown table. The
thresholds of hydroknee.validation (SAMPLED_ERROR_FRACTION, OBSERVER_SAMPLE_LIMIT) are
read off this table (docs/sampled-data.md).

    python benchmarks/sampled_limits.py
"""

from __future__ import annotations

import numpy as np

from hydroknee import simulate
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee.validation import sampled_law_limit, sampled_stability_bound
from hydroknee.scenario import Scenario

HORIZON = 1.5


def _run(name, T, d):
    cfg = apply_overrides(get("retuned"), {"simulation.duration": HORIZON,
                                           "controller.sample_period": T,
                                           "controller.delay_samples": d})
    return simulate(cfg, name)


def main():
    base = get("retuned")
    k, what, _ = sampled_law_limit(base, ["sf"])
    eps = base.controller.backstepping.observer_epsilon
    print(f"retuned preset: fastest loop {what} = {k:g} 1/s, epsilon = {eps:g} s, "
          f"{HORIZON:g} s runs, seed 0\n")
    print("| controller | delay | bound kT | last stable | first stopped | event |")
    print("|---|---|---|---|---|---|")
    for d in (0, 1, 2):
        bound = sampled_stability_bound(d)
        last = None
        for frac in np.arange(0.5, 1.3, 0.05):
            T = round(frac * bound / k / 1e-5) * 1e-5
            r = _run("sf", T, d)
            if r.stopped_early:
                print(f"| sf | {d} | {bound:.3f} | kT = {last} ({last / bound:.2f} of the "
                      f"bound) | kT = {k * T:.3f} ({k * T / bound:.2f}) | "
                      f"{r.metrics['event']['type']} |" if last else
                      f"| sf | {d} | {bound:.3f} | - | kT = {k * T:.3f} | "
                      f"{r.metrics['event']['type']} |")
                break
            last = round(k * T, 3)
    for d in (0, 1):
        last = None
        for T in (1e-5, 2e-5, 3e-5, 4e-5, 5e-5, 6e-5, 8e-5, 1e-4):
            r = _run("of", T, d)
            ratio = (d + 1) * T / eps
            if r.stopped_early:
                print(f"| of | {d} | - | (d+1) T/eps = {last:.3f} | (d+1) T/eps = "
                      f"{ratio:.3f} | {r.metrics['event']['type']} |")
                break
            last = ratio


if __name__ == "__main__":
    main()
