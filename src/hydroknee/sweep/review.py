"""The reviewer's table of a sweep report: what hides behind a small error, per
controller and grid point, over the runs that completed their horizon.

The metrics are those every run's ``metrics.json`` carries (:mod:`hydroknee.sim.review`,
docs/sweeps.md, *Metrics a reviewer reads*), read from the store:

- the chatter of the rod velocity, ``chatter_velocity_rms`` [m/s]: its median, 95 %
  quantile and maximum, and the largest ratio of it to the reference's velocity RMS,
  ``reference_velocity_rms``, against which a run is flagged as a limit cycle above
  :data:`hydroknee.tracking.LIMIT_CYCLE_FRACTION`; the number of runs flagged
  (``limit_cycle``);
- cavitation: the runs with at least one episode in either chamber and the most
  episodes of one run per chamber (``cavitation_episodes.b``, ``cavitation_episodes.s``);
- the energy drawn from the supply, ``supply_energy`` [J]: its 5, 50 and 95 % quantiles
  (the orifice valve's; the paper's valve has none).

A metric the store lacks, or that no completed run has (``None`` in every run: the
paper's valve's supply energy, a chatter the plant step cannot resolve), is ``nan``
(``None`` in ``summary.json``).
"""

from __future__ import annotations

import math

import numpy as np

from .coords import selections


#: Quantiles of the chatter and of the supply energy in the table.
CHATTER_QUANTILES = (0.5, 0.95)
SUPPLY_QUANTILES = (0.05, 0.5, 0.95)


def _completed(part, name: str, done: np.ndarray) -> np.ndarray | None:
    """The finite values of ``name`` over the completed runs (``None``: not stored)."""
    if name not in part:
        return None
    values = np.asarray(part[name].values, dtype=float)[done]
    return values[np.isfinite(values)]


def _quantile(values: np.ndarray | None, q: float) -> float:
    return float(np.quantile(values, q)) if values is not None and values.size else math.nan


def _max(values: np.ndarray | None) -> float:
    return float(values.max()) if values is not None and values.size else math.nan


def review_table(ds, keep: list[str]) -> list[dict]:
    """The reviewer's metrics of the completed runs per combination of the dimensions
    ``keep`` (the report's: the controller and every grid key), pooled over the others.

    Returns
    -------
    list of dict
        One row per combination: its coordinates, ``completed`` (runs), the chatter's
        ``chatter_velocity_rms_q50``, ``_q95`` and ``_max`` [m/s], ``chatter_ratio_max``
        (largest chatter over reference velocity RMS, [-]), ``limit_cycle_runs``,
        ``cavitation_runs``, ``cavitation_episodes_b_max`` and ``_s_max``, and
        ``supply_energy_q05``, ``_q50`` and ``_q95`` [J].
    """
    out = []
    for sel in selections(ds, keep):
        part = ds.sel(sel)
        done = ~np.asarray(part["stopped_early"].values, dtype=bool)
        row = {**sel, "completed": int(done.sum())}
        chatter = _completed(part, "chatter_velocity_rms", done)
        for q in CHATTER_QUANTILES:
            row[f"chatter_velocity_rms_q{round(q * 100):02d}"] = _quantile(chatter, q)
        row["chatter_velocity_rms_max"] = _max(chatter)
        ratio = None
        if "chatter_velocity_rms" in part and "reference_velocity_rms" in part:
            c = np.asarray(part["chatter_velocity_rms"].values, dtype=float)[done]
            v = np.asarray(part["reference_velocity_rms"].values, dtype=float)[done]
            ok = np.isfinite(c) & np.isfinite(v) & (v > 0.0)
            ratio = c[ok] / v[ok]
        row["chatter_ratio_max"] = _max(ratio)
        row["limit_cycle_runs"] = (int(np.asarray(part["limit_cycle"].values)[done].sum())
                                   if "limit_cycle" in part else math.nan)
        episodes = [np.asarray(part[f"cavitation_episodes.{ch}"].values, dtype=float)[done]
                    if f"cavitation_episodes.{ch}" in part else None for ch in ("b", "s")]
        if all(e is not None for e in episodes):
            row["cavitation_runs"] = int(np.sum((episodes[0] > 0) | (episodes[1] > 0)))
        else:
            row["cavitation_runs"] = math.nan
        for ch, e in zip(("b", "s"), episodes):
            m = _max(None if e is None else e[np.isfinite(e)])
            row[f"cavitation_episodes_{ch}_max"] = m if math.isnan(m) else int(m)
        supply = _completed(part, "supply_energy", done)
        for q in SUPPLY_QUANTILES:
            row[f"supply_energy_q{round(q * 100):02d}"] = _quantile(supply, q)
        out.append(row)
    return out


__all__ = ["review_table", "CHATTER_QUANTILES", "SUPPLY_QUANTILES"]
