"""``hydroknee margins``'s result: the table, ``metrics.json``, the |S| figure and the
report, formatted from a :class:`~hydroknee.experiments.margins.MarginsResult` (nothing
is computed here)."""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

import numpy as np

from ..fmt import sig
from ..result import ExperimentResult, write_result
from ..scenario import Scenario

COLUMNS = ("controller", "preset", "t_s", "knee_angle_deg", "rod_position_mm",
           "gain_margin_db", "phase_margin_deg", "delay_margin_ms", "delay_margin_samples",
           "sensitivity_peak", "sensitivity_frequency_Hz", "pole_frequency_Hz",
           "pole_damping", "stable")


def table_rows(result) -> list[dict]:
    """One row per controller and operating point."""
    rows = []
    for name in result.controllers:
        for pm in result.points[name]:
            m, pt = pm.margins, pm.point
            rows.append({"controller": name, "preset": result.presets[name], "t_s": pt.t,
                         "knee_angle_deg": math.degrees(pt.q),
                         "rod_position_mm": pt.x1 * 1e3,
                         "gain_margin_db": m.gain_margin_db,
                         "phase_margin_deg": m.phase_margin,
                         "delay_margin_ms": m.delay_margin * 1e3,
                         "delay_margin_samples": m.delay_margin_samples,
                         "sensitivity_peak": m.sensitivity_peak,
                         "sensitivity_frequency_Hz": m.sensitivity_frequency,
                         "pole_frequency_Hz": m.pole_frequency,
                         "pole_damping": m.pole_damping, "stable": m.stable})
    return rows


def _num(v, digits=3) -> str:
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "–")
    return sig(v, digits)


def markdown_table(result) -> str:
    """The report's table (docs/margins.md shows the same)."""
    head = ("| controller | knee angle [deg] | rod [mm] | GM [dB] | PM [deg] | "
            "delay margin [ms] | [samples] | peak abs S | at [Hz] | least-damped pole "
            "[Hz, zeta] | stable |")
    lines = [head, "|" + "---|" * 11]
    for r in table_rows(result):
        lines.append(
            f"| `{r['controller']}` | {r['knee_angle_deg']:.1f} | {r['rod_position_mm']:.2f} | "
            f"{_num(r['gain_margin_db'])} | {_num(r['phase_margin_deg'])} | "
            f"{_num(r['delay_margin_ms'])} | {_num(r['delay_margin_samples'])} | "
            f"{_num(r['sensitivity_peak'])} | {_num(r['sensitivity_frequency_Hz'])} | "
            f"{_num(r['pole_frequency_Hz'])}, {_num(r['pole_damping'], 2)} | "
            f"{_num(r['stable'])} |")
    return "\n".join(lines)


def table_csv(result) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in table_rows(result):
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def metrics(result) -> dict:
    """``metrics.json``: per controller its preset, delay and points (operating point and
    margins; inf written as the string "inf")."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return "inf" if v > 0 else ("-inf" if v < 0 else None)
        return v

    out = {"plant": result.plant, "friction_linearised": result.friction, "controllers": {}}
    for name in result.controllers:
        cfg = result.configs[name]
        pts = []
        for pm in result.points[name]:
            pt = pm.point
            pts.append({"t": pt.t, "rod_position": pt.x1, "knee_angle": pt.q,
                        "pressure_b": pt.Pb, "pressure_s": pt.Ps, "holding_command": pt.u0,
                        "residual_rates": list(pt.residual), "law_command": pt.u_law,
                        "plant_states": list(pm.plant_states),
                        "law_states": list(pm.law_states),
                        **{k: clean(v) for k, v in pm.margins.as_dict().items()}})
        out["controllers"][name] = {"preset": result.presets[name],
                                    "sample_period": cfg.controller.sample_period,
                                    "delay_samples": cfg.controller.delay_samples,
                                    "points": pts}
    return out


def sensitivity_figure(result):
    """|S| against frequency, one panel per controller, a curve per operating point."""
    from .plotting import plt

    n = len(result.controllers)
    fig, axes = plt.subplots(n, 1, figsize=(7.5, 2.2 * n + 0.8), sharex=True,
                             layout="constrained", squeeze=False)
    for ax, name in zip(axes[:, 0], result.controllers):
        for pm in result.points[name]:
            S = np.abs(1.0 / (1.0 + pm.L))
            ax.loglog(pm.omega / (2 * math.pi), S,
                      label=f"q = {math.degrees(pm.point.q):.0f} deg"
                      + ("" if pm.margins.stable else " (unstable)"))
        ax.axhline(2.0, color="grey", lw=0.8, ls="--")
        ax.set_ylabel(f"|S|, {name}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("frequency [Hz] (up to the Nyquist frequency)")
    axes[0, 0].set_title(f"sensitivity of the sampled loop broken at the valve command, "
                         f"{result.plant}")
    return fig


def report(result) -> str:
    first = result.configs[result.controllers[0]]
    T, d = first.controller.sample_period, first.controller.delay_samples
    lines = [f"# Linear margins on `{result.plant}`", "",
             f"The sampled loop (T = {sig(T)} s, {d} sample(s) of delay) linearised at "
             f"{len(result.points[result.controllers[0]])} operating points over one "
             "reference period (docs/margins.md): the rod at rest at the reference's "
             "position, the pressures holding the load, broken at the valve command. "
             "The valve's overlap and the law's deadband inverse are linearised by their "
             "slopes outside the band; adaptation is frozen; the seal friction is "
             + ("kept." if result.friction else "left out."), "",
             "Gains from: " + ", ".join(f"`{n}` {result.presets[n]}"
                                       for n in result.controllers) + ".", "",
             markdown_table(result), "",
             "A margin of a loop whose closed loop is unstable (stable: no) is the distance "
             "to a crossing, not a guarantee; the least-damped pole's negative damping "
             "is the growing oscillation.", ""]
    return "\n".join(lines)


def margins_result(result, scenario: Scenario | None = None) -> ExperimentResult:
    """The result as written: ``report.md``, ``table.csv``, ``metrics.json``,
    ``sensitivity.png``/``.pdf``, ``scenario.toml`` (the first controller's
    configuration) and ``provenance.json``."""
    first = result.controllers[0]
    sc = Scenario(**{**dict(result.configs[first]),
                     "preset": result.presets[first],
                     "description": f"hydroknee margins on {result.plant}"})
    return ExperimentResult(
        command="margins", scenario=sc, controllers=tuple(result.controllers),
        rows={"table.csv": table_csv(result)}, metrics=metrics(result),
        report=report(result), figures={"sensitivity": lambda: sensitivity_figure(result)},
        scenario_note=f"hydroknee margins: the configuration of {first}",
        provenance={"plant": result.plant, "presets": dict(result.presets),
                    "points": len(result.points[first]), "friction": result.friction})


def write_margins(result, out: str | os.PathLike, *, force: bool = False,
                  html: bool = False) -> Path:
    """Write the result (:func:`margins_result`) through the one writer."""
    return write_result(margins_result(result), out, force=force, html=html)


__all__ = ["COLUMNS", "table_rows", "markdown_table", "table_csv", "metrics",
           "sensitivity_figure", "report", "margins_result", "write_margins"]
