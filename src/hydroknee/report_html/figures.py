"""The interactive figures of each report kind, from a result directory's files.

Every builder returns a list of figures in :mod:`.page`'s format. Time series are drawn
through :func:`hydroknee.envelope.envelope` with :data:`PAGE_BUCKETS` buckets: at most
``2 * PAGE_BUCKETS + 2`` points per trace, each bucket's extremes kept.
"""

from __future__ import annotations

import numpy as np

from ..control import registry
from ..envelope import envelope
from .page import arr, colour

#: Buckets of a series on the page (about two per pixel column of a 1200 px figure).
PAGE_BUCKETS = 2000

#: Colour and label of each controller: the laws' declared styles, those of the static
#: figures (:data:`hydroknee.control.registry.STYLES`).
STYLE = {name: (st.colour, st.label) for name, st in registry.STYLES.items()}
#: Plotly's name of each matplotlib line style of those declarations.
_PLOTLY_DASH = {"-": "solid", "--": "dash", "-.": "dashdot", ":": "dot"}
_DASH = {name: _PLOTLY_DASH[st.dashes] for name, st in registry.STYLES.items()}
_EXTRA = ["#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#3182bd"]


def style(name: str, names=()) -> tuple[str, str, str]:
    """``(colour, dash, label)`` of an entry; ``NAME@PRESET`` in a colour of its own."""
    base, _, preset = name.partition("@")
    if preset:
        fixed = [n for n in names if "@" in n]
        i = fixed.index(name) if name in fixed else 0
        return (_EXTRA[i % len(_EXTRA)], "dot",
                f"{STYLE.get(base, ('k', base))[1]}, {preset} preset's gains")
    if registry.is_user_law(base):  # a user's law: its own colour
        st = registry.style_of(base)
        return colour(st.colour), _PLOTLY_DASH[st.dashes], st.label
    c, label = STYLE.get(base, ("tab:blue", base))
    return colour(c), _DASH.get(base, "solid"), label


def line(x, y, name: str, color: str, dash: str = "solid", width: float = 1.3,
         group: str | None = None, show: bool = True, **extra) -> dict:
    """A line trace; ``(x, y)`` drawn through its envelope."""
    x, y = envelope(np.asarray(x, dtype=float), np.asarray(y, dtype=float), PAGE_BUCKETS)
    trace = {"type": "scatter", "mode": "lines", "name": name, "x": arr(x), "y": arr(y),
             "line": {"color": color, "dash": dash, "width": width}, "showlegend": show}
    if group:
        trace["legendgroup"] = group
    trace.update(extra)
    return trace


def level(t0: float, t1: float, y: float, name: str, color: str = "#000000",
          dash: str = "dash", group: str | None = None, show: bool = True, **extra) -> dict:
    """A horizontal line from ``t0`` to ``t1`` as a trace (so that the legend can hide
    it)."""
    trace = {"type": "scatter", "mode": "lines", "name": name, "x": [t0, t1], "y": [y, y],
             "line": {"color": color, "dash": dash, "width": 1.0}, "hoverinfo": "name+y",
             "showlegend": show}
    if group:
        trace["legendgroup"] = group
    trace.update(extra)
    return trace


def _span(series: dict) -> tuple[float, float]:
    """First and last time [s] of a series."""
    t = series["t"]
    return (float(t[0]), float(t[-1])) if len(t) else (0.0, 1.0)


def _axes(x: str = "time t [s]", y: str = "", **extra) -> dict:
    """A layout with axis titles ``x`` and ``y``."""
    out = {"xaxis": {"title": {"text": x}}, "yaxis": {"title": {"text": y}}}
    out.update(extra)
    return out


def plant_levels(scenario: dict) -> dict:
    """Supply, tank and cavitation-floor pressures [Pa] of a scenario's plant, where the
    plant has them (0 or absent: none)."""
    plant = scenario.get("plant", {})
    out = {}
    if plant.get("supply_pressure"):
        out["supply"] = float(plant["supply_pressure"])
    if plant.get("tank_pressure"):
        out["tank"] = float(plant["tank_pressure"])
    if plant.get("pressure_clamp"):
        out["cavitation floor"] = float(plant.get("min_pressure", 0.0))
    return out


