"""The reviewer's columns (:mod:`hydroknee.sim.review`) of the comparison's and the
ladder's tables: chatter, the limit-cycle flag, cavitation episodes, the command's
variation, the supply energy and the efficiency.

Rows of a record written before these metrics existed lack them; the tables drawn from
such a record (docs/comparison.md, docs/fidelity.md) are then the tables they always were.
"""

from __future__ import annotations

import numpy as np

from ..fmt import sig

#: The comparison's reviewer columns (``table.csv``), with their units: means over the
#: completed runs, and the number of them in a limit cycle.
COMPARE_COLUMNS = {
    "chatter_velocity_rms": "m/s", "limit_cycle_runs": "", "cavitation_episodes_b": "",
    "cavitation_episodes_s": "", "command_variation": "V", "supply_energy": "J",
    "efficiency": "",
}
#: The ladder's reviewer columns (``table.csv``), with their units: one run's metrics.
LADDER_COLUMNS = {
    "chatter_velocity_rms": "m/s", "chatter_peak_frequency": "Hz", "limit_cycle": "",
    "cavitation_episodes_b": "", "cavitation_episodes_s": "", "command_variation": "V",
    "supply_energy": "J", "mechanical_work_positive": "J", "mechanical_work_negative": "J",
    "efficiency": "",
}
HEADER = (" chatter RMS [mm/s] | limit cycle | cavitation episodes b / s | "
          "command variation [V] | supply energy [J] | efficiency |")
HEADER_RULE = "---|" * 6


def _num(v) -> str:
    return "-" if v is None else sig(v)


def _mean_of(ms: list[dict], key: str, sub: str | None = None) -> float | None:
    """Mean of a metric over runs, ``None`` when no run has it."""
    vals = [m.get(key) if sub is None else (m.get(key) or {}).get(sub) for m in ms]
    vals = [v for v in vals if v is not None]
    return float(np.mean(vals)) if vals else None


def compare_values(done: list[dict]) -> dict:
    """The comparison's reviewer columns over the completed runs' metrics ``done``."""
    return {
        "chatter_velocity_rms": _mean_of(done, "chatter_velocity_rms"),
        "limit_cycle_runs": sum(bool(m.get("limit_cycle")) for m in done),
        "cavitation_episodes_b": _mean_of(done, "cavitation_episodes", "b"),
        "cavitation_episodes_s": _mean_of(done, "cavitation_episodes", "s"),
        "command_variation": _mean_of(done, "command_variation"),
        "supply_energy": _mean_of(done, "supply_energy"),
        "efficiency": _mean_of(done, "efficiency"),
    }


def ladder_values(m: dict) -> dict:
    """The ladder's reviewer columns of one run's metrics ``m``."""
    ep = m.get("cavitation_episodes") or {}
    out = {k: m.get(k) for k in LADDER_COLUMNS}
    out.update(cavitation_episodes_b=ep.get("b"), cavitation_episodes_s=ep.get("s"))
    return out


def has_review(rows: list[dict]) -> bool:
    """Whether every row carries the reviewer's columns (a record written with them)."""
    return bool(rows) and all("chatter_velocity_rms" in r for r in rows)


def cells(r: dict, cycle_key: str) -> str:
    """The reviewer's Markdown cells of a row; a limit cycle in bold (``cycle_key``: a
    flag, or a number of runs)."""
    chatter = r.get("chatter_velocity_rms")
    chatter = "-" if chatter is None else sig(chatter * 1e3)
    cycle = r.get(cycle_key)
    if cycle is None:
        cycle = "-"
    elif isinstance(cycle, bool):
        cycle = "**yes**" if cycle else "no"
    else:
        cycle = f"**{cycle}**" if cycle else "0"
    return (f" {chatter} | {cycle} | {_num(r.get('cavitation_episodes_b'))} / "
            f"{_num(r.get('cavitation_episodes_s'))} | {_num(r.get('command_variation'))} | "
            f"{_num(r.get('supply_energy'))} | {_num(r.get('efficiency'))} |")
