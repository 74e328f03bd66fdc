"""Run scenarios: validate, simulate, and write result directories that are never
half-written. The Python API behind ``hydroknee simulate`` and ``hydroknee reproduce``.

Each run, study and batch is described as an experiment's result
(:func:`run_result`, :func:`run_files_result`, :func:`batch_result`) and written by
:func:`hydroknee.result.write_result`, the one writer of every command: a result
directory is assembled in a hidden staging directory beside it
(``.NAME.XXXXXXXX.partial``) and renamed into place only when every file is written,
so an interrupted run (Ctrl-C, ``kill``) never leaves a directory under the final name;
``kill -9`` can leave the staging directory, whose name says it is incomplete. An
existing result directory is replaced only with ``force=True`` (the old one is moved
aside first and deleted after the new one is in place).

Every result directory carries ``scenario.toml`` (the resolved scenario, every key
explicit) and ``provenance.json`` (package version, seed, SHA-256 of the scenario's
canonical form, the command and its controllers), so that the run can be repeated
exactly with ``hydroknee simulate --scenario DIR/scenario.toml`` (or ``reproduce``).

Examples
--------
>>> from hydroknee import scenario, runner
>>> sc = scenario.load("scenarios/paper.toml", overrides={"simulation.duration": 0.1})
>>> result = runner.simulate(sc, "sf", out="results/sf-run")  # doctest: +SKIP
>>> result.stopped_early, result.metrics["event"]  # doctest: +SKIP
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from pathlib import Path

from .outputs import (OutputExistsError, OutputPathError, check_file_writable, check_writable,
                      csv_text)
from .result import ExperimentResult, write_result
from .scenario import PROVENANCE_FILE, SCENARIO_FILE, Scenario
from .validation import ScenarioWarning, validate as validate_scenario


def result_directory(out: str | os.PathLike, scenario: Scenario) -> Path:
    """The result directory of ``scenario`` under the output directory ``out``.

    ``out / output.directory`` (``out`` itself when that is empty). The scenario's
    validators already reject absolute paths and ``..``; this also resolves symbolic
    links and refuses a result that would land outside ``out``.

    Raises
    ------
    OutputPathError
    """
    root = Path(out)
    sub = scenario.output.directory
    final = root / sub if sub else root
    r_root, r_final = root.resolve(), final.resolve()
    if r_final != r_root and r_root not in r_final.parents:
        raise OutputPathError(
            f"output.directory = {sub!r}: resolves to {r_final}, outside the output "
            f"directory {r_root}; allowed: a relative path inside --out")
    return final


def _warn(found) -> None:
    for w in found:
        warnings.warn(str(w), ScenarioWarning, stacklevel=3)


def simulate(scenario: Scenario, controller: str | None = None, *,
             out: str | os.PathLike | None = None, force: bool = False,
             strict: bool | None = None, validate: bool = True,
             progress: Callable[[int, int], None] | None = None,
             plot: bool = False, pdf: bool = False, html: bool = False):
    """Validate and simulate one scenario; write its result directory if ``out``.

    Parameters
    ----------
    scenario : Scenario
        The resolved scenario (:func:`hydroknee.scenario.load`).
    controller : str, optional
        A study controller (``sf``, ``of``, ...) whose switches replace the scenario's.
    out : path, optional
        Output directory; the results go to ``out / output.directory``: the time series
        (``output.timeseries``), the metrics (``output.metrics``), ``scenario.toml`` and
        ``provenance.json``. A path ending in ``.csv`` is the time-series file itself,
        with the others beside it (:func:`sidecar_paths`).
    force : bool
        Replace an existing result directory.
    strict : bool, optional
        Warnings are errors (default ``scenario.validation.strict``).
    validate : bool
        Run :func:`hydroknee.validation.validate` first (warnings are issued as
        :class:`~hydroknee.validation.ScenarioWarning`).
    progress : callable, optional
        ``progress(steps_done, steps_total)``.
    plot : bool
        Also write the run's figure (:func:`hydroknee.experiments.plotting.run_figure`)
        with the results: ``run.png`` in the result directory, or ``NAME.png`` beside
        ``NAME.csv`` (needs ``out``).
    pdf : bool
        The figure also as PDF (``run.pdf``, ``NAME.pdf``).
    html : bool
        Also write the interactive page ``report.html`` into the result directory
        (:mod:`hydroknee.report_html`; needs ``out`` to be a directory).

    Returns
    -------
    RunResult
        Check ``result.stopped_early`` and ``result.metrics["event"]``: a run stopped
        by an event still returns (and writes) everything up to the event.

    Raises
    ------
    ScenarioError
        Invalid scenario (nothing is simulated or written).
    OutputExistsError, OutputPathError
        Before anything is simulated.
    """
    from .sim.simulate import simulate as run

    if controller is not None:
        scenario = scenario.with_controller(controller)
    if validate:
        _warn(validate_scenario(scenario, None, strict))
    formats = (("png", "pdf") if pdf else ("png",)) if plot else ()
    if formats and out is None:
        raise ValueError("plot: the figure is written with the results; give out")
    if html and (out is None or str(out).lower().endswith(".csv")):
        raise ValueError("html: the page is written into a result directory; give out "
                         "(a directory, not NAME.csv)")
    final = files = None
    if out is not None and str(out).lower().endswith(".csv"):
        files = sidecar_paths(out, formats)
        for path in files.values():
            check_file_writable(path, force)
    elif out is not None:
        final = result_directory(out, scenario)
        check_writable(final, force, root=out)
        clash = {f"{FIGURE_STEM}.{e}" for e in formats} & {scenario.output.timeseries,
                                                           scenario.output.metrics}
        if clash:
            raise OutputPathError(f"output.timeseries / output.metrics = {clash.pop()!r}: "
                                  "the name of the run's figure (--plot); choose another")
    name = scenario.controller_name
    # validated above (validate), or by the caller
    result = run(scenario, None if name == "custom" else name, progress=progress)
    if final is not None:
        write_run(result, scenario, final, force=force, root=out, formats=formats,
                  html=html)
    if files is not None:
        write_run_files(result, scenario, files, force=force)
    return result


#: Stem of the run's figure in a result directory (``simulate --plot``).
FIGURE_STEM = "run"


def sidecar_paths(csv_path: str | os.PathLike, figures=()) -> dict[str, Path]:
    """The files of a run written as ``NAME.csv``: the series, ``NAME.metrics.json``,
    ``NAME.scenario.toml`` and ``NAME.provenance.json``, and its figure
    ``NAME.<format>`` for each of ``figures`` (``"png"``, ``"pdf"``; keys
    ``figure.png`` ...)."""
    csv_path = Path(csv_path)
    stem = csv_path.with_suffix("")
    files = {"timeseries": csv_path, "metrics": Path(f"{stem}.metrics.json"),
             "scenario": Path(f"{stem}.{SCENARIO_FILE}"),
             "provenance": Path(f"{stem}.{PROVENANCE_FILE}")}
    files.update({f"figure.{ext}": Path(f"{stem}.{ext}") for ext in figures})
    return files


def _plant_step(result) -> dict:
    """The plant step a run used, and the check that chose it for ``dt = "auto"``."""
    return {"dt": result.metrics["dt"], "check": result.metrics.get("dt_check")}


def _series_writer(series):
    """Write ``series`` as a run's CSV (:func:`hydroknee.sim.results.write_csv`, looked
    up when the file is written)."""
    def write(path):
        from .sim import results

        results.write_csv(path, series)
    return write


def _run_figure(result):
    """A function drawing the run's figure (:func:`hydroknee.experiments.plotting.run_figure`)."""
    def draw():
        from .experiments.plotting import run_figure

        return run_figure(result)
    return draw


