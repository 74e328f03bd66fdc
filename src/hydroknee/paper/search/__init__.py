"""Systematic searches that define the ``calibrated``, ``retuned`` and ``physical-2026a``
presets.

Two searches, each re-runnable from Python with a budget (the retune twice):

- :func:`calibrate` keeps every published value fixed (``k1 = 20, k2 = 60,
  k3 = 100, kd = 5, kb = 0.05, Phi_h = 120, sigma_h = 0.01, epsilon = 0.002``, the
  1.5 V / 1.5 V deadband, eleven RBF nodes on [-1.5, 1.5]) and grids only the
  quantities the paper leaves open (:data:`OPEN_QUANTITIES`): valve gain, RBF
  width, observer ``beta1``, leakage, initial rod position and the direction-aware
  input gain (a named deviation from the printed law). Objective, lexicographic:
  the number of claims C1-C4 held (:func:`hydroknee.paper.claims.evaluate`,
  with every run a claim compares completed, :data:`CLAIM_RUNS`), then the
  lowest :func:`constrained_cost`. The best rows of the screening are
  re-run on the full horizon and several seeds before one is chosen.
- :func:`retune` fixes the open quantities (:data:`RETUNE_FIXED`) and re-chooses
  the gains and adaptation rates (:data:`RETUNE_BOUNDS`) with
  :func:`scipy.optimize.differential_evolution` (fixed seed, budget in objective
  evaluations) against the settled RMS error of the four constrained controllers,
  summed, on seeds other than the figures' seed 0. A run that stops early,
  reaches ``|z1| >= kb`` or asks the valve for more than its rated flow
  (:data:`RETUNE_MAX_FLOW`) makes the point infeasible (a hard constraint,
  enforced by a penalty above every feasible cost). :func:`retune_physical` runs it on
  the ``physical-2026a`` preset's plant, under ``|u| <= 10 V`` and the validation of every
  point.

Both searches spread their evaluations over a :mod:`multiprocessing` pool
(``processes``, default 2) and write one progress line per evaluation to an
optional log file. Both use a shorter horizon than the figures' 10 s (5 s for the
calibration's screening, 3 s for the retune's search; the settled metrics start
at 1 s) and re-check their best points on the full 10 s horizon.

One module per search, :mod:`~hydroknee.paper.search.calibration` and
:mod:`~hydroknee.paper.search.retune`, with what they share in
:mod:`~hydroknee.paper.search.common`. Each search returns a frozen record
(:mod:`~hydroknee.paper.search.record`: :class:`CalibrationResult`,
:class:`RetuneResult`) that :func:`save_record` writes and :func:`load_record` reads
(:mod:`~hydroknee.paper.search.io`). Their public names are re-exported here.

Examples
--------
>>> from hydroknee.experiments import search
>>> cal = search.calibrate(budget=50, log="/tmp/calibration.log")  # doctest: +SKIP
>>> cal.best["overrides"]  # doctest: +SKIP
>>> ret = search.retune(budget=400, log="/tmp/retune.log")  # doctest: +SKIP
>>> search.save_record(ret, "data/search/retune.jsonl")  # doctest: +SKIP
"""

from __future__ import annotations


from ..claims import CONSTRAINED, UNCONSTRAINED
from .calibration import (CALIBRATION_DURATION, CALIBRATION_SPACE, COST_RESOLUTION,
                          OPEN_QUANTITIES, calibrate, calibration_table, grid, rank_key)
from ...experiments.tuning.plumbing import SEARCH_DURATION, VERIFY_DURATION
from .common import CLAIM_RUNS, constrained_cost, evaluate_setting
from .io import load_record, save_record
from .record import CalibrationResult, RetuneResult, SearchResult
from .retune import (INFEASIBLE, PHYSICAL_BOUNDS, PHYSICAL_BOUNDS_WARNING_FREE,
                     PHYSICAL_MAX_COMMAND, PHYSICAL_START,
                     RETUNE_BOUNDS, RETUNE_FIXED, RETUNE_MAX_FLOW, RETUNE_ROD_POSITIONS,
                     RETUNE_START, RetuneObjective, physical_fixed, retune, retune_physical)


__all__ = [
    "CALIBRATION_DURATION", "CALIBRATION_SPACE", "CLAIM_RUNS", "CONSTRAINED",
    "COST_RESOLUTION", "INFEASIBLE", "OPEN_QUANTITIES", "PHYSICAL_BOUNDS",
    "PHYSICAL_BOUNDS_WARNING_FREE",
    "PHYSICAL_MAX_COMMAND", "PHYSICAL_START", "RETUNE_BOUNDS", "RETUNE_FIXED",
    "RETUNE_MAX_FLOW", "RETUNE_ROD_POSITIONS", "RETUNE_START", "SEARCH_DURATION",
    "UNCONSTRAINED", "VERIFY_DURATION", "CalibrationResult", "RetuneObjective",
    "RetuneResult", "SearchResult", "calibrate", "calibration_table",
    "constrained_cost", "evaluate_setting", "grid", "load_record", "rank_key",
    "physical_fixed", "retune", "retune_physical", "save_record",
]
