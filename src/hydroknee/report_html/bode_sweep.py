"""The pages of ``bode`` and ``sweep report``, and the Wilson-interval markers they and
the comparison share."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from . import figures as F
from .page import arr, markdown_html
from .util import fmt, read_json, read_series, split_markdown, table

def wilson_bars(name, title, labels, p, lo, hi, xtitle="") -> dict:
    """A figure of probabilities ``p`` per label, their intervals ``[lo, hi]`` as error
    bars."""
    return {"name": name, "title": title,
            "data": [{"type": "scatter", "mode": "markers", "name": "P, 95 % Wilson interval",
                      "x": labels, "y": p, "marker": {"size": 9, "color": "#1f77b4"},
                      "error_y": {"type": "data", "symmetric": False,
                                  "array": [h - v for v, h in zip(p, hi)],
                                  "arrayminus": [v - lw for v, lw in zip(p, lo)]}}],
            "layout": {"xaxis": {"title": {"text": xtitle}, "type": "category"},
                       "yaxis": {"title": {"text": "P(|z1| >= kb)"}, "range": [-0.05, 1.05]}}}


def page_bode(d: Path, scenario: dict, record: dict):
    """The bode page of directory ``d``: ``(title, intro, sections, figures)``."""
    with open(d / "response.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    col = {k: np.array([float(r[k]) for r in rows]) for k in (rows[0] if rows else {})}
    f = col.get("f_Hz", np.array([]))
    good = col.get("coherence", np.zeros(0)) > 0.9
    trace = lambda y, name, c, dash, xa="x", ya="y", **kw: {  # noqa: E731
        "type": "scatter", "mode": "lines+markers", "name": name, "x": arr(f), "y": arr(y),
        "line": {"color": c, "dash": dash}, "marker": {"size": 4}, "xaxis": xa,
        "yaxis": ya, **kw}
    data = [trace(col["magnitude_m_per_s_V"], "measured", "#1f77b4", "solid", legendgroup="m"),
            trace(col["model_magnitude_m_per_s_V"], "controller's model", "#000000", "dash",
                  legendgroup="g"),
            trace(col["phase_deg"], "measured", "#1f77b4", "solid", "x2", "y2",
                  legendgroup="m", showlegend=False),
            trace(col["model_phase_deg"], "controller's model", "#000000", "dash", "x2", "y2",
                  legendgroup="g", showlegend=False),
            trace(col["coherence"], "coherence", "#2ca02c", "solid", "x3", "y3")]
    layout = {"xaxis": {"type": "log", "domain": [0, 1], "anchor": "y", "showticklabels": False},
              "yaxis": {"type": "log", "domain": [0.58, 1],
                        "title": {"text": "|H| [(m/s)/V]"}},
              "xaxis2": {"type": "log", "matches": "x", "anchor": "y2", "showticklabels": False},
              "yaxis2": {"domain": [0.24, 0.54], "title": {"text": "phase [deg]"}},
              "xaxis3": {"type": "log", "matches": "x", "anchor": "y3",
                         "title": {"text": "frequency [Hz]"}},
              "yaxis3": {"domain": [0, 0.18], "range": [0, 1.05],
                         "title": {"text": "coherence"}}}
    figs = [{"name": "bode", "title": "Frequency response, valve command to rod velocity: "
             "magnitude, phase and coherence", "data": data, "layout": layout,
             "height": 720}]
    ts = d / "timeseries.csv"
    if ts.is_file():
        s = read_series(ts)
        figs.append({"name": "chirp", "title": "The chirp run: command u and rod velocity x2",
                     "data": [F.line(s["t"], s["u"], "command u [V]", "#1f77b4"),
                              F.line(s["t"], s["x2"] * 1e3, "rod velocity x2 [mm/s]",
                                     "#d62728", yaxis="y2")],
                     "layout": {"xaxis": {"title": {"text": "time t [s]"}},
                                "yaxis": {"title": {"text": "u [V]"}},
                                "yaxis2": {"title": {"text": "x2 [mm/s]"}, "overlaying": "y",
                                           "side": "right"}}})
    head = ["f [Hz]", "|H| [(m/s)/V]", "phase [deg]", "coherence", "model |G| [(m/s)/V]",
            "model phase [deg]"]
    keys = ["f_Hz", "magnitude_m_per_s_V", "phase_deg", "coherence",
            "model_magnitude_m_per_s_V", "model_phase_deg"]
    bands = table(head, [[fmt(float(r[k])) for k in keys] for r in rows], "hk-bode")
    intro = (f"<p>Open-loop chirp from {fmt(record.get('f0'))} to {fmt(record.get('f1'))} "
             f"Hz, amplitude {fmt(record.get('amplitude'))} V, offset "
             f"{fmt(record.get('offset'), digits=4)} V; coherence above 0.9 in "
             f"{int(good.sum())} of {good.size} bands.</p>")
    return "Bode: the plant's frequency response", intro, [
        ("Bands (response.csv)", bands)], figs


def page_sweep(d: Path, scenario: dict, record: dict):
    """The sweep report's page of directory ``d``: ``(title, intro, sections, figures)``."""
    summary = read_json(d / "summary.json") or {}
    title, body = split_markdown((d / "report.md").read_text())
    dims = summary.get("dimensions", [])
    grid = [k for k in dims if k not in ("controller", "sample", "seed")]
    figs = []

    def point(r) -> str:
        return ", ".join(f"{k}={r[k]}" for k in grid) or "all runs"

    viol = summary.get("violation", [])
    controllers = list(dict.fromkeys(r["controller"] for r in viol))
    data = []
    for n in controllers:
        rs = [r for r in viol if r["controller"] == n]
        c, _, label = F.style(n)
        data.append({"type": "scatter", "mode": "markers", "name": label,
                     "x": [point(r) for r in rs], "y": [r["p"] for r in rs],
                     "marker": {"size": 9, "color": c},
                     "error_y": {"type": "data", "symmetric": False,
                                 "array": [r["wilson_high"] - r["p"] for r in rs],
                                 "arrayminus": [r["p"] - r["wilson_low"] for r in rs]}})
    if data:
        figs.append({"name": "violation", "title": "P(|z1| >= kb) per controller and grid "
                     "point, 95 % Wilson interval", "data": data,
                     "layout": {"xaxis": {"title": {"text": "grid point"}, "type": "category"},
                                "yaxis": {"title": {"text": "P(|z1| >= kb)"},
                                          "range": [-0.05, 1.05]},
                                "scattermode": "group"}})
    quant = [r for r in summary.get("quantiles", []) if r.get("q50") is not None]
    metric = summary.get("quantile_metric", "rms_z1")
    data = []
    for n in dict.fromkeys(r["controller"] for r in quant):
        rs = [r for r in quant if r["controller"] == n]
        c, _, label = F.style(n)
        data.append({"type": "box", "name": label, "x": [point(r) for r in rs],
                     "lowerfence": [r["q05"] * 1e3 for r in rs],
                     "q1": [r["q25"] * 1e3 for r in rs], "median": [r["q50"] * 1e3 for r in rs],
                     "q3": [r["q75"] * 1e3 for r in rs],
                     "upperfence": [r["q95"] * 1e3 for r in rs],
                     "marker": {"color": c}, "line": {"color": c}})
    if data:
        figs.append({"name": "quantiles", "title": f"Distribution of {metric} over the "
                     "completed runs: box 25-75 %, whiskers 5-95 %, line the median",
                     "data": data,
                     "layout": {"boxmode": "group",
                                "xaxis": {"title": {"text": "grid point"}, "type": "category"},
                                "yaxis": {"title": {"text": f"{metric} [mm]"}}}})
    events = summary.get("events", [])
    kinds = [k for k in dict.fromkeys(k for r in events for k in r)
             if k not in ("controller", "runs", *grid)]
    if events and kinds:
        xs = [f"{r['controller']}: {point(r)}" for r in events]
        data = [{"type": "bar", "name": k, "x": xs, "y": [r.get(k, 0.0) for r in events]}
                for k in kinds]
        figs.append({"name": "events", "title": "Share of runs per event", "data": data,
                     "layout": {"barmode": "stack", "yaxis": {"title": {"text": "share"}},
                                "xaxis": {"type": "category"}}})
    sens = summary.get("sensitivity", [])
    if sens:
        keys = [r["key"] for r in sorted(sens, key=lambda r: r["rank"])][::-1]
        data = []
        for n in dict.fromkeys(c for r in sens for c in r["controllers"]):
            c, _, label = F.style(n)
            vals = {r["key"]: r["controllers"].get(n) for r in sens}
            rho = [None if vals[k] is None else vals[k]["rho"] for k in keys]
            data.append({"type": "bar", "orientation": "h", "name": label, "y": keys, "x": rho,
                         "marker": {"color": c},
                         "error_x": {"type": "data", "symmetric": False,
                                     "array": [0 if vals[k] is None or vals[k]["rho"] is None
                                               else vals[k]["high"] - vals[k]["rho"]
                                               for k in keys],
                                     "arrayminus": [0 if vals[k] is None or vals[k]["rho"]
                                                    is None else vals[k]["rho"] - vals[k]["low"]
                                                    for k in keys]}})
        figs.append({"name": "sensitivity", "title": "Sensitivity ranking: Spearman's rho of "
                     f"each random key with {summary.get('sensitivity_metric', metric)}, 95 % "
                     "interval (top: the most influential)", "data": data,
                     "layout": {"barmode": "group",
                                "xaxis": {"title": {"text": "rho"}, "range": [-1.05, 1.05]},
                                "yaxis": {"type": "category"}, "margin": {"l": 160}},
                     "height": 200 + 60 * len(keys)})
    return title or "Sweep report", "", [("", markdown_html(body))], figs


__all__ = ["wilson_bars", "page_bode", "page_sweep"]
