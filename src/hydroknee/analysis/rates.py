"""The closed loop's rates and time scales, and the sampled loop's stability bound.

Functions of a :class:`~hydroknee.params.Config` (a scenario's configuration), shared by
validation (:mod:`hydroknee.validation`: the step rule and the sampled law's checks) and
the automatic plant step (:func:`hydroknee.sim.step.first_candidate`). Nothing here
simulates or reports: the rates are returned with the keys they read, and the callers
judge them.

The step rule. RK4's stability limit on the imaginary axis is ``dt omega ~ 2.8``; on the
real axis ``2.78``. Measured on the ``retuned`` preset (0.3-0.5 s runs): the loop
diverges from ``dt omega_h ~ 1.0`` on (``omega_h ~ 1279 rad/s``, i.e. ``dt ~ 8e-4 s``),
where the held control and the hydraulic mode interact; with ``dt omega_h <= 0.77`` the
RMS error agrees with ``dt = 1e-5 s`` to 0.01 mm. Gains, the observer rate
``1/epsilon`` and the damping rate ``c/m`` diverged near ``dt rate ~ 3``. The rule
``dt <= 0.5 / omega_max`` (:data:`DT_SAFETY`) keeps a factor of two below the first
divergence; the default ``dt = 1e-5 s`` is at ``dt omega_max = 0.013``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import reference_table
from ..control.python_law import USER_LAW
from ..params import ALL_CONTROLLERS, CONTROLLERS, Config
from ..plant.cylinder import chamber_volumes
from ..plant.fluid import effective_bulk_modulus
from ..problems import PLANT_KEYS, TABLE_KEYS  # noqa: F401 - the key groups' home
from ..scenario.problems import ScenarioError
from ..scenario.records import controller_name

#: ``dt * omega_max`` may not exceed this (see the module docstring).
DT_SAFETY = 0.5

#: The keys of the entrained air's modulus at the initial pressures (plant.fluid).
AIR_KEYS = ("plant.air_fraction", "plant.polytropic_exponent", "initial.pressure_b",
            "initial.pressure_s")


def selected_controllers(config: Config, controllers=None) -> dict[str, dict[str, bool]]:
    """The controllers a check is for, name -> switches (``output_feedback``,
    ``disturbance_observer``, ``barrier``, ``open_loop``).

    ``None``: the configuration's own switches; ``"study"``: the six of the study; otherwise
    an iterable of controller names (:data:`hydroknee.params.ALL_CONTROLLERS`), empty
    (``()``) for a command that runs none of them (``hydroknee bode`` on its base
    scenario, ``kinematics``, ``reference show``): the checks of a law then run only
    for the laws that run. The open-loop controller uses none of the law's parts: its
    other switches read false.
    """
    if controllers is None:
        ct = config.controller
        if ct.open_loop:
            return {controller_name(ct): dict(ALL_CONTROLLERS["open-loop"])}
        if ct.kind == "python":
            return {controller_name(ct): dict(USER_LAW)}
        if ct.kind != "backstepping":
            return {controller_name(ct): dict(ALL_CONTROLLERS[ct.kind],
                                              deadband_inverse=ct.deadband_inverse,
                                              open_loop=False)}
        bs = ct.backstepping
        return {controller_name(ct): dict(output_feedback=bs.output_feedback,
                                          disturbance_observer=bs.disturbance_observer,
                                          barrier=bs.barrier, open_loop=False,
                                          kind="backstepping",
                                          deadband_inverse=ct.deadband_inverse)}
    if controllers == "study":
        return {name: ALL_CONTROLLERS[name] for name in CONTROLLERS}
    if isinstance(controllers, str):
        controllers = [controllers]
    return {name: dict(USER_LAW) if ":" in name else ALL_CONTROLLERS[name]
            for name in controllers}




def closed_loop_laws(selected: dict) -> dict:
    """The selected controllers that run the law of section 3 (all but the open-loop one
    and the PID, LADRC and sliding-mode baselines)."""
    return {n: s for n, s in selected.items()
            if not s.get("open_loop") and s.get("kind", "backstepping") == "backstepping"}


def baselines(selected: dict) -> dict:
    """The selected PID, LADRC and sliding-mode baselines."""
    return {n: s for n, s in selected.items()
            if not s.get("open_loop")
            and s.get("kind", "backstepping") not in ("backstepping", "python")}


def user_laws(selected: dict) -> dict:
    """The selected users' Python laws (``controller.kind = "python"``)."""
    return {n: s for n, s in selected.items() if s.get("kind") == "python"}


