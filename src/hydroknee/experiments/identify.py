"""``hydroknee identify``: fit a scenario's plant to a rig's record, validate the fit on a
record it did not see, and write the result directory.

:func:`identify` reads nothing from the command line: a notebook calls it with a
scenario, a :class:`~.identify_data.Record` and the boxes of
:func:`~.identify_fit.parse_fit`; :func:`write_identify` writes ``fit.json`` (values,
95 % intervals, the correlation matrix, the strongly correlated pairs, the fit per
channel), ``report.md``, ``fitted.toml`` (the scenario with the fitted values, for
``simulate``, ``bode`` or ``compare``), ``residuals.png`` (the weighted residuals
against time and their spectrum), ``validation.png`` (measured against simulated, with
``--validate``), ``scenario.toml`` (the replay of the record at the fitted values) and
``provenance.json``, staged and moved into place when complete.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..scenario import Scenario, apply_overrides
from .identify_data import Record, nrmse_fit, replay_scenario, sigmas
from .identify_fit import (Fit, Objective, fit as run_fit, lead_in, nuisance_boxes,
                           segments)

#: A record longer than twice this is fitted on its first PREFIX_SECONDS first (every
#: start), and the whole record from that fit: a plant that integrates the command drifts
#: far from a long record at the scenario's values, where the fit's steps are small [s].
PREFIX_SECONDS = 1.0

#: The channels' units in the report and the figures: (factor from SI, unit).
SHOWN = {"x1": (1e3, "mm"), "q": (180.0 / math.pi, "deg"), "Pb": (1e-6, "MPa"),
         "Ps": (1e-6, "MPa")}


@dataclass(frozen=True)
class Validation:
    """The fitted scenario replaying a record it did not see: ``record``, the run's
    samples ``simulated`` [SI] and the NRMSE ``fit`` [%] per channel."""

    record: Record
    simulated: dict = field(repr=False)
    fit: dict


@dataclass(frozen=True)
class Identification:
    """What :func:`identify` found.

    Attributes
    ----------
    scenario : Scenario
        The scenario fitted (the model).
    fitted : Scenario
        ``scenario`` with the fitted values.
    record : Record
    sigma : dict
        ``{channel: (sigma [SI], its source)}``.
    result : Fit
    fit_percent : dict
        NRMSE fit on the record itself [%] per channel.
    shooting : str
    validation : Validation or None
    """

    scenario: Scenario
    fitted: Scenario
    record: Record
    sigma: dict
    result: Fit
    fit_percent: dict
    shooting: str
    validation: Validation | None = None


def replay(scenario, record: Record) -> dict:
    """``{channel: samples}`` of ``scenario`` replaying ``record`` from its measured start
    (one run, single shooting)."""
    from ..sim.simulate import simulate

    run = simulate(replay_scenario(scenario, record))
    tt = record.t - record.t[0]
    return {n: np.interp(tt, run.series["t"], run.series[n]) for n in record.y}


def identify(scenario: Scenario, record: Record, boxes, *, shooting: str = "single",
             starts: int = 1, seed: int = 0, max_nfev: int = 30,
             validate: Record | None = None, threads: int | None = None,
             progress=None) -> Identification:
    """Fit ``boxes`` of ``scenario`` to ``record`` (:mod:`.identify_fit`; a long record
    after a fit on its first :data:`PREFIX_SECONDS`, where the ``starts`` are tried),
    then replay the fitted scenario on ``validate``.

    Raises
    ------
    ScenarioError
        The replay of a record is not a valid run of the scenario.
    NotIdentifiable
        A fitted parameter does not move the output of this record.
    """
    rep = replay_scenario(scenario, record)
    sig = sigmas(record, scenario)
    weights = {n: v[0] for n, v in sig.items()}
    lead = lead_in(rep, record.period)

    def objective(rec):
        segs = segments(rec, shooting, lead)
        return Objective(rep, list(boxes), rec, weights, segs,
                         nuisance_boxes(rec, weights, segs), threads=threads)

    start = scenario
    n_pre = int(round(PREFIX_SECONDS / record.period))
    if len(record.t) > 2 * n_pre:  # warm start: the starts on a prefix, then the whole
        pre = run_fit(objective(prefix(record, n_pre)), scenario, starts=starts, seed=seed,
                      max_nfev=max_nfev, progress=progress)
        start = apply_overrides(scenario, {b.key: float(v)
                                           for b, v in zip(pre.boxes, pre.values)})
        starts = 1
    res = run_fit(objective(record), start, starts=starts, seed=seed, max_nfev=max_nfev,
                  progress=progress)
    fitted = apply_overrides(scenario, {b.key: float(v) for b, v in zip(res.boxes, res.values)})
    own = {n: nrmse_fit(record.y[n], res.simulated[n]) for n in record.y}
    val = None
    if validate is not None:
        sim = replay(fitted, validate)
        val = Validation(validate, sim, {n: nrmse_fit(validate.y[n], sim[n])
                                         for n in validate.y})
    return Identification(scenario, fitted, record, sig, res, own, shooting, val)


def prefix(record: Record, n: int) -> Record:
    """The first ``n`` samples of ``record``."""
    from dataclasses import replace

    return replace(record, t=record.t[:n], u=record.u[:n],
                   y={k: v[:n] for k, v in record.y.items()})


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def summary(ident: Identification) -> dict:
    """``fit.json``: the fitted values, their intervals and boxes, the correlation, the
    strongly correlated pairs, the residuals' scale, the fit per channel, the starts."""
    r = ident.result
    return {
        "parameters": [{"key": b.key, "value": float(v), "interval_95": [float(lo), float(hi)],
                        "box": [b.lo, b.hi], "log": b.log, "at_bound": b.key in r.at_bound}
                       for b, v, (lo, hi) in zip(r.boxes, r.values, r.intervals)],
        "correlation": {"keys": [b.key for b in r.boxes],
                        "matrix": [[float(c) for c in row] for row in r.correlation]},
        "strongly_correlated": [{"keys": [a, b], "correlation": c}
                                for a, b, c in r.correlated_pairs()],
        "residual_scale": r.scale, "cost": r.cost,
        "channels": {n: {"column": ident.record.channels[n].column, "sigma": s,
                         "sigma_from": src, "fit_percent": ident.fit_percent[n]}
                     for n, (s, src) in ident.sigma.items()},
        "validation": None if ident.validation is None else {
            "file": ident.validation.record.path, "fit_percent": ident.validation.fit},
        "shooting": ident.shooting, "starts": r.starts, "runs": r.runs,
        "initial_states": r.states,
    }


