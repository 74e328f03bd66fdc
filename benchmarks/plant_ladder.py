"""Cost per step of each rung of the fidelity ladder, against the paper's rung.

Run ``python benchmarks/plant_ladder.py`` (``--write`` updates its section of
``benchmarks/RESULTS.md``; ``--smoke`` runs a tiny horizon that only checks that every
rung runs). Everything is measured in this one process run: the compiled kernel
:func:`hydroknee.sim.closed_loop.run_closed_loop` on the arrays of each rung of the ladder
with the ``physical-2026a`` preset's gains (state feedback) and one plant step, ``dt = 1e-5 s``
(the preset chooses its own, ``simulation.dt = "auto"``), the rungs interleaved in every round,
the median over rounds of the thread's CPU time per step (``time.thread_time``: the
machine is shared, and the time the run waited for a core is not its cost). Two loops:

- the law sampled every step (``controller.sample_period = dt``, the setting of rungs
  1-6), where the law's evaluation is part of every step;
- the law sampled at 1 kHz on every rung, where the plant is nearly all of the cost.

Target: the orifice rung with spool dynamics and friction (rung 6, which also has the
clamps) costs at most 1.5 times the paper's rung per step. Two rows more: the top rung
with the leg as the load (:data:`LEG`; target: at most 1.3 times the top rung per step,
issue 18, section 7), and the leg's code on the top rung's own trajectory
(:data:`LEG_CODE`), which tells the cost of the leg's kernels from that of the leg's
different trajectory; and the top rung with 1 % entrained air (:data:`AIR`, docs/fluid.md;
target: at most 1.3 times the top rung per step, the same issue and section). No number
here is asserted by a test: the machines are shared and noisy; the ratios are measured in
the same run.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
#: Heading of this script's section of RESULTS.md.
HEADING = "## Fidelity ladder: cost per step"
TARGET = 1.5
#: The leg as the load on the top rung (docs/exoskeleton.md): the default [leg], a 1 kg
#: rod, the law's model mass the leg's at the reference's mean angle. Target: at most
#: LEG_TARGET times the top rung per step (issue 18, section 7).
LEG = {"plant.load": "leg", "plant.mass": 1.0, "controller.mass": "leg"}
LEG_TARGET = 1.3
#: The leg's kernels on the top rung's trajectory: (G5') with J = 1e-7 kg m^2, no leg
#: mass and the preset's rod mass moves the rod as the paper's load does (within 1e-8 m,
#: tests/plant/test_leg.py), so the rung's saturation, cavitation and rod speed, and
#: with them the data-dependent costs (the library's exp and tanh by their argument),
#: are the top rung's: the difference is the cost of the leg's code alone.
LEG_CODE = {"plant.load": "leg", "leg.inertia": 1e-7, "leg.mass": 0.0}
#: Oil with 1 % entrained air on the top rung (docs/fluid.md), adiabatic (the default
#: polytropic exponent 1.4), with the 1 kPa floor that air needs (the floor alone costs
#: nothing: benchmarks/fluid.py). Target: at most AIR_TARGET times the top rung per step
#: (issue 18, section 7).
AIR = {"plant.air_fraction": 0.01, "plant.min_pressure": 1e3}
AIR_TARGET = 1.3


def _arrays(config):
    from hydroknee.disturbance import random_samples, steps_per_draw
    from hydroknee.params import with_controller
    from hydroknee.sensors import noise_samples
    from hydroknee import layout as L
    from hydroknee.sim.packing import (initial_state, n_samples, n_steps, pack,
                                       sampler_state)
    from hydroknee.sim.simulate import resolve_step

    config = resolve_step(with_controller(config, "sf"))[0]  # an automatic dt chosen
    steps = n_steps(config)
    per_draw = steps_per_draw(config.disturbance, config.simulation.dt)
    return dict(p=pack(config), X=initial_state(config), S=sampler_state(config),
                rand=random_samples(config.disturbance, steps, per_draw, config.simulation.seed),
                noise=noise_samples(config.sensor, n_samples(config), config.simulation.seed),
                steps=steps, per_draw=per_draw,
                log_every=config.simulation.log_every,
                log=np.zeros((steps // config.simulation.log_every + 2, L.N_CHANNELS)),
                acc=np.zeros(L.N_ACC))


def _time_one(a) -> tuple[float, int]:
    """One run of the compiled loop on the arrays ``a``: ``(seconds, steps)``, the
    seconds the calling thread spent on a core (``time.thread_time``: on the shared
    machine the time it waited for one is not the step's cost)."""
    from hydroknee.sim.closed_loop import init_accumulators, run_closed_loop

    X, S, acc = a["X"].copy(), a["S"].copy(), a["acc"]
    init_accumulators(acc)
    t0 = time.thread_time()
    status, step, _ = run_closed_loop(X, S, a["p"], a["rand"], a["noise"], 0, a["steps"] + 1,
                                      a["steps"], a["per_draw"], a["log_every"], a["log"], 0,
                                      acc)
    wall = time.thread_time() - t0
    if status != 0:
        raise RuntimeError(f"the benchmark run stopped (status {status}) at step {step}")
    return wall, a["steps"]


def measure(duration: float, rounds: int) -> dict:
    """Median ns per step of every rung, in both loops."""
    from hydroknee.experiments.ladder import RUNGS, rung_configs
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    # one plant step for every rung and loop, so that the rungs' costs per step compare
    base = apply_overrides(get("physical-2026a"), {"simulation.duration": duration, "simulation.dt": 1e-5})
    loops = {}
    for label, period in (("law every step", None), ("law at 1 kHz", 1e-3)):
        cfgs = rung_configs(base)
        top = cfgs[-1]
        cfgs += [apply_overrides(top, LEG), apply_overrides(top, LEG_CODE),  # with the leg
                 apply_overrides(top, AIR)]  # with air
        if period is not None:
            cfgs = [apply_overrides(c, {"controller.sample_period": period}) for c in cfgs]
        else:
            cfgs = [apply_overrides(c, {"controller.sample_period": c.simulation.dt,
                                        "sensor.velocity": "exact",
                                        "sensor.position_resolution": 0.0,
                                        "sensor.pressure_noise": 0.0}) for c in cfgs]
        arrays = [_arrays(c) for c in cfgs]
        for a in arrays:  # compile and warm up
            _time_one(a)
        times = [[] for _ in arrays]
        for _ in range(rounds):
            for i, a in enumerate(arrays):
                wall, steps = _time_one(a)
                times[i].append(wall / steps * 1e9)
        names = [r.name for r in RUNGS] + ["leg", "leg code", "air"]
        loops[label] = {n: statistics.median(t) for n, t in zip(names, times)}
    return loops


def table(loops: dict) -> str:
    from hydroknee.experiments.ladder import RUNGS

    labels = list(loops)
    lines = ["| rung | " + " | ".join(f"{lab}: ns/step | vs paper" for lab in labels) + " |",
             "|---|" + "---|---|" * len(labels)]
    for i, r in enumerate(RUNGS):
        cells = []
        for lab in labels:
            ns = loops[lab][r.name]
            cells += [f"{ns:.0f}", f"{ns / loops[lab]['paper']:.2f}x"]
        lines.append(f"| {i + 1}. {r.name} | " + " | ".join(cells) + " |")
    top = RUNGS[-1].name
    for name, label in (("leg", 'top rung with plant.load = "leg"'),
                        ("leg code", "the leg's code on the top rung's trajectory "
                                     "(J = 1e-7 kg m², no leg mass)"),
                        ("air", "top rung with 1 % air (plant.air_fraction = 0.01, "
                                "1 kPa floor)")):
        cells = []
        for lab in labels:
            ns = loops[lab][name]
            cells += [f"{ns:.0f}", f"{ns / loops[lab]['paper']:.2f}x"]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    verdicts, legs, code, airs = [], [], [], []
    for lab in labels:
        ratio = loops[lab]["friction"] / loops[lab]["paper"]
        verdicts.append(f"{lab}: {ratio:.2f}x ({'met' if ratio <= TARGET else 'NOT met'})")
        leg = loops[lab]["leg"] / loops[lab][top]
        legs.append(f"{lab}: {leg:.2f}x ({'met' if leg <= LEG_TARGET else 'NOT met'})")
        code.append(f"{lab}: {loops[lab]['leg code'] / loops[lab][top]:.2f}x")
        air = loops[lab]["air"] / loops[lab][top]
        airs.append(f"{lab}: {air:.2f}x ({'met' if air <= AIR_TARGET else 'NOT met'})")
    return ("\n".join(lines) + "\n\norifice + spool + clamps + friction (rung 6) / paper "
            f"(rung 1), target <= {TARGET}x: " + "; ".join(verdicts)
            + f"\n\nthe leg on the top rung / the top rung ({top}), target <= "
            f"{LEG_TARGET}x: " + "; ".join(legs)
            + "\n\nthe leg's code alone, on the top rung's trajectory / the top rung: "
            + "; ".join(code)
            + f"\n\n1 % air on the top rung / the top rung, target <= {AIR_TARGET}x: "
            + "; ".join(airs))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--smoke", action="store_true", help="tiny horizon, one round")
    ap.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = ap.parse_args(argv)
    duration, rounds = (0.02, 1) if args.smoke else (args.duration, args.rounds)
    load = os.getloadavg()[0]  # the machine is shared: what else ran at the start
    loops = measure(duration, rounds)
    body = table(loops)
    machine = (f"{platform.machine()}, {os.cpu_count()} cores, Python "
               f"{platform.python_version()}, load average {load:.1f} at the start")
    text = (f"{HEADING}\n\nWritten by `python benchmarks/plant_ladder.py --write`: the "
            f"compiled loop with the `physical-2026a` preset's gains (sf, {duration:g} s at "
            f"dt = 1e-5 s) on every rung of the ladder, the rungs interleaved, median of "
            f"{rounds} rounds of the thread's CPU time per step; {machine}.\n\n{body}\n")
    print(text)
    if args.write and not args.smoke:
        print(f"wrote {write_section(HEADING, text)}")


if __name__ == "__main__":
    sys.exit(main())
