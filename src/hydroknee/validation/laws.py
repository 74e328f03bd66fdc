"""The checks of each control law, grouped by law: the backstepping law of section 3
(its initial barrier error, the paper's stability conditions and its sampled loop), the
PID, LADRC and sliding-mode baselines (their sample period and sampled position loop) and
the open-loop controller (its input signal).

Each check runs only for the selected controllers of its law
(:func:`hydroknee.analysis.rates.selected_controllers`).
"""

from __future__ import annotations

import math

from .. import reference_table
from ..analysis.rates import baselines, closed_loop_laws, sampled_law_limit, \
    sampled_stability_bound, user_laws
from ..control.registry import LAWS, import_path_ok
from ..input_table import input_problems
from ..plant.linkage import rod_position
from ..scenario import Problem
from .context import STROKE_KEYS, Check, Context

#: The sampled law is refused from this fraction of the sampled loop's stability bound
#: (:func:`sampled_stability_bound`) and warned about from the second: measured on the
#: ``retuned`` preset, state feedback diverged from 0.94 (no delay), 0.67 (one sample) and
#: 0.69 (two samples) of the bound (docs/sampled-data.md).
SAMPLED_ERROR_FRACTION = 0.6
_MEASURED_ONSET = {0: "measured: the retuned state-feedback loop diverges from 0.94 of it",
                   1: "measured: the retuned state-feedback loop diverges from 0.67 of it",
                   2: "measured: the retuned state-feedback loop diverges from 0.69 of it"}
_UNMEASURED = "not measured at this delay"
SAMPLED_WARNING_FRACTION = 0.3
#: ``(delay + 1) T / epsilon`` from which the law fed by the high-gain observer is
#: refused (half of it: a warning); measured on the ``retuned`` preset, output feedback
#: diverged from 0.31 (no delay) and 0.39 (one sample) and ran at 0.24 and 0.31.
OBSERVER_SAMPLE_LIMIT = 0.3

#: The paper's stability conditions: lower bounds (strict) of the gains.
STABILITY_STATE = {"k1": 0.0, "k2": 1.0, "k3": 1.0, "kd": 1.0}
STABILITY_OUTPUT = {"k1": 0.0, "k2": 1.5, "k3": 1.5, "kd": 1.0}


# -- the backstepping law of section 3 --


def _initial_barrier_error(ctx: Context) -> list[Problem]:
    barrier = [name for name, s in ctx.selected.items() if s["barrier"]]
    if not (barrier and ctx.reference_in_reach and ctx.initial_ok):
        return []
    ref, ct = ctx.scenario.reference, ctx.scenario.controller
    x0 = ctx.x0
    qd0 = float(reference_table.knee_reference_series(ref, 0.0)[0][0])
    x1d0 = float(rod_position(qd0, ctx.geom)) if math.isfinite(qd0) else math.nan
    z10 = x0 - x1d0  # nan (an absurd frequency) is reported by the step check
    if not abs(z10) >= ct.kb:
        return []
    return [Problem(
        "controller.kb", ct.kb,
        f"> |z1(0)| = {abs(z10):.6g} m, or initial.rod_position inside "
        f"({x1d0 - ct.kb:.6g}, {x1d0 + ct.kb:.6g}) m",
        f"the initial tracking error z1(0) = x1(0) - x1d(0) = {x0:.6g} - ({x1d0:.6g}) "
        f"= {z10:.6g} m is already at or beyond kb; the barrier law of "
        f"{', '.join(barrier)} is undefined there")]


def _stability_conditions(ctx: Context) -> list[Problem]:
    families = {False: ("state feedback", STABILITY_STATE, "section 3.1, after eq 44"),
                True: ("output feedback", STABILITY_OUTPUT, "section 3.2, after eq 68")}
    problems = []
    for k in ("k1", "k2", "k3", "kd"):
        value = getattr(ctx.scenario.controller, k)
        broken, strictest = [], -math.inf
        for of, (label, cond, where) in families.items():
            names = [n for n, s in closed_loop_laws(ctx.selected).items()
                     if s["output_feedback"] == of
                     and (k != "kd" or s["disturbance_observer"])]
            if not names:
                continue
            strictest = max(strictest, cond[k])
            if not value > cond[k]:
                broken.append(f"{k} > {cond[k]:g} for {label} ({', '.join(names)}; {where})")
        if broken:
            problems.append(Problem(
                f"controller.{k}", value, f"> {strictest:g} 1/s",
                "violates the paper's stability condition " + " and ".join(broken),
                severity="warning", depends=(f"controller.{k}",)))
    return problems