def run_files_result(result, scenario: Scenario, files: dict[str, Path]) -> ExperimentResult:
    """One run as the files of :func:`sidecar_paths`: a set whose time series is moved
    into place last (:func:`hydroknee.result.write_result`), so that a time series on
    disk always has its own metrics, scenario and provenance beside it."""
    figures = [k for k in files if k.startswith("figure.")]
    return ExperimentResult(
        command="simulate", scenario=scenario, controllers=(result.controller,),
        rows={files["timeseries"].name: _series_writer(result.series)},
        metrics=result.metrics, metrics_file=files["metrics"].name,
        figures={files["timeseries"].stem: _run_figure(result)} if figures else {},
        formats=tuple(k.partition(".")[2] for k in figures),
        scenario_file=files["scenario"].name, provenance_file=files["provenance"].name,
        repeat=f"hydroknee simulate --scenario {files['scenario'].name} --out NEW.csv",
        provenance={"files": {k: p.name for k, p in files.items()},
                    "plant_step": _plant_step(result),
                    "stopped_early": result.stopped_early,
                    "event": result.metrics["event"]},
        primary=files["timeseries"].name)


def write_run_files(result, scenario: Scenario, files: dict[str, Path],
                    force: bool = False) -> None:
    """Write one run as the files of :func:`sidecar_paths` (:func:`run_files_result`)."""
    write_result(run_files_result(result, scenario, files), files["timeseries"].parent,
                 force=force)


