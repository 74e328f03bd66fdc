"""Checks of the actuator's size (docs/exoskeleton.md, "Sizing the actuator"): the sized
valve's keys (null leakage on a zero-lapped orifice valve, a slew rate on a spool with
dynamics), and the warnings of the sizing rules (Moog's servo-valve sizing notes, docs/exoskeleton.md): a spool slower than
three times the load's hydraulic resonance, and a stall force more than three times the
largest load (:mod:`hydroknee.analysis.sizing`)."""

from __future__ import annotations

from ..analysis.sizing import highest_resonance, loads, stall_force
from ..scenario import Problem, ScenarioError
from .context import LINKAGE_KEYS, REFERENCE_KEYS, STROKE_KEYS, Check, Context

#: The spool's -90 degree frequency over the highest hydraulic resonance, at least [-].
SPOOL_FACTOR = 3.0
#: The stall force over the largest load, at most [-] (the rule is 1.3; three times is
#: an actuator far larger than its task).
STALL_FACTOR = 3.0

LEG_KEYS = tuple(f"leg.{k}" for k in (
    "mass", "com_distance", "inertia", "thigh_pitch", "gravity", "passive_damping",
    "elastic_flexion_moment", "elastic_flexion_rate", "elastic_flexion_angle",
    "elastic_extension_moment", "elastic_extension_rate", "elastic_extension_angle"))
LOAD_KEYS = (LINKAGE_KEYS + ("kinematics.d7", "reference.frequency") + REFERENCE_KEYS
             + LEG_KEYS + tuple(f"plant.{k}" for k in (
                 "load", "mass", "damping", "coulomb_friction", "stribeck_friction"))
             + tuple(f"disturbance.{k}" for k in (
                 "scale", "frequency", "fd_sin", "fd_cos", "fd_random", "fd_const",
                 "fe_sin", "fe_cos", "fe_const")) + ("simulation.duration",))
RESONANCE_KEYS = STROKE_KEYS + LOAD_KEYS + tuple(f"plant.{k}" for k in (
    "spool_bandwidth", "bulk_modulus", "air_fraction", "polytropic_exponent",
    "supply_pressure", "valve_model"))
STALL_KEYS = LOAD_KEYS + tuple(f"plant.{k}" for k in (
    "valve_model", "supply_pressure", "area_b", "area_s"))


def _valve_keys(ctx: Context) -> list[Problem]:
    pl = ctx.scenario.plant
    problems = []
    if pl.null_leakage > 0.0 and pl.valve_model != "orifice":
        problems.append(Problem(
            "plant.null_leakage", pl.null_leakage,
            "0 with plant.valve_model = \"paper\" (or plant.valve_model = \"orifice\")",
            "the null leakage is the orifice valve's supply-to-tank flow at null; the "
            "paper's valve (3) has no supply"))
    elif pl.null_leakage > 0.0 and (pl.deadband_upper > 0.0 or pl.deadband_lower > 0.0):
        problems.append(Problem(
            "plant.null_leakage", pl.null_leakage,
            f"0 with an overlap (plant.deadband_upper = {pl.deadband_upper!r}, "
            f"plant.deadband_lower = {pl.deadband_lower!r} V), or both deadbands 0",
            "the null leakage is an underlapped (zero-lapped) spool's; the deadband keys are "
            "an overlapped spool's overlap, and a spool has one or the other"))
    if pl.spool_slew_rate > 0.0 and pl.spool_bandwidth == 0.0:
        problems.append(Problem(
            "plant.spool_slew_rate", pl.spool_slew_rate,
            "0 with plant.spool_bandwidth = 0 (or a spool bandwidth > 0 Hz)",
            "the slew rate limits the spool's lag; without spool dynamics the spool sits at "
            "the command and has no speed to limit"))
    return problems


def _in_reach(ctx: Context) -> bool:
    """Whether the load can be evaluated: the reference within reach and the stroke."""
    if not ctx.reference_in_reach:
        return False
    lo, hi = ctx.rod_span
    return ctx.stroke[0] < lo and hi < ctx.stroke[1]


def _spool_resonance(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    pl = sc.plant
    if pl.spool_bandwidth == 0.0 or not _in_reach(ctx):
        return []
    try:
        f_h, x1 = highest_resonance(sc)
    except ScenarioError:  # a table that does not load: reported by reference_table
        return []
    if pl.spool_bandwidth >= SPOOL_FACTOR * f_h:
        return []
    mass = "J/r^2 + m_rod" if pl.load == "leg" else "plant.mass"
    return [Problem(
        "plant.spool_bandwidth", pl.spool_bandwidth,
        f">= {SPOOL_FACTOR:g} x the highest hydraulic resonance {f_h:.4g} Hz = "
        f"{SPOOL_FACTOR * f_h:.4g} Hz",
        f"the spool's -90 degree point should lie at least {SPOOL_FACTOR:g} times above "
        f"the load's hydraulic resonance sqrt(beta_e (Ab^2/Vb + As^2/Vs)/m_eq), m_eq = "
        f"{mass}, highest over the reference's stroke at x1 = {x1:.4g} m (Moog's servo-valve "
        "sizing notes, docs/exoskeleton.md): a slower spool adds its lag where the loop must damp the "
        "resonance", severity="warning")]


def _stall_force(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    pl = sc.plant
    if pl.valve_model != "orifice" or not ctx.reference_in_reach:
        return []
    try:
        largest = loads(sc).largest
    except ScenarioError:
        return []
    stall = stall_force(pl)
    if not (largest > 0.0 and stall > STALL_FACTOR * largest):
        return []
    key = "plant.area_b" if pl.area_b >= pl.area_s else "plant.area_s"
    return [Problem(
        key, getattr(pl, key.split(".")[1]),
        f"a stall force plant.supply_pressure x max(plant.area_b, plant.area_s) <= "
        f"{STALL_FACTOR:g} x the largest load {largest:.4g} N = {STALL_FACTOR * largest:.4g} N",
        f"the stall force {stall:.4g} N is {stall / largest:.3g} times the largest force "
        "the reference asks of the rod (inertia, gravity and the hold at rest with the leg, "
        "damping, friction, fd and fe; hydroknee.analysis.sizing): sizing practice is 1.3 "
        "times (Moog's servo-valve sizing notes, docs/exoskeleton.md), and an oversized actuator meters its flow in a small "
        "fraction of the valve's stroke", severity="warning")]


VALVE_KEYS = Check("sized_valve_keys", ("plant.null_leakage", "plant.valve_model",
                                        "plant.deadband_upper", "plant.deadband_lower",
                                        "plant.spool_slew_rate", "plant.spool_bandwidth"),
                   _valve_keys)
SPOOL_RESONANCE = Check("spool_resonance", RESONANCE_KEYS, _spool_resonance)
STALL_FORCE = Check("stall_force", STALL_KEYS, _stall_force)
