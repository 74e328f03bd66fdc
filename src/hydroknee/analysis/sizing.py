"""The actuator's size against its load: the forces a reference asks of the rod, the
stall force, the hydraulic resonance over the reference's stroke (read by validation's
sizing warnings, :mod:`hydroknee.validation.sizing`), and the sizing of an actuator for a
leg from a stated task (:func:`size_actuator`, docs/exoskeleton.md, "Sizing the
actuator"; Moog's servo-valve sizing notes).

The load. With the paper's plant (1) the rod must exert
``F = m x1'' + c x1' + Fd + Fe + Ff`` (``Fd + Fe = m s (fd + fe)``, ``Ff`` the seal
friction); with the leg (G4), turned to the rod by ``r = dx1/dq``,
``F = (J q'' - tau_g(q) - tau_el(q) + b q') / r + m_rod x1'' + c x1' + Fd + Fe + Ff``.
Besides the swing the knee must hold the leg at rest anywhere in its range (at the
start, or when the wearer stops it): ``F = -tau_g(q) / r(q)``. The largest load is the
largest magnitude of either, each direction apart (extending ``F > 0``, retracting
``F < 0``). The random term of ``fd`` is taken at both ends of its range; a ``[human]``
table's torque is not in it (the passive wearer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..anthropometry import leg_from_body
from ..plant.cylinder import chamber_volumes
from ..plant.fluid import effective_bulk_modulus
from ..plant.linkage import geometry, rod_from_angle
from ..reference_table import cycle, knee_reference_series

#: Samples of the reference's cycle the loads and the resonance are evaluated on [-].
SAMPLES = 2001


@dataclass(frozen=True)
class Loads:
    """The forces the reference asks of the rod over its cycle [N].

    Attributes
    ----------
    t, q, x1, dx1 : ndarray
        The cycle's times [s], knee angles [rad], rod positions [m] and speeds [m/s].
    torque : ndarray
        The knee torque the actuator must give over the swing, ``F r`` without the rod's
        own terms [N m] (0 with the paper's load).
    swing : ndarray, shape (2, n)
        The rod force over the swing with the random term of fd at 0 and at 1 [N].
    hold : ndarray
        The force that holds the leg at rest at each angle of the swing [N] (0 with the
        paper's load).
    leg : ndarray
        The force the leg's motion asks of the rod over the swing, ``torque / r`` [N] (0
        with the paper's load).
    """

    t: np.ndarray
    q: np.ndarray
    x1: np.ndarray
    dx1: np.ndarray
    torque: np.ndarray
    swing: np.ndarray
    hold: np.ndarray
    leg: np.ndarray

    @property
    def extending(self) -> float:
        """The largest extending force, the larger of the swing's and the hold's [N]."""
        return float(max(self.swing.max(), self.hold.max(), 0.0))

    @property
    def retracting(self) -> float:
        """The largest retracting force's magnitude [N]."""
        return float(max(-self.swing.min(), -self.hold.min(), 0.0))

    @property
    def largest(self) -> float:
        """The largest load either way [N]."""
        return max(self.extending, self.retracting)


def loads(config, samples: int = SAMPLES) -> Loads:
    """The forces the reference of ``config`` asks of the rod over one cycle (module
    docstring) [N]; the reference must lie within the linkage's reach."""
    ref, pl, ds = config.reference, config.plant, config.disturbance
    t = np.linspace(0.0, cycle(ref, config.simulation.duration), samples)
    q, dq, ddq = knee_reference_series(ref, t)
    g = geometry(config.kinematics)
    x1, r, dr = rod_from_angle(q, g.d5, g.d6, g.d7, g.q_offset)
    dx1, ddx1 = r * dq, r * ddq + dr * dq * dq
    w = 2.0 * math.pi * ds.frequency * t
    fd_fe = ds.scale * ((ds.fd_sin + ds.fe_sin) * np.sin(w) + (ds.fd_cos + ds.fe_cos) * np.cos(w)
                        + ds.fd_const + ds.fe_const)
    friction = (pl.coulomb_friction + pl.stribeck_friction) * np.sign(dx1)
    rod = pl.mass * (ddx1 + fd_fe) + pl.damping * dx1 + friction
    if pl.load == "leg":
        torque = knee_torque(config, q, dq, ddq)
        hold = gravity(config, q) * -1.0 / r
    else:
        torque, hold = np.zeros_like(q), np.zeros_like(q)
    base = torque / r if pl.load == "leg" else np.zeros_like(q)
    rand = pl.mass * ds.scale * ds.fd_random
    swing = np.vstack([base + rod, base + rod + rand])
    return Loads(t=t, q=q, x1=x1, dx1=dx1, torque=torque, swing=swing, hold=hold, leg=base)


def gravity(config, q):
    """Gravity's knee torque ``-m g d sin(theta_t + q - pi)`` (G1)-(G2) [N m]."""
    leg = config.leg
    return -leg.mass * leg.gravity * leg.com_distance * np.sin(leg.thigh_pitch + q - math.pi)


def knee_torque(config, q, dq, ddq):
    """The knee torque that moves the leg along ``q(t)`` (G4 without the rod):
    ``J q'' - tau_g - tau_el + b q'`` [N m]."""
    leg = config.leg
    el = (leg.elastic_flexion_moment * np.exp(-leg.elastic_flexion_rate
                                               * (q - leg.elastic_flexion_angle))
          - leg.elastic_extension_moment * np.exp(-leg.elastic_extension_rate
                                                   * (leg.elastic_extension_angle - q)))
    return leg.inertia * ddq - gravity(config, q) - el + leg.passive_damping * dq


def stall_force(plant) -> float:
    """The stall force ``Psup max(Ab, As)`` [N] (0 without a supply: the paper's valve)."""
    if plant.valve_model != "orifice":
        return 0.0
    return plant.supply_pressure * max(plant.area_b, plant.area_s)


def equivalent_mass(config, x1) -> np.ndarray:
    """The mass the chambers' stiffness moves at rod position(s) ``x1`` [kg]:
    ``J / r^2 + m_rod`` with the leg (G5), ``plant.mass`` with the paper's load."""
    x1 = np.asarray(x1, dtype=float)
    pl = config.plant
    if pl.load != "leg":
        return np.full_like(x1, pl.mass)
    g = geometry(config.kinematics)
    length = g.d7 + x1
    cos_q2 = (g.d5 ** 2 + g.d6 ** 2 - length ** 2) / (2.0 * g.d5 * g.d6)  # (12)
    q = g.q_offset + np.arccos(np.clip(cos_q2, -1.0, 1.0))  # (11)
    r = rod_from_angle(q, g.d5, g.d6, g.d7, g.q_offset)[1]
    return config.leg.inertia / (r * r) + pl.mass


def resonance_modulus(plant) -> float:
    """The bulk modulus the resonance bound uses [Pa]: the effective modulus (F2) at the
    supply pressure, the stiffest the oil gets in chambers at or below supply
    (``plant.bulk_modulus`` without air; with the paper's valve, which has no supply, the
    liquid's)."""
    if plant.air_fraction == 0.0 or plant.valve_model != "orifice":
        return plant.bulk_modulus
    return float(effective_bulk_modulus(np.float64(plant.supply_pressure),
                                        np.float64(plant.bulk_modulus),
                                        np.float64(plant.air_fraction),
                                        np.float64(plant.polytropic_exponent)))


def resonance(config, x1) -> np.ndarray:
    """The hydraulic resonance ``sqrt(beta (Ab^2/Vb + As^2/Vs) / m_eq) / (2 pi)`` [Hz]
    at rod position(s) ``x1`` [m] (docs/exoskeleton.md), with the chambers' volumes there, the
    modulus of :func:`resonance_modulus` and the mass of :func:`equivalent_mass`."""
    pl = config.plant
    vb, vs = chamber_volumes(np.asarray(x1, dtype=float), pl.area_b, pl.area_s, pl.volume_b,
                             pl.volume_s)
    k = resonance_modulus(pl) * (pl.area_b ** 2 / vb + pl.area_s ** 2 / vs)
    return np.sqrt(k / equivalent_mass(config, x1)) / (2.0 * math.pi)


def highest_resonance(config, samples: int = SAMPLES) -> tuple[float, float]:
    """The highest hydraulic resonance over the reference's stroke, and the rod position
    where it is: ``(f [Hz], x1 [m])``."""
    x1 = loads(config, samples).x1
    f = resonance(config, x1)
    i = int(np.argmax(f))
    return float(f[i]), float(x1[i])


# ---- sizing an actuator for a leg ---------------------------------------------------------

@dataclass(frozen=True)
class SizingTask:
    """What the actuator is sized for, and the sizing rules' factors (Moog's servo-valve sizing notes, docs/exoskeleton.md).

    Every value is stated and justified in docs/exoskeleton.md, "Sizing the actuator".
    """

    body_mass: float = 75.0            # the wearer [kg]
    height: float = 1.75               # [m]
    exo_mass: float = 0.0              # the exoskeleton's shank link [kg]
    passive_damping: float = 0.3       # the relaxed limb's knee damping [N m s/rad]
    supply_pressure: float = 7e6       # chosen first [Pa, absolute]
    tank_pressure: float = 1e5         # vented tank [Pa, absolute]
    load_fraction: float = 2.0 / 3.0   # of the supply, at most, as load pressure [-]
    stall_margin: float = 1.3          # stall force over the largest load, at least [-]
    rod_ratio: float = 0.5             # rod diameter over bore, at least [-]
    stroke_margin: float = 5e-3        # stroke beyond the reference at each end [m]
    dead_volume: float = 0.5e-6        # each chamber's volume at its end of stroke [m^3]
    rod_mass: float = 0.1              # piston and rod [kg]
    flow_margin: float = 1.1           # on the valve's rated flow [-]
    valve_fraction: float = 1.0 / 3.0  # of the supply across the valve at the largest speed
    rated_pressure_drop: float = 3.5e6  # per land, the data sheets' convention [Pa]
    spool_factor: float = 3.0          # spool -90 degree point over the highest resonance
    null_leakage_fraction: float = 0.03  # null leakage over the rated flow [-]
    air_fraction: float = 0.01         # entrained air at the atmosphere [-]
    liquid_modulus: float = 1.6e9      # mineral oil [Pa]
    #: the physical-2026a preset's seal friction and rod damping per metre of seal
    #: circumference (40 N, 20 N and 1000 N s/m on its 29.9 mm bore) [N/m, N s/m^2]
    seal: tuple = field(default=(40.0, 20.0, 1000.0))
    seal_bore: float = 2.0 * math.sqrt(7e-4 / math.pi)


def _bore(area: float) -> float:
    return 2.0 * math.sqrt(area / math.pi)


def size_actuator(task: SizingTask = SizingTask(), base=None) -> dict[str, float]:
    """The actuator's keys for ``task`` on the configuration ``base`` (the leg, the
    linkage and the reference; default the paper's with the leg of ``task``), as dotted
    keys (docs/exoskeleton.md derives each):

    - the piston areas from the largest loads, each direction apart:
      ``A = F / (load_fraction (Psup - Pt))``, the bore at least ``As / (1 -
      rod_ratio^2)`` (a single rod of at least ``rod_ratio`` of the bore), the seal
      friction and rod damping scaled with the bore's circumference (the loads are
      iterated to a fixed point);
    - the initial pressures: the annulus at mid-supply, the bore's balancing it at rest;
    - the stroke: the reference's rod span with ``stroke_margin`` at each end, the
      volumes at ``x1 = 0`` from ``dead_volume`` at each end;
    - the rated flow per land: the largest flow ``max(Ab v_ext, As v_ret)`` at
      ``valve_fraction`` of the supply across the valve (half per land), scaled to the
      rated drop and by ``flow_margin``;
    - the spool: ``spool_factor`` times the highest resonance over the stroke (rounded
      up to 10 Hz), its slew rate a full stroke of 20 V in one period of that frequency;
    - the null leakage ``null_leakage_fraction`` of the rated flow.
    """
    from ..params import Config
    from ..scenario import apply_overrides

    leg = leg_from_body(task.body_mass, task.height, task.exo_mass)
    keys = {"plant.load": "leg", "leg.mass": leg.mass, "leg.com_distance": leg.com_distance,
            "leg.inertia": leg.inertia, "leg.passive_damping": task.passive_damping,
            "plant.mass": task.rod_mass, "plant.valve_model": "orifice",
            "plant.supply_pressure": task.supply_pressure,
            "plant.tank_pressure": task.tank_pressure,
            "plant.coulomb_friction": 0.0, "plant.stribeck_friction": 0.0,
            "plant.damping": 0.0}
    cfg = apply_overrides(base if base is not None else Config(), keys)
    dp = task.supply_pressure - task.tank_pressure
    per_m = [v / (math.pi * task.seal_bore) for v in task.seal]
    for _ in range(50):  # the seal's terms depend on the bore: a fixed point
        ld = loads(cfg)
        as_ = ld.retracting / (task.load_fraction * dp)
        ab = max(ld.extending / (task.load_fraction * dp),
                 as_ / (1.0 - task.rod_ratio ** 2))  # a single rod: Ab > As
        seal = [v * math.pi * _bore(ab) for v in per_m]
        new = {"plant.area_b": ab, "plant.area_s": as_, "plant.coulomb_friction": seal[0],
               "plant.stribeck_friction": seal[1], "plant.damping": seal[2]}
        done = all(math.isclose(getattr(cfg.plant, k.split(".")[1]), v, rel_tol=1e-12)
                   for k, v in new.items())
        cfg = apply_overrides(cfg, new)
        if done:
            break
    ld = loads(cfg)
    lo, hi = float(ld.x1.min()) - task.stroke_margin, float(ld.x1.max()) + task.stroke_margin
    vb = task.dead_volume - ab * lo  # Vb + Ab x1 = dead volume at x1 = lo
    vs = task.dead_volume + as_ * hi  # Vs - As x1 = dead volume at x1 = hi
    flow = max(ab * max(ld.dx1.max(), 0.0), as_ * max(-ld.dx1.min(), 0.0))
    land = task.valve_fraction * dp / 2.0
    rated = task.flow_margin * flow * math.sqrt(task.rated_pressure_drop / land)
    cfg = apply_overrides(cfg, {
        "plant.volume_b": vb, "plant.volume_s": vs, "plant.air_fraction": task.air_fraction,
        "plant.bulk_modulus": task.liquid_modulus, "plant.rated_flow": rated,
        "plant.rated_pressure_drop": task.rated_pressure_drop,
        "plant.pressure_clamp": True, "plant.min_pressure": 1e3,
        "plant.deadband_upper": 0.0, "plant.deadband_lower": 0.0,
        "plant.command_limit": 10.0})
    f_h, _ = highest_resonance(cfg)
    spool = 10.0 * math.ceil(task.spool_factor * f_h / 10.0)
    out = {**keys, "plant.area_b": ab, "plant.area_s": as_, "plant.volume_b": vb,
           "plant.volume_s": vs, "plant.coulomb_friction": cfg.plant.coulomb_friction,
           "plant.stribeck_friction": cfg.plant.stribeck_friction,
           "plant.damping": cfg.plant.damping, "plant.rated_flow": rated,
           "plant.rated_pressure_drop": task.rated_pressure_drop,
           "plant.spool_bandwidth": spool, "plant.spool_slew_rate": 20.0 * spool,
           "plant.null_leakage": task.null_leakage_fraction * rated,
           "plant.air_fraction": task.air_fraction, "plant.bulk_modulus": task.liquid_modulus,
           "initial.pressure_s": 0.5 * (task.supply_pressure + task.tank_pressure)}
    out["initial.pressure_b"] = out["initial.pressure_s"] * as_ / ab
    return out


__all__ = ["SAMPLES", "Loads", "loads", "gravity", "knee_torque", "stall_force",
           "equivalent_mass", "resonance_modulus", "resonance", "highest_resonance",
           "SizingTask", "size_actuator"]
