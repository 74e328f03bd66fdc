"""``hydroknee reference show``: what a reference asks of the mechanism and the valve,
before any loop is closed.

Over one cycle of the reference (:func:`hydroknee.reference_table.cycle`) it evaluates
the desired knee angle and its derivatives with the loop's own kernels, the desired rod
motion through the linkage, the chamber range of the mounting, and the flow the motion
needs against what the valve gives at full command (:func:`hydroknee.flow.flow_margin`).
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

import numpy as np

from ..flow import flow_margin
from ..plant.cylinder import stroke_limits
from ..plant.linkage import geometry, rod_from_angle
from ..reference_table import knee_reference_series
from ..result import ExperimentResult, write_result
from ..scenario import Scenario

#: Samples over the cycle.
SAMPLES = 2001


def reference_summary(scenario: Scenario, samples: int = SAMPLES) -> dict:
    """The reference's demands on the mechanism and the valve.

    Returns
    -------
    dict
        ``cycle`` [s]; ``knee_angle`` (min, max [deg] and their times [s]);
        ``peak_knee_speed`` [deg/s], ``peak_knee_acceleration`` [deg/s^2];
        ``rod`` (``x1d0``, the desired rod position at t = 0, a natural
        ``initial.rod_position``; min, max; the chamber range ``stroke``) [m];
        ``peak_rod_speed`` and ``peak_rod_acceleration`` [m/s, m/s^2]; ``flow``
        (:func:`~hydroknee.flow.flow_margin` without its series, flows in m^3/s); and
        ``series``: the sampled signals (not JSON), with the linkage over its whole
        reach (``reach_q`` [rad], ``reach_x1`` [m]; ``reach_range``, its ends [rad]).
    """
    cfg = scenario
    fm = flow_margin(cfg, samples, series=True)
    s = fm.pop("series")
    t = s["t"]
    q, dq, ddq = knee_reference_series(cfg.reference, t)
    g = geometry(cfg.kinematics)
    x, J, H = rod_from_angle(q, g.d5, g.d6, g.d7, g.q_offset)
    dx, ddx = J * dq, H * dq * dq + J * ddq
    pl = cfg.plant
    lo, hi = stroke_limits(pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
    i, j = int(np.argmin(q)), int(np.argmax(q))
    a_lo, a_hi = g.angle_range
    reach_q = np.linspace(a_lo, a_hi, 1001)[1:-1]
    reach_x = rod_from_angle(reach_q, g.d5, g.d6, g.d7, g.q_offset)[0]
    return {
        "cycle": float(t[-1]),
        "knee_angle": {"min": math.degrees(q[i]), "t_min": float(t[i]),
                       "max": math.degrees(q[j]), "t_max": float(t[j])},
        "peak_knee_speed": math.degrees(float(np.max(np.abs(dq)))),
        "peak_knee_acceleration": math.degrees(float(np.max(np.abs(ddq)))),
        "rod": {"x1d0": float(x[0]), "min": float(np.min(x)), "max": float(np.max(x)),
                "stroke": [float(lo), float(hi)]},
        "peak_rod_speed": float(np.max(np.abs(dx))),
        "peak_rod_acceleration": float(np.max(np.abs(ddx))),
        "flow": fm,
        "series": {"t": t, "qd": q, "dqd": dq, "ddqd": ddq, "x1d": x, "dx1d": dx,
                   "ddx1d": ddx, **{k: v for k, v in s.items() if k != "t"},
                   "reach_q": reach_q, "reach_x1": reach_x, "reach_range": (a_lo, a_hi)},
    }


def summary_text(summary: dict) -> str:
    """The margins and ranges as printed by the command."""
    ka, rod, fl = summary["knee_angle"], summary["rod"], summary["flow"]
    lines = [
        f"cycle {summary['cycle']:.4g} s; knee angle {ka['min']:.4g} deg (t = "
        f"{ka['t_min']:.4g} s) to {ka['max']:.4g} deg (t = {ka['t_max']:.4g} s)",
        f"peak knee speed {summary['peak_knee_speed']:.4g} deg/s, acceleration "
        f"{summary['peak_knee_acceleration']:.4g} deg/s^2",
        f"rod {rod['min'] * 1e3:.4g} to {rod['max'] * 1e3:.4g} mm within the chamber range "
        f"({rod['stroke'][0] * 1e3:.4g}, {rod['stroke'][1] * 1e3:.4g}) mm; x1d(0) = "
        f"{rod['x1d0']:.6g} m",
        f"peak rod speed {summary['peak_rod_speed']:.4g} m/s, acceleration "
        f"{summary['peak_rod_acceleration']:.4g} m/s^2",
    ]
    for label in ("extend", "retract"):
        d = fl[label]
        avail = d["available_at_peak"]
        avail_text = "unbounded (no plant.command_limit)" if math.isinf(avail) else \
            f"{avail * 6e4:.4g} L/min"
        short = ("; below 1: at full command the valve cannot give the flow the reference "
                 "needs" if d["min_margin"] < 1.0 else "")
        lines.append(f"{label}: needs up to {d['peak_need'] * 6e4:.4g} L/min; the valve at "
                     f"full command gives {avail_text} there; margin at the peak "
                     f"{d['margin_at_peak']:.3g}, smallest {d['min_margin']:.3g}{short}")
    return "\n".join(lines) + "\n"


def reference_figure(scenario: Scenario, summary: dict):
    """Six panels over the cycle: qd, x1d with the chamber range, the rod speed, the
    flow needed against the valve's, qd'' and x1 against the knee angle."""
    from .plotting import plt

    s, rod = summary["series"], summary["rod"]
    t = s["t"]
    fig, axes = plt.subplots(2, 3, figsize=(12.0, 6.4), layout="constrained")
    ax = axes[0, 0]
    ax.plot(t, np.degrees(s["qd"]), color="k", lw=1.2)
    ax.set(xlabel="t [s]", ylabel="qd [deg]", title="desired knee angle")
    ax = axes[0, 1]
    ax.plot(t, s["x1d"] * 1e3, color="tab:blue", lw=1.2)
    for lim, name in zip(rod["stroke"], ("chamber b empty", "chamber s empty")):
        ax.axhline(lim * 1e3, color="tab:red", ls="--", lw=1.0)
        ax.annotate(name, (t[0], lim * 1e3), color="tab:red", fontsize=8,
                    va="bottom" if lim < 0 else "top")
    ax.set(xlabel="t [s]", ylabel="x1d [mm]", title="desired rod position")
    ax = axes[0, 2]
    ax.plot(t, s["dx1d"] * 1e3, color="tab:blue", lw=1.2)
    ax.set(xlabel="t [s]", ylabel="dx1d/dt [mm/s]", title="desired rod speed")
    ax = axes[1, 0]
    for label, color in (("extend", "tab:blue"), ("retract", "tab:orange")):
        need = s[f"{label}_need"] * 6e4
        ax.plot(t, need, color=color, lw=1.2, label=f"needed, {label}ing")
        avail = s[f"{label}_available"] * 6e4
        if np.all(np.isfinite(avail)):
            ax.plot(t, avail, color=color, ls="--", lw=1.0,
                    label=f"valve at full command, {label}ing")
    ax.set(xlabel="t [s]", ylabel="flow [L/min]", title="flow: needed and available")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    ax.plot(t, np.degrees(s["ddqd"]), color="k", lw=1.2)
    ax.set(xlabel="t [s]", ylabel="d2qd/dt2 [deg/s^2]", title="desired knee acceleration")
    ax = axes[1, 2]
    ax.plot(np.degrees(s["qd"]), s["x1d"] * 1e3, color="tab:blue", lw=1.5,
            label="over the reference")
    for lim in rod["stroke"]:
        ax.axhline(lim * 1e3, color="tab:red", ls="--", lw=1.0)
    ax.set(xlabel="knee angle [deg]", ylabel="x1 [mm]",
           title="rod against knee angle (stroke dashed)")
    ax.legend(fontsize=7)
    ref = scenario.reference
    what = (f"table {Path(ref.file).name}" if ref.kind == "table" else
            f"sine {math.degrees(ref.mean_angle):.4g} +- {math.degrees(ref.amplitude):.4g} "
            f"deg at {ref.frequency:.4g} Hz")
    fig.suptitle(f"reference: {what}; preset {scenario.preset}", fontsize=10)
    return fig


