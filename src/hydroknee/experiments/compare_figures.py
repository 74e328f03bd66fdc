"""The figures of ``hydroknee compare`` (:mod:`hydroknee.experiments.compare`): the error
in small multiples with the envelope over the seeds (``tracking.png``), the error against
the sample rate (``sample_rate.png``), and the series the HTML page draws
(``series.parquet``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .entries import split_name

if TYPE_CHECKING:
    from .compare import CompareResult

#: Columns of ``series.parquet`` (besides ``controller``), float32, SI units.
SERIES_COLUMNS = ("t", "x1d", "x1", "z1", "z1_lo", "z1_hi", "u", "Pb", "Ps")


def error_envelope(runs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, lo, hi)``: the smallest and the largest ``z1`` [m] over the seeds' runs at
    each logged time (the runs of one controller share their time grid; a run an event
    stopped counts up to its end)."""
    series = [r.series for r in runs if r.series is not None and len(r.series["t"])]
    if not series:
        return np.empty(0), np.empty(0), np.empty(0)
    n = max(len(s["t"]) for s in series)
    z = np.full((len(series), n), np.nan)
    for i, s in enumerate(series):
        z[i, :len(s["z1"])] = s["z1"]
    t = max(series, key=lambda s: len(s["t"]))["t"]
    return np.asarray(t, dtype=float), np.nanmin(z, axis=0), np.nanmax(z, axis=0)


def series_frame(result: CompareResult):
    """The series of ``series.parquet``: per controller its first seed's run and the
    error envelope over the seeds (:func:`error_envelope`), on the longest run's time
    grid (NaN after the end of a shorter first-seed run); float32."""
    import pandas as pd

    parts = []
    for name in result.controllers:
        t, lo, hi = error_envelope(result.runs[name])
        s = result.runs[name][0].series
        cols = {"t": t, "z1_lo": lo, "z1_hi": hi}
        for key in ("x1d", "x1", "z1", "u", "Pb", "Ps"):
            v = np.full(t.size, np.nan)
            v[:len(s[key])] = s[key][:t.size]
            cols[key] = v
        frame = pd.DataFrame({k: np.asarray(cols[k], dtype=np.float32) for k in SERIES_COLUMNS})
        frame.insert(0, "controller", name)
        parts.append(frame)
    df = pd.concat(parts, ignore_index=True)
    df["controller"] = pd.Categorical(df["controller"], categories=list(result.controllers))
    return df


def tracking_figure(result: CompareResult):
    """The error ``z1`` in small multiples: one row per controller (shared axes,
    symmetric log scale), the whole run on the left and its last period of the
    reference (the last second for a table reference) on the right; in each panel the
    first seed's error, the envelope over the seeds (shaded) and ``+-kb``."""
    from .plotting import envelope, plt

    names = result.controllers
    kb = result.configs[names[0]].controller.kb
    ref = result.configs[names[0]].reference
    period = 1.0 / ref.frequency if getattr(ref, "kind", "sine") == "sine" else 1.0
    rows = len(names)
    fig, axes = plt.subplots(rows, 2, figsize=(11.0, 1.2 + 1.25 * rows), sharey=True,
                             sharex="col", width_ratios=(2.2, 1.0), squeeze=False,
                             layout="constrained")
    t_end = max(float(result.runs[n][0].series["t"][-1]) for n in names
                if len(result.runs[n][0].series["t"]))
    window = min(period, t_end)
    for row, name in enumerate(names):
        color, ls, label = _line(name, names)
        t, lo, hi = error_envelope(result.runs[name])
        s = result.runs[name][0].series
        for col, ax in enumerate(axes[row]):
            keep = slice(None) if col == 0 else t >= t_end - window
            first = slice(None) if col == 0 else s["t"] >= t_end - window
            if t.size:
                tl, yl = envelope(t[keep], lo[keep] * 1e3)
                th, yh = envelope(t[keep], hi[keep] * 1e3)
                grid = np.union1d(tl, th)
                ax.fill_between(grid, np.interp(grid, tl, yl), np.interp(grid, th, yh),
                                color=color, alpha=0.25, lw=0,
                                label=f"envelope over {len(result.seeds)} seeds")
            ax.plot(*envelope(s["t"][first], s["z1"][first] * 1e3), color=color, ls=ls,
                    lw=0.9, label=f"seed {result.seeds[0]}")
            for sign in (1, -1):
                ax.axhline(sign * kb * 1e3, color="black", ls="--", lw=0.7)
            ax.set_yscale("symlog", linthresh=0.01)
            ax.set_yticks([-100, -1, -0.01, 0, 0.01, 1, 100])
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        axes[row][0].set_ylabel(name, fontsize=9)
        axes[row][0].legend(fontsize=6, loc="upper right", ncol=2, frameon=False)
    axes[0][0].set_title(f"error $z_1$ [mm], {result.plant} plant, whole run "
                         "($\\pm k_b$ dashed; symmetric log scale)", fontsize=9)
    axes[0][1].set_title(f"the last {window:g} s (one period)", fontsize=9)
    axes[-1][0].set_xlabel("t [s]")
    axes[-1][1].set_xlabel("t [s]")
    return fig


def rate_figure(result: CompareResult):
    """Settled RMS error against the sampling rate, log-log (first seed); a run an event
    stopped is left out (``result.rates``)."""
    from .plotting import plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    for name in result.controllers:
        pts = [(1.0 / r["sample_period"], r["rms_z1_settled"]) for r in result.rates
               if r["controller"] == name and r["rms_z1_settled"] is not None]
        if pts:
            f, e = zip(*pts)
            color, ls, label = _line(name, result.controllers)
            ax.plot(f, np.array(e) * 1e3, marker="o", ms=4, color=color, ls=ls,
                    label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("sampling rate 1/T [Hz]")
    ax.set_ylabel("settled RMS error of $z_1$ [mm]")
    ax.set_title(f"error against the sample rate, {result.plant} plant")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return fig


#: Dash patterns of the ``NAME@PRESET`` entries (black), in their order in the table.
_PRESET_DASHES = ((0, (1, 3)), (0, (6, 2, 1, 2)), (0, (3, 1, 1, 1, 1, 1)), (0, (8, 4)))


def _line(name: str, names: Sequence[str]) -> tuple[str, object, str]:
    """Colour, line style and label of an entry of the figures: a named controller in
    its colour and dashes, each ``NAME@PRESET`` entry in black with its own dashes."""
    from .plotting import DASHES, STYLE

    color, label = _style(name, STYLE)
    if "@" not in name:
        return color, DASHES.get(split_name(name)[0], "-"), label
    fixed = [n for n in names if "@" in n]
    return color, _PRESET_DASHES[fixed.index(name) % len(_PRESET_DASHES)], label


def _style(name: str, style: dict) -> tuple[str, str]:
    """Colour and label of an entry; ``NAME@PRESET`` in black, labelled with its preset."""
    base, preset = split_name(name)
    if preset is not None:
        return "black", f"{style.get(base, ('k', base))[1]}, {preset} preset's gains"
    return style.get(base, ("k", base))


__all__ = ["SERIES_COLUMNS", "error_envelope", "series_frame", "tracking_figure",
           "rate_figure"]