def time_scales(config: Config, controllers=None,
                plant_only: bool = False) -> list[tuple[float, str, str, tuple]]:
    """Rates of the closed loop that bound the step, fastest first.

    With ``plant_only`` the rates of the controller (gains, observer, adaptation) are
    left out: under sampled-data control RK4 integrates the plant alone, and the law's
    rates bound the sample period instead (:func:`sampled_law_limit`).

    Returns
    -------
    list of tuple
        ``(rate [1/s], what, main key, keys read)``: the hydraulic natural frequency
        ``sqrt(beta_e/m (Ab^2/Vb0 + As^2/Vs0))`` at the initial rod position (chamber
        volumes ``Vb + Ab x1(0)``, ``Vs - As x1(0)``), the leakage rate
        ``beta_e (Cli + Cle) (1/Vb0 + 1/Vs0)`` (a bound on the pressure modes), the
        damping rate ``c/m``, the gains ``k1, k2, k3`` (and ``kd`` with the disturbance
        observer), the high-gain observer's fastest rate
        ``max(1, (beta1 + sqrt(beta1^2 - 4))/2) / epsilon`` (output feedback), the
        adaptation rate ``Phi_h sigma_h`` and the angular frequencies ``2 pi f`` of the
        reference and of the disturbances; on the rungs of the fidelity ladder also the
        spool's fastest rate ``2 pi f_spool max(1, zeta + sqrt(zeta^2 - 1))``, the
        friction's slope at rest ``(Fc + Fs)/(m v_f)`` and the orifice valve's laminar
        stiffness ``beta_e/V QN / sqrt(dpN delta)`` (the slope of the flow at ``dp = 0``
        on the smaller chamber at x1(0)). With entrained air (``plant.air_fraction >
        0``) each chamber's ``beta_e`` is its effective modulus at its initial pressure
        (:func:`operating_moduli`), and the laminar stiffness is the stiffer chamber's. The open-loop controller adds no rate of its
        own.
    """
    with np.errstate(all="ignore"):  # extreme values give inf, reported by check()
        return _time_scales(config, controllers, plant_only)


