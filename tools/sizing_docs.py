"""The `physical` preset's sizing and its runs in docs/exoskeleton.md, from the sizing function
and the preset: ``python tools/sizing_docs.py docs/exoskeleton.md`` rewrites the blocks
``physical-sizing`` (every number of the derivation, from
:func:`hydroknee.analysis.sizing.size_actuator` and its task) and ``physical-runs`` (the PID's
and the state feedback's runs on the preset, 3 s, seed 0)."""

from __future__ import annotations

import math
import sys
import warnings

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

import numpy as np

from tools.pages import pages_main

#: The runs of the ``physical-runs`` block: controller, horizon [s] (seed 0).
RUNS = (("pid", 3.0), ("sf", 3.0))


def _g(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}g}"


def sizing_numbers() -> dict[str, float]:
    """Every number the derivation quotes, by name, from the sizing task and function."""
    from hydroknee.analysis.sizing import (SizingTask, gravity, highest_resonance, loads,
                                           resonance, size_actuator, stall_force)
    from hydroknee.plant.fluid import effective_bulk_modulus
    from hydroknee.plant.linkage import geometry, rod_from_angle
    from hydroknee.plant.servo_valve import null_pressure_gain, underlap
    from hydroknee.presets import get

    task = SizingTask()
    keys = size_actuator(task)
    cfg = get("physical")
    ref, leg, pl = cfg.reference, cfg.leg, cfg.plant
    ld = loads(cfg)
    w = 2 * math.pi * ref.frequency
    g = geometry(cfg.kinematics)
    r = rod_from_angle(ld.q, g.d5, g.d6, g.d7, g.q_offset)[1]
    f = resonance(cfg, ld.x1)
    f_hi, x_hi = highest_resonance(cfg)
    dp = pl.supply_pressure - pl.tank_pressure
    beta = [float(effective_bulk_modulus(np.float64(P), np.float64(pl.bulk_modulus),
                                         np.float64(pl.air_fraction),
                                         np.float64(pl.polytropic_exponent)))
            for P in (1e6, cfg.initial.pressure_s, pl.supply_pressure)]
    i_ret = int(np.argmin(np.minimum(ld.hold, ld.swing.min(axis=0))))
    flow = max(pl.area_b * ld.dx1.max(), -pl.area_s * ld.dx1.min())
    return {
        "mean_deg": math.degrees(ref.mean_angle), "amp_deg": math.degrees(ref.amplitude),
        "freq": ref.frequency, "speed": ref.amplitude * w, "accel": ref.amplitude * w * w,
        "leg_mass": leg.mass, "leg_d": leg.com_distance, "leg_J": leg.inertia,
        "leg_b": leg.passive_damping,
        "pendulum_hz": math.sqrt(leg.mass * leg.gravity * leg.com_distance / leg.inertia)
        / (2 * math.pi),
        "gravity_max": float(np.abs(gravity(cfg, ld.q)).max()),
        "inertia_max": leg.inertia * ref.amplitude * w * w,
        "swing_torque_max": float(np.abs(ld.torque).max()),
        "r_min": float(r.min()) * 1e3, "r_max": float(r.max()) * 1e3,
        "x_lo": float(ld.x1.min()) * 1e3, "x_hi": float(ld.x1.max()) * 1e3,
        "v_max": float(np.abs(ld.dx1).max()),
        "F_ext": ld.extending, "F_ret": ld.retracting,
        "F_ret_deg": math.degrees(float(ld.q[i_ret])),
        "hold_max": float(np.abs(ld.hold).max()),
        "swing_ext": float(ld.swing.max()), "swing_ret": float(-ld.swing.min()),
        "P_sup": pl.supply_pressure / 1e6, "P_load": task.load_fraction * dp / 1e6,
        "A_b": pl.area_b * 1e6, "A_s": pl.area_s * 1e6,
        "bore": 2e3 * math.sqrt(pl.area_b / math.pi),
        "rod": 2e3 * math.sqrt((pl.area_b - pl.area_s) / math.pi),
        "ratio": pl.area_b / pl.area_s,
        "stall": stall_force(pl), "stall_ratio": stall_force(pl) / ld.largest,
        "stall_ret_ratio": pl.supply_pressure * pl.area_s / ld.retracting,
        "coulomb": pl.coulomb_friction, "stribeck": pl.stribeck_friction, "damping": pl.damping,
        "stroke": (ld.x1.max() - ld.x1.min() + 2 * task.stroke_margin) * 1e3,
        "margin": task.stroke_margin * 1e3, "dead": task.dead_volume * 1e6,
        "V_b": pl.volume_b * 1e6, "V_s": pl.volume_s * 1e6,
        "flow": flow * 6e4, "land_drop": task.valve_fraction * dp / 2 / 1e6,
        "rated": pl.rated_flow * 6e4, "rated_key": keys["plant.rated_flow"] * 6e4,
        "beta_1MPa": beta[0] / 1e9, "beta_mid": beta[1] / 1e9, "beta_sup": beta[2] / 1e9,
        "f_lo": float(f.min()), "f_hi": f_hi, "x_f_hi": x_hi * 1e3,
        "spool": pl.spool_bandwidth, "slew": pl.spool_slew_rate,
        "null": pl.null_leakage * 6e4, "underlap": underlap(pl) * 100,
        "null_gain": null_pressure_gain(pl) / 1e6,
        "null_power": pl.null_leakage * dp,
        "P_s0": cfg.initial.pressure_s / 1e6, "P_b0": cfg.initial.pressure_b / 1e6,
    }