def kinematics_figure(scenario: Scenario, summary: dict):
    """x1 against the knee angle: the linkage over its reach, the part the reference
    uses, and the stroke limits of the chambers (all from :func:`reference_summary`)."""
    from .plotting import plt

    s, rod = summary["series"], summary["rod"]
    a_lo = s["reach_range"][0]
    q, x = s["reach_q"], s["reach_x1"]
    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    ax.plot(np.degrees(q), x * 1e3, color="0.6", lw=1.0, label="linkage over its reach")
    ax.plot(np.degrees(s["qd"]), s["x1d"] * 1e3, color="tab:blue", lw=2.5,
            label="over the reference")
    for lim, name in zip(rod["stroke"], ("chamber b empty (-Vb/Ab)",
                                          "chamber s empty (Vs/As)")):
        ax.axhline(lim * 1e3, color="tab:red", ls="--", lw=1.0)
        ax.annotate(name, (np.degrees(a_lo) + 2, lim * 1e3), color="tab:red", fontsize=8,
                    va="bottom" if lim < 0 else "top")
    k = scenario.kinematics
    ax.set(xlabel="knee angle q [deg]", ylabel="x1 [mm]",
           title=f"d1-d4 = {k.d1:.4g}, {k.d2:.4g}, {k.d3:.4g}, {k.d4:.4g} m; "
                 f"d7 = {k.d7:.5g} m", ylim=(rod["stroke"][0] * 1e3 - 20,
                                            rod["stroke"][1] * 1e3 + 20))
    ax.legend(fontsize=8, loc="center right")
    return fig


