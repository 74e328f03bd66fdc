"""Checks of the valve and the pressures: the orifice valve's own keys, the pressure
clamp, the entrained air's cavitation floor and the friction's regularisation."""

from __future__ import annotations

from ..plant.servo_valve import expected_load_force, linearised_flow_gains, relief_pressure
from ..scenario import Problem
from .context import CLAMP_KEYS, ORIFICE_KEYS, Check, Context


def valve_orifice(ctx: Context) -> list[Problem]:
    pl = ctx.scenario.plant
    if pl.valve_model != "orifice":
        return []
    problems = []
    if not pl.supply_pressure > pl.tank_pressure:
        problems.append(Problem(
            "plant.supply_pressure", pl.supply_pressure,
            f"> plant.tank_pressure = {pl.tank_pressure!r} Pa",
            "the orifice valve drives the chambers from supply to tank: a supply pressure "
            "at or below the tank pressure reverses or stops every flow"))
    if not pl.rated_flow > 0.0:
        problems.append(Problem(
            "plant.rated_flow", pl.rated_flow, "> 0 m^3/s (e.g. 3.333e-4 for 20 L/min per land)",
            "the orifice valve's flows are rated_flow x opening x sqrt(dp/rated_pressure_drop): "
            "without a rated flow the valve passes nothing"))
    band = max(pl.deadband_upper, pl.deadband_lower)
    if not pl.command_limit > band:
        problems.append(Problem(
            "plant.command_limit", pl.command_limit,
            f"> max(plant.deadband_upper, plant.deadband_lower) = {band!r} V",
            "the orifice valve's opening is E(u) / E(command_limit): the full command must "
            "open it, i.e. lie beyond the deadband (the spool overlap); 0 (no limit) has no "
            "full opening"))
    if problems:
        return problems
    kv_ext, kv_ret = linearised_flow_gains(pl, expected_load_force(ctx.config))
    if not (kv_ext > 0.0 and kv_ret > 0.0):
        problems.append(Problem(
            "plant.supply_pressure", pl.supply_pressure,
            "a supply pressure at which the valve can move the expected load both ways",
            f"the flow gains linearised at the expected load are {kv_ext:.3g} (extending) "
            f"and {kv_ret:.3g} m^3/(s V) (retracting): the supply cannot drive the rod "
            "against its average load in both directions"))
    return problems


def _pressure_limits(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    pl = sc.plant
    if not pl.pressure_clamp:
        return []
    lo, hi = pl.min_pressure, relief_pressure(pl)
    if not hi > lo:
        what = ("plant.max_pressure = 0 means 1.1 x plant.supply_pressure = "
                f"{hi!r} Pa; set plant.max_pressure or plant.supply_pressure"
                if pl.max_pressure == 0.0 else "the clamp would leave no pressure at all")
        return [Problem("plant.max_pressure", pl.max_pressure,
                        f"> plant.min_pressure = {lo!r} Pa",
                        f"the relief pressure must exceed the cavitation floor: {what}")]
    problems = []
    if pl.valve_model == "orifice" and pl.supply_pressure > hi:
        problems.append(Problem(
            "plant.max_pressure", pl.max_pressure,
            f">= plant.supply_pressure = {pl.supply_pressure!r} Pa (or 0: 1.1 x supply)",
            f"the relief pressure {hi!r} Pa is below the supply pressure: the relief valve "
            "would bleed the supply itself"))
    for key in ("initial.pressure_b", "initial.pressure_s"):
        value = getattr(sc.initial, key.split(".")[1])
        if not lo <= value <= hi:
            problems.append(Problem(
                key, value, f"[{lo!r}, {hi!r}] Pa (plant.min_pressure, relief pressure)",
                "the initial chamber pressure lies outside the pressure clamp"))
    return problems


#: The lowest cavitation floor with entrained air [Pa]: beta_e (F2) falls to 0 with the
#: pressure (to about n P / x); at 1 kPa the air of x0 = 0.01 fills 21 % of the volume and
#: beta_e is about 7 kPa, and below it the mixture approaches a foam (docs/fluid.md).
AIR_MIN_FLOOR = 1e3


def _air_floor(ctx: Context) -> list[Problem]:
    pl = ctx.scenario.plant
    if pl.air_fraction == 0.0:
        return []
    if not pl.pressure_clamp:
        return [Problem(
            "plant.pressure_clamp", pl.pressure_clamp,
            f"true, with plant.min_pressure >= {AIR_MIN_FLOOR:g} Pa, for plant.air_fraction "
            f"= {pl.air_fraction!r} > 0",
            "entrained air's modulus beta_e = (1 - x)/beta_l + x/(n P) falls to 0 with the "
            "absolute pressure P: without the cavitation floor a chamber's pressure can "
            "reach 0 Pa, where the mixture has no stiffness (set plant.air_fraction = 0 for "
            "the constant modulus)")]
    if not pl.min_pressure >= AIR_MIN_FLOOR:
        return [Problem(
            "plant.min_pressure", pl.min_pressure,
            f">= {AIR_MIN_FLOOR:g} Pa (absolute) for plant.air_fraction = "
            f"{pl.air_fraction!r} > 0",
            "with entrained air the effective modulus falls to 0 as the pressure does: the "
            "cavitation floor must hold the chambers where the mixture keeps a stiffness and "
            "stays bubbly, not a foam (docs/fluid.md)")]
    return []


def _friction_smoothing(ctx: Context) -> list[Problem]:
    pl = ctx.scenario.plant
    if not (pl.stribeck_friction > 0.0 and pl.friction_velocity >= pl.stribeck_velocity / 3):
        return []
    return [Problem(
        "plant.friction_velocity", pl.friction_velocity,
        f"< plant.stribeck_velocity / 3 = {pl.stribeck_velocity / 3:.4g} m/s",
        "the tanh regularisation of the friction's sign spans the Stribeck peak, which then "
        "never shows its breakaway force", severity="warning")]


def _spool_start(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    pl, xs = sc.plant, sc.initial.spool_position
    if not (pl.spool_bandwidth > 0.0 and pl.command_limit > 0.0) or abs(xs) <= pl.command_limit:
        return []
    return [Problem(
        "initial.spool_position", xs,
        f"[-{pl.command_limit!r}, {pl.command_limit!r}] V (+-plant.command_limit)",
        "the spool, in volts of the command that holds it, starts beyond the valve's rated "
        "input: the command the valve receives is clipped there, so nothing could have "
        "put the spool where it starts")]


VALVE_ORIFICE = Check("valve_orifice", ORIFICE_KEYS, valve_orifice)
PRESSURE_LIMITS = Check("pressure_limits", CLAMP_KEYS, _pressure_limits)
AIR_FLOOR = Check("air_floor", ("plant.air_fraction", "plant.pressure_clamp",
                                "plant.min_pressure"), _air_floor)
FRICTION_SMOOTHING = Check("friction_smoothing", ("plant.stribeck_friction",
                                                  "plant.stribeck_velocity",
                                                  "plant.friction_velocity"),
                           _friction_smoothing)
SPOOL_START = Check("spool_start", ("initial.spool_position", "plant.spool_bandwidth",
                                    "plant.command_limit"), _spool_start)