def sizing_table() -> str:
    """The ``physical-sizing`` block: the derivation's numbers as a table."""
    n = sizing_numbers()
    rows = [
        ("the swing", f"q = {n['mean_deg']:.0f}° ± {n['amp_deg']:.0f}° at {n['freq']:g} Hz: "
         f"peak speed {_g(n['speed'])} rad/s, peak acceleration {_g(n['accel'])} rad/s²"),
        ("the leg", f"m = {_g(n['leg_mass'])} kg, d = {_g(n['leg_d'])} m, J = "
         f"{_g(n['leg_J'])} kg m², b = {_g(n['leg_b'])} N m s/rad; pendulum frequency "
         f"{_g(n['pendulum_hz'])} Hz"),
        ("knee torques", f"gravity up to {_g(n['gravity_max'])} N m, inertia up to "
         f"{_g(n['inertia_max'])} N m, over the swing together at most "
         f"{_g(n['swing_torque_max'])} N m; holding at rest up to {_g(n['gravity_max'])} N m"),
        ("through the linkage", f"r = {_g(n['r_min'])}-{_g(n['r_max'])} mm/rad; rod from "
         f"{_g(n['x_lo'])} to {_g(n['x_hi'])} mm, speed up to {_g(n['v_max'])} m/s"),
        ("largest loads", f"extending {_g(n['F_ext'])} N (swing {_g(n['swing_ext'])} N), "
         f"retracting {_g(n['F_ret'])} N (the hold at {n['F_ret_deg']:.0f}°; swing "
         f"{_g(n['swing_ret'])} N)"),
        ("supply", f"{_g(n['P_sup'])} MPa; load pressure at most {_g(n['P_load'])} MPa"),
        ("areas", f"As = {_g(n['F_ret'])} N / {_g(n['P_load'])} MPa = {_g(n['A_s'])} mm²; "
         f"Ab = {_g(n['A_b'])} mm² (bore {_g(n['bore'], 2)} mm, rod {_g(n['rod'], 2)} mm, "
         f"Ab/As = {_g(n['ratio'])})"),
        ("stall force", f"{_g(n['stall'])} N extending, {_g(n['stall_ratio'])} × the largest "
         f"load; retracting {_g(n['stall_ret_ratio'])} × its load"),
        ("seal", f"Coulomb {_g(n['coulomb'])} N, Stribeck {_g(n['stribeck'])} N, viscous "
         f"{_g(n['damping'])} N s/m"),
        ("stroke and volumes", f"{_g(n['stroke'])} mm ({_g(n['margin'])} mm beyond the "
         f"reference each way), {_g(n['dead'])} cm³ dead at each end: Vb = {_g(n['V_b'])} cm³, "
         f"Vs = {_g(n['V_s'])} cm³ at x1 = 0"),
        ("valve flow", f"largest {_g(n['flow'])} L/min at {_g(n['land_drop'])} MPa per land: "
         f"rated {_g(n['rated'])} L/min per land at 3.5 MPa with 10 %"),
        ("fluid", f"βe = {_g(n['beta_1MPa'])} GPa at 1 MPa, {_g(n['beta_mid'])} GPa at "
         f"{_g(n['P_s0'])} MPa, {_g(n['beta_sup'])} GPa at supply"),
        ("resonance", f"{_g(n['f_lo'])}-{_g(n['f_hi'])} Hz over the stroke (highest at "
         f"x1 = {_g(n['x_f_hi'])} mm)"),
        ("spool", f"{n['spool']:g} Hz (≥ 3 × {_g(n['f_hi'])} Hz), slew {n['slew']:g} V/s"),
        ("null leakage", f"{_g(n['null'])} L/min ({_g(n['null_power'])} W): underlap "
         f"{_g(n['underlap'])} % of the stroke, pressure gain {_g(n['null_gain'])} MPa/V"),
        ("start", f"Ps(0) = {_g(n['P_s0'])} MPa, Pb(0) = {_g(n['P_b0'])} MPa"),
    ]
    out = ["| step | numbers |", "|---|---|"]
    out += [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(out)


def run_metrics() -> dict[str, dict]:
    """The metrics of :data:`RUNS` on the ``physical`` preset."""
    import hydroknee
    from hydroknee.scenario import load

    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for ctl, horizon in RUNS:
            sc = load(preset="physical", overrides={"simulation.duration": horizon,
                                               "simulation.seed": 0})
            out[ctl] = hydroknee.simulate(sc.with_controller(ctl)).metrics
    return out


def runs_table(metrics: dict[str, dict] | None = None) -> str:
    """The ``physical-runs`` block."""
    metrics = run_metrics() if metrics is None else metrics
    out = ["| controller | RMS error, settled [mm] | largest, settled [mm] | chatter RMS "
           "[mm/s] | limit cycle | cavitation episodes b / s | saturated [s] | supply "
           "energy [J] | positive work [J] |", "|---|---|---|---|---|---|---|---|---|"]
    for ctl, m in metrics.items():
        ep = m["cavitation_episodes"]
        out.append(f"| {ctl} | {_g(m['rms_z1_settled'] * 1e3)} | "
                   f"{_g(m['max_abs_z1_settled'] * 1e3)} | "
                   f"{_g(m['chatter_velocity_rms'] * 1e3)} | "
                   f"{'yes' if m['limit_cycle'] else 'no'} | {ep['b']} / {ep['s']} | "
                   f"{_g(m['saturation_time'])} | {_g(m['supply_energy'])} | "
                   f"{_g(m['mechanical_work_positive'])} |")
    return "\n".join(out)


def tables() -> dict[str, str]:
    return {"physical-sizing": sizing_table(), "physical-runs": runs_table()}


if __name__ == "__main__":
    sys.exit(pages_main("python tools/sizing_docs.py", __doc__.splitlines()[0], tables))
