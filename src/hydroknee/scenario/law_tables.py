"""The law's table of ``[controller]``, a discriminated union on the law's name (scenario
layout 3): ``controller.kind`` names the law, and a scenario gives that law's table
``[controller.<kind>]`` and no other.

:func:`legacy_controller` and :func:`other_law_tables` are what :func:`.resolve.resolve`
does with a file of layout 1 or 2 (the backstepping law's keys in ``[controller]``, a
table for every law) and with a table or key of a law that does not run; the per-law
keys of the commands that run several laws from one base are :mod:`.per_law`'s.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

from ..control.registry import law_table_of
from .keys import MOVED_KEYS
from .problems import NO_VALUE, Problem
from .records import SCHEMA_VERSION

#: The layout from which ``[controller]`` is a discriminated union on the law's name.
UNION_VERSION = 3


def file_version(raw: Mapping) -> int:
    """The layout a file's data says it has (1 without ``schema_version``; a value that
    is not a layout counts as the current one, and is reported by its check)."""
    version = raw.get("schema_version", 1)
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version:
        return SCHEMA_VERSION
    return version


def legacy_controller(raw: dict, origin: str) -> list[str]:
    """Read the ``[controller]`` of a file of layout 1 or 2 as layout 3 reads it: the
    backstepping law's keys given in ``[controller]`` itself move into
    ``[controller.backstepping]`` (in place), with a ``FutureWarning``; returns their
    names."""
    table = raw.get("controller")
    if not isinstance(table, dict):
        return []
    moved = [name for name in table if f"controller.{name}" in MOVED_KEYS]
    if not moved:
        return []
    table = dict(table)
    own = table.get("backstepping")
    own = dict(own) if isinstance(own, dict) else {}
    for name in moved:
        own.setdefault(name, table.pop(name))
    table["backstepping"] = own
    raw["controller"] = table
    where = f" of {origin}" if origin != "scenario" else ""
    warnings.warn(
        f"[controller] {', '.join(moved)}{where} (a file of layout 1 or 2) are read as "
        "[controller.backstepping] keys; hydroknee scenario upgrade FILE rewrites the file",
        FutureWarning, stacklevel=4)
    return moved


def other_law_tables(file_kind: str, kind: str, file_tables, override_keys, legacy: bool,
                     origin: str) -> list[Problem]:
    """Problems for the law tables given beside another law: a file's table
    ``[controller.<law>]`` beside the file's own law ``file_kind`` (its
    ``controller.kind``, or its preset's), and a ``--set`` key of one beside the law
    ``kind`` that runs (``--controller`` may switch a file's law: its table then stays
    with the scenario, as a preset's tables do). A file of layout 1 or 2 (``legacy``),
    whose dump held every law's table, has them dropped with a ``FutureWarning``
    instead."""
    problems = []
    others = [law for law in file_tables if law != file_kind]
    if legacy and others:
        warnings.warn(", ".join(f"[controller.{law}]" for law in others)
                      + f" of {origin} {'is' if len(others) == 1 else 'are'} left out: the "
                      f"file's law is {file_kind!r} (controller.kind), and a file of layout 3 "
                      "gives its law's table only (hydroknee scenario upgrade FILE rewrites "
                      "the file)", FutureWarning, stacklevel=4)
        others = []
    for law in others:
        problems.append(Problem(
            f"controller.{law}", NO_VALUE, f"the table of the law controller.kind names, "
            f"[controller.{file_kind}]",
            f"the table of the {law} law, but the file's law is {file_kind!r} "
            f"(controller.kind): a scenario gives its law's table only; set "
            f"controller.kind = {law!r} to run it, or leave the table out"))
    for key in override_keys:
        law = law_table_of(key)
        if law is not None and law != kind:
            problems.append(Problem(
                key, NO_VALUE, f"a key of the run's law's table [controller.{kind}] or a "
                "key every law shares",
                f"a key of the {law} law's table, but the run's law is {kind!r} "
                f"(controller.kind); set controller.kind = {law!r} (or --controller) to run it"))
    return problems


__all__ = ["UNION_VERSION", "file_version", "legacy_controller", "other_law_tables"]
