"""Fig 5: desired knee angle and desired rod displacement over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import matplotlib.pyplot as plt

from ..sim.results import RunResult
from ..experiments.plotting import envelope, save

STEM = "fig05_reference"


def make(runs: dict[str, RunResult], out_dir: Path, preset: str,
         formats=("png", "pdf")) -> list[Path]:
    """Draw :func:`figure` and save it in ``formats``."""
    return save(figure(runs, preset), out_dir, STEM, formats)


def figure(runs: dict[str, RunResult], preset: str):
    """Plot ``qd`` [deg] and ``x1d`` [mm] as logged by the longest run (the reference is
    the same in every run; a run stopped by an event logged it only up to the event)."""
    s = max((r.series for r in runs.values()), key=lambda series: len(series["t"]))
    fig, ax1 = plt.subplots(figsize=(7.5, 4.2))
    fig.subplots_adjust(left=0.10, right=0.89, top=0.92, bottom=0.21)
    ax1.plot(*envelope(s["t"], np.degrees(s["qd"])), color="tab:red", lw=1.5,
             label="desired knee angle $q_d$")
    ax1.set_xlabel("time $t$ [s]")
    ax1.set_ylabel("desired knee angle $q_d$ [deg]", color="tab:red")
    ax2 = ax1.twinx()
    ax2.plot(*envelope(s["t"], s["x1d"] * 1e3), color="tab:blue", lw=1.5,
             label="desired rod displacement $x_{1d}$")
    ax2.set_ylabel("desired rod displacement $x_{1d}$ [mm]", color="tab:blue")
    ax1.set_title(f"Fig. 5: reference ({preset} preset)")
    ax1.grid(alpha=0.3)
    lines = ax1.get_lines() + ax2.get_lines()
    ax1.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper center",
               bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    return fig
