"""Shared figure style and saving for the study's figures.

Figures are cheap to draw and still faithful: a series is drawn through its envelope
(:func:`envelope`, the smallest and the largest sample of each of :data:`DRAW_BUCKETS`
buckets, so that no spike is hidden), a copy made for drawing only (the CSVs and the
metrics keep every logged sample); the axes sit at fixed positions (no layout engine);
PDF is written only where asked.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..control import registry  # noqa: E402
from ..envelope import DRAW_BUCKETS, envelope  # noqa: E402,F401 - the figures' decimation
from ..result import DPI as _DPI, save_figure  # noqa: E402
from ..sim.results import RunResult  # noqa: E402

class _ByController(dict):
    """A controller's entry of each law's declared style; a user's law, named by its
    import path, gets its own (:func:`hydroknee.control.registry.style_of`)."""

    def __init__(self, part):
        super().__init__({name: part(st) for name, st in registry.STYLES.items()
                          if name != "open-loop"})
        self._part = part

    def __missing__(self, name):
        if not registry.is_user_law(name):
            raise KeyError(name)
        return self._part(registry.style_of(name))

    def get(self, name, default=None):
        try:
            return self[name]
        except KeyError:
            return default


#: Colour and label of each controller in every figure (each law's declaration,
#: :mod:`hydroknee.control.registry`; a user's law its own).
STYLE = _ByController(lambda st: (st.colour, st.label))
#: Dashed lines for the ablations, so that a run hidden under another still shows.
DASHES = _ByController(lambda st: st.dashes)


#: Resolution of the PNG figures [dots per inch] (:data:`hydroknee.result.DPI`).
DPI = _DPI


def save(fig, out_dir: Path, stem: str, formats=("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``stem.<format>`` for each of ``formats`` in ``out_dir`` (which
    exists) and close it: :func:`hydroknee.result.save_figure`, the one figure saver."""
    return save_figure(fig, out_dir, stem, formats)


def _mark_stop(ax, run: RunResult, key: str, color: str) -> None:
    """Mark the last valid point of a run that an event stopped with a cross."""
    if run.stopped_early and len(run.series["t"]):
        ax.plot(run.series["t"][-1], run.series[key][-1] * 1e3, marker="x", ms=9, mew=2,
                color=color, ls="none")


def _plot_runs(ax, runs: dict[str, RunResult], names, key: str) -> None:
    """One line per named run of ``series[key]`` [mm] (its :func:`envelope`), with its
    stopping event marked."""
    for name in names:
        s = runs[name].series
        color, label = STYLE[name]
        if runs[name].stopped_early:
            ev = runs[name].metrics["event"]
            label += f" (stopped at {ev['time']:.3g} s: {ev['type']})"
        t, y = envelope(s["t"], s[key] * 1e3)
        ax.plot(t, y, color=color, lw=1.1, ls=DASHES[name], label=label)
        _mark_stop(ax, runs[name], key, color)


def _finish(ax, ylabel: str, title: str) -> None:
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=11)
    ax.grid(alpha=0.3)


def _legend_below(fig, ax, ncol: int = 2) -> None:
    """The legend of ``ax``'s lines under the figure's axes, never over the data."""
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=ncol, fontsize=8,
               frameon=False, bbox_to_anchor=(0.5, 0.0))


def tracking_figure(runs: dict[str, RunResult], names, title: str):
    """Desired and actual rod displacement of the named runs [mm] over time [s]."""
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    fig.subplots_adjust(left=0.10, right=0.97, top=0.92, bottom=0.26)
    longest = max((runs[n].series for n in names), key=lambda s: len(s["t"]))
    ax.plot(*envelope(longest["t"], longest["x1d"] * 1e3), color="black", lw=2.0,
            label="desired $x_{1d}$")
    _plot_runs(ax, runs, names, "x1")
    _finish(ax, "rod displacement $x_1$ [mm]", title)
    _legend_below(fig, ax)
    return fig


