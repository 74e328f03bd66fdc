"""The checks of the controllers that are not a law's own: the PID, LADRC and
sliding-mode baselines' sample period and sampled position loop (from the loop gains
their declarations state) and the open-loop controller (its input signal). The
backstepping law's own checks (its initial barrier error, the paper's stability
conditions and its sampled loop) are declared in its module, :mod:`hydroknee.control.law`,
and a user's law's (its sample period and import path) in
:mod:`hydroknee.control.python_law` (:attr:`hydroknee.control.declaration.Law.checks`);
:mod:`hydroknee.validation.registry` runs them at their stages.

Each check runs only for the selected controllers of its law
(:func:`hydroknee.analysis.rates.selected_controllers`).
"""

from __future__ import annotations

import math

from ..analysis.rates import baselines, sampled_stability_bound
from ..control.law import (OBSERVER_SAMPLE_LIMIT, SAMPLED_ERROR_FRACTION,  # noqa: F401
                           SAMPLED_WARNING_FRACTION, STABILITY_OUTPUT, STABILITY_STATE)
from ..control.registry import LAWS
from ..input_table import input_problems
from ..scenario import Problem
from .context import Check, Context

# -- the PID, LADRC and sliding-mode baselines --


def _baseline_sampling(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    ct = sc.controller
    base = baselines(ctx.selected)
    if not base:
        return []
    T, d = ct.sample_period, ct.delay_samples
    names = ", ".join(base)
    if T == 0.0:
        return [Problem(
            "controller.sample_period", T, "> 0 s, a whole multiple of simulation.dt",
            f"the baselines ({names}) are sampled-data laws only; continuous control (0) "
            "is implemented for the backstepping law of section 3")]
    problems = []
    bound = sampled_stability_bound(d)
    kinds = {s["kind"] for s in base.values()}
    limit = SAMPLED_ERROR_FRACTION * bound / T  # the largest loop gain accepted [1/s]
    # each sampled law's position loop gain, as its declaration states it
    # (hydroknee.control.registry)
    loops = [(g.key, g.value(ct), g.rate(ct), g.what, g.requirement(ct, limit), g.depends)
             for kind, law in LAWS.items() if kind in kinds
             for g in (law.loop_gain,) if g is not None]
    for key, value, rate, what, requirement, own in loops:
        kT = rate * T
        if kT >= SAMPLED_ERROR_FRACTION * bound:
            depends = ("controller.sample_period", "controller.delay_samples", key) + own
            problems.append(Problem(
                key, value, f"{requirement} at controller.sample_period = {T!r} s",
                f"the sampled position loop e[n+1] = e[n] - kT e[n-d] of {names} is unstable "
                f"from kT = {bound:.3g}: {what} times the sample period is {kT:.3g} "
                f"(refused from {SAMPLED_ERROR_FRACTION:g} of the bound)",
                depends=depends))
    return problems


# -- the open-loop controller --


def _open_loop_input(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    if not any(s.get("open_loop") for s in ctx.selected.values()):
        return []
    problems = []
    T = sc.controller.sample_period
    if T == 0.0:
        problems.append(Problem(
            "controller.sample_period", T, "> 0 s, a whole multiple of simulation.dt",
            "the open-loop input is applied by the sampler, as a DAC would; continuous "
            "control (0) evaluates a law on the state, which the open-loop controller has "
            "not"))
    inp = sc.input
    if inp.kind in ("sine", "chirp"):
        f_max = max(inp.frequency, inp.frequency_end) if inp.kind == "chirp" else inp.frequency
        key = "input.frequency_end" if inp.kind == "chirp" and inp.frequency_end >= \
            inp.frequency else "input.frequency"
        if T > 0.0 and f_max >= 0.5 / T:
            problems.append(Problem(
                key, f_max, f"< {0.5 / T:.6g} Hz, half the sampling rate of "
                f"controller.sample_period = {T!r} s",
                "the input is sampled and held at the sample period: above half the "
                "sampling rate it aliases", severity="warning"))
    if inp.kind == "chirp" and not inp.start_time < sc.simulation.duration:
        problems.append(Problem(
            "input.start_time", inp.start_time,
            f"< simulation.duration = {sc.simulation.duration!r} s",
            "the chirp sweeps from start_time to the end of the run"))
    return problems + input_problems(sc)


BASELINE_SAMPLING = Check("baseline_sampling", (
    "controller.kind", "controller.sample_period", "controller.delay_samples",
    *(key for law in LAWS.values() if law.loop_gain is not None
      for key in (law.loop_gain.key, *law.loop_gain.depends))), _baseline_sampling)
OPEN_LOOP_INPUT = Check("open_loop_input", (
    "controller.open_loop", "controller.sample_period", "input.kind", "input.frequency",
    "input.frequency_end", "input.start_time", "simulation.duration", "input.file",
    "input.time_column", "input.value_column", "input.table_start"), _open_loop_input)
