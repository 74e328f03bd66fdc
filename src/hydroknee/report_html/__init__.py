"""An interactive, self-contained ``report.html`` for a result directory.

:func:`build_page` reads only the files of a result directory (``metrics.json`` or
``summary.json``, ``report.md``, ``scenario.toml``, ``provenance.json``, the series
CSVs and ``series.parquet``) and returns one HTML page that opens offline: plotly.js is
inlined once, the figures' data are embedded as typed arrays, there is no external
reference. The kind of page follows the command that wrote the directory
(``provenance.json``'s ``command``, :data:`KINDS`):

- ``simulate``: the metrics, and the run's tracking, error with ``+-kb``, command with
  its limit, pressures with supply, tank and floor, and the command's spectrum;
- ``reproduce``: the report's tables and claims, those figures for the study's six
  controllers (constrained and unconstrained apart), and the error against the sample
  rate;
- ``ladder``: the report's tables, the settled and the largest error, the command and
  the pressures across the rungs;
- ``compare``: the report's tables, the tracking, the error in small multiples (one
  panel per controller, shared axes, the whole run beside its last period, the
  envelope over seeds), the command, the pressures, P(``|z1| >= kb``) with its Wilson
  interval, and the error against the sample rate;
- ``bode``: the measured and the model's magnitude and phase, the coherence, the table
  of bands and the chirp run;
- ``sweep report``: the report's tables, P(``|z1| >= kb``) per grid point with Wilson
  intervals, the quantiles of the error, the events and the sensitivity ranking.

Every page ends with the scenario and the provenance in collapsed ``<details>``.
:func:`write_page` writes it into a directory (atomically, refusing an existing page
without ``force``); the commands' ``--html`` build it inside their staged result
directory so that it appears with the rest.
"""

from __future__ import annotations

import html
import os
from pathlib import Path

import numpy as np

from . import figures as F
from .bode_sweep import page_bode, page_sweep, wilson_bars
from .page import markdown_html, render
from .util import (fmt, kb_of, read_json, read_series, read_toml, settle_time, split_markdown,
                   table)

#: File name of the page in a result directory.
PAGE_NAME = "report.html"

#: The commands whose directories have a page, to the kind of page.
KINDS = {"simulate": "run", "reproduce": "study", "ladder": "ladder", "compare": "compare",
         "bode": "bode", "sweep report": "sweep"}

#: Size budget of a page [bytes]: a 10 s study (six runs of 10001 logged rows) stays below.
SIZE_BUDGET = 10_000_000


class NotAResultDirectory(ValueError):
    """The directory holds no result a page can be built from."""


def kind_of(directory: str | os.PathLike) -> str:
    """The kind of page of a result directory (:data:`KINDS`), from its provenance.

    Raises
    ------
    NotAResultDirectory
    """
    d = Path(directory)
    if not d.is_dir():
        raise NotAResultDirectory(f"{d}: not a directory; give the result directory of a "
                                  "command (simulate, reproduce, ladder, compare, bode, "
                                  "sweep report)")
    record = read_json(d / "provenance.json")
    command = None if record is None else record.get("command")
    if command not in KINDS:
        what = "no provenance.json" if record is None else f"command {command!r}"
        raise NotAResultDirectory(
            f"{d}: {what}; a page is built for the result directory of "
            f"{', '.join(KINDS)} (its provenance.json names the command)")
    return KINDS[command]


#: Metrics of a run shown on its page: key, label, scale, unit.
RUN_METRICS = (("rms_z1", "RMS z1", 1e3, "mm"), ("max_abs_z1", "max |z1|", 1e3, "mm"),
               ("rms_z1_settled", "RMS z1, settled", 1e3, "mm"),
               ("max_abs_z1_settled", "max |z1|, settled", 1e3, "mm"),
               ("first_violation_time", "first |z1| >= kb", 1.0, "s"),
               ("rms_u", "RMS u", 1.0, "V"), ("max_abs_u", "max |u|", 1.0, "V"),
               ("saturation_time", "command saturated", 1.0, "s"),
               ("min_pressure", "min pressure", 1e-6, "MPa"),
               ("max_pressure", "max pressure", 1e-6, "MPa"),
               ("chatter_velocity_rms", "chatter RMS (rod velocity above "
                "simulation.chatter_frequency, settled)", 1e3, "mm/s"),
               ("chatter_peak_frequency", "chatter frequency (zero crossings)", 1.0, "Hz"),
               ("limit_cycle", "limit cycle (chatter > 0.1 x reference velocity RMS)", None,
                ""),
               ("cavitation_episodes", "cavitation episodes b / s", None, ""),
               ("command_variation", "command variation per sample, settled", 1.0, "V"),
               ("supply_energy", "supply energy", 1.0, "J"),
               ("mechanical_work_positive", "mechanical work, positive", 1.0, "J"),
               ("mechanical_work_negative", "mechanical work, negative", 1.0, "J"),
               ("efficiency", "efficiency (positive work / supply energy)", 1.0, ""),
               ("simulated_time", "simulated time", 1.0, "s"), ("dt", "plant step", 1.0, "s"),
               ("kb", "kb", 1e3, "mm"))


