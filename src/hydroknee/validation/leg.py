"""Checks of the leg as the load: the moment arm over the reference and at the start,
and the keys that need the leg (``controller.mass = "leg"``, a ``[human]`` table)."""

from __future__ import annotations

import math

import numpy as np

from ..plant.leg import MIN_ARM, arm_at
from ..plant.linkage import angle_from_rod
from ..scenario import Problem, ScenarioError
from .context import LINKAGE_KEYS, REFERENCE_KEYS, Check, Context, deg

HUMAN_KEYS = tuple(f"human.{k}" for k in ("kind", "file", "time_column", "torque_column",
                                          "periodic", "smoothing"))


def _leg_arm(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.plant.load != "leg" or not ctx.reference_in_reach:
        return []  # the reach checks report a reference outside it
    bound = f">= {MIN_ARM:g} m/rad (plant.leg.MIN_ARM), away from the ends of the reach"
    problems = []
    if sc.reference.kind == "table":
        t, q = ctx.reference_samples()[:2]
    else:
        ref = sc.reference
        q = ref.mean_angle + ref.amplitude * np.sin(np.linspace(-np.pi / 2, np.pi / 2, 2001))
        t = None
    r = arm_at(q, ctx.geom)
    i = int(np.argmin(r))
    if not r[i] >= MIN_ARM:
        if t is not None:
            key, value = "reference.file", ctx.table.path
            where = f"{ctx.table.path}: {ctx.table_row(t[i])}: at t = {t[i]:.6g} s "
        else:
            key = "reference.amplitude" if sc.reference.amplitude > 0 else "reference.mean_angle"
            value = getattr(sc.reference, key.split(".")[1])
            where = ""
        problems.append(Problem(
            key, value, f"a reference whose moment arm r = dx1/dq stays {bound}",
            f"with plant.load = \"leg\" the leg's inertia appears at the rod as J/r^2: "
            f"{where}the knee angle {deg(q[i])} deg has r = {r[i]:.4g} m/rad"))
    x0 = ctx.x0
    if ctx.initial_ok and math.isfinite(x0):
        g = ctx.geom
        q0 = float(angle_from_rod(x0, g.d5, g.d6, g.d7, g.q_offset))
        r0 = float(arm_at(q0, g))
        if not r0 >= MIN_ARM:
            problems.append(Problem(
                "initial.rod_position", sc.initial.rod_position,
                f"a start whose moment arm r = dx1/dq is {bound}",
                f"with plant.load = \"leg\": x1(0) = {x0:.6g} m is the knee angle "
                f"{deg(q0)} deg, where r = {r0:.4g} m/rad"))
    return problems


def _leg_keys(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    problems = []
    if sc.plant.load != "leg":
        if sc.controller.mass == "leg":
            problems.append(Problem(
                "controller.mass", "leg", "a mass [kg] or \"plant\" with plant.load = "
                "\"paper\"", "\"leg\" is the leg's equivalent mass: it needs plant.load = "
                "\"leg\""))
        if sc.human.kind != "none":
            problems.append(Problem(
                "human.kind", sc.human.kind, "\"none\" with plant.load = \"paper\"",
                "the human's torque acts on the knee: it needs plant.load = \"leg\""))
        return problems
    if sc.human.kind == "table":
        from ..human_table import load_human

        try:
            table = load_human(sc.human)[0]
        except ScenarioError as exc:
            return problems + list(exc.problems)
        if not sc.human.periodic and sc.simulation.duration > table.span:
            problems.append(Problem(
                "simulation.duration", sc.simulation.duration,
                f"<= {table.span!r} s, the span of {table.path}, or human.periodic = true",
                "a human's table that is not repeated ends before the run does"))
    return problems


LEG_ARM = Check("leg_arm", ("plant.load", "initial.rod_position", "kinematics.d7")
                + LINKAGE_KEYS + REFERENCE_KEYS, _leg_arm)
LEG_KEYS = Check("leg_keys", ("plant.load", "controller.mass", "simulation.duration")
                 + HUMAN_KEYS, _leg_keys)