def _time_scales(config: Config, controllers,
                 plant_only: bool) -> list[tuple[float, str, str, tuple]]:
    sel = selected_controllers(config, controllers)
    pl = _Floats(config.plant)
    ct = _Floats(config.controller.backstepping)
    x0 = np.float64(initial_rod(config))
    vb0, vs0 = chamber_volumes(x0, pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
    out = []
    m_rate, leg_keys = np.float64(rate_mass(config)), rate_mass_keys(config)
    if vb0 > 0 and vs0 > 0 and config.plant.air_fraction == 0.0:
        w_h = np.sqrt(pl.bulk_modulus / m_rate
                      * (pl.area_b ** 2 / vb0 + pl.area_s ** 2 / vs0))
        out.append((w_h, "the hydraulic natural frequency sqrt(beta_e/m (Ab^2/Vb + As^2/Vs)) "
                    "at x1(0)", "plant.bulk_modulus",
                    ("plant.bulk_modulus", "plant.mass", *PLANT_KEYS, "initial.rod_position",
                     *leg_keys)))
        leak = pl.bulk_modulus * (pl.internal_leakage + pl.external_leakage) * (1 / vb0 + 1 / vs0)
        out.append((leak, "the leakage rate beta_e (Cli + Cle) (1/Vb + 1/Vs) at x1(0)",
                    "plant.internal_leakage" if pl.internal_leakage >= pl.external_leakage
                    else "plant.external_leakage",
                    ("plant.internal_leakage", "plant.external_leakage", "plant.bulk_modulus",
                     *PLANT_KEYS, "initial.rod_position")))
    elif vb0 > 0 and vs0 > 0:  # oil with air: beta_e (F2) at each chamber's initial pressure
        bb, bs = operating_moduli(config)
        w_h = np.sqrt((bb * pl.area_b ** 2 / vb0 + bs * pl.area_s ** 2 / vs0) / m_rate)
        out.append((w_h, "the hydraulic natural frequency sqrt((beta_e(Pb) Ab^2/Vb + "
                    "beta_e(Ps) As^2/Vs)/m) at x1(0) and the initial pressures",
                    "plant.bulk_modulus",
                    ("plant.bulk_modulus", "plant.mass", *PLANT_KEYS, "initial.rod_position",
                     *AIR_KEYS, *leg_keys)))
        leak = (pl.internal_leakage + pl.external_leakage) * (bb / vb0 + bs / vs0)
        out.append((leak, "the leakage rate (Cli + Cle) (beta_e(Pb)/Vb + beta_e(Ps)/Vs) at "
                    "x1(0) and the initial pressures",
                    "plant.internal_leakage" if pl.internal_leakage >= pl.external_leakage
                    else "plant.external_leakage",
                    ("plant.internal_leakage", "plant.external_leakage", "plant.bulk_modulus",
                     *PLANT_KEYS, "initial.rod_position", *AIR_KEYS)))
    out.append((pl.damping / m_rate, "the damping rate c/m", "plant.damping",
                ("plant.damping", "plant.mass", *leg_keys)))
    ref = _Floats(config.reference)
    if config.reference.kind == "table":
        try:
            span = reference_table.cycle(config.reference, config.simulation.duration)
            out.append((2 * np.pi / span, "the angular frequency of the reference's cycle "
                        "2 pi / span", "reference.file", TABLE_KEYS))
        except ScenarioError:  # reported by the reference_table check
            pass
    else:
        out.append((2 * np.pi * ref.frequency, "the angular frequency of the reference "
                    "2 pi f", "reference.frequency", ("reference.frequency",)))
    dist = _Floats(config.disturbance)
    out.append((2 * np.pi * dist.frequency, "the angular frequency of the disturbances 2 pi f",
                "disturbance.frequency", ("disturbance.frequency",)))
    out += _ladder_time_scales(config, vb0, vs0)
    sel = closed_loop_laws(sel)
    if plant_only or not sel:
        return _fastest_first(out)
    for k in ("k1", "k2", "k3"):
        key = f"controller.backstepping.{k}"
        out.append((getattr(ct, k), f"the gain {key}", key, (key,)))
    if any(s["disturbance_observer"] for s in sel.values()):
        out.append((ct.kd, "the gain controller.backstepping.kd", "controller.backstepping.kd", ("controller.backstepping.kd",)))
    if any(s["output_feedback"] for s in sel.values()):
        b = ct.observer_beta1
        rate = max(1.0, (b + np.sqrt(max(b * b - 4.0, 0.0))) / 2.0) / ct.observer_epsilon
        out.append((rate, "the high-gain observer rate max(1, (beta1 + sqrt(beta1^2 - 4))/2)"
                    "/epsilon", "controller.backstepping.observer_epsilon",
                    ("controller.backstepping.observer_epsilon", "controller.backstepping.observer_beta1")))
    out.append((ct.adaptation_gain * ct.sigma, "the adaptation rate Phi_h sigma_h",
                "controller.backstepping.adaptation_gain", ("controller.backstepping.adaptation_gain", "controller.backstepping.sigma")))
    return _fastest_first(out)


def _ladder_time_scales(config: Config, vb0, vs0) -> list:
    """The rates the ladder's rungs add to the plant (see :func:`time_scales`)."""
    pl = _Floats(config.plant)
    out = []
    if pl.spool_bandwidth > 0:
        z = pl.spool_damping
        rate = 2 * np.pi * pl.spool_bandwidth * max(1.0, z + np.sqrt(max(z * z - 1.0, 0.0)))
        out.append((rate, "the spool's fastest rate 2 pi spool_bandwidth max(1, zeta + "
                    "sqrt(zeta^2 - 1))", "plant.spool_bandwidth",
                    ("plant.spool_bandwidth", "plant.spool_damping")))
    if pl.coulomb_friction + pl.stribeck_friction > 0:
        rate = ((pl.coulomb_friction + pl.stribeck_friction)
                / (rate_mass(config) * pl.friction_velocity))
        out.append((rate, "the friction's slope at rest (Fc + Fs)/(m friction_velocity)",
                    "plant.friction_velocity",
                    ("plant.coulomb_friction", "plant.stribeck_friction", "plant.mass",
                     "plant.friction_velocity", *rate_mass_keys(config))))
    if config.plant.valve_model == "orifice" and pl.rated_flow > 0 and vb0 > 0 and vs0 > 0:
        if config.plant.air_fraction == 0.0:
            stiff, air, which = pl.bulk_modulus / min(vb0, vs0), (), "smaller"
        else:  # beta_e (F2) of each chamber at its initial pressure
            bb, bs = operating_moduli(config)
            stiff, air, which = max(bb / vb0, bs / vs0), AIR_KEYS, "stiffer"
        rate = (stiff * pl.rated_flow
                / np.sqrt(pl.rated_pressure_drop * pl.laminar_pressure))
        out.append((rate, "the orifice valve's laminar stiffness beta_e/V QN/sqrt(dpN "
                    f"laminar_pressure) on the {which} chamber at x1(0)", "plant.laminar_pressure",
                    ("plant.laminar_pressure", "plant.rated_flow", "plant.rated_pressure_drop",
                     "plant.bulk_modulus", *PLANT_KEYS, "initial.rod_position", *air)))
    return out


def rate_mass(config: Config) -> float:
    """The mass the rates of the rod's motion divide by [kg]: ``plant.mass``, and with
    the leg (``plant.load = "leg"``) the smallest equivalent mass anywhere in the reach,
    ``J / min(d5, d6)^2 + m_rod`` (G5): the moment arm ``r = d5 d6 sin q2 / L`` is the
    distance from the knee to the actuator's line, at most the shorter side."""
    pl = config.plant
    if pl.load != "leg":
        return pl.mass
    from ..plant.linkage import geometry

    g = geometry(config.kinematics)
    arm_sq = min(g.d5, g.d6) ** 2
    if arm_sq == 0.0:  # a side so short its square underflows: the reach checks refuse it
        return math.inf
    return config.leg.inertia / arm_sq + pl.mass


def rate_mass_keys(config: Config) -> tuple[str, ...]:
    """The keys :func:`rate_mass` reads besides ``plant.mass``."""
    if config.plant.load != "leg":
        return ()
    return ("plant.load", "leg.inertia", "kinematics.d1", "kinematics.d2", "kinematics.d3",
            "kinematics.d4")


def operating_moduli(config: Config) -> tuple[float, float]:
    """The effective bulk moduli ``(beta_e(Pb0), beta_e(Ps0))`` [Pa] of the two chambers
    at their initial pressures ``initial.pressure_b``, ``initial.pressure_s`` (absolute),
    eq (F2) of :mod:`hydroknee.plant.fluid`: ``plant.bulk_modulus`` for both without air."""
    pl, ini = config.plant, config.initial
    return tuple(float(effective_bulk_modulus(np.float64(P), np.float64(pl.bulk_modulus),
                                              np.float64(pl.air_fraction),
                                              np.float64(pl.polytropic_exponent)))
                 for P in (ini.pressure_b, ini.pressure_s))


def initial_rod(config: Config) -> float:
    """The initial rod position x1(0) of a configuration [m]: ``initial.rod_position``, or for
    ``"reference"`` the desired x1d(0) (:func:`hydroknee.reference_table.initial_rod_state`);
    NaN when the reference cannot give it (a table that does not load, a reference
    outside the linkage's reach: the reference checks report those)."""
    try:
        return reference_table.initial_rod_state(config.initial, config.reference,
                                                 config.kinematics)[0]
    except ScenarioError:
        return math.nan


def _fastest_first(rates: list) -> list[tuple[float, str, str, tuple]]:
    # a rate that is not a number (degenerate values) sorts first too
    return [(float(r), *rest) for r, *rest in
            sorted(rates, key=lambda s: -s[0] if s[0] == s[0] else -math.inf)]


def sampled_stability_bound(delay_samples: int) -> float:
    """Largest ``k T`` for which ``z[n+1] = z[n] - k T z[n-d]`` is stable [-].

    The recurrence is a loop whose state integrates the held command of a proportional
    law of gain ``k`` [1/s], sampled at period ``T`` and applied ``d`` samples late:
    the backstepping errors are such loops (``z3`` integrates the command through (7)-
    (10), ``z2`` the held virtual law). Its characteristic polynomial
    ``lambda^(d+1) - lambda^d + kT`` has a root on the unit circle first at
    ``kT = 2 sin(pi / (2 (2d + 1)))``: 2 without delay, 1 with one sample of delay.
    """
    return 2.0 * math.sin(math.pi / (2.0 * (2 * delay_samples + 1)))


def sampled_law_limit(config: Config, controllers=None) -> tuple[float, str, tuple]:
    """The fastest loop of the sampled law: ``(rate [1/s], what, keys read)``, the largest
    of ``k1``, ``k2 + kd`` (``k2`` without the disturbance observer: ``D_hat = Z_hat +
    kd z2`` adds ``kd`` to the gain on ``z2`` in (31)) and ``k3``."""
    sel = closed_loop_laws(selected_controllers(config, controllers))
    ct = config.controller.backstepping
    dob = any(s["disturbance_observer"] for s in sel.values())
    loops = [(ct.k1, "the gain controller.backstepping.k1", ("controller.backstepping.k1",)),
             (ct.k2 + ct.kd, "the gain on z2, controller.backstepping.k2 + controller.backstepping.kd",
              ("controller.backstepping.k2", "controller.backstepping.kd")) if dob else
             (ct.k2, "the gain controller.backstepping.k2", ("controller.backstepping.k2",)),
             (ct.k3, "the gain controller.backstepping.k3", ("controller.backstepping.k3",))]
    return max(loops, key=lambda item: item[0])


class _Floats:
    """A record's float fields as numpy scalars (inf/nan instead of exceptions)."""

    def __init__(self, record):
        self._record = record

    def __getattr__(self, name):
        value = getattr(self._record, name)
        return np.float64(value) if isinstance(value, float) else value


__all__ = ["AIR_KEYS", "DT_SAFETY", "PLANT_KEYS", "TABLE_KEYS", "baselines", "closed_loop_laws",
           "initial_rod", "operating_moduli", "rate_mass", "rate_mass_keys", "sampled_law_limit",
           "sampled_stability_bound",
           "selected_controllers", "time_scales"]