def error_figure(runs: dict[str, RunResult], names, title: str, settle: float = 1.0):
    """Tracking error ``z1`` of the named runs [mm] with ``+-kb`` drawn (top), and the
    same after the first ``settle`` seconds on its own scale (bottom)."""
    fig, (ax, zoom) = plt.subplots(2, 1, figsize=(7.5, 7.0), height_ratios=(3, 2))
    fig.subplots_adjust(left=0.10, right=0.97, top=0.945, bottom=0.165, hspace=0.32)
    kb = runs[names[0]].config.controller.kb
    _plot_runs(ax, runs, names, "z1")
    ax.axhline(kb * 1e3, color="black", ls="--", lw=1.0, label=r"$\pm k_b$")
    ax.axhline(-kb * 1e3, color="black", ls="--", lw=1.0)
    _finish(ax, "tracking error $z_1 = x_1 - x_{1d}$ [mm]", title)
    settled = {n: r for n, r in runs.items() if n in names and len(r.series["t"])
               and r.series["t"][-1] > settle}
    for name, run in settled.items():
        s = run.series
        keep = s["t"] >= settle
        color, _ = STYLE[name]
        zoom.plot(*envelope(s["t"][keep], s["z1"][keep] * 1e3), color=color, lw=1.0,
                  ls=DASHES[name])
    zoom.set_xlabel("time $t$ [s]")
    zoom.set_ylabel("$z_1$ after %g s [mm]" % settle)
    zoom.grid(alpha=0.3)
    if not settled:
        zoom.text(0.5, 0.5, f"no run lasted beyond {settle:g} s", ha="center", va="center",
                  transform=zoom.transAxes)
    _legend_below(fig, ax)
    return fig


def run_figure(run: RunResult):
    """One run (``hydroknee simulate --plot``), four panels over time [s]: the rod
    position and its reference [mm], the tracking error ``z1`` with ``+-kb`` [mm], the
    valve command (the controller's ``u`` and, where a command limit cuts it, the
    valve's) [V], and the chamber pressures [MPa]. A run stopped by an event has a
    vertical line at the event's time, in every panel's legend."""
    s = run.series
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 9.5), sharex=True)
    fig.subplots_adjust(left=0.11, right=0.97, top=0.93, bottom=0.06, hspace=0.22)
    track, error, command, pressure = axes
    color, label = STYLE.get(run.controller, ("tab:blue", run.controller))
    track.plot(*envelope(s["t"], s["x1d"] * 1e3), color="black", lw=1.6,
               label="desired $x_{1d}$")
    track.plot(*envelope(s["t"], s["x1"] * 1e3), color=color, lw=1.1, label="$x_1$")
    track.set_ylabel("rod position [mm]")
    kb = run.config.controller.kb
    error.plot(*envelope(s["t"], s["z1"] * 1e3), color=color, lw=1.1, label="$z_1$")
    error.axhline(kb * 1e3, color="black", ls="--", lw=1.0, label=r"$\pm k_b$")
    error.axhline(-kb * 1e3, color="black", ls="--", lw=1.0)
    error.set_ylabel("tracking error $z_1$ [mm]")
    command.plot(*envelope(s["t"], s["u"]), color=color, lw=1.0, label="controller $u$")
    if not np.array_equal(s["u"], s["u_valve"]):
        command.plot(*envelope(s["t"], s["u_valve"]), color="black", lw=0.9, ls="--",
                     label="at the valve (limited)")
    command.set_ylabel("valve command [V]")
    pressure.plot(*envelope(s["t"], s["Pb"] / 1e6), color="tab:red", lw=1.0,
                  label="$P_b$")
    pressure.plot(*envelope(s["t"], s["Ps"] / 1e6), color="tab:purple", lw=1.0,
                  label="$P_s$")
    pressure.set_ylabel("chamber pressure [MPa]")
    pressure.set_xlabel("time $t$ [s]")
    event = run.metrics["event"]
    title = f"{label}: {run.metrics['simulated_time']:g} s, seed {run.config.simulation.seed}"
    if event:
        title += f"; stopped at {event['time']:.4g} s ({event['type']})"
        for ax in axes:
            ax.axvline(event["time"], color="tab:red", lw=1.0, ls=":",
                       label=f"stopped: {event['type']}")
    fig.suptitle(title, fontsize=11)
    for ax in axes:  # above each panel, never over the data
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=4, fontsize=8,
                  frameon=False, borderaxespad=0.1)
    return fig
