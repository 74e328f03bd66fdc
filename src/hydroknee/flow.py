"""The flow a reference needs against what the valve gives at full command.

Used by validation (``reference_flow``), ``hydroknee reference show`` and the ladder's
report: one computation of the margins.
"""

from __future__ import annotations

import math

import numpy as np

from .analysis.sizing import loads
from .params import Config
from .plant.servo_valve import expected_load_force, model_valve_gain, steady_pressures
from .reference_table import cycle
from .sim.closed_loop import reference_at
from .sim.packing import pack


def flow_margin(config: Config, samples: int = 2001, series: bool = False) -> dict:
    """The valve's flow at full command against the flow the reference needs.

    Over one cycle of the reference (:func:`hydroknee.reference_table.cycle`: a period
    of the sinusoid or of a periodic table, else the run), the rod must pass
    ``Qb = Ab x1d'`` into chamber b while extending and ``Qs = As |x1d'|`` into chamber
    s while retracting, against the
    load ``F = m x1d'' + c x1d' + m (fd + fe)`` (the random term at its mean), and with
    ``plant.load = "leg"`` the force the leg's motion and weight ask of the rod, ``(J q''
    - tau_g - tau_el + b q') / r`` (:func:`hydroknee.analysis.sizing.loads`). At full
    opening the orifice valve gives, against that load,
    ``QN sqrt((Psup - Pb)/dpN)`` extending and ``QN sqrt((Psup - Ps)/dpN)`` retracting
    at the steady pressures of :func:`~hydroknee.plant.servo_valve.steady_pressures`;
    the paper's valve gives ``kv E(limit)`` whatever the load.

    Returns
    -------
    dict
        ``extend`` and ``retract``, each with ``peak_need`` [m^3/s] (and ``peak_speed``
        [m/s]), ``available_at_peak`` [m^3/s], ``margin_at_peak`` and ``min_margin`` (the
        smallest ratio available / needed over the period, where the need exceeds 5 %
        of its peak); and ``load_force`` (min, max, mean, the expected load [N]) and
        ``model_kv`` [m^3/(s V)]. With ``series`` also ``series``: the time ``t`` [s],
        the desired rod velocity ``v`` [m/s], the load ``F`` [N], and per direction
        the flow needed and the flow available [m^3/s] at each sample.
    """
    # reference_at reads the reference and the linkage only: pack those alone, so that
    # the controller's, the sampler's or the step's values (absurd ones included, which
    # validation reports) do not enter the margin's arithmetic
    p = pack(Config(reference=config.reference, kinematics=config.kinematics))
    pl, ds = config.plant, config.disturbance
    period = cycle(config.reference, config.simulation.duration)
    t = np.linspace(0.0, period, samples)
    _, v, a = np.array([reference_at(tt, p) for tt in t]).T  # x1d, its rate and acceleration
    w = 2 * np.pi * ds.frequency * t
    fd = ds.scale * (ds.fd_sin * np.sin(w) + ds.fd_cos * np.cos(w) + 0.5 * ds.fd_random
                     + ds.fd_const)
    fe = ds.scale * (ds.fe_sin * np.sin(w) + ds.fe_cos * np.cos(w) + ds.fe_const)
    F = pl.mass * a + pl.damping * v + pl.mass * (fd + fe)
    if pl.load == "leg":  # on the same samples of the same cycle
        F = F + loads(config, samples).leg
    out = {"load_force": {"min": float(F.min()), "max": float(F.max()),
                          "mean": float(F.mean()), "expected": expected_load_force(config)},
           "model_kv": model_valve_gain(config)}
    arrays = {"t": t, "v": v, "F": F}
    for label, sign, area in (("extend", 1.0, pl.area_b), ("retract", -1.0, pl.area_s)):
        need = np.where(sign * v > 0, area * np.abs(v), 0.0)
        avail = np.array([_full_flow(config, f, sign > 0) for f in F])
        arrays[f"{label}_need"], arrays[f"{label}_available"] = need, avail
        i = int(np.argmax(need))
        if need[i] == 0.0:  # a reference that never moves this way needs no flow
            out[label] = {"peak_need": 0.0, "peak_speed": 0.0,
                          "available_at_peak": float(avail[i]), "margin_at_peak": math.inf,
                          "min_margin": math.inf}
            continue
        use = need > 0.05 * need[i]
        out[label] = {"peak_need": float(need[i]), "peak_speed": float(abs(v[i])),
                      "available_at_peak": float(avail[i]),
                      "margin_at_peak": float(avail[i] / need[i]),
                      "min_margin": float(np.min(avail[use] / need[use]))}
    if series:
        out["series"] = arrays
    return out


def _full_flow(config: Config, load: float, extending: bool) -> float:
    pl = config.plant
    if pl.valve_model == "paper":  # (3): Qb = kv E(limit) extending, Qs = kv |E(-limit)|
        lim = pl.command_limit
        if lim == 0.0:
            return math.inf
        return pl.valve_gain * (lim - (pl.deadband_upper if extending else pl.deadband_lower))
    Pb, Ps = steady_pressures(pl, load, extending)
    dp = (pl.supply_pressure - Pb) if extending else (pl.supply_pressure - Ps)
    return pl.rated_flow * math.sqrt(max(dp, 0.0) / pl.rated_pressure_drop)


__all__ = ["flow_margin"]