def run_result(result, scenario: Scenario, formats=()) -> ExperimentResult:
    """One run's result directory: the time series (``output.timeseries``), the metrics
    (``output.metrics``) and the run's figure ``run.<format>`` for each of ``formats``."""
    out = scenario.output
    figures = {f"figure.{ext}": f"{FIGURE_STEM}.{ext}" for ext in formats}
    return ExperimentResult(
        command="simulate", scenario=scenario, controllers=(result.controller,),
        rows={out.timeseries: _series_writer(result.series)},
        metrics=result.metrics, metrics_file=out.metrics,
        figures={FIGURE_STEM: _run_figure(result)} if formats else {},
        formats=tuple(formats),
        provenance={"files": {"timeseries": out.timeseries, "metrics": out.metrics,
                              **figures},
                    "plant_step": _plant_step(result),
                    "stopped_early": result.stopped_early,
                    "event": result.metrics["event"]})


def write_run(result, scenario: Scenario, final: str | os.PathLike, force: bool = False,
              root: str | os.PathLike | None = None, formats=(), html: bool = False) -> Path:
    """Write one run's result directory (:func:`run_result`, staged, then moved into
    place); ``root`` as for :func:`hydroknee.outputs.staged_directory` (the ``out`` of
    :func:`result_directory`); with ``html``, the page ``report.html``
    (:mod:`hydroknee.report_html`)."""
    return write_result(run_result(result, scenario, formats), final, force=force, root=root,
                        html=html)


def reproduce(scenario: Scenario, out: str | os.PathLike = "results", *, force: bool = False,
              compare: bool = True, strict: bool | None = None, validate: bool = True,
              progress: Callable[[int, int], None] | None = None, pdf: bool = False,
              html: bool = False) -> dict:
    """Validate ``scenario`` for the six study controllers and run the study on it.

    Writes :func:`hydroknee.paper.reproduce.reproduce`'s directory (figures,
    ``runs/*.csv``, ``metrics.json``, ``report.md``) plus ``scenario.toml`` and
    ``provenance.json`` to ``out / output.directory``. A controller stopped by an event
    is recorded (its CSV holds the series up to the event, ``metrics.json`` the event)
    and the others still run. ``progress(runs_done, runs_total)`` counts simulations.
    The figures are PNG, and PDF too with ``pdf=True``; ``html=True`` adds the
    interactive page ``report.html`` (:mod:`hydroknee.report_html`).

    Returns
    -------
    dict
        The content of ``metrics.json``.
    """
    from .paper.reproduce import reproduce as run

    if validate:
        _warn(validate_scenario(scenario, "study", strict))
    final = result_directory(out, scenario)
    check_writable(final, force, root=out)
    summary = run(final, preset=scenario.preset, config=scenario, seed=None,
                  compare=compare, force=force, progress=progress, root=out, pdf=pdf,
                  html=html, scenario=scenario)
    return summary


