"""Fig. 9: Tracking error of SF and OF without the barrier function, with +-kb."""

from __future__ import annotations

from pathlib import Path

from ..sim.results import RunResult
from .claims import UNCONSTRAINED
from .plotting import error_figure, save

STEM = "fig09_error_unconstrained"


def make(runs: dict[str, RunResult], out_dir: Path, preset: str,
         formats=("png", "pdf")) -> list[Path]:
    """Draw the figure from the runs and save it in ``formats``."""
    fig = error_figure(runs, UNCONSTRAINED, f"Fig. 9: tracking error without the BLF ({preset} preset)")
    return save(fig, out_dir, STEM, formats)