def _shown(value, scale):
    """A metric's cell: a number scaled, a flag as yes/no, a per-chamber record as b / s."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, dict):
        return " / ".join(str(value.get(k)) for k in ("b", "s"))
    return fmt(value, scale)


def run_metrics_table(metrics: dict) -> str:
    """The metrics of one run as an HTML table (numbers by the reports' formatter,
    :func:`hydroknee.fmt.sig`, 3 significant digits)."""
    rows = [[label, _shown(metrics.get(key), scale), unit, key]
            for key, label, scale, unit in RUN_METRICS if key in metrics]
    ev = metrics.get("event")
    rows.append(["run", "completed" if not ev else
                 f"{ev['type']} at {fmt(ev['time'], digits=4)} s", "", "event"])
    return table(["metric", "value", "unit", "metrics.json key"], rows, "hk-metrics")


def _page_run(d: Path, scenario: dict, record: dict):
    """The page of one run (simulate): ``(title, intro, sections, figures)``."""
    metrics = read_json(d / scenario.get("output", {}).get("metrics", "metrics.json")) or {}
    files = record.get("files", {})
    series = read_series(d / files.get("timeseries", "timeseries.csv"))
    name = record.get("controllers", ["run"])[0]
    label = F.style(name)[2]
    ev = metrics.get("event")
    figs = F.series_figures({name: series}, kb_of(scenario, metrics), scenario,
                            settle_time(scenario), {name: ev})
    title = f"Run: {label}"
    intro = (f"<p>hydroknee simulate, controller <code>{html.escape(name)}</code>, "
             f"{fmt(metrics.get('simulated_time'))} s, seed {record.get('seed')}"
             + (f"; stopped at {fmt(ev['time'], digits=4)} s ({html.escape(ev['type'])})"
                if ev else "") + ".</p>")
    return title, intro, [("Metrics", run_metrics_table(metrics))], figs


_CONSTRAINED = ("sf", "of", "sf-nodob", "of-nodob")
_UNCONSTRAINED = ("sf-noblf", "of-noblf")


def _page_study(d: Path, scenario: dict, record: dict):
    """The page of a study (reproduce): ``(title, intro, sections, figures)``."""
    metrics = read_json(d / "metrics.json") or {}
    title, body = split_markdown((d / "report.md").read_text())
    runs = {p.stem: read_series(p) for p in sorted((d / "runs").glob("*.csv"))}
    order = [n for n in (*_CONSTRAINED, *_UNCONSTRAINED) if n in runs] + \
        [n for n in runs if n not in _CONSTRAINED + _UNCONSTRAINED]
    runs = {n: runs[n] for n in order}
    ctl = metrics.get("controllers", {})
    kb = kb_of(scenario, next(iter(ctl.values()), None))
    settle = settle_time(scenario)
    events = {n: ctl.get(n, {}).get("event") for n in runs}
    constrained = [n for n in order if n in _CONSTRAINED]
    unconstrained = [n for n in order if n in _UNCONSTRAINED]
    figs = []
    if constrained:
        part = F.series_figures({n: runs[n] for n in constrained}, kb, scenario, settle,
                                {n: events[n] for n in constrained})
        figs += [f for f in part if f["name"] in ("tracking", "error")]
        for f in figs:
            f["title"] += " (constrained controllers, Figs 6-7)"
    if unconstrained:
        part = F.series_figures({n: runs[n] for n in unconstrained}, kb, scenario, settle,
                                {n: events[n] for n in unconstrained}, prefix="noblf-")
        for f in part:
            if f["name"] in ("noblf-tracking", "noblf-error"):
                f["title"] += " (without the BLF, Figs 8-9)"
                figs.append(f)
    allf = F.series_figures(runs, kb, scenario, settle, events, prefix="all-")
    figs += [f for f in allf if f["name"] in ("all-command", "all-pressures", "all-spectrum")]
    rates = metrics.get("sampled_rates")
    if rates:
        figs.append(_sample_rate_study(rates))
    return title or "Study", "", [("", markdown_html(body))], figs


def _sample_rate_study(rates: dict) -> dict:
    """The largest error against the sample rate of Fig. 10's runs."""
    by: dict[str, list] = {}
    for v in rates.values():
        m = v["metrics"]
        err = None if m.get("stopped_early") else m.get("rms_z1_settled")
        by.setdefault(v["controller"], []).append((v["rate"], err, m.get("max_abs_z1")))
    data = []
    for n, pts in by.items():
        pts.sort()
        c, d, label = F.style(n)
        data.append({"type": "scatter", "mode": "lines+markers", "name": label,
                     "x": [p[0] for p in pts], "y": [None if p[2] is None else p[2] * 1e3
                                                     for p in pts],
                     "line": {"color": c, "dash": d}})
    return {"name": "sample-rate", "title": "Largest error against the sample rate "
            "(retuned preset, Fig. 10's runs)", "data": data,
            "layout": {"xaxis": {"title": {"text": "sample rate [Hz]"}, "type": "log"},
                       "yaxis": {"title": {"text": "max |z1| [mm]"}, "type": "log"}}}


