"""The cost of a control law written in Python over the built-in loop, per sample.

::

    python benchmarks/python_controller.py [--write] [--smoke]

On the ``physical-2026a`` preset (1 kHz control, the automatic plant step) it times, in this
one process and interleaved, ``hydroknee.sim.simulate.simulate`` with

- the built-in open-loop controller (a constant 0 V command: the compiled loop with a
  law that costs nothing);
- a trivial Python law returning 0 V (``Trivial`` below, by its import path
  ``__main__:Trivial``): the same run, bit for bit, with Python called once per sample;
- the same with a ``state()`` method (one logged column);
- a law offering a numba-compiled ``step_array`` returning 0 V (``TrivialCompiled``):
  the whole loop compiled, the same run bit for bit;
- the same with one logged state (``state_columns``).

The added cost per sample is the difference of the medians divided by the samples.
``--write`` replaces the "Python controller" section of benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
SECTION = "## Python controller: the cost per sample"
#: The target of issue 19: at most this much added per sample [us].
TARGET_US = 5.0
#: The target for a law compiled with numba (step_array): less than this added [us].
TARGET_COMPILED_US = 1.0


class Trivial:
    """A law that commands 0 V."""

    def __init__(self, params, sample_period):
        pass

    def reset(self, seed):
        pass

    def step(self, t, y):
        return 0.0


class TrivialWithState(Trivial):
    """The same, with one logged state."""

    def state(self):
        return {"zero": 0.0}


def _zero_step(t, y, state):
    """0 V, compiled by numba in :func:`main`."""
    return 0.0


class TrivialCompiled:
    """A law that commands 0 V from a numba-compiled ``step_array``."""

    step_array = None  # set in main(), where numba is imported

    def __init__(self, params, sample_period):
        pass

    def reset(self, seed):
        pass

    def initial_state(self):
        import numpy as np

        return np.zeros(1)


class TrivialCompiledWithState(TrivialCompiled):
    """The same, with one logged state."""

    state_columns = {"zero": 0}


def _time(simulate, cfg, name) -> float:
    t0 = time.perf_counter()
    simulate(cfg, name)
    return time.perf_counter() - t0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=2.0, help="simulated time [s]")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--smoke", action="store_true", help="a tiny run that checks the paths")
    args = ap.parse_args(argv)
    duration, repeats = (0.02, 1) if args.smoke else (args.duration, args.repeats)

    import numba
    import numpy as np

    from hydroknee import presets
    from hydroknee.scenario import apply_overrides
    from hydroknee.sim.simulate import simulate
    from hydroknee.sim.simulate import resolve_step

    cfg = apply_overrides(presets.get("physical-2026a"), {"simulation.duration": duration})
    cfg = resolve_step(cfg.with_controller("open-loop"))[0]  # the step chosen once
    TrivialCompiled.step_array = numba.njit(_zero_step)
    names = ("open-loop", "__main__:Trivial", "__main__:TrivialWithState",
             "__main__:TrivialCompiled", "__main__:TrivialCompiledWithState")
    runs = [simulate(cfg, n) for n in names]  # loads (and compiles) the code
    for run in runs[1:]:
        assert np.array_equal(runs[0].series["x1"], run.series["x1"]), "the runs differ"
        assert run.metrics["event"] is None
    load = os.getloadavg()[0]
    times = {n: [] for n in names}
    for _ in range(repeats):
        for n in names:
            times[n].append(_time(simulate, cfg, n))
    load_end = os.getloadavg()[0]
    samples = round(duration / cfg.controller.sample_period)
    N = round(cfg.controller.sample_period / cfg.simulation.dt)
    us = {n: 1e6 * statistics.median(v) / samples for n, v in times.items()}
    # each law's added time: the median over the rounds of its run minus the built-in
    # run of the same round (interleaved, so a change of the machine's load between
    # rounds cancels)
    added, added_state, added_jit, added_jit_state = (
        1e6 * statistics.median(a - b for a, b in zip(times[n], times[names[0]])) / samples
        for n in names[1:])
    ratio = added / added_jit if added_jit > 0 else float("inf")
    lines = [
        SECTION,
        "",
        f"Written by `python benchmarks/python_controller.py --write`: `hydroknee.sim."
        f"simulate.simulate` on the `physical-2026a` preset, {duration:g} s at 1 kHz control "
        f"({samples} samples), plant step {cfg.simulation.dt:g} s ({N} RK4 steps per "
        f"sample), {repeats} interleaved rounds, medians (the added time: the median over "
        f"the rounds of the law's run minus the built-in run of the same round); "
        f"{platform.machine()}, Python "
        f"{platform.python_version()}, 2 cores shared with other jobs (load average "
        f"{load:.1f} at the start, {load_end:.1f} at the end).",
        "",
        "| law | us per sample | added over the built-in loop [us] |",
        "|---|---|---|",
        f"| built-in `open-loop` (0 V, compiled) | {us[names[0]]:.2f} | - |",
        f"| Python `step` returning 0 V | {us[names[1]]:.2f} | {added:.2f} |",
        f"| the same with `state()` (one column) | {us[names[2]]:.2f} | {added_state:.2f} |",
        f"| numba-compiled `step_array` returning 0 V | {us[names[3]]:.2f} | "
        f"{added_jit:.2f} |",
        f"| the same with `state_columns` (one column) | {us[names[4]]:.2f} | "
        f"{added_jit_state:.2f} |",
        "",
        f"Target <= {TARGET_US:g} us added per sample by a trivial Python law: "
        f"{added:.2f} us ({'met' if added <= TARGET_US else 'not met'}). Target < "
        f"{TARGET_COMPILED_US:g} us added per sample by a numba-compiled law: "
        f"{added_jit:.2f} us ({'met' if added_jit < TARGET_COMPILED_US else 'not met'}), "
        + (f"{ratio:.1f} times less than the Python `step`'s" if added_jit > 0 else
           "within the timing noise of zero") + ". The runs are the same bit "
        "for bit; the Python law's difference is the Python call, the measurement handed "
        "to it as a dict, and one kernel call per sample instead of one per run; the "
        "compiled law's is one call of the kernel per sample from compiled code, the "
        "array y filled, and the call of the law through a function pointer.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write and not args.smoke:
        write_section(SECTION, text)


if __name__ == "__main__":
    sys.exit(main())
