"""Cost per step of the fluid with entrained air, against the constant modulus.

Run ``python benchmarks/fluid.py`` (``--write`` updates its section of
``benchmarks/RESULTS.md``; ``--smoke`` runs a tiny horizon that only checks that it runs).
Everything is measured in this one process run, as in ``benchmarks/plant_ladder.py`` (whose
array builder and timer it uses): the compiled kernel
:func:`hydroknee.sim.closed_loop.run_closed_loop` on the ``physical-2026a`` preset's arrays (sf,
the law sampled at 1 kHz, one plant step ``dt = 1e-5 s`` for all), the cases interleaved
in every round, the median over rounds of the thread's CPU time per step. The cases:

- ``physical-2026a``: the preset, the constant modulus (``plant.air_fraction = 0``, the code
  path of (2)) and its 0 Pa floor;
- ``floor 1 kPa``: the same with the floor that air needs (``plant.min_pressure = 1e3``);
- ``1 % air``: that floor and ``plant.air_fraction = 0.01`` (docs/fluid.md), with the
  default polytropic exponent 1.4;
- ``1 % air, n = 1``: the same air compressed isothermally, whose (F1) needs no power.

Target: ``1 % air`` costs at most 1.3 times ``physical-2026a`` per step. No number here is
asserted by a test: the machines are shared and noisy; the ratios are measured in the same
run.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
from plant_ladder import _arrays, _time_one  # noqa: E402

#: Heading of this script's section of RESULTS.md.
HEADING = "## Fluid with entrained air: cost per step"
TARGET = 1.3
CASES = {
    "physical-2026a": {},
    "floor 1 kPa": {"plant.min_pressure": 1e3},
    "1 % air": {"plant.min_pressure": 1e3, "plant.air_fraction": 0.01},
    "1 % air, n = 1": {"plant.min_pressure": 1e3, "plant.air_fraction": 0.01,
                       "plant.polytropic_exponent": 1.0},
}


def measure(duration: float, rounds: int) -> dict:
    """Median ns per step of every case."""
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    base = apply_overrides(get("physical-2026a"), {"simulation.duration": duration,
                                             "simulation.dt": 1e-5})
    arrays = {name: _arrays(apply_overrides(base, over)) for name, over in CASES.items()}
    for a in arrays.values():  # compile and warm up
        _time_one(a)
    times = {name: [] for name in arrays}
    for _ in range(rounds):
        for name, a in arrays.items():
            wall, steps = _time_one(a)
            times[name].append(wall / steps * 1e9)
    return {name: statistics.median(t) for name, t in times.items()}


def table(ns: dict) -> str:
    lines = ["| case | ns/step | vs physical-2026a |", "|---|---|---|"]
    for name, value in ns.items():
        lines.append(f"| {name} | {value:.0f} | {value / ns['physical-2026a']:.2f}x |")
    ratio = ns["1 % air"] / ns["physical-2026a"]
    return ("\n".join(lines) + f"\n\n1 % air / physical-2026a, target <= {TARGET}x: {ratio:.2f}x "
            f"({'met' if ratio <= TARGET else 'NOT met'})")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--smoke", action="store_true", help="tiny horizon, one round")
    ap.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = ap.parse_args(argv)
    duration, rounds = (0.02, 1) if args.smoke else (args.duration, args.rounds)
    load = os.getloadavg()[0]  # the machine is shared: what else ran at the start
    body = table(measure(duration, rounds))
    machine = (f"{platform.machine()}, {os.cpu_count()} cores, Python "
               f"{platform.python_version()}, load average {load:.1f} at the start")
    text = (f"{HEADING}\n\nWritten by `python benchmarks/fluid.py --write`: the compiled "
            f"loop on the `physical-2026a` preset (sf, the law at 1 kHz, {duration:g} s at "
            f"dt = 1e-5 s), the cases interleaved, median of {rounds} rounds of the "
            f"thread's CPU time per step; "
            f"{machine}.\n\n{body}\n")
    print(text)
    if args.write and not args.smoke:
        print(f"wrote {write_section(HEADING, text)}")


if __name__ == "__main__":
    sys.exit(main())