def kinematics_result(scenario: Scenario, summary: dict) -> ExperimentResult:
    """``hydroknee kinematics --out``'s result: ``kinematics.png``/``.pdf``,
    ``scenario.toml`` and ``provenance.json``, from :func:`reference_summary`'s
    ``summary``."""
    return ExperimentResult(
        command="kinematics", scenario=scenario,
        figures={"kinematics": lambda: kinematics_figure(scenario, summary)},
        scenario_note="hydroknee kinematics: the scenario with the mounting's kinematics",
        repeat="hydroknee reference show --scenario scenario.toml --out NEW_DIR",
        provenance={"files": ["kinematics.png", "kinematics.pdf"]})


def write_kinematics_figure(scenario: Scenario, out: str | os.PathLike, *,
                            force: bool = False) -> Path:
    """Write :func:`kinematics_result` (staged; an existing ``out`` needs ``force``)."""
    return write_result(kinematics_result(scenario, reference_summary(scenario)), out,
                        force=force)


def series_csv(summary: dict) -> str:
    """The sampled signals as CSV (SI units, angles in rad)."""
    s = summary["series"]
    names = ["t", "qd", "dqd", "ddqd", "x1d", "dx1d", "ddx1d", "F", "extend_need",
             "extend_available", "retract_need", "retract_available"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for row in zip(*(s[n] for n in names)):
        w.writerow([repr(float(v)) for v in row])
    return buf.getvalue()


def _json_safe(obj):
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items() if k != "series"}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def reference_result(scenario: Scenario, summary: dict) -> ExperimentResult:
    """``hydroknee reference show``'s result: ``reference.csv``, ``margins.json`` (its
    summary), ``reference.png``/``.pdf``, ``scenario.toml`` and ``provenance.json``, from
    :func:`reference_summary`'s ``summary``."""
    return ExperimentResult(
        command="reference show", scenario=scenario,
        rows={"reference.csv": series_csv(summary)},
        metrics=_json_safe(summary), metrics_file="margins.json",
        figures={"reference": lambda: reference_figure(scenario, summary)},
        scenario_note="hydroknee reference show: the scenario whose reference it shows",
        repeat="hydroknee reference show --scenario scenario.toml --out NEW_DIR",
        provenance={"files": ["reference.png", "reference.pdf", "reference.csv",
                              "margins.json"]})


def write_reference_show(scenario: Scenario, out: str | os.PathLike, *,
                         force: bool = False) -> dict:
    """Write :func:`reference_result` into ``out`` (staged, moved into place when
    complete; an existing ``out`` needs ``force``). Returns the summary."""
    summary = reference_summary(scenario)
    write_result(reference_result(scenario, summary), out, force=force)
    return summary


__all__ = ["reference_summary", "summary_text", "reference_figure", "kinematics_figure",
           "write_kinematics_figure", "kinematics_result", "series_csv",
           "reference_result", "write_reference_show", "SAMPLES"]