#: Metric columns of a batch table, in order.
BATCH_COLUMNS = ("rms_z1", "max_abs_z1", "rms_z1_settled", "max_abs_z1_settled",
                 "first_violation_time", "rms_u", "max_abs_u", "min_pressure",
                 "max_pressure", "stopped_early")


def batch_paths(table: str | os.PathLike) -> dict[str, Path]:
    """The files of a batch written as ``NAME.csv``: the table, ``NAME.scenario.toml``
    (the base scenario) and ``NAME.provenance.json`` (seeds and variations)."""
    table = Path(table)
    stem = table.with_suffix("")
    return {"table": table, "scenario": Path(f"{stem}.{SCENARIO_FILE}"),
            "provenance": Path(f"{stem}.{PROVENANCE_FILE}")}


def check_variations(scenario: Scenario, variations, controllers=None,
                     strict: bool | None = None) -> list:
    """Validate every variation of a batch on top of ``scenario``, field by field and
    across fields, for the controllers that will run.

    Returns the warnings; raises :class:`~hydroknee.scenario.ScenarioError` with every
    error of every variation, each naming the variation it is in.
    """
    from .scenario import ScenarioError, resolve
    from .scenario.resolve import not_configuration_keys
    from .validation import check, split

    strict = bool(strict) or scenario.validation.strict
    errors, warnings = [], []
    for variation in variations:
        if not variation:
            continue
        label = "variation " + ", ".join(f"{k}={v}" for k, v in variation.items())
        res = resolve(None, variation, base=scenario)
        errs, warns = split(check(res.scenario, controllers, invalid=res.invalid), strict)
        errors += [p.within(label)
                   for p in not_configuration_keys(variation) + res.problems + errs]
        warnings += [p.within(label) for p in warns]
    if errors:
        raise ScenarioError(errors, warnings)
    return warnings


def batch_rows(runs, vary_keys) -> tuple[list[str], list[list]]:
    """Header and rows of a batch table: one row per run, its seed, its variation and
    its metrics (:data:`BATCH_COLUMNS`), then the event and its time."""
    header = ["index", "seed", *vary_keys, *BATCH_COLUMNS, "event", "event_time"]
    rows = []
    for r in runs:
        m = r.metrics
        ev = m["event"]
        rows.append([r.index, r.seed, *(r.overrides.get(k, "") for k in vary_keys),
                     *("" if m[c] is None else m[c] for c in BATCH_COLUMNS),
                     ev["type"] if ev else "", ev["time"] if ev else ""])
    return header, rows


def batch_summary(runs) -> dict:
    """Counts (``runs``, ``completed``, ``stopped``), events (type: runs it stopped)
    and the distribution of the RMS errors over the completed runs of a batch [m]."""
    import numpy as np

    completed = [r for r in runs if not r.metrics["stopped_early"]]
    events: dict[str, int] = {}
    for r in runs:
        if r.metrics["event"]:
            events[r.metrics["event"]["type"]] = events.get(r.metrics["event"]["type"], 0) + 1
    out = {"runs": len(runs), "completed": len(completed),
           "stopped": len(runs) - len(completed), "events": events}
    for key in ("rms_z1", "rms_z1_settled", "max_abs_z1"):
        values = [r.metrics[key] for r in completed if r.metrics[key] is not None]
        if values:
            a = np.asarray(values)
            out[key] = {"min": float(a.min()), "median": float(np.median(a)),
                        "max": float(a.max())}
    return out


