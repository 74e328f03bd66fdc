"""Fig. 9: Tracking error of SF and OF without the barrier function, with +-kb."""

from __future__ import annotations

from pathlib import Path

from ..sim.results import RunResult
from .claims import UNCONSTRAINED
from ..experiments.plotting import error_figure, save

STEM = "fig09_error_unconstrained"


def figure(runs: dict[str, RunResult], preset: str):
    """Draw the figure from the runs."""
    return error_figure(runs, UNCONSTRAINED, f"Fig. 9: tracking error without the BLF ({preset} preset)")


def make(runs: dict[str, RunResult], out_dir: Path, preset: str,
         formats=("png", "pdf")) -> list[Path]:
    """Draw :func:`figure` and save it in ``formats``."""
    return save(figure(runs, preset), out_dir, STEM, formats)