def report_text(ident: Identification) -> str:
    """``report.md``: the values with their intervals, the correlated pairs, the fit per
    channel on the record and on the validation record."""
    r = ident.result
    lines = ["# Identification", "",
             f"`{Path(ident.record.path).name}`: {len(ident.record.t)} samples at "
             f"{1.0 / ident.record.period:g} Hz ({len(ident.record.t) * ident.record.period:g}"
             f" s), channels {', '.join(ident.record.y)}; {ident.shooting} shooting, "
             f"{len(r.starts)} start(s), {r.runs} simulations.", "",
             "| parameter | fitted | 95 % interval | box |", "|---|---|---|---|"]
    for b, v, (lo, hi) in zip(r.boxes, r.values, r.intervals):
        note = " (at its bound: the interval is not reliable)" if b.key in r.at_bound else ""
        lines.append(f"| `{b.key}` | {_fmt(v)} | {_fmt(lo)} to {_fmt(hi)}{note} | "
                     f"[{_fmt(b.lo)}, {_fmt(b.hi)}]{' log' if b.log else ''} |")
    pairs = r.correlated_pairs()
    lines += ["", f"Residual scale {r.scale:.3g} (the residuals' RMS in sigmas: about 1 when "
              "the sigmas are the noise and the model fits).", ""]
    if pairs:
        lines.append("Not separately identifiable from this record (correlation beyond "
                     "0.95): " + "; ".join(f"`{a}` and `{b}` ({c:+.3f})" for a, b, c in pairs)
                     + ".")
        lines.append("")
    lines += ["| channel | column | sigma | from | fit on the record [%] |"
              + (" fit on the validation record [%] |" if ident.validation else ""),
              "|---|---|---|---|---|" + ("---|" if ident.validation else "")]
    for n, (s, src) in ident.sigma.items():
        row = (f"| {n} | `{ident.record.channels[n].column}` | {s:.3g} | {src} | "
               f"{ident.fit_percent[n]:.2f} |")
        if ident.validation:
            v = ident.validation.fit.get(n)
            row += f" {v:.2f} |" if v is not None else " - |"
        lines.append(row)
    return "\n".join(lines) + "\n"


