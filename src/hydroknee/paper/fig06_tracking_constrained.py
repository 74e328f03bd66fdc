"""Fig. 6: Desired and actual rod displacement of the four constrained controllers."""

from __future__ import annotations

from pathlib import Path

from ..sim.results import RunResult
from .claims import CONSTRAINED
from ..experiments.plotting import tracking_figure, save

STEM = "fig06_tracking_constrained"


def figure(runs: dict[str, RunResult], preset: str):
    """Draw the figure from the runs."""
    return tracking_figure(runs, CONSTRAINED, f"Fig. 6: position tracking of the constrained controllers ({preset} preset)")


def make(runs: dict[str, RunResult], out_dir: Path, preset: str,
         formats=("png", "pdf")) -> list[Path]:
    """Draw :func:`figure` and save it in ``formats``."""
    return save(figure(runs, preset), out_dir, STEM, formats)