def _sampled_law_stability(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    ct = sc.controller
    T, d = ct.sample_period, ct.delay_samples
    if T == 0.0 or not closed_loop_laws(ctx.selected):
        return []
    delay = "no delay" if d == 0 else f"{d} sample{'s' if d > 1 else ''} of delay"
    deps = ("controller.sample_period", "controller.delay_samples")
    problems = []
    rate, what, keys = sampled_law_limit(ctx.config, ctx.controllers)
    bound = sampled_stability_bound(d)
    kT = rate * T
    if kT >= SAMPLED_WARNING_FRACTION * bound:
        error = kT >= SAMPLED_ERROR_FRACTION * bound
        limit = (SAMPLED_ERROR_FRACTION if error else SAMPLED_WARNING_FRACTION) * bound / rate
        verdict = ("the sampled law is unstable" if error
                   else "close to the sampled law's stability limit")
        problems.append(Problem(
            "controller.sample_period", T,
            f"< {limit:.4g} s at {delay}, or smaller gains",
            f"{verdict}: {what} = {rate:.4g} 1/s times the sample period {T!r} s is {kT:.3g}, "
            f"{kT / bound:.2f} of the bound kT = {bound:.3g} of the sampled loop "
            f"z[n+1] = z[n] - kT z[n-d] with {delay} ({_MEASURED_ONSET.get(d, _UNMEASURED)}; "
            f"refused from {SAMPLED_ERROR_FRACTION:g})",
            severity="error" if error else "warning", depends=deps + keys))
    observed = [n for n, s_ in ctx.selected.items() if s_["output_feedback"]]
    if sc.sensor.velocity == "observer":
        observed = list(closed_loop_laws(ctx.selected))
    if observed:
        ratio = (d + 1) * T / ct.observer_epsilon
        if ratio >= 0.5 * OBSERVER_SAMPLE_LIMIT:
            error = ratio >= OBSERVER_SAMPLE_LIMIT
            limit = (1.0 if error else 0.5) * OBSERVER_SAMPLE_LIMIT * ct.observer_epsilon / (d + 1)
            verdict = ("the sampled law with the high-gain observer is unstable" if error
                       else "close to the stability limit of the sampled law with the "
                       "high-gain observer")
            problems.append(Problem(
                "controller.sample_period", T, f"< {limit:.4g} s at {delay} "
                f"(epsilon = {ct.observer_epsilon!r} s), or a slower observer",
                f"{verdict} ({', '.join(observed)}): (delay + 1) T / epsilon = {ratio:.3g} "
                f"(measured: the retuned output-feedback loop diverges from 0.31 without "
                f"delay and 0.39 with one sample; refused from {OBSERVER_SAMPLE_LIMIT:g})",
                severity="error" if error else "warning",
                depends=deps + ("controller.observer_epsilon",)))
    return problems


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


# -- a user's Python law --


def _user_law(ctx: Context) -> list[Problem]:
    """A user's law needs a sample period (it is called once per sample) and an import
    path of the form package.module:Class (the page your-controller); whether it imports
    is found when the run starts (the event controller_error)."""
    sc = ctx.scenario
    users = user_laws(ctx.selected)
    if not users:
        return []
    problems = []
    T = sc.controller.sample_period
    if T == 0.0:
        problems.append(Problem(
            "controller.sample_period", T, "> 0 s, a whole multiple of simulation.dt",
            f"a law written in Python ({', '.join(users)}) is called once per sample; "
            "continuous control (0) has no sample"))
    path = sc.controller.python.path if sc.controller.kind == "python" else None
    if path is not None and not import_path_ok(path):
        problems.append(Problem(
            "controller.python.path", path, "package.module:Class (dotted identifiers, "
            "one colon, a class name)", "the import path of the law's class"))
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


INITIAL_BARRIER_ERROR = Check("initial_barrier_error", ("controller.kb", "initial.rod_position",
                                                        "reference.frequency") + STROKE_KEYS,
                              _initial_barrier_error)
STABILITY_CONDITIONS = Check("stability_conditions", ("controller.k1", "controller.k2",
                                                      "controller.k3", "controller.kd"),
                             _stability_conditions)
SAMPLED_LAW_STABILITY = Check("sampled_law_stability", (
    "controller.sample_period", "controller.delay_samples", "controller.k1", "controller.k2",
    "controller.k3", "controller.kd", "controller.observer_epsilon", "sensor.velocity"),
    _sampled_law_stability)
BASELINE_SAMPLING = Check("baseline_sampling", (
    "controller.kind", "controller.sample_period", "controller.delay_samples",
    *(key for law in LAWS.values() if law.loop_gain is not None
      for key in (law.loop_gain.key, *law.loop_gain.depends))), _baseline_sampling)
USER_LAW = Check("user_law", ("controller.kind", "controller.sample_period",
                            "controller.python.path"), _user_law)
OPEN_LOOP_INPUT = Check("open_loop_input", (
    "controller.open_loop", "controller.sample_period", "input.kind", "input.frequency",
    "input.frequency_end", "input.start_time", "simulation.duration", "input.file",
    "input.time_column", "input.value_column", "input.table_start"), _open_loop_input)