def residual_figure(ident: Identification):
    """The residuals of each channel against time and their amplitude spectrum."""
    from .plotting import plt

    rec, r = ident.record, ident.result
    names = list(rec.y)
    fig, axes = plt.subplots(len(names), 2, figsize=(9, 2.2 * len(names) + 0.6),
                             layout="constrained", squeeze=False)
    t = rec.t - rec.t[0]
    for (a, b), n in zip(axes, names):
        k, unit = SHOWN[n]
        e = (r.simulated[n] - rec.y[n]) * k
        a.plot(t, e, lw=0.5, color="tab:blue")
        a.set_ylabel(f"{n}: sim - meas [{unit}]")
        spec = np.abs(np.fft.rfft(e - e.mean())) * 2.0 / len(e)
        f = np.fft.rfftfreq(len(e), rec.period)
        b.loglog(f[1:], spec[1:], lw=0.5, color="tab:blue")
        b.set_ylabel(f"|FFT| [{unit}]")
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("frequency [Hz]")
    axes[0, 0].set_title("residuals against time")
    axes[0, 1].set_title("their spectrum")
    return fig


def validation_figure(ident: Identification):
    """Measured against simulated on the validation record, with the fit per channel."""
    from .plotting import plt

    v = ident.validation
    names = list(v.record.y)
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names) + 0.6),
                             layout="constrained", squeeze=False, sharex=True)
    t = v.record.t - v.record.t[0]
    for ax, n in zip(axes[:, 0], names):
        k, unit = SHOWN[n]
        ax.plot(t, v.record.y[n] * k, lw=0.8, color="black", label="measured")
        ax.plot(t, v.simulated[n] * k, lw=0.8, color="tab:orange", ls="--",
                label=f"fitted model (fit {v.fit[n]:.1f} %)")
        ax.set_ylabel(f"{n} [{unit}]")
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(f"validation on {Path(v.record.path).name}, a record the fit did not see")
    return fig


def identify_result(ident: Identification, command: str = "identify"):
    """The :class:`hydroknee.result.ExperimentResult` of a fit (module docstring):
    ``fit.json``, ``report.md``, ``fitted.toml``, the replay's ``scenario.toml``, the
    residuals' (and the validation's) figure and the provenance."""
    from .. import provenance as prov
    from ..outputs import jsonable
    from ..result import ExperimentResult

    fitted = Scenario(**{**dict(ident.fitted), "preset": getattr(ident.scenario, "preset",
                                                                 "paper")})
    rep = replay_scenario(fitted, ident.record)
    rep = Scenario(**{**dict(rep), "preset": fitted.preset,
                      "description": "the record replayed at the fitted values"})
    figures = {"residuals": lambda: residual_figure(ident)}
    if ident.validation is not None:
        figures["validation"] = lambda: validation_figure(ident)
    files = ["fit.json", "report.md", "fitted.toml", "scenario.toml",
             *(f"{stem}.png" for stem in figures)]
    return ExperimentResult(
        command=command, scenario=rep, controllers=("open-loop",),
        rows={"fit.json": prov.to_json(jsonable(summary(ident))),
              "fitted.toml": prov.scenario_text(
                  fitted, "hydroknee identify: the scenario with the fitted values (fit.json)")},
        report=report_text(ident), figures=figures, formats=("png",),
        scenario_note="hydroknee identify: the record replayed at the fitted values",
        provenance=jsonable(dict(
            files=files, data={"file": ident.record.path, "sha256": ident.record.sha256},
            validation=None if ident.validation is None else {
                "file": ident.validation.record.path,
                "sha256": ident.validation.record.sha256},
            fitted=[b.key for b in ident.result.boxes], shooting=ident.shooting)),
        repeat="hydroknee simulate --scenario scenario.toml --out NEW.csv")


def write_identify(ident: Identification, out: str | os.PathLike, *, force: bool = False,
                   command: str = "identify") -> Path:
    """Write the result directory (:func:`identify_result`) through the one result
    writer, staged."""
    from ..result import write_result

    return write_result(identify_result(ident, command), out, force=force)


__all__ = ["PREFIX_SECONDS", "prefix", "SHOWN", "Validation", "Identification", "replay", "identify", "summary",
           "report_text", "residual_figure", "validation_figure", "identify_result",
           "write_identify"]
