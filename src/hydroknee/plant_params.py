"""The plant's record: the scenario section ``[plant]``, the hydraulic cylinder and the
servo valve of eqs (1)-(4) and Table 1, and the fidelity ladder's keys (docs/fidelity.md);
re-exported by :mod:`hydroknee.params`."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .bounds import (MAX_AIR_FRACTION, MAX_AREA, MAX_BULK_MODULUS, MAX_DAMPING, MAX_FLOW,
                     MAX_FORCE, MAX_LEAKAGE, MAX_MASS, MAX_PRESSURE, MAX_SLEW_RATE,
                     MAX_SPOOL_BANDWIDTH, MAX_VALVE_GAIN, MAX_VOLUME)
from .fields import Record


class PlantParams(Record):
    """Hydraulic cylinder and servo valve, eqs (1)-(4) and Table 1."""

    mass: float = Field(10.0, gt=0, le=MAX_MASS, description="m: mass acting on the rod [kg]")
    load: Literal["paper", "leg"] = Field(
        "paper", description="the load: the paper's constant plant.mass at the rod (1), or "
        "the leg of [leg] about the knee through the linkage, plant.mass then the rod's own "
        "moving mass m_rod (plant.leg, docs/exoskeleton.md)")
    damping: float = Field(
        1000.0, ge=0, le=MAX_DAMPING, description="c: viscous damping on the rod [N s/m]")
    area_b: float = Field(
        7e-4, gt=0, le=MAX_AREA, description="Ab: piston area of chamber b [m^2]")
    area_s: float = Field(
        3e-4, gt=0, le=MAX_AREA, description="As: piston area of chamber s [m^2]")
    bulk_modulus: float = Field(
        0.9e9, gt=0, le=MAX_BULK_MODULUS, description="beta_e: effective bulk modulus; "
        "with plant.air_fraction > 0 the liquid's modulus beta_l (plant.fluid) [Pa]")
    air_fraction: float = Field(
        0.0, ge=0, le=MAX_AIR_FRACTION,
        description="x0: volume fraction of undissolved air in the oil at 101325 Pa; the "
        "effective modulus then falls with the pressure, 1/beta_e = (1 - x)/beta_l + "
        "x/(n P) (plant.fluid, docs/fluid.md; needs plant.pressure_clamp with "
        "plant.min_pressure >= 1 kPa); 0: the constant plant.bulk_modulus [-]")
    polytropic_exponent: float = Field(
        1.4, ge=1.0, le=1.4,
        description="n: the entrained air's polytropic exponent, 1 (isothermal, slow "
        "compression) to 1.4 (adiabatic, fast) [-]")
    volume_b: float = Field(
        92e-6, gt=0, le=MAX_VOLUME, description="Vb: initial volume of chamber b [m^3]")
    volume_s: float = Field(
        7e-6, gt=0, le=MAX_VOLUME, description="Vs: initial volume of chamber s [m^3]")
    valve_gain: float = Field(
        3e-5, gt=0, le=MAX_VALVE_GAIN,
        description="kv: valve flow/signal gain [m^3/(s V)] (not given by the paper)"
    )
    deadband_upper: float = Field(1.5, ge=0, description="b-bar: positive deadband width [V]")
    deadband_lower: float = Field(1.5, ge=0, description="b: negative deadband width [V]")
    internal_leakage: float = Field(
        1e-13, ge=0, le=MAX_LEAKAGE,
        description="Cli: internal leakage coefficient, Qli = Cli (Pb - Ps) [m^3/(s Pa)]"
    )
    external_leakage: float = Field(
        1e-14, ge=0, le=MAX_LEAKAGE,
        description="Cle: external leakage coefficient, Qle = Cle (P - "
        "plant.tank_pressure) from each chamber to the surroundings [m^3/(s Pa)]"
    )
    # ---- the fidelity ladder (docs/fidelity.md); the defaults are the paper's plant --------
    valve_model: Literal["paper", "orifice"] = Field(
        "paper", description="the valve: the paper's flow (3) with the deadband (4), or a "
        "critically lapped 4/3 servo valve with turbulent orifice flow between supply, tank "
        "and the chambers (plant.servo_valve; the deadband is its spool overlap)")
    command_limit: float = Field(
        0.0, ge=0, description="rated input of the valve: it receives the command clipped to "
        "+-command_limit; 0: no limit (the paper) [V]")
    supply_pressure: float = Field(
        0.0, ge=0, le=MAX_PRESSURE,
        description="supply pressure, absolute; the orifice valve needs it above "
        "plant.tank_pressure [Pa]")
    tank_pressure: float = Field(
        0.0, ge=0, le=MAX_PRESSURE, description="tank (return) pressure, absolute, and the "
        "pressure of the surroundings the external leakage drains to [Pa]")
    rated_flow: float = Field(
        0.0, ge=0, le=MAX_FLOW,
        description="rated flow of one metering land at full opening and "
        "plant.rated_pressure_drop across it (the datasheet convention); the orifice valve "
        "needs it > 0 [m^3/s]")
    rated_pressure_drop: float = Field(
        3.5e6, gt=0, le=MAX_PRESSURE,
        description="pressure drop per land at which rated_flow is rated "
        "(datasheets: 3.5 MPa per land, 7 MPa across the valve) [Pa]")
    laminar_pressure: float = Field(
        3e5, gt=0, le=MAX_PRESSURE,
        description="width of the laminar transition of the orifice flow near "
        "dp = 0: sign(dp) sqrt(|dp|) is replaced by dp / (dp^2 + laminar_pressure^2)^(1/4) [Pa]")
    spool_bandwidth: float = Field(
        0.0, ge=0, le=MAX_SPOOL_BANDWIDTH,
        description="natural (-90 degree) frequency of the spool's second-order lag "
        "behind the command; 0: the spool follows the command instantly [Hz]")
    spool_damping: float = Field(0.7, gt=0, description="damping ratio of the spool's lag [-]")
    null_leakage: float = Field(
        0.0, ge=0, le=MAX_FLOW,
        description="the orifice valve's total supply-to-tank flow at null (spool centred, "
        "chambers at mid-pressure, no load flow), realised as an equivalent underlap of the "
        "four lands, which sets the pressure gain at null (plant.servo_valve.underlap); 0: a "
        "critically lapped spool without leakage; needs plant.deadband_upper = "
        "plant.deadband_lower = 0 (the deadband is the overlap) [m^3/s]")
    spool_slew_rate: float = Field(
        0.0, ge=0, le=MAX_SLEW_RATE,
        description="largest speed of the spool (its pilot stage's flow limit): the "
        "spool's lag moves at most this fast, so a large step ramps at this rate; 0: no "
        "limit; needs plant.spool_bandwidth > 0 [V/s]")
    pressure_clamp: bool = Field(
        False, description="hold the chamber pressures in [min_pressure, max_pressure]: "
        "cavitation at the floor (the missing liquid volume is vapour; no liquid is created) "
        "and a relief valve at the ceiling (the excess flows to tank)")
    min_pressure: float = Field(
        0.0, ge=0, le=MAX_PRESSURE,
        description="cavitation floor of the chamber pressures, absolute [Pa]")
    max_pressure: float = Field(
        0.0, ge=0, le=MAX_PRESSURE,
        description="relief pressure of the chambers, absolute; 0: 1.1 x "
        "plant.supply_pressure (plant.servo_valve.relief_pressure) [Pa]")
    coulomb_friction: float = Field(
        0.0, ge=0, le=MAX_FORCE,
        description="Coulomb friction force on the rod, on top of the viscous c of "
        "(1) [N]")
    stribeck_friction: float = Field(
        0.0, ge=0, le=MAX_FORCE,
        description="Stribeck friction: the static (breakaway) force exceeds the "
        "Coulomb force by this much at low speed (plant.friction) [N]")
    stribeck_velocity: float = Field(
        0.01, gt=0, description="velocity over which the Stribeck term decays, "
        "exp(-(v/stribeck_velocity)^2) [m/s]")
    friction_velocity: float = Field(
        1e-3, gt=0, description="regularisation of the friction's sign near v = 0: "
        "tanh(v/friction_velocity) [m/s]")


__all__ = ["PlantParams"]