def command_limit(scenario: dict) -> float:
    """The scenario's command limit [V] (``plant.command_limit``; 0: none)."""
    return float(scenario.get("plant", {}).get("command_limit", 0.0) or 0.0)


def reference_period(scenario: dict) -> float | None:
    """One period of a sine reference [s]; ``None`` for a table."""
    ref = scenario.get("reference", {})
    if ref.get("kind", "sine") == "sine" and ref.get("frequency"):
        return 1.0 / float(ref["frequency"])
    return None


def spectrum(t, u, settle: float) -> tuple[np.ndarray, np.ndarray] | None:
    """One-sided amplitude spectrum of ``u`` after ``settle`` seconds (the whole run if
    it is shorter than twice that), Hann window, mean removed: ``(f [Hz], |U| [V])``;
    ``None`` for fewer than 16 samples."""
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    if t.size and t[-1] > 2 * settle:
        keep = t >= settle
        t, u = t[keep], u[keep]
    if t.size < 16:
        return None
    dt = float(np.median(np.diff(t)))
    w = np.hanning(t.size)
    U = np.fft.rfft((u - u.mean()) * w)
    f = np.fft.rfftfreq(t.size, dt)
    return f[1:], 2.0 * np.abs(U[1:]) / w.sum()


# ---------------------------------------------------------------------------------------
# time series of one or more runs
# ---------------------------------------------------------------------------------------

def series_figures(runs: dict[str, dict], kb: float, scenario: dict, settle: float,
                   events: dict | None = None, prefix: str = "", names=None) -> list[dict]:
    """Tracking, error with ``+-kb``, command with its limit, pressures with supply,
    tank and floor, and the command's spectrum, for the runs ``{name: series}``."""
    names = list(runs) if names is None else names
    if not runs:
        return []
    events = events or {}
    t0, t1 = min(_span(s)[0] for s in runs.values()), max(_span(s)[1] for s in runs.values())
    longest = max(runs.values(), key=lambda s: len(s["t"]))
    single = len(runs) == 1
    figs = []
    # tracking
    data = [line(longest["t"], longest["x1d"] * 1e3, "desired x1d", "#000000", width=2.2,
                 opacity=0.45)]
    for n in names:
        c, d, label = style(n, names)
        data.append(line(runs[n]["t"], runs[n]["x1"] * 1e3, "x1" if single else label, c, d))
    figs.append({"name": f"{prefix}tracking", "title": "Tracking: rod position x1 and its "
                 "reference x1d", "data": data, "layout": _axes(y="rod position [mm]")})
    # error
    data = []
    for n in names:
        c, d, label = style(n, names)
        data.append(line(runs[n]["t"], runs[n]["z1"] * 1e3, "z1" if single else label, c, d))
    data += [level(t0, t1, kb * 1e3, "±kb", group="kb"),
             level(t0, t1, -kb * 1e3, "-kb", group="kb", show=False)]
    figs.append({"name": f"{prefix}error", "title": "Tracking error z1 = x1 - x1d with ±kb",
                 "data": data, "layout": _axes(y="error z1 [mm]")})
    # command
    data = []
    for n in names:
        c, d, label = style(n, names)
        s = runs[n]
        data.append(line(s["t"], s["u"], "controller u" if single else label, c, d))
        if single and "u_valve" in s and not np.array_equal(s["u"], s["u_valve"]):
            data.append(line(s["t"], s["u_valve"], "at the valve (limited)", "#000000",
                             "dash", 1.0))
    limit = command_limit(scenario)
    if limit:
        data += [level(t0, t1, limit, "command limit", "#d62728", group="limit"),
                 level(t0, t1, -limit, "-limit", "#d62728", group="limit", show=False)]
    figs.append({"name": f"{prefix}command", "title": "Valve command u" +
                 (" with its limit" if limit else " (no command limit)"), "data": data,
                 "layout": _axes(y="command [V]")})
    # pressures
    data = []
    for n in names:
        c, d, label = style(n, names)
        s = runs[n]
        if single:
            data += [line(s["t"], s["Pb"] / 1e6, "Pb", "#d62728"),
                     line(s["t"], s["Ps"] / 1e6, "Ps", "#9467bd")]
        else:
            data += [line(s["t"], s["Pb"] / 1e6, f"{label}: Pb", c, "solid", group=n),
                     line(s["t"], s["Ps"] / 1e6, f"{label}: Ps", c, "dot", group=n)]
    for i, (what, p) in enumerate(plant_levels(scenario).items()):
        data.append(level(t0, t1, p / 1e6, what, ["#000000", "#555555", "#8c564b"][i % 3],
                          ["dash", "dot", "dashdot"][i % 3]))
    figs.append({"name": f"{prefix}pressures", "title": "Chamber pressures Pb, Ps"
                 + (" with " + ", ".join(plant_levels(scenario)) if plant_levels(scenario)
                    else ""), "data": data, "layout": _axes(y="pressure [MPa]")})
    # spectrum of the command (a chatter or limit cycle shows as a peak)
    data = []
    for n in names:
        sp = spectrum(runs[n]["t"], runs[n]["u"], settle)
        if sp is None:
            continue
        c, d, label = style(n, names)
        data.append(line(sp[0], sp[1], "u" if single else label, c, d))
    if data:
        figs.append({"name": f"{prefix}spectrum", "title": "Spectrum of the command u "
                     "(chatter and limit cycles show as peaks)",
                     "note": f"Amplitude spectrum after {settle:g} s (the whole run when it "
                             "is shorter than twice that), Hann window, mean removed.",
                     "data": data,
                     "layout": _axes("frequency [Hz]", "amplitude [V]",
                                     yaxis={"title": {"text": "amplitude [V]"},
                                            "type": "log"})})
    for fig in figs:  # an event that stopped a run: a vertical line in every panel
        shapes = [{"type": "line", "xref": "x", "yref": "paper", "x0": ev["time"],
                   "x1": ev["time"], "y0": 0, "y1": 1,
                   "line": {"color": "#d62728", "dash": "dot", "width": 1}}
                  for n, ev in events.items() if ev and fig["name"] != f"{prefix}spectrum"]
        if shapes:
            fig["layout"]["shapes"] = shapes
    return figs


