"""Checks of the integration step, the sampling and the delay: the automatic step, the
step against the horizon and the closed loop's time scales, the sample and random
periods as whole numbers of steps, and the sensor model that needs a sample period."""

from __future__ import annotations

import math

from ..analysis.rates import DT_SAFETY, time_scales
from ..disturbance import random_term_varies, whole_ratio
from ..scenario import Problem
from ..sim.step import MAX_SUBSTEPS, min_substeps
from .context import PLANT_KEYS, TIME_KEYS, Check, Context, value_of


def _auto_step(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.simulation.dt != "auto" or sc.controller.sample_period > 0.0:
        return []
    return [Problem("simulation.dt", "auto", "a step in seconds under continuous control, "
                    "or controller.sample_period > 0",
                    'the automatic step is a whole fraction of the sample period; '
                    "controller.sample_period = 0 (continuous control) has none")]


def _step_horizon(ctx: Context) -> list[Problem]:
    sim = ctx.scenario.simulation
    if sim.dt == "auto":
        return []
    if not sim.dt > sim.duration:
        return []
    return [Problem("simulation.dt", sim.dt, f"<= simulation.duration = {sim.duration!r} s",
                    "the integration step is longer than the horizon")]


def _step_time_scale(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.simulation.dt == "auto":
        return []  # the automatic step is chosen within the rule
    xmin, xmax = ctx.stroke
    if not xmin < ctx.x0 < xmax:
        return []  # the hydraulic frequency needs positive chamber volumes
    sampled = sc.controller.sample_period > 0.0
    rate, what, main, keys = time_scales(ctx.config, ctx.controllers, plant_only=sampled)[0]
    if not math.isfinite(rate):
        return [Problem(
            main, value_of(sc, main), "values for which the rate is a finite number",
            f"{what} is not a finite number ({rate!r}): the values overflow or are "
            "degenerate", depends=("simulation.dt",) + keys)]
    dt = sc.simulation.dt
    if not dt > DT_SAFETY / rate:
        return []
    return [Problem(
        "simulation.dt", dt,
        f"0 < dt <= {DT_SAFETY / rate:.3g} s ({DT_SAFETY:g}/omega, omega = {rate:.4g} 1/s)",
        f"too large for the fastest time scale of the closed loop, {what} = "
        f"{rate:.4g} 1/s (set by {main} = {value_of(sc, main)!r}); fixed-step RK4 diverges "
        "in this closed loop from dt*omega ~ 1", depends=("simulation.dt",) + keys)]


def _sample_period_multiple(ctx: Context) -> list[Problem]:
    ct, sim = ctx.scenario.controller, ctx.scenario.simulation
    T, dt = ct.sample_period, sim.dt
    if T == 0.0 or dt == "auto":
        return []
    ratio = T / dt
    if not math.isfinite(ratio) or ratio > 1e15:
        return [Problem("controller.sample_period", T, "a whole multiple of simulation.dt",
                        f"the sample period is {ratio!r} integration steps of {dt!r} s")]
    n = round(ratio)
    if n >= 1 and abs(n * dt - T) <= 1e-9 * T:
        return []
    lo = max(1, math.floor(ratio))
    return [Problem(
        "controller.sample_period", T,
        f"a whole multiple of simulation.dt = {dt!r} s (e.g. {lo * dt:.6g} or "
        f"{(lo + 1) * dt:.6g} s), or 0 for continuous control",
        f"the sample period is {T / dt:.6g} integration steps; the plant is sub-stepped "
        "under the held command, so a sample must fall on a step")]


def _sampling_needs_a_period(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.controller.sample_period > 0.0:
        return []
    sn = sc.sensor
    problems = []
    for key, value, default in (("controller.delay_samples", sc.controller.delay_samples, 0),
                                ("sensor.position_resolution", sn.position_resolution, 0.0),
                                ("sensor.position_noise", sn.position_noise, 0.0),
                                ("sensor.pressure_noise", sn.pressure_noise, 0.0),
                                ("sensor.velocity", sn.velocity, "exact")):
        if value != default:
            problems.append(Problem(
                key, value, f"{default!r} under continuous control, or a "
                "controller.sample_period > 0",
                "delays and the sensor model belong to sampled-data control; "
                "controller.sample_period = 0 (continuous control) evaluates the law on "
                "the exact state at every RK4 stage"))
    return problems


def _random_period_multiple(ctx: Context) -> list[Problem]:

    sc = ctx.scenario
    P, dt, T = sc.disturbance.random_period, sc.simulation.dt, sc.controller.sample_period
    if not random_term_varies(sc.disturbance):
        return []  # a constant term (not drawn, or scaled to 0): the period has no effect
    if dt == "auto":
        if not T > 0.0 or min_substeps(P, T) is not None:
            return []  # (no automatic step under continuous control: auto_step reports it)
        return [Problem(
            "disturbance.random_period", P,
            f"a whole multiple of controller.sample_period / N = {T!r} s / N for a power of "
            f"two N <= {MAX_SUBSTEPS} (e.g. {T!r} s, the sample period)",
            'with simulation.dt = "auto" the step is controller.sample_period / N, and the '
            "random term changes only between integration steps: its period must be a "
            "whole number of steps")]
    if whole_ratio(P, dt) is not None:
        return []
    ratio = P / dt
    if not math.isfinite(ratio) or ratio > 1e15:
        return [Problem("disturbance.random_period", P, "a whole multiple of simulation.dt",
                        f"the period is {ratio!r} integration steps of {dt!r} s")]
    lo = max(1, math.floor(ratio))
    return [Problem(
        "disturbance.random_period", P,
        f"a whole multiple of simulation.dt = {dt!r} s (e.g. {lo * dt:.6g} or "
        f"{(lo + 1) * dt:.6g} s)",
        f"disturbance.random_period / simulation.dt = {ratio:.6g} is not a whole number: "
        "the random term changes only between integration steps, so its period must be "
        "a whole number of steps")]


def _chatter_frequency(ctx: Context) -> list[Problem]:
    sim, T = ctx.scenario.simulation, ctx.scenario.controller.sample_period
    fc = sim.chatter_frequency
    if sim.dt != "auto":
        if fc < 0.5 / sim.dt:
            return []
        return [Problem(
            "simulation.chatter_frequency", fc,
            f"< {0.5 / sim.dt:.6g} Hz, the Nyquist frequency 1/(2 simulation.dt) of the "
            f"plant step {sim.dt!r} s",
            "the chatter metrics high-pass the rod velocity at every plant step: the "
            "filter's cut-off must be below the step's Nyquist frequency",
            depends=("simulation.dt",))]
    if not T > 0.0 or fc < 0.5 / T:
        return []  # (no automatic step under continuous control: auto_step reports it)
    return [Problem(
        "simulation.chatter_frequency", fc,
        f"< {0.5 / T:.6g} Hz, the Nyquist frequency of the longest automatic step "
        f"(controller.sample_period = {T!r} s), or a simulation.dt in seconds",
        'with simulation.dt = "auto" the plant step may be as long as the sample period; '
        "if the chosen step's Nyquist frequency is not above the cut-off, the chatter "
        "metrics are None", severity="warning",
        depends=("simulation.dt", "controller.sample_period"))]


AUTO_STEP = Check("auto_step", ("simulation.dt", "controller.sample_period"), _auto_step)
STEP_HORIZON = Check("step_horizon", TIME_KEYS, _step_horizon)
STEP_TIME_SCALE = Check("step_time_scale", ("simulation.dt", "initial.rod_position")
                        + PLANT_KEYS, _step_time_scale)
RANDOM_PERIOD_MULTIPLE = Check("random_period_multiple", (
    "disturbance.random_period", "simulation.dt", "controller.sample_period",
    "disturbance.random", "disturbance.scale", "disturbance.fd_random"),
    _random_period_multiple)
SAMPLE_PERIOD_MULTIPLE = Check("sample_period_multiple", ("controller.sample_period",
                                                          "simulation.dt"),
                               _sample_period_multiple)
CHATTER_FREQUENCY = Check("chatter_frequency", (
    "simulation.chatter_frequency", "simulation.dt", "controller.sample_period"),
    _chatter_frequency)
SAMPLING_NEEDS_A_PERIOD = Check("sampling_needs_a_period", (
    "controller.sample_period", "controller.delay_samples", "sensor.position_resolution",
    "sensor.position_noise", "sensor.pressure_noise", "sensor.velocity"),
    _sampling_needs_a_period)
