"""Fig. 8: Desired and actual rod displacement of SF and OF without the barrier function."""

from __future__ import annotations

from pathlib import Path

from ..sim.results import RunResult
from .claims import UNCONSTRAINED
from ..experiments.plotting import tracking_figure, save

STEM = "fig08_tracking_unconstrained"


def figure(runs: dict[str, RunResult], preset: str):
    """Draw the figure from the runs."""
    return tracking_figure(runs, UNCONSTRAINED, f"Fig. 8: position tracking without the BLF ({preset} preset)")


def make(runs: dict[str, RunResult], out_dir: Path, preset: str,
         formats=("png", "pdf")) -> list[Path]:
    """Draw :func:`figure` and save it in ``formats``."""
    return save(figure(runs, preset), out_dir, STEM, formats)