def _page_ladder(d: Path, scenario: dict, record: dict):
    """The page of a fidelity ladder: ``(title, intro, sections, figures)``."""
    metrics = read_json(d / "metrics.json") or {}
    title, body = split_markdown((d / "report.md").read_text())
    rungs = [r["name"] for r in metrics.get("rungs", [])]
    rows = metrics.get("rows", [])
    names = list(dict.fromkeys(r["controller"] for r in rows))
    kb = kb_of(scenario)

    def per(key, scale=1.0):
        out = {}
        for n in names:
            by = {r["rung"]: r.get(key) for r in rows if r["controller"] == n}
            out[n] = [None if by.get(g) is None else by[g] * scale for g in rungs]
        return out

    def fig(name, title, key, scale, ytitle, log=False, extra=()):
        data = []
        for n, ys in per(key, scale).items():
            c, dsh, label = F.style(n, names)
            data.append({"type": "scatter", "mode": "lines+markers", "name": label,
                         "x": rungs, "y": ys, "line": {"color": c, "dash": dsh}})
        data += list(extra)
        return {"name": name, "title": title, "data": data,
                "layout": {"xaxis": {"title": {"text": "rung"}},
                           "yaxis": {"title": {"text": ytitle},
                                     **({"type": "log"} if log else {})}}}

    kb_line = {"type": "scatter", "mode": "lines", "name": "kb", "x": rungs,
               "y": [kb * 1e3] * len(rungs), "line": {"color": "#000000", "dash": "dash"}}
    figs = [fig("settled-error", "Settled RMS error across the rungs", "rms_z1_settled",
                1e3, "settled RMS z1 [mm]", log=True),
            fig("max-error", "Largest error across the rungs, with kb", "max_abs_z1", 1e3,
                "max |z1| [mm]", log=True, extra=[kb_line]),
            fig("max-command", "Largest command across the rungs", "max_abs_u", 1.0,
                "max |u| [V]"),
            fig("min-pressure", "Smallest chamber pressure across the rungs", "min_pressure",
                1e-6, "min pressure [MPa]")]
    return title or "Fidelity ladder", "", [("", markdown_html(body))], figs


def _read_parquet(path: Path) -> dict[str, dict[str, np.ndarray]]:
    """``series.parquet`` of a comparison as ``{controller: {column: values}}``."""
    import pandas as pd

    df = pd.read_parquet(path)
    out = {}
    for name, part in df.groupby("controller", sort=False, observed=True):
        out[str(name)] = {c: part[c].to_numpy(dtype=float) for c in part.columns
                          if c != "controller"}
    return out


