"""Fig. 7: Tracking error of the four constrained controllers, with +-kb."""

from __future__ import annotations

from pathlib import Path

from ..sim.results import RunResult
from .claims import CONSTRAINED
from ..experiments.plotting import error_figure, save

STEM = "fig07_error_constrained"


def figure(runs: dict[str, RunResult], preset: str):
    """Draw the figure from the runs."""
    return error_figure(runs, CONSTRAINED, f"Fig. 7: tracking error of the constrained controllers ({preset} preset)")


def make(runs: dict[str, RunResult], out_dir: Path, preset: str,
         formats=("png", "pdf")) -> list[Path]:
    """Draw :func:`figure` and save it in ``formats``."""
    return save(figure(runs, preset), out_dir, STEM, formats)
