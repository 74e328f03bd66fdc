"""Run scenarios: validate, simulate, and write result directories that are never
half-written. The Python API behind ``hydroknee simulate`` and ``hydroknee reproduce``.

A result directory is assembled in a hidden staging directory beside it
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

import json
import os
import platform
import warnings
from collections.abc import Callable
from pathlib import Path

from . import __version__
from .outputs import (OutputExistsError, OutputPathError, atomic_file, check_file_writable,
                      check_writable, staged_directory)
from .params import CONTROLLERS
from .scenario import PROVENANCE_FILE, SCENARIO_FILE, Scenario
from .validation import ScenarioWarning, ensure_valid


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


def environment() -> dict:
    """Versions of the interpreter and the numerical libraries."""
    import numba
    import numpy

    return {"python": platform.python_version(), "numpy": numpy.__version__,
            "numba": numba.__version__, "platform": platform.platform()}


def provenance(scenario: Scenario, command: str, controllers: list[str], **extra) -> dict:
    """The ``provenance.json`` record of a result directory."""
    return {
        "hydroknee_version": __version__,
        "command": command,
        "controllers": list(controllers),
        "seed": scenario.simulation.seed,
        "scenario": SCENARIO_FILE,
        "scenario_sha256": scenario.sha256(),
        **extra,
        "repeat": f"hydroknee {command} --scenario {SCENARIO_FILE} --out NEW_DIR",
        "environment": environment(),
    }


def scenario_text(scenario: Scenario, note: str = "") -> str:
    """``scenario.toml`` of a result directory: the resolved scenario with comments."""
    header = [f"Resolved hydroknee scenario, written by hydroknee {__version__}.",
              f"sha256 of its canonical form: {scenario.sha256()}"]
    if note:
        header.append(note)
    return scenario.to_toml(header=header)


def _json(data) -> str:
    return json.dumps(data, indent=2) + "\n"


def _warn(found) -> None:
    for w in found:
        warnings.warn(str(w), ScenarioWarning, stacklevel=3)


def simulate(scenario: Scenario, controller: str | None = None, *,
             out: str | os.PathLike | None = None, force: bool = False,
             strict: bool | None = None, validate: bool = True,
             progress: Callable[[int, int], None] | None = None):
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
        Run :func:`hydroknee.validation.ensure_valid` first (warnings are issued as
        :class:`~hydroknee.validation.ScenarioWarning`).
    progress : callable, optional
        ``progress(steps_done, steps_total)``.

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
        _warn(ensure_valid(scenario, None, strict))
    final = files = None
    if out is not None and str(out).lower().endswith(".csv"):
        files = sidecar_paths(out)
        for path in files.values():
            check_file_writable(path, force)
    elif out is not None:
        final = result_directory(out, scenario)
        check_writable(final, force)
    name = scenario.controller_name
    result = run(scenario.config(), None if name == "custom" else name, progress=progress)
    if final is not None:
        write_run(result, scenario, final, force=force)
    if files is not None:
        write_run_files(result, scenario, files)
    return result


def sidecar_paths(csv_path: str | os.PathLike) -> dict[str, Path]:
    """The files of a run written as ``NAME.csv``: the series, ``NAME.metrics.json``,
    ``NAME.scenario.toml`` and ``NAME.provenance.json``."""
    csv_path = Path(csv_path)
    stem = csv_path.with_suffix("")
    return {"timeseries": csv_path, "metrics": Path(f"{stem}.metrics.json"),
            "scenario": Path(f"{stem}.{SCENARIO_FILE}"),
            "provenance": Path(f"{stem}.{PROVENANCE_FILE}")}


def write_run_files(result, scenario: Scenario, files: dict[str, Path]) -> None:
    """Write one run as the files of :func:`sidecar_paths`, each atomically."""
    from .sim.results import write_csv

    write_csv(files["timeseries"], result.series)
    record = provenance(scenario, "simulate", [result.controller],
                        files={k: p.name for k, p in files.items()},
                        stopped_early=result.stopped_early, event=result.metrics["event"])
    record["scenario"] = files["scenario"].name
    record["repeat"] = f"hydroknee simulate --scenario {files['scenario'].name} --out NEW.csv"
    for key, text in (("metrics", _json(result.metrics)),
                      ("scenario", scenario_text(scenario)),
                      ("provenance", _json(record))):
        with atomic_file(files[key]) as fh:
            fh.write(text)


def write_run(result, scenario: Scenario, final: str | os.PathLike, force: bool = False) -> Path:
    """Write one run's result directory (staged, then moved into place)."""
    from .sim.results import write_csv

    out = scenario.output
    with staged_directory(final, force) as stage:
        write_csv(stage / out.timeseries, result.series)
        metrics = stage / out.metrics
        metrics.parent.mkdir(parents=True, exist_ok=True)
        metrics.write_text(_json(result.metrics))
        (stage / SCENARIO_FILE).write_text(scenario_text(scenario))
        (stage / PROVENANCE_FILE).write_text(_json(provenance(
            scenario, "simulate", [result.controller],
            files={"timeseries": out.timeseries, "metrics": out.metrics},
            stopped_early=result.stopped_early, event=result.metrics["event"])))
    return Path(final)


def reproduce(scenario: Scenario, out: str | os.PathLike = "results", *, force: bool = False,
              compare: bool = True, strict: bool | None = None, validate: bool = True,
              progress: Callable[[int, int], None] | None = None) -> dict:
    """Validate ``scenario`` for the six study controllers and run the study on it.

    Writes :func:`hydroknee.experiments.reproduce.reproduce`'s directory (figures,
    ``runs/*.csv``, ``metrics.json``, ``report.md``) plus ``scenario.toml`` and
    ``provenance.json`` to ``out / output.directory``. A controller stopped by an event
    is recorded (its CSV holds the series up to the event, ``metrics.json`` the event)
    and the others still run. ``progress(runs_done, runs_total)`` counts simulations.

    Returns
    -------
    dict
        The content of ``metrics.json``.
    """
    from .experiments.reproduce import reproduce as run

    if validate:
        _warn(ensure_valid(scenario, "study", strict))
    final = result_directory(out, scenario)
    check_writable(final, force)
    note = ("reproduce replaces the controller switches (output_feedback, "
            "disturbance_observer, barrier) by those of each study controller.")
    extra = {
        SCENARIO_FILE: scenario_text(scenario, note),
        PROVENANCE_FILE: _json(provenance(scenario, "reproduce", list(CONTROLLERS),
                                          compare=compare)),
    }
    summary = run(final, preset=scenario.preset, config=scenario.config(), seed=None,
                  compare=compare, force=force, progress=progress, extra_files=extra)
    return summary


__all__ = ["simulate", "reproduce", "write_run", "result_directory", "staged_directory",
           "provenance", "OutputExistsError", "OutputPathError"]
