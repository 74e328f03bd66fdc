"""The fidelity ladder: the study's controllers on plants that climb, rung by rung, from
the paper's model to a physically credible one (``hydroknee ladder``, docs/fidelity.md).

Every rung is the one before it plus the keys of one more physical effect, taken from the
top preset (:data:`~hydroknee.experiments.ladder_rungs.LADDERS`, the rungs' titles from
the top's values). The ``physical-2026a`` preset's ladder (:data:`RUNGS`):

1. ``paper``: the paper's valve (3)-(4), unbounded command, the law sampled every step;
2. ``saturation``: the valve's rated input;
3. ``orifice``: the critically lapped 4/3 servo valve, orifice flow between the supply
   and the tank;
4. ``spool``: the spool's second-order lag;
5. ``cavitation``: the cavitation floor and the relief valve;
6. ``friction``: Coulomb and Stribeck seal friction;
7. ``sampled``: sampled-data control on a quantised position and noisy pressures
   (the ``physical-2026a`` preset itself when the gains are its own).

The ``physical`` preset's ladder has eleven: ``leg`` (the leg as the load, and the
controllers' model mass with it) after ``paper``, ``lap`` (the zero-lapped valve's
overlap and null leakage) after ``orifice``, ``slew`` (the spool's slew limit) after
``spool``, ``air`` (entrained air) after ``cavitation``; ``sampled`` brings its
sample of delay.

The controllers keep the paper's model, f, g and h of (7)-(9) with one ``kv``: on the
orifice rungs its ``kv`` is the valve's linearised flow gain at the expected load
(:func:`hydroknee.plant.servo_valve.model_valve_gain`), a model mismatch by design. The
gains are those of the chosen preset (``retuned``, ``physical-2026a`` or ``physical``); every other
key (the reference, the disturbance, the initial state) is the preset's too.

:func:`run_ladder` runs the six controllers on every rung in one parallel batch;
:func:`write_ladder` writes the table, the figure and the report.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from .. import provenance as prov
from ..flow import flow_margin
from ..outputs import csv_table, jsonable
from ..params import CONTROLLERS, Config, with_controller
from ..plant.servo_valve import model_valve_gain
from ..presets import get as get_preset
from ..result import ExperimentResult, write_result
from ..scenario import Scenario
from ..sim.batch import simulate_many
from .ladder_report import (TABLE_COLUMNS, claims_by_rung, doc_tables,
                            effort_table, failures_table, first_failures, ladder_figure,
                            margin_table, render_report, rung_table, rungs_table, run_row,
                            settled_table, summary, table_rows)
from .ladder_rungs import (LADDER_PRESETS, LADDERS, RUNGS, TOP, TOPS, Ladder, LadderResult,
                           Rung, Verdict, ladder_of, ladder_rungs, rung_configs,
                           rung_overrides)


def run_ladder(preset: str = "physical", base: Config | None = None, *,
               duration: float | None = None, seed: int | None = None,
               controllers: Sequence[str] = tuple(CONTROLLERS),
               verdict: Verdict | None = None,
               progress: Callable[[int, int], None] | None = None) -> LadderResult:
    """Run ``controllers`` on every rung of the ladder, all runs in one parallel batch.

    Parameters
    ----------
    preset : str
        ``retuned``, ``physical-2026a`` or ``physical``: whose gains (and reference, disturbance,
        initial state) the ladder uses; the ladder climbs to the plant of its top preset
        (:data:`~hydroknee.experiments.ladder_rungs.TOPS`: ``physical`` to ``physical``'s, the
        others to ``physical-2026a``'s).
    base : Config, optional
        A configuration to use instead of the preset's (``--set`` on top of it);
        ``preset`` is then its label, which chooses the top as above.
    duration : float, optional
        Horizon of every run [s]; ``None`` keeps the configuration's.
    seed : int, optional
        Seed of the random disturbance and the sensor noise; default the configuration's.
    controllers : sequence of str
        Controllers to run (default the study's six).
    verdict : Verdict, optional
        Claims to decide on each rung's runs (the paper's C1-C4, which need the six
        study controllers, are :data:`hydroknee.paper.claims.LADDER_VERDICT`, the
        ``hydroknee ladder`` command's); none by default.
    progress : callable, optional
        ``progress(runs_done, runs_total)``.
    """
    from ..validation import check

    if preset not in LADDER_PRESETS and base is None:
        raise ValueError(f"preset {preset!r}: the ladder runs the gains of "
                         f"{', '.join(LADDER_PRESETS[:-1])} or {LADDER_PRESETS[-1]}")
    base = get_preset(preset) if base is None else base
    sim = {}
    if duration is not None:
        sim["duration"] = float(duration)
    if seed is not None:
        sim["seed"] = int(seed)
    if sim:
        base = base.model_copy(update={"simulation": base.simulation.model_copy(update=sim)})
    ladder = ladder_of(preset)
    top = get_preset(ladder.top)
    rungs = ladder_rungs(ladder, top)
    configs = rung_configs(base, top, ladder)
    flat, names = [], []
    for cfg in configs:
        for name in controllers:
            flat.append(with_controller(cfg, name))
            names.append(name)
    results = simulate_many(flat, names, keep_series=True, progress=progress)
    k = len(controllers)
    runs = tuple(dict(zip(controllers, results[i * k:(i + 1) * k]))
                 for i in range(len(configs)))
    claims = [verdict.decide(rung_runs) if verdict else {} for rung_runs in runs]
    problems = tuple([f"{p.severity}: {p}"
                      for p in check(cfg, list(controllers))]
                     for cfg in configs)
    return LadderResult(preset=preset, top=ladder.top, rungs=rungs, configs=tuple(configs),
                        runs=runs,
                        claims=tuple(claims), problems=problems,
                        flow_margin=flow_margin(configs[-1]),
                        model_kv=tuple(model_valve_gain(c) for c in configs),
                        claim_names=verdict.names if verdict else (),
                        claims_note=verdict.note(configs[-1].reference.model_dump())
                        if verdict else "")


def ladder_result(result: LadderResult, scenario: Scenario | None = None) -> ExperimentResult:
    """A ladder run as it is written: ``table.csv``, one scenario per rung
    (``rungs/N-name.toml``, to repeat any run with ``hydroknee simulate --scenario``),
    ``metrics.json``, ``report.md``, ``ladder.png``/``.pdf``, ``scenario.toml`` (default:
    the bottom rung's configuration) and ``provenance.json``; formatting only of what
    ``result`` holds (:mod:`hydroknee.experiments.ladder_report`)."""
    scenario = scenario or Scenario(**{**dict(result.configs[0]), "preset": result.preset})
    rungs = {}
    for i, (rung, cfg) in enumerate(zip(result.rungs, result.configs)):
        sc = Scenario(**{**dict(cfg), "preset": result.preset,
                         "description": f"fidelity ladder rung {i + 1}: {rung.name}"})
        rungs[f"rungs/{i + 1}-{rung.name}.toml"] = prov.scenario_text(
            sc, f"rung {i + 1} ({rung.name}) of hydroknee ladder --preset {result.preset}")
    sim = result.configs[0].simulation
    return ExperimentResult(
        command="ladder", scenario=scenario, controllers=tuple(result.runs[0]),
        rows={"table.csv": csv_table(table_rows(result), TABLE_COLUMNS)},
        metrics=jsonable(summary(result)), report=render_report(result),
        figures={"ladder": lambda: ladder_figure(result)}, files=rungs,
        scenario_note=("hydroknee ladder runs this scenario's gains on every rung of the "
                       "ladder; rungs/*.toml are the rungs' scenarios"),
        repeat=(f"hydroknee ladder --preset {result.preset} --duration "
                f"{sim.duration!r} --seed {sim.seed} --out NEW_DIR"),
        provenance={"rungs": [r.name for r in result.rungs], "duration": sim.duration})


def write_ladder(result: LadderResult, out: str | os.PathLike, *, force: bool = False,
                 scenario: Scenario | None = None, html: bool = False) -> Path:
    """Write a ladder run's directory (:func:`ladder_result`) and, with ``html``,
    ``report.html`` (:mod:`hydroknee.report_html`); staged and moved into place when
    complete (:func:`hydroknee.result.write_result`)."""
    return write_result(ladder_result(result, scenario), out, force=force, html=html)


__all__ = ["RUNGS", "Rung", "LADDER_PRESETS", "TOP", "TOPS", "LADDERS", "Ladder", "ladder_of",
           "ladder_rungs", "LadderResult",
           "rung_overrides", "rung_configs", "run_ladder", "Verdict", "table_rows", "first_failures",
           "flow_margin", "ladder_figure", "rung_table", "claims_by_rung", "failures_table",
           "margin_table", "rungs_table", "render_report", "summary", "write_ladder",
           "TABLE_COLUMNS",
           "doc_tables", "settled_table", "effort_table", "run_row", "ladder_result"]