# ---------------------------------------------------------------------------------------
# comparison: small multiples of the error, whole run and one period, envelope over seeds
# ---------------------------------------------------------------------------------------

def _grid_layout(rows: int, cols: int, widths=None, gap: float = 0.06,
                 vgap: float = 0.035) -> dict:
    """Axes of a ``rows x cols`` grid: each column's x axes matched, every y axis
    matched to the first (shared axes)."""
    widths = widths or [1.0 / cols] * cols
    total = sum(widths)
    widths = [w / total * (1 - gap * (cols - 1)) for w in widths]
    h = (1 - vgap * (rows - 1)) / rows
    layout = {}
    x0 = 0.0
    for c in range(cols):
        for r in range(rows):
            k = r * cols + c + 1
            xa, ya = ("xaxis" if k == 1 else f"xaxis{k}"), ("yaxis" if k == 1 else f"yaxis{k}")
            top = 1 - r * (h + vgap)
            layout[xa] = {"domain": [x0, x0 + widths[c]], "anchor": "y" if k == 1 else f"y{k}",
                          "showticklabels": r == rows - 1}
            if r > 0:  # the column's first axis
                layout[xa]["matches"] = "x" if c == 0 else f"x{c + 1}"
            layout[ya] = {"domain": [top - h, top], "anchor": "x" if k == 1 else f"x{k}"}
            if k != 1:
                layout[ya]["matches"] = "y"
        x0 += widths[c] + gap
    return layout


