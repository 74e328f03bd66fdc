"""Helpers of the page builders: reading a result directory's files, formatting numbers
and tables."""

from __future__ import annotations

import html
import json
import tomllib
from pathlib import Path

import numpy as np

def read_json(path: Path):
    """The JSON in ``path``; ``None`` if there is no such file."""
    return json.loads(path.read_text()) if path.is_file() else None


def read_toml(path: Path) -> dict:
    """The TOML in ``path``; ``{}`` if there is no such file."""
    if not path.is_file():
        return {}
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def read_series(path: Path) -> dict[str, np.ndarray]:
    """The columns of a run's CSV (:func:`hydroknee.sim.results.read_csv`), SI units."""
    from ..sim.results import read_csv

    return read_csv(path)


def settle_time(scenario: dict) -> float:
    """The scenario's ``simulation.settle_time`` [s] (default 1 s)."""
    sim = scenario.get("simulation", scenario.get("sim", {}))
    return float(sim.get("settle_time", 1.0))


def kb_of(scenario: dict, metrics: dict | None = None) -> float:
    """The error bound kb [m]: the metrics' ``kb``, else the scenario's ``controller.kb``."""
    if metrics and metrics.get("kb"):
        return float(metrics["kb"])
    return float(scenario.get("controller", {}).get("kb", 0.05))


def split_markdown(text: str) -> tuple[str, str]:
    """``(title, body)`` of a Markdown report: its first ``# `` heading and the rest."""
    lines = text.splitlines()
    if lines and lines[0].startswith("# "):
        return lines[0][2:].strip().replace("`", ""), "\n".join(lines[1:])
    return "", text


def fmt(x, scale: float = 1.0, digits: int = 3) -> str:
    """``x * scale`` to ``digits`` significant digits, as the reports print it; a dash
    for ``None``."""
    from ..fmt import sig

    return "–" if x is None else sig(x * scale, digits)


def table(header: list[str], rows: list[list[str]], cls: str = "") -> str:
    """An HTML table of ``header`` and ``rows`` (cells escaped), of class ``cls``."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


__all__ = ["read_json", "read_toml", "read_series", "settle_time", "kb_of", "split_markdown",
           "fmt", "table"]
