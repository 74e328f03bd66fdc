"""The comparison of the paper's law with the baselines (``hydroknee compare``,
docs/comparison.md).

:func:`run_compare` runs each controller on the same plant, reference, disturbance
seeds and sample period, each with its own gains: with ``gains = "tuned"`` the preset
``<plant>-<controller>`` recorded by the fair tuning
(:mod:`hydroknee.experiments.tuning.fair`) where it exists, otherwise the plant preset's.
It also runs each controller on one seed at several sample periods (the error against
the sample rate). :func:`write_compare` writes the table, two figures and the report.

The table's columns, over the seeds: the settled RMS error (mean, with the 95 % Student
interval of the mean), its ratio to the first controller's (geometric mean of the
per-seed ratios, with its 95 % interval: the seeds are paired), the largest settled
``|z1|``, P(``|z1| >= kb``) (the fraction of runs whose ``|z1|`` reached kb, or that a
barrier law stopped there, with its 95 % Wilson interval), the RMS and the largest
command, the time the valve's command is saturated, the control effort ``int u^2 dt``
and the runs an event stopped.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import provenance as prov
from ..control.registry import is_user_law
from ..params import ALL_CONTROLLERS, BASELINES, Config
from ..presets import PRESETS, get as get_preset
from ..result import ExperimentResult, write_result
from ..scenario import Scenario, apply_overrides, for_law, with_controller_overrides
from ..sim.batch import simulate_many
from ..sim.simulate import resolve_step
from ..sim.step import StepError
from ..stats import mean_interval, wilson_interval
from .entries import check_laws, gains_label, split_name
from .compare_figures import (SERIES_COLUMNS, error_envelope, rate_figure, series_frame,
                              tracking_figure)
from ..fmt import sig
from . import review_tables as rt

#: The controllers ``hydroknee compare`` runs by default: the paper's two laws and every
#: baseline (:data:`hydroknee.control.registry.BASELINES`).
COMPARE_CONTROLLERS = ("sf", "of", *BASELINES)
#: The held-out disturbance seeds of the recorded comparison (docs/comparison.md; the
#: fair tuning trains on 1 and 2). Not a default: without ``seeds`` a comparison runs
#: its scenario's own seed.
HELD_OUT_SEEDS = tuple(range(10, 20))


def tuned_preset(plant: str, controller: str) -> str:
    """The preset holding ``controller``'s tuned gains on ``plant``'s preset
    (``<plant>-<controller>``), or ``plant`` itself when there is none; for an entry
    ``NAME@PRESET``, ``PRESET``."""
    controller, preset = split_name(controller)
    if preset is not None:
        return preset
    name = f"{plant}-{controller}"
    return name if name in PRESETS else plant


def controller_config(plant: str, controller: str, gains: str = "tuned",
                      overrides: dict | None = None) -> tuple[str, Config]:
    """``(preset name, configuration)`` of one controller of the comparison.

    Parameters
    ----------
    plant : str
        A preset: the plant, reference, disturbance and sampling (``retuned``,
        ``physical-2026a``, ...).
    controller : str
        A named controller, or ``NAME@PRESET``: that controller with the gains of
        ``PRESET`` whatever ``gains`` says (``sf@physical-2026a``: the ``physical-2026a`` preset's own
        gains beside the fair tuning's); or a user's law by its import path
        (``package.module:Class``, docs/your-controller.md), on the plant preset's
        scenario with its ``controller.python.params`` from ``overrides``.
    gains : str
        ``tuned``: the controller's preset from the fair tuning (:func:`tuned_preset`);
        ``preset``: the plant preset's own gains.
    overrides : dict, optional
        Dotted keys applied on top (``--set``), by the one override applier: the keys
        every law shares and those of the entry's law's table, not another law's
        (per-law ``--set``, :func:`hydroknee.scenario.with_controller_overrides`); the
        controller's switches win.
    """
    base, fixed = split_name(controller)
    if is_user_law(base):  # a user's law: the plant preset's scenario, the law's path
        if fixed is not None and fixed not in PRESETS:
            raise ValueError(f"{controller!r}: unknown preset {fixed!r}; expected one of "
                             f"{', '.join(PRESETS)}")
        name = fixed or plant
        return name, with_controller_overrides(get_preset(name), base, dict(overrides or {}),
                                               per_law=True)
    if base not in ALL_CONTROLLERS or base == "open-loop":
        names = [n for n in ALL_CONTROLLERS if n != "open-loop"]
        raise ValueError(f"unknown controller {base!r}; expected one of "
                         f"{', '.join(names)} (optionally NAME@PRESET)")
    if fixed is not None and fixed not in PRESETS:
        raise ValueError(f"{controller!r}: unknown preset {fixed!r}; expected one of "
                         f"{', '.join(PRESETS)}")
    if gains not in ("tuned", "preset"):
        raise ValueError(f"gains {gains!r}: 'tuned' or 'preset'")
    name = tuned_preset(plant, controller) if gains == "tuned" or fixed else plant
    return name, with_controller_overrides(get_preset(name), base, dict(overrides or {}),
                                           per_law=True)


@dataclass(frozen=True)
class CompareResult:
    """What :func:`run_compare` ran and measured.

    Attributes
    ----------
    plant : str
    controllers : tuple of str
    presets : dict
        Controller to the preset its gains come from.
    configs : dict
        Controller to its configuration (seed aside).
    seeds : tuple of int
    runs : dict
        Controller to its runs, one per seed (series kept for the first seed only).
    sample_periods : tuple of float
        Periods of the sample-rate runs [s].
    rate_runs : dict
        Controller to its runs at each sample period (first seed); ``None`` where the
        automatic plant step (``simulation.dt = "auto"``) found no step meeting the
        tolerance.
    table : list of dict
        The table's rows (:func:`table_rows`), computed once when the runs are done.
    rates : list of dict
        The error against the sample period (:func:`rate_rows`), likewise.
    """

    plant: str
    controllers: tuple[str, ...]
    presets: dict
    configs: dict
    seeds: tuple[int, ...]
    runs: dict
    sample_periods: tuple[float, ...]
    rate_runs: dict
    table: list = field(default_factory=list, repr=False)
    rates: list = field(default_factory=list, repr=False)


def run_compare(plant: str = "retuned", controllers: Sequence[str] = COMPARE_CONTROLLERS, *,
                seeds: Sequence[int] | None = None, duration: float | None = None,
                gains: str = "tuned", overrides: dict | None = None,
                sample_periods: Sequence[float] | None = None,
                progress: Callable[[int, int], None] | None = None) -> CompareResult:
    """Run every controller on every seed, and on the first seed at each sample period.

    Parameters
    ----------
    plant : str
        The plant's preset (``retuned`` or ``physical-2026a`` for the recorded comparison).
    controllers : sequence of str
        Named controllers; the first is the reference of the ratios.
    seeds : sequence of int, optional
        Disturbance (and sensor noise) seeds; default the scenario's own
        ``simulation.seed`` (``plant``'s preset with ``overrides``), one seed.
    duration : float, optional
        Horizon of every run [s]; default the scenario's own ``simulation.duration``.
    gains : str
        ``tuned`` or ``preset`` (:func:`controller_config`).
    overrides : dict, optional
        ``--set`` keys applied to every controller's configuration.
    sample_periods : sequence of float, optional
        Sample periods of the error-against-rate runs [s]; default :func:`rate_grid`.
    progress : callable, optional
        ``progress(runs_done, runs_total)``.

    Raises
    ------
    ValueError
        An unknown controller, an empty list, a repeated name, or a configuration that
        validation refuses (the message names the key).
    """
    from ..validation import check

    controllers = tuple(controllers)
    if not controllers:
        raise ValueError("--controllers: name at least one controller")
    if len(set(controllers)) != len(controllers):
        raise ValueError(f"--controllers {','.join(controllers)}: a controller is repeated")
    check_laws(controllers, dict(overrides or {}))
    # its horizon and seed (the keys every law shares)
    scenario = _with(get_preset(plant), for_law(dict(overrides or {}), None))
    if seeds is None:
        seeds = (scenario.simulation.seed,)
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("--seeds: at least one seed")
    if duration is None:
        duration = scenario.simulation.duration
    presets, configs = {}, {}
    # one horizon for every entry, whatever its gains' preset says
    sim = {"simulation.duration": float(duration)}
    for name in controllers:
        presets[name], cfg = controller_config(plant, name, gains, {**(overrides or {}), **sim})
        law = split_name(name)[0]
        errors = [p for p in check(cfg, None if is_user_law(law) else [law])
                  if p.severity == "error"]
        if errors:
            raise ValueError(f"{name} (preset {presets[name]}): " + "; ".join(map(str, errors)))
        configs[name] = cfg
    periods = tuple(sample_periods) if sample_periods is not None else \
        rate_grid(configs[controllers[0]])
    flat, labels = [], []
    for name in controllers:
        for s in seeds:
            flat.append(_with(configs[name], {"simulation.seed": s}))
            labels.append(name)
    n_main = len(flat)
    rate_keys = []
    no_step: dict[tuple[str, float], str] = {}
    for name in controllers:
        for T in periods:
            try:
                cfg = _with(configs[name], {"simulation.seed": seeds[0],
                                            "controller.sample_period": T})
            except ValueError:
                continue
            if cfg.simulation.dt != "auto" and abs(T / cfg.simulation.dt - round(T / cfg.simulation.dt)) > 1e-9:
                continue
            try:
                cfg, _ = resolve_step(cfg)  # simulation.dt = "auto": choose it now
            except StepError as exc:  # no step meets the tolerance at this period
                no_step[(name, T)] = str(exc)
                continue
            flat.append(cfg)
            labels.append(name)
            rate_keys.append((name, T))
    results = simulate_many(flat, labels, keep_series=True, progress=progress)
    runs = {name: [] for name in controllers}
    for label, r in zip(labels[:n_main], results[:n_main]):
        runs[label].append(r)
    rate_runs = {name: {} for name in controllers}
    for (name, T), r in zip(rate_keys, results[n_main:]):
        rate_runs[name][T] = r
    for (name, T) in no_step:
        rate_runs[name][T] = None
    done = CompareResult(plant=plant, controllers=controllers, presets=presets,
                         configs=configs, seeds=seeds, runs=runs,
                         sample_periods=periods, rate_runs=rate_runs)
    return replace(done, table=table_rows(done), rates=rate_rows(done))


def _with(config: Config, overrides: dict) -> Config:
    return apply_overrides(config, overrides)


def rate_grid(config: Config) -> tuple[float, ...]:
    """Sample periods of the error-against-rate runs [s]: with a fixed plant step, the
    configuration's own period times 1, 2, 5, 10, 20 and 50 (whole multiples of the
    step); with ``simulation.dt = "auto"``, 0.1, 0.2, 0.5, 1, 2 and 5 times it."""
    T0 = config.controller.sample_period
    factors = (0.1, 0.2, 0.5, 1, 2, 5) if config.simulation.dt == "auto" else (1, 2, 5, 10, 20, 50)
    return tuple(float(f"{T0 * k:.6g}") for k in factors)


# ---------------------------------------------------------------------------------------
# what the runs show
# ---------------------------------------------------------------------------------------

#: Columns of ``table.csv``, with their units.
TABLE_COLUMNS = {
    "controller": "", "preset": "", "runs": "", "rms_z1_settled_mean": "m",
    "rms_z1_settled_lo": "m", "rms_z1_settled_hi": "m", "ratio_to_first": "",
    "ratio_lo": "", "ratio_hi": "", "max_abs_z1_settled": "m", "p_violation": "",
    "p_violation_lo": "", "p_violation_hi": "", "rms_u": "V", "max_abs_u": "V",
    "saturation_time": "s", "effort": "V^2 s", "events": "", **rt.COMPARE_COLUMNS,
}


def _violated(m: dict) -> bool:
    return bool(m["max_abs_z1"] is not None and m["max_abs_z1"] >= m["kb"]) or (
        m["event"] is not None and m["event"]["type"] == "barrier_violation")


def table_rows(result: CompareResult) -> list[dict]:
    """One row per controller (:data:`TABLE_COLUMNS`); ``None`` where no run settled."""
    first = result.controllers[0]
    ref = result.runs[first]  # seed by seed: the runs are paired
    rows = []
    for name in result.controllers:
        ms = [r.metrics for r in result.runs[name]]
        done = [m for m in ms if not m["stopped_early"] and m["rms_z1_settled"] is not None]
        row = {k: None for k in TABLE_COLUMNS}
        row.update(controller=name, runs=len(ms),
                   preset=gains_label(result.presets[name], result.configs[name], name),
                   events=sum(m["stopped_early"] for m in ms))
        if done:
            mean, lo, hi = mean_interval([m["rms_z1_settled"] for m in done])
            row.update(rms_z1_settled_mean=mean, rms_z1_settled_lo=lo, rms_z1_settled_hi=hi,
                       max_abs_z1_settled=max(m["max_abs_z1_settled"] for m in done),
                       rms_u=float(np.mean([m["rms_u"] for m in done])),
                       max_abs_u=max(m["max_abs_u"] for m in done),
                       saturation_time=float(np.mean([m["saturation_time"] for m in done])),
                       effort=float(np.mean([m["rms_u"] ** 2 * m["simulated_time"]
                                             for m in done])), **rt.compare_values(done))
        pairs = [(a.metrics, b.metrics) for a, b in zip(result.runs[name], ref)
                 if all(not m["stopped_early"] and m["rms_z1_settled"]
                        for m in (a.metrics, b.metrics))]
        if pairs:
            logs = [math.log(a["rms_z1_settled"] / b["rms_z1_settled"]) for a, b in pairs]
            m, lo, hi = mean_interval(logs)
            row.update(ratio_to_first=math.exp(m), ratio_lo=math.exp(lo), ratio_hi=math.exp(hi))
        k = sum(_violated(m) for m in ms)
        p_lo, p_hi = wilson_interval(k, len(ms))
        row.update(p_violation=k / len(ms), p_violation_lo=p_lo, p_violation_hi=p_hi)
        rows.append(row)
    return rows


def rate_rows(result: CompareResult) -> list[dict]:
    """Settled RMS error of each controller at each sample period (first seed)."""
    rows = []
    for name in result.controllers:
        for T, r in sorted(result.rate_runs[name].items()):
            if r is None:
                rows.append({"controller": name, "sample_period": T, "rms_z1_settled": None,
                             "event": "no plant step meets the tolerance"})
                continue
            m = r.metrics
            rows.append({"controller": name, "sample_period": T,
                         "rms_z1_settled": None if m["stopped_early"] else m["rms_z1_settled"],
                         "event": m["event"]["type"] if m["event"] else None})
    return rows


def _mm(v) -> str:
    return "-" if v is None else sig(v * 1e3)


def _num(v) -> str:
    return "-" if v is None else sig(v)


def markdown_table(result: CompareResult) -> str:
    """The comparison's table in Markdown (lengths in mm), from ``result.table``."""
    return rows_table(result.table)


def rows_table(rows: list[dict]) -> str:
    """:func:`markdown_table` from the rows of :func:`table_rows` (as ``metrics.json``
    stores them), with the reviewer's columns when the rows have them
    (:mod:`hydroknee.experiments.review_tables`)."""
    first = rows[0]["controller"]
    review = rt.has_review(rows)
    lines = [f"| controller | gains (preset) | settled RMS [mm], mean [95 % CI] | ratio to "
             f"{first} [95 % CI] | max settled \\|z1\\| [mm] | P(\\|z1\\| >= kb) [95 % CI] | "
             "RMS u [V] | max \\|u\\| [V] | saturated [s] | effort int u^2 dt [V^2 s] | "
             "events |" + (rt.HEADER if review else ""),
             "|---|---|---|---|---|---|---|---|---|---|---|" + (rt.HEADER_RULE if review else "")]
    for r in rows:
        rms = "-" if r["rms_z1_settled_mean"] is None else (
            f"{_mm(r['rms_z1_settled_mean'])} [{_mm(r['rms_z1_settled_lo'])}, "
            f"{_mm(r['rms_z1_settled_hi'])}]")
        ratio = "-" if r["ratio_to_first"] is None else (
            f"{_num(r['ratio_to_first'])} [{_num(r['ratio_lo'])}, {_num(r['ratio_hi'])}]")
        pv = f"{_num(r['p_violation'])} [{_num(r['p_violation_lo'])}, {_num(r['p_violation_hi'])}]"
        lines.append(f"| {r['controller']} | {r['preset']} | {rms} | {ratio} | "
                     f"{_mm(r['max_abs_z1_settled'])} | {pv} | {_num(r['rms_u'])} | "
                     f"{_num(r['max_abs_u'])} | {_num(r['saturation_time'])} | "
                     f"{_num(r['effort'])} | {r['events']}/{r['runs']} |"
                     + (rt.cells(r, "limit_cycle_runs") if review else ""))
    return "\n".join(lines) + "\n"


def rate_table(result: CompareResult) -> str:
    """Settled RMS error [mm] of each controller at each sample period, Markdown, from
    ``result.rates``."""
    periods = sorted({r["sample_period"] for r in result.rates})
    lines = ["| controller | " + " | ".join(f"{sig(1.0 / T)} Hz" for T in periods) + " |",
             "|---|" + "---|" * len(periods)]
    for name in result.controllers:
        cells = []
        for T in periods:
            r = next((x for x in result.rates
                      if x["controller"] == name and x["sample_period"] == T), None)
            if r is None:
                cells.append("n/a")
            elif r["rms_z1_settled"] is None:
                cells.append(f"stopped ({r['event']})")
            else:
                cells.append(_mm(r["rms_z1_settled"]))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def winner(result: CompareResult) -> str:
    """One sentence: the controller with the lowest mean settled RMS among those that
    completed every run, and its margin over the runner-up."""
    rows = [r for r in result.table
            if r["events"] == 0 and r["rms_z1_settled_mean"] is not None]
    if not rows:
        return "No controller completed every run."
    rows.sort(key=lambda r: r["rms_z1_settled_mean"])
    best = rows[0]
    if len(rows) == 1:
        return f"Only {best['controller']} completed every run."
    second = rows[1]
    overlap = best["rms_z1_settled_hi"] >= second["rms_z1_settled_lo"]
    return (f"Lowest settled RMS error: {best['controller']} "
            f"({_mm(best['rms_z1_settled_mean'])} mm), "
            f"{sig(second['rms_z1_settled_mean'] / best['rms_z1_settled_mean'])} times below "
            f"the runner-up {second['controller']} ({_mm(second['rms_z1_settled_mean'])} mm)"
            + ("; their 95 % intervals overlap." if overlap else
               "; their 95 % intervals do not overlap."))


def render_report(result: CompareResult) -> str:
    """The report: what ran, the table, the error against the sample rate, the winner."""
    cfg = result.configs[result.controllers[0]]
    seeds = ", ".join(map(str, result.seeds))
    lines = [f"# Comparison on the {result.plant} plant", "",
             f"- controllers: {', '.join(result.controllers)}, each with the gains of the "
             f"preset named in the table",
             f"- horizon {sig(cfg.simulation.duration)} s, settled metrics after "
             f"{sig(cfg.simulation.settle_time)} s; seeds {seeds}",
             f"- sample period {sig(cfg.controller.sample_period)} s, plant step "
             f"{cfg.simulation.dt if cfg.simulation.dt == 'auto' else sig(cfg.simulation.dt)} s; kb = "
             f"{sig(cfg.controller.kb * 1e3)} mm; command limit "
             f"{sig(cfg.plant.command_limit) + ' V' if cfg.plant.command_limit else 'none'}",
             "", "## Table", "", markdown_table(result), winner(result), "",
             "## Error against the sample rate (first seed)", "", rate_table(result),
             "", "Figures: `tracking.png` (the error per controller: first seed, envelope over "
             "the seeds, whole run and last period) and `sample_rate.png`.", ""]
    return "\n".join(lines)


def summary(result: CompareResult) -> dict:
    """The numbers of the comparison (``metrics.json``)."""
    return {
        "plant": result.plant, "controllers": list(result.controllers),
        "presets": result.presets, "seeds": list(result.seeds),
        "duration": result.configs[result.controllers[0]].simulation.duration,
        "table": result.table, "sample_rate": result.rates,
        "runs": {n: [r.metrics for r in result.runs[n]] for n in result.controllers},
    }


def compare_result(result: CompareResult) -> ExperimentResult:
    """A comparison as it is written: ``table.csv``, ``series.parquet``
    (:func:`series_frame`), one scenario per controller (``scenarios/NAME.toml``;
    ``NAME@PRESET`` as ``NAME_at_PRESET.toml``, a user law's ``package.module:Class`` as
    ``package.module_Class.toml``), ``metrics.json``, ``report.md``,
    ``tracking.png``/``.pdf``, ``sample_rate.png``/``.pdf``, ``scenario.toml`` (the first
    controller's) and ``provenance.json``; formatting only of what ``result`` holds."""
    from ..outputs import csv_table, jsonable

    first = result.controllers[0]
    scenario = Scenario(**{**dict(result.configs[first]), "preset": result.presets[first]})
    scenarios = {}
    for name in result.controllers:
        sc = Scenario(**{**dict(result.configs[name]), "preset": result.presets[name],
                         "description": f"hydroknee compare: {name}"})
        stem = name.replace("@", "_at_").replace(":", "_")
        scenarios[f"scenarios/{stem}.toml"] = prov.scenario_text(
            sc, f"{name} in hydroknee compare --preset {result.plant}; repeat one seed "
                f"with hydroknee simulate --scenario scenarios/{stem}.toml")
    return ExperimentResult(
        command="compare", scenario=scenario, controllers=tuple(result.controllers),
        rows={"table.csv": csv_table(result.table, TABLE_COLUMNS),
              "series.parquet": lambda path: series_frame(result).to_parquet(
                  path, compression="zstd", index=False)},
        metrics=jsonable(summary(result)), report=render_report(result),
        figures={"tracking": lambda: tracking_figure(result),
                 "sample_rate": lambda: rate_figure(result)},
        files=scenarios,
        scenario_note=(f"the first controller's ({first}); scenarios/*.toml are each "
                       "controller's"),
        repeat=(f"hydroknee compare --preset {result.plant} --controllers "
                f"{','.join(result.controllers)} --seeds "
                f"{','.join(map(str, result.seeds))} --duration "
                f"{result.configs[first].simulation.duration!r} --out NEW_DIR"),
        provenance={"seeds": list(result.seeds), "presets": result.presets,
                    "sample_periods": list(result.sample_periods)})


def write_compare(result: CompareResult, out: str | os.PathLike, *, force: bool = False,
                  html: bool = False) -> Path:
    """Write a comparison's directory (:func:`compare_result`) and, with ``html``,
    ``report.html`` (:mod:`hydroknee.report_html`); staged and moved into place when
    complete (:func:`hydroknee.result.write_result`)."""
    return write_result(compare_result(result), out, force=force, html=html)


__all__ = ["COMPARE_CONTROLLERS", "HELD_OUT_SEEDS", "CompareResult",
           "split_name", "tuned_preset", "controller_config", "run_compare", "rate_grid",
           "table_rows", "rows_table", "rate_rows", "tracking_figure", "error_envelope",
           "series_frame", "SERIES_COLUMNS", "rate_figure", "markdown_table", "rate_table",
           "winner", "render_report", "summary", "write_compare", "compare_result",
           "TABLE_COLUMNS"]