def _page_compare(d: Path, scenario: dict, record: dict):
    """The page of a comparison: ``(title, intro, sections, figures)``."""
    metrics = read_json(d / "metrics.json") or {}
    title, body = split_markdown((d / "report.md").read_text())
    names = metrics.get("controllers", [])
    kb = kb_of(scenario)
    figs = []
    series_file = d / "series.parquet"
    note = ""
    if series_file.is_file():
        runs = _read_parquet(series_file)
        runs = {n: runs[n] for n in names if n in runs}
        base = F.series_figures(runs, kb, scenario, settle_time(scenario), names=list(runs))
        figs.append(next(f for f in base if f["name"] == "tracking"))
        figs.append(F.error_panels(runs, list(runs), kb, F.reference_period(scenario),
                                   settle_time(scenario)))
        figs += [f for f in base if f["name"] in ("command", "pressures", "spectrum")]
    else:
        note = ("<p class=\"hk-note\">This directory has no series.parquet (written by "
                "hydroknee compare since the HTML report exists): only the tables and the "
                "figures of metrics.json are drawn.</p>")
    rows = metrics.get("table", [])
    if rows:
        figs.append(wilson_bars(
            "violation", "P(|z1| >= kb) per controller, 95 % Wilson interval",
            [r["controller"] for r in rows], [r["p_violation"] for r in rows],
            [r["p_violation_lo"] for r in rows], [r["p_violation_hi"] for r in rows]))
    rate = metrics.get("sample_rate", [])
    if rate:
        data = []
        for n in names:
            pts = sorted((1.0 / r["sample_period"], r["rms_z1_settled"]) for r in rate
                         if r["controller"] == n and r["rms_z1_settled"] is not None)
            if pts:
                c, dsh, label = F.style(n, names)
                data.append({"type": "scatter", "mode": "lines+markers", "name": label,
                             "x": [p[0] for p in pts], "y": [p[1] * 1e3 for p in pts],
                             "line": {"color": c, "dash": dsh}})
        if data:
            figs.append({"name": "sample-rate", "title": "Settled RMS error against the "
                         "sample rate (first seed)", "data": data,
                         "layout": {"xaxis": {"title": {"text": "sample rate 1/T [Hz]"},
                                              "type": "log"},
                                    "yaxis": {"title": {"text": "settled RMS z1 [mm]"},
                                              "type": "log"}}})
    return title or "Comparison", note, [("", markdown_html(body))], figs


_BUILDERS = {"run": _page_run, "study": _page_study, "ladder": _page_ladder,
             "compare": _page_compare, "bode": page_bode, "sweep": page_sweep}


def build_page(directory: str | os.PathLike) -> str:
    """The HTML page of a result directory, from its files only.

    Raises
    ------
    NotAResultDirectory
        No ``provenance.json`` of a known command.
    """
    d = Path(directory)
    kind = kind_of(d)
    record = read_json(d / "provenance.json")
    scenario_file = d / record.get("scenario", "scenario.toml") \
        if isinstance(record.get("scenario"), str) else d / "scenario.toml"
    scenario = read_toml(scenario_file)
    title, intro, sections, figs = _BUILDERS[kind](d, scenario, record)
    meta = (f'<p class="hk-note">hydroknee {html.escape(str(record.get("hydroknee_version")))}'
            f", <code>{html.escape(record.get('command', ''))}</code>; repeat: "
            f"<code>{html.escape(str(record.get('repeat', '')))}</code></p>")
    appendices = [("Scenario (scenario.toml)", scenario_file.read_text()
                   if scenario_file.is_file() else "(none)"),
                  ("Provenance (provenance.json)", (d / "provenance.json").read_text())]
    return render(title, f'<div class="hk-kind" data-kind="{kind}">{intro}{meta}</div>',
                  sections, figs, appendices)


def write_page(directory: str | os.PathLike, force: bool = False) -> Path:
    """Build the page of ``directory`` and write it as ``directory/report.html``,
    atomically (:func:`hydroknee.outputs.atomic_file`); an existing page is replaced
    only with ``force`` (:class:`~hydroknee.outputs.OutputExistsError`, checked before
    the page is built)."""
    from ..outputs import atomic_file, check_file_writable

    target = Path(directory) / PAGE_NAME
    kind_of(directory)
    check_file_writable(target, force)
    text = build_page(directory)
    with atomic_file(target) as fh:
        fh.write(text)
    return target


__all__ = ["PAGE_NAME", "KINDS", "SIZE_BUDGET", "NotAResultDirectory", "kind_of",
           "build_page", "write_page", "run_metrics_table"]
