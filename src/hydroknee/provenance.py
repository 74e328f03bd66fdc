"""Provenance of every output: the resolved scenario as ``scenario.toml`` and the
``provenance.json`` record beside it.

This is the one writer of both, used by every command through
:func:`hydroknee.result.write_result`: the package version, the command and its controllers, the seed, the SHA-256
of the scenario's canonical form (:meth:`hydroknee.scenario.Scenario.sha256`), for a
table reference the file and the SHA-256 of its bytes, the command that repeats the
run, the interpreter and library versions, and whatever the command adds (files, seeds,
variations, the event).
"""

from __future__ import annotations

import json
import platform

from . import __version__
from .scenario import SCENARIO_FILE, SCHEMA_VERSION, Scenario, to_toml


def environment() -> dict:
    """Versions of the interpreter and the numerical libraries."""
    import numba
    import numpy

    return {"python": platform.python_version(), "numpy": numpy.__version__,
            "numba": numba.__version__, "platform": platform.platform()}


def record(scenario: Scenario, command: str, controllers: list[str], *,
           scenario_file: str = SCENARIO_FILE, repeat: str | None = None, **extra) -> dict:
    """The ``provenance.json`` record of an output; ``scenario_schema_version`` is the
    layout of the scenario file written with it (:data:`hydroknee.scenario.SCHEMA_VERSION`).

    Parameters
    ----------
    scenario : Scenario
        The resolved scenario that was run.
    command : str
        ``simulate``, ``reproduce`` or ``batch``.
    controllers : list of str
        The controllers that ran.
    scenario_file : str
        Name of the scenario file written beside the record.
    repeat : str, optional
        How to repeat the output; default ``hydroknee COMMAND --scenario FILE --out
        NEW_DIR``.
    **extra
        Further fields (files, seeds, variations, the event).

    A recorded open-loop command (``input.kind = "table"``) adds ``input_table``: its
    file and the SHA-256 of its bytes. A scenario whose controller is a user's Python law
    (``controller.kind = "python"``) adds ``user_controller``: its import path, its module's file and that file's
    SHA-256 (:func:`hydroknee.user_law.source`); users' laws among ``controllers``
    (named by their import paths, as ``sweep``, ``compare`` and ``ladder`` run them) add
    ``user_controllers``, one such record each.
    """
    table = {}
    if scenario.reference.kind == "table":  # the scenario names the file; this its bytes
        from .reference_table import load

        table = {"reference_table": {"file": scenario.reference.file,
                                     "sha256": load(scenario.reference)[0].sha256}}
    if scenario.human.kind == "table":  # the human's torque table: its bytes too
        from .human_table import load_human

        table["human_table"] = {"file": scenario.human.file,
                                "sha256": load_human(scenario.human)[0].sha256}
    if scenario.input.kind == "table" and scenario.controller.open_loop:  # a recorded command
        from .input_table import load as load_input

        table["input_table"] = {"file": scenario.input.file,
                                "sha256": load_input(scenario.input).sha256}
    from .control.registry import user_law_path

    # users' laws: the scenario's own and those among the controllers that ran (sweep,
    # compare, ladder), each module's file hashed once
    users = [p for p in (user_law_path(c.partition("@")[0]) for c in controllers) if p]
    own = scenario.controller.python.path if scenario.controller.kind == "python" else None
    if users or own:
        from .user_law import source

        sources = {path: source(path)
                   for path in dict.fromkeys(users + ([own] if own else []))}
        if own:  # a user's law: its path and its code's hash
            table["user_controller"] = sources[own]
        if users:
            table["user_controllers"] = [sources[path] for path in dict.fromkeys(users)]
    return {
        "hydroknee_version": __version__,
        "command": command,
        "controllers": list(controllers),
        "seed": scenario.simulation.seed,
        "scenario": scenario_file,
        "scenario_schema_version": SCHEMA_VERSION,
        "scenario_sha256": scenario.sha256(),
        **table,
        **extra,
        "repeat": repeat or f"hydroknee {command} --scenario {scenario_file} --out NEW_DIR",
        "environment": environment(),
    }


def scenario_text(scenario: Scenario, note: str = "") -> str:
    """``scenario.toml`` of an output: the resolved scenario with every key documented,
    under a header with the version and the scenario's hash."""
    header = [f"Resolved hydroknee scenario, written by hydroknee {__version__}.",
              f"sha256 of its canonical form: {scenario.sha256()}"]
    if note:
        header.append(note)
    return to_toml(scenario, header=header)


def to_json(data) -> str:
    """JSON text of a record or of metrics, as every output writes it."""
    return json.dumps(data, indent=2) + "\n"


__all__ = ["environment", "record", "scenario_text", "to_json"]
