"""``hydroknee identify``'s speed and the calibration of its intervals.

Run ``python benchmarks/identify.py`` (``--write`` updates its section of
``benchmarks/RESULTS.md``; ``--smoke`` runs a 0.5 s record with two parameters, which
only checks that it runs; ``--coverage N`` adds the longer coverage study: N noise draws
of a 2 s record, four parameters).

- **Speed**: a 10 s multisine record at 1 kHz (``hydroknee experiment``'s design on the
  ``physical-2026a`` preset, 1-40 Hz, 3 V) simulated on a hidden truth with eight values away
  from the preset's, recorded with the preset's 1 um encoder and 10 kPa pressure noise
  (:func:`hydroknee.experiments.identify_data.synthetic_record`), then fitted from the
  preset's values (:func:`hydroknee.experiments.identify.identify`, single shooting, one
  start). Target: under 60 s on this machine. The wall time, the simulations, each
  value's error and whether its 95 % interval holds the truth are printed.
- **Coverage** (``--coverage``): how often each parameter's 95 % interval holds the
  truth over seeded noise draws (the suite's test runs 20 draws of a 0.4 s record with
  two parameters).

No number here is asserted by a test: the machine is shared and noisy.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)

#: Heading of this script's section of RESULTS.md.
HEADING = "## identify: a 10 s record, eight parameters"
TARGET = 60.0
RATED = 0.0003333333333333333
#: The hidden truth of the speed case: eight values away from the physical-2026a preset's.
TRUTH = {"plant.bulk_modulus": 1.25e9, "plant.rated_flow": 1.15 * RATED,
         "plant.internal_leakage": 3e-13, "plant.coulomb_friction": 55.0,
         "plant.stribeck_friction": 15.0, "plant.spool_bandwidth": 110.0,
         "plant.mass": 12.0, "plant.damping": 1300.0}


def case(tmp: Path, duration: float, keys, seed: int = 0, starts_at_truth: bool = False,
         max_nfev: int = 30):
    """Design, record and fit one case; ``(seconds, identification, truth)``."""
    from hydroknee.experiments.excitation import design
    from hydroknee.experiments.identify import identify
    from hydroknee.experiments.identify_data import read_record, synthetic_record
    from hydroknee.experiments.identify_fit import parse_fit
    from hydroknee.presets import get
    from hydroknee.scenario import Scenario, apply_overrides
    from hydroknee.sim.simulate import simulate

    base = apply_overrides(get("physical-2026a"), {"sensor.pressure_noise": 1e4,
                                             "sensor.position_resolution": 1e-6})
    d = design(base, "multisine", 3.0, (1.0, 40.0), duration, 1000.0,
               tmp / f"input-{duration}.csv")
    sc = Scenario(**{**dict(d.config), "preset": "physical-2026a"})
    truth = {k: TRUTH[k] for k in keys}
    run = simulate(apply_overrides(sc, truth))
    path = tmp / f"rig-{duration}-{seed}.csv"
    synthetic_record(run.series, path, position_resolution=1e-6, pressure_noise=1e4,
                     seed=seed)
    model = apply_overrides(sc, truth) if starts_at_truth else sc
    boxes = parse_fit([",".join(keys)], model)
    rec = read_record(str(path))
    t0 = time.perf_counter()
    ident = identify(model, rec, boxes, max_nfev=max_nfev)
    return time.perf_counter() - t0, ident, truth


def speed_table(seconds, ident, truth) -> str:
    r = ident.result
    lines = ["| parameter | truth | fitted | error | 95 % interval | holds the truth |",
             "|---|---|---|---|---|---|"]
    for b, v, (lo, hi) in zip(r.boxes, r.values, r.intervals):
        t = truth[b.key]
        lines.append(f"| `{b.key}` | {t:.4g} | {v:.5g} | {100 * (v / t - 1):+.3f} % | "
                     f"{lo:.5g} to {hi:.5g} | {'yes' if lo <= t <= hi else 'no'} |")
    fits = ", ".join(f"{n} {p:.2f} %" for n, p in ident.fit_percent.items())
    return ("\n".join(lines) + f"\n\n{seconds:.1f} s wall, {r.runs} simulations, residual "
            f"scale {r.scale:.3g}, fit {fits}; target < {TARGET:g} s: "
            f"{'met' if seconds < TARGET else 'NOT met'}")


def coverage(tmp: Path, draws: int, duration: float = 2.0) -> str:
    keys = ["plant.bulk_modulus", "plant.rated_flow", "plant.internal_leakage",
            "plant.coulomb_friction"]
    hits = dict.fromkeys(keys, 0)
    for seed in range(draws):
        _, ident, truth = case(tmp, duration, keys, seed=seed, starts_at_truth=True,
                               max_nfev=10)
        for b, (lo, hi) in zip(ident.result.boxes, ident.result.intervals):
            hits[b.key] += lo <= truth[b.key] <= hi
    lines = ["| parameter | intervals holding the truth |", "|---|---|"]
    lines += [f"| `{k}` | {h} of {draws} |" for k, h in hits.items()]
    return (f"Coverage: {draws} noise draws of a {duration:g} s record, four parameters, "
            "the fit started at the truth:\n\n" + "\n".join(lines))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="the record's length [s]")
    ap.add_argument("--coverage", type=int, default=0, help="noise draws of the coverage study")
    ap.add_argument("--smoke", action="store_true", help="a 0.5 s record, two parameters")
    ap.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = ap.parse_args(argv)
    keys = list(TRUTH)[:2] if args.smoke else list(TRUTH)
    duration = 0.5 if args.smoke else args.duration
    with tempfile.TemporaryDirectory() as tmp:
        seconds, ident, truth = case(Path(tmp), duration, keys)
        body = speed_table(seconds, ident, truth)
        if args.coverage:
            body += "\n\n" + coverage(Path(tmp), args.coverage)
    machine = f"{platform.machine()}, Python {platform.python_version()}"
    text = (f"{HEADING}\n\nWritten by `python benchmarks/identify.py --write"
            + (f" --coverage {args.coverage}" if args.coverage else "")
            + f"`: a {duration:g} s multisine record at 1 kHz on the `physical-2026a` preset with "
            f"{len(keys)} values hidden, recorded with a 1 um encoder and 10 kPa pressure "
            f"noise, fitted from the preset's values (single shooting, one start); "
            f"{machine}.\n\n{body}\n")
    print(text)
    if args.write and not args.smoke:
        print(f"wrote {write_section(HEADING, text)}")


if __name__ == "__main__":
    sys.exit(main())
