"""Checks of the reference and its reach: the table, the linkage's reach, the cylinder's
stroke, the initial rod position and the flow the reference needs."""

from __future__ import annotations

import math

import numpy as np

from .. import reference_table
from ..plant.linkage import ReachError, rod_position
from ..scenario import Problem
from .context import (LINKAGE_KEYS, ORIFICE_KEYS, PLANT_KEYS, REFERENCE_KEYS, STROKE_KEYS,
                      TABLE_KEYS, Check, Context, deg, value_of)
from .valve import valve_orifice


def _reference_table(ctx: Context) -> list[Problem]:
    ref, sc = ctx.scenario.reference, ctx.scenario
    if ref.kind != "table":
        return []
    if ctx.table is None:
        return list(ctx.table_problems)
    problems = reference_table.unit_problems(ref, ctx.table)
    if not ref.periodic and sc.simulation.duration > ctx.table.span:
        problems.append(Problem(
            "simulation.duration", sc.simulation.duration,
            f"<= {ctx.table.span!r} s, the span of {ctx.table.path}, or reference.periodic "
            "= true", "a table that is not repeated ends before the run does"))
    return problems


def _table_reach(ctx: Context) -> list[Problem]:
    ref, geom, table = ctx.scenario.reference, ctx.geom, ctx.table
    a_lo, a_hi = geom.angle_range
    problems = []
    for q, t, beyond in ((ctx.q_span[0], ctx.q_times[0], not ctx.q_span[0] > a_lo),
                         (ctx.q_span[1], ctx.q_times[1], not ctx.q_span[1] < a_hi)):
        if not beyond:
            continue
        hint = ""
        as_rad = np.asarray(table.angles) * (180.0 / math.pi)  # the same numbers read as rad
        if ref.angle_unit == "deg" and np.all((as_rad > a_lo) & (as_rad < a_hi)):
            hint = "; the table fits the reach if its angles are rad: check reference.angle_unit"
        problems.append(Problem(
            "reference.file", table.path,
            f"knee angles (column {ref.angle_column!r} + reference.offset) strictly inside the "
            f"linkage's reach ({deg(a_lo)}, {deg(a_hi)}) deg",
            f"{table.path}: column {ref.angle_column!r}, {ctx.table_row(t)}: at t = {t:.6g} s "
            f"the desired knee angle is {deg(q)} deg, outside the reach{hint}"))
    return problems


def _reference_reach(ctx: Context) -> list[Problem]:
    if ctx.scenario.reference.kind == "table":
        return _table_reach(ctx) if ctx.table is not None else []
    if ctx.reference_in_reach:
        return []
    ref, geom = ctx.scenario.reference, ctx.geom
    a_lo, a_hi = geom.angle_range
    q_lo, q_hi = ctx.q_span
    try:
        rod_position(np.array([q_lo, q_hi]), geom)
        detail = "the ends of the reach are singular (the linkage is folded or straight)"
    except ReachError as exc:
        detail = str(exc)
    mean_inside = a_lo < ref.mean_angle < a_hi
    key = "reference.amplitude" if mean_inside and ref.amplitude > 0 else "reference.mean_angle"
    return [Problem(
        key, getattr(ref, key.split(".")[1]),
        f"mean_angle +- amplitude strictly inside the linkage's reach ({deg(a_lo)}, "
        f"{deg(a_hi)}) deg = ({a_lo:.6g}, {a_hi:.6g}) rad",
        f"the desired knee angle (reference.mean_angle = {ref.mean_angle!r}, "
        f"reference.amplitude = {ref.amplitude!r} rad) spans [{deg(q_lo)}, {deg(q_hi)}] "
        f"deg; {detail}")]


def _reference_stroke(ctx: Context) -> list[Problem]:
    if not ctx.reference_in_reach:
        return []
    xmin, xmax = ctx.stroke
    x_lo, x_hi = ctx.rod_span
    q_lo, q_hi = ctx.q_span
    d7 = ctx.scenario.kinematics.d7
    problems = []
    for x, q, beyond, end in ((x_hi, q_hi, x_hi >= xmax, "s"), (x_lo, q_lo, x_lo <= xmin, "b")):
        if not beyond:
            continue
        if ctx.table is not None:
            ref, t = ctx.scenario.reference, ctx.q_times[1 if end == "s" else 0]
            limit = f"Vs/As = {xmax:.6g} m" if end == "s" else f"-Vb/Ab = {xmin:.6g} m"
            problems.append(Problem(
                "reference.file", ctx.table.path,
                f"desired rod positions inside the chamber range ({xmin:.6g}, {xmax:.6g}) m "
                "(-Vb/Ab, Vs/As) for the mounting's kinematics.d7",
                f"{ctx.table.path}: column {ref.angle_column!r}, {ctx.table_row(t)}: with "
                f"kinematics.d7 = {d7!r} m the reference leaves the stroke at t = {t:.6g} s, "
                f"knee angle {deg(q)} deg: x1 = {x:.6g} m, at or beyond the end stop of "
                f"chamber {end} at {limit}"))
            continue
        key = "reference.amplitude" if ctx.scenario.reference.amplitude > 0 \
            else "reference.mean_angle"
        limit = f"Vs/As = {xmax:.6g} m" if end == "s" else f"-Vb/Ab = {xmin:.6g} m"
        problems.append(Problem(
            key, value_of(ctx.scenario, key),
            f"desired rod positions inside the chamber range ({xmin:.6g}, {xmax:.6g}) m "
            "(-Vb/Ab, Vs/As) for the mounting's kinematics.d7",
            f"with kinematics.d7 = {d7!r} m the reference leaves the stroke of the fixed "
            f"mechanism: at the knee angle {deg(q)} deg the desired rod position is "
            f"x1 = {x:.6g} m, at or beyond the end stop of chamber {end} at {limit}"))
    return problems


