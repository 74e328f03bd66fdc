"""Shared figure style and saving for the study's figures."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..sim.results import RunResult  # noqa: E402

#: Colour and label of each controller in every figure.
STYLE = {
    "sf": ("tab:blue", "state feedback (SF)"),
    "of": ("tab:orange", "output feedback (OF)"),
    "sf-nodob": ("tab:green", "SF without DOB"),
    "of-nodob": ("tab:red", "OF without DOB"),
    "sf-noblf": ("tab:purple", "SF without BLF"),
    "of-noblf": ("tab:brown", "OF without BLF"),
    "pid": ("tab:gray", "PID with feed-forward"),
    "ladrc": ("tab:olive", "linear ADRC"),
    "sf-dbi": ("tab:cyan", "SF with deadband inverse"),
    "smc": ("tab:pink", "sliding mode (boundary layer)"),
}
#: Dashed lines for the ablations, so that a run hidden under another still shows.
DASHES = {"sf": "-", "of": "-", "sf-nodob": "--", "of-nodob": "--", "sf-noblf": "-",
          "of-noblf": "--", "pid": "-.", "ladrc": "-.", "sf-dbi": ":",
          "smc": "-."}


def save(fig, out_dir: Path, stem: str) -> list[Path]:
    """Save ``fig`` as ``stem.png`` and ``stem.pdf`` in ``out_dir`` (which exists); close
    it."""
    paths = []
    for ext in ("png", "pdf"):
        path = out_dir / f"{stem}.{ext}"
        # deterministic PDF bytes: no creation date
        meta = {"CreationDate": None} if ext == "pdf" else {"Software": None}
        fig.savefig(path, dpi=150, metadata=meta)
        paths.append(path)
    plt.close(fig)
    return paths


def _mark_stop(ax, run: RunResult, key: str, color: str) -> None:
    """Mark the last valid point of a run that an event stopped with a cross."""
    if run.stopped_early and len(run.series["t"]):
        ax.plot(run.series["t"][-1], run.series[key][-1] * 1e3, marker="x", ms=9, mew=2,
                color=color, ls="none")


def _plot_runs(ax, runs: dict[str, RunResult], names, key: str) -> None:
    """One line per named run of ``series[key]`` [mm], with its stopping event marked."""
    for name in names:
        s = runs[name].series
        color, label = STYLE[name]
        if runs[name].stopped_early:
            ev = runs[name].metrics["event"]
            label += f" (stopped at {ev['time']:.3g} s: {ev['type']})"
        ax.plot(s["t"], s[key] * 1e3, color=color, lw=1.1, ls=DASHES[name], label=label)
        _mark_stop(ax, runs[name], key, color)


def _finish(ax, ylabel: str, title: str) -> None:
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def tracking_figure(runs: dict[str, RunResult], names, title: str):
    """Desired and actual rod displacement of the named runs [mm] over time [s]."""
    fig, ax = plt.subplots(figsize=(7.5, 4.2), layout="constrained")
    longest = max((runs[n].series for n in names), key=lambda s: len(s["t"]))
    ax.plot(longest["t"], longest["x1d"] * 1e3, color="black", lw=2.0, label="desired $x_{1d}$")
    _plot_runs(ax, runs, names, "x1")
    _finish(ax, "rod displacement $x_1$ [mm]", title)
    return fig


def error_figure(runs: dict[str, RunResult], names, title: str, settle: float = 1.0):
    """Tracking error ``z1`` of the named runs [mm] with ``+-kb`` drawn (top), and the
    same after the first ``settle`` seconds on its own scale (bottom)."""
    fig, (ax, zoom) = plt.subplots(2, 1, figsize=(7.5, 6.4), layout="constrained",
                                   height_ratios=(3, 2))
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
        zoom.plot(s["t"][keep], s["z1"][keep] * 1e3, color=color, lw=1.0, ls=DASHES[name])
    zoom.set_xlabel("time $t$ [s]")
    zoom.set_ylabel("$z_1$ after %g s [mm]" % settle)
    zoom.grid(alpha=0.3)
    if not settled:
        zoom.text(0.5, 0.5, f"no run lasted beyond {settle:g} s", ha="center", va="center",
                  transform=zoom.transAxes)
    return fig