def error_panels(runs: dict[str, dict], names, kb: float, period: float | None,
                 settle: float = 0.0) -> dict:
    """One row per controller: the error z1 of the first seed and the envelope over the
    seeds (``z1_lo``, ``z1_hi``), ``+-kb``; left the whole run, right its last period.

    The shared y axis opens on the settled error: ``+-1.2`` times the largest ``|z1|``
    of the envelopes after ``settle`` seconds [s] (the whole run if none is that long),
    so that a start-up transient or ``kb`` does not flatten it; a double-click resets
    it, a second one shows everything."""
    rows = len(names)
    layout = _grid_layout(rows, 2, widths=[2.2, 1.0])
    data = []
    t_end = max(float(runs[n]["t"][-1]) for n in names if len(runs[n]["t"]))
    window = period if period else min(1.0, t_end)
    for r, n in enumerate(names):
        s = runs[n]
        c, d, label = style(n, names)
        for col in (0, 1):
            k = r * 2 + col + 1
            xa, ya = ("x" if k == 1 else f"x{k}"), ("y" if k == 1 else f"y{k}")
            t = np.asarray(s["t"])
            keep = slice(None) if col == 0 else t >= t_end - window
            tt = t[keep]
            if tt.size == 0:
                continue
            first = r == 0 and col == 0
            common = {"xaxis": xa, "yaxis": ya}
            data.append(line(tt, s["z1_lo"][keep] * 1e3, "envelope over seeds", c, width=0,
                             group="envelope", show=first, hoverinfo="skip", **common))
            data.append(line(tt, s["z1_hi"][keep] * 1e3, "envelope over seeds", c, width=0,
                             group="envelope", show=False, fill="tonexty",
                             fillcolor=_alpha(c, 0.25), hoverinfo="skip", **common))
            data.append(line(tt, s["z1"][keep] * 1e3, f"{label} (first seed)", c, d,
                             group=n, show=col == 0, **common))
            data.append(level(float(tt[0]), float(tt[-1]), kb * 1e3, "±kb", group="kb",
                              show=first, **common))
            data.append(level(float(tt[0]), float(tt[-1]), -kb * 1e3, "-kb", group="kb",
                              show=False, **common))
        layout["yaxis" if r == 0 else f"yaxis{r * 2 + 1}"]["title"] = {
            "text": n, "font": {"size": 11}}
    last = (rows - 1) * 2
    layout["xaxis" if last == 0 else f"xaxis{last + 1}"]["title"] = {"text": "time t [s]"}
    layout[f"xaxis{last + 2}"]["title"] = {"text": f"last {window:g} s"}
    layout["annotations"] = [{"text": "error z1 [mm], whole run", "xref": "paper",
                              "yref": "paper", "x": 0, "y": 1.0, "yanchor": "bottom",
                              "showarrow": False},
                             {"text": "one period (the last)", "xref": "paper",
                              "yref": "paper", "x": 0.7, "y": 1.0, "yanchor": "bottom",
                              "showarrow": False}]
    peak = 0.0
    for n in names:
        t = np.asarray(runs[n]["t"])
        late = t >= settle if t.size and t[-1] > settle else slice(None)
        for key in ("z1_lo", "z1_hi"):
            v = np.abs(np.asarray(runs[n][key])[late])
            v = v[np.isfinite(v)]
            peak = max(peak, float(v.max()) if v.size else 0.0)
    if peak > 0:
        layout["yaxis"]["range"] = [-1.2 * peak * 1e3, 1.2 * peak * 1e3]
    layout["margin"] = {"l": 80, "r": 20, "t": 40, "b": 50}
    return {"name": "error-panels", "title": "Tracking error per controller: first seed, "
            "envelope over the seeds, ±kb; whole run and its last period", "data": data,
            "layout": layout, "height": 150 + 130 * rows,
            "note": "Shared axes: zooming one panel zooms its column; the shaded band is "
                    "the smallest and largest z1 over the seeds at each time. The y axis "
                    f"opens on the error after {settle:g} s; double-click twice to see "
                    "the whole run (the start-up transient, ±kb)."}


def _alpha(hex_colour: str, a: float) -> str:
    """A ``#rrggbb`` colour as ``rgba`` with opacity ``a``."""
    h = hex_colour.lstrip("#")
    if len(h) != 6:
        return f"rgba(0,0,0,{a})"
    return f"rgba({int(h[0:2], 16)},{int(h[2:4], 16)},{int(h[4:6], 16)},{a})"


__all__ = ["PAGE_BUCKETS", "STYLE", "style", "line", "level", "series_figures",
           "error_panels", "spectrum", "plant_levels", "command_limit", "reference_period"]