def _initial_position(ctx: Context) -> list[Problem]:
    if ctx.initial_ok:
        return []
    x0 = ctx.x0
    on_reference = ctx.scenario.initial.rod_position == "reference"
    if on_reference and not math.isfinite(x0):
        return []  # no x1d(0): the reference checks say why
    xmin, xmax = ctx.stroke
    r_lo, r_hi = ctx.geom.rod_range
    where = []
    if not xmin < x0 < xmax:
        where.append(f"outside the chamber range (-Vb/Ab, Vs/As) = ({xmin:.6g}, {xmax:.6g}) "
                     "m, where a chamber volume is zero or negative")
    if not r_lo < x0 < r_hi:
        where.append(f"outside the linkage's reach ({r_lo:.6g}, {r_hi:.6g}) m")
    lo, hi = ctx.initial_range
    what = (f"the reference's x1d(0) = {x0:.6g} m" if on_reference
            else "the initial rod position")
    return [Problem("initial.rod_position", ctx.scenario.initial.rod_position,
                    f"({lo:.6g}, {hi:.6g}) m", f"{what} is " + " and ".join(where))]


def _reference_flow(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.reference.kind != "table":
        return []  # the paper's sinusoid: the ladder's report shows its margins
    if not (ctx.reference_in_reach and ctx.stroke[0] < ctx.rod_span[0]
            and ctx.rod_span[1] < ctx.stroke[1]):
        return []
    pl = sc.plant
    if pl.valve_model == "orifice" and (valve_orifice(ctx) or pl.command_limit == 0.0):
        return []  # valve_orifice says why
    from ..flow import flow_margin

    fm = flow_margin(ctx.config)
    problems = []
    for label, area in (("extend", "Ab"), ("retract", "As")):
        d = fm[label]
        if not d["min_margin"] < 1.0:
            continue
        orifice = pl.valve_model == "orifice"
        valve = ("the orifice valve at full command (plant.command_limit = "
                 f"{pl.command_limit!r} V, supply {pl.supply_pressure:.4g} Pa) against the "
                 "load" if orifice else
                 f"the paper's valve at plant.command_limit = {pl.command_limit!r} V")
        problems.append(Problem(
            "plant.supply_pressure" if orifice else "plant.command_limit",
            pl.supply_pressure if orifice else pl.command_limit,
            "a valve whose flow covers the reference's everywhere (margin >= 1)",
            f"{label}ing, the reference needs up to {d['peak_need'] * 6e4:.4g} L/min "
            f"({area} x {d['peak_speed']:.4g} m/s at the peak) but {valve} gives "
            f"{d['available_at_peak'] * 6e4:.4g} L/min there; the smallest margin over the "
            f"cycle is {d['min_margin']:.3g} (hydroknee reference show plots it)",
            severity="error" if orifice else "warning"))
    return problems


REFERENCE_TABLE = Check("reference_table", TABLE_KEYS + ("simulation.duration",),
                        _reference_table)
REFERENCE_REACH = Check("reference_reach", LINKAGE_KEYS + REFERENCE_KEYS, _reference_reach)
REFERENCE_STROKE = Check("reference_stroke", STROKE_KEYS, _reference_stroke)
INITIAL_POSITION = Check("initial_position", ("initial.rod_position", "kinematics.d7")
                         + LINKAGE_KEYS + PLANT_KEYS, _initial_position)
REFERENCE_FLOW = Check("reference_flow", STROKE_KEYS + ORIFICE_KEYS + (
    "reference.frequency", "simulation.duration", "plant.damping") + tuple(
    f"disturbance.{k}" for k in ("scale", "frequency", "fd_sin", "fd_cos", "fd_random",
                                 "fd_const", "fe_sin", "fe_cos", "fe_const")),
    _reference_flow)