def batch_result(scenario: Scenario, controller: str, runs, seeds, variations,
                 files: dict[str, Path]) -> ExperimentResult:
    """A batch as the files of :func:`batch_paths`: the table (moved into place last),
    the base scenario and the provenance with the seeds and the variations."""
    header, rows = batch_rows(runs, list(variations[0]))
    return ExperimentResult(
        command="batch", scenario=scenario, controllers=(controller,),
        rows={files["table"].name: csv_text([header, *rows])},
        scenario_note=("hydroknee batch runs this scenario for every seed and variation "
                       f"listed in {files['provenance'].name}"),
        scenario_file=files["scenario"].name, provenance_file=files["provenance"].name,
        repeat=("hydroknee.sim.batch.run_batch(hydroknee.scenario.load("
                f"'{files['scenario'].name}'), '{controller}', "
                "seeds=<seeds>, variations=<variations>)"),
        provenance={"seeds": seeds, "variations": variations,
                    "table": files["table"].name},
        primary=files["table"].name)


def batch(scenario: Scenario, controller: str, *, seeds=(0,), variations=None,
          out: str | os.PathLike | None = None, traces: str | os.PathLike | None = None,
          force: bool = False, strict: bool | None = None, validate: bool = True,
          threads: int | None = None, progress: Callable[[int, int], None] | None = None):
    """Validate and run a batch (every variation with every seed) in parallel; write its
    table and traces if asked. The Python API behind ``hydroknee batch``.

    Parameters
    ----------
    scenario : Scenario
        Base scenario.
    controller : str
        Study controller whose switches apply to every run.
    seeds : iterable of int
        Seeds of the random disturbance.
    variations : sequence of dict, optional
        Dotted-key overrides, each run with every seed.
    out : path, optional
        The table ``NAME.csv``, written with ``NAME.scenario.toml`` and
        ``NAME.provenance.json`` as one set (:func:`batch_paths`,
        :func:`hydroknee.outputs.staged_files`).
    traces : path, optional
        A directory that receives each run's time series as ``run_<index>.csv``, staged
        and moved into place when complete.
    force : bool
        Replace existing outputs.
    strict, validate
        As for :func:`simulate`; every variation is validated too, for ``controller``.
    threads, progress
        As for :func:`hydroknee.sim.batch.run_batch`.

    Returns
    -------
    list of BatchRun

    Raises
    ------
    ScenarioError
        Invalid scenario or variation (nothing is run or written).
    OutputExistsError, OutputPathError
        Before anything is run.
    """
    from .sim.batch import run_batch

    scenario = scenario.with_controller(controller)
    variations = [dict(v) for v in variations] if variations else [{}]
    seeds = [int(s) for s in seeds]
    if validate:
        _warn(validate_scenario(scenario, None, strict))
        _warn(check_variations(scenario, variations, None, strict))
    files = batch_paths(out) if out is not None else None
    for path in (files or {}).values():
        check_file_writable(path, force)
    if traces is not None:
        check_writable(Path(traces), force)
    runs = run_batch(scenario, controller, seeds=seeds, variations=variations,
                     keep_series=traces is not None, threads=threads, progress=progress)
    if files is not None:
        write_result(batch_result(scenario, controller, runs, seeds, variations, files),
                     files["table"].parent, force=force)
    if traces is not None:
        write_result(ExperimentResult(
            command="batch", scenario=None,
            rows={f"run_{r.index:05d}.csv": _series_writer(r.series) for r in runs}),
            traces, force=force)
    return runs


__all__ = ["simulate", "reproduce", "batch", "write_run", "run_result", "run_files_result",
           "batch_result", "result_directory",
           "sidecar_paths", "batch_paths", "batch_rows", "batch_summary",
           "check_variations", "OutputExistsError", "OutputPathError"]
