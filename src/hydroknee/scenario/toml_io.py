"""Scenario files: reading and parsing TOML, loading a scenario, writing it back with
every key documented."""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomli_w

from .keys import field_doc, field_range, plain_fields, sub_tables, subrecord
from .problems import NO_VALUE, Problem, ScenarioError
from .records import SCHEMA_VERSION, SCHEMA_VERSION_DOC, SECTIONS, TOP_LEVEL, Scenario
from .resolve import resolve


def read_toml(path: str | os.PathLike) -> dict:
    """Parse a TOML file; unreadable or malformed files raise :class:`ScenarioError`."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ScenarioError([Problem(str(path), NO_VALUE, "an existing TOML file",
                                     "scenario file not found")]) from None
    except IsADirectoryError:
        raise ScenarioError([Problem(str(path), NO_VALUE, "a TOML file",
                                     "is a directory, not a scenario file")]) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError([Problem(str(path), NO_VALUE, "UTF-8 text",
                                     f"not UTF-8 text ({exc.reason} at byte {exc.start})")]
                            ) from None
    except OSError as exc:
        raise ScenarioError([Problem(str(path), NO_VALUE, "a readable file",
                                     f"cannot be read ({exc.strerror})")]) from None
    return parse_toml(text, origin=str(path))


def parse_toml(text: str, origin: str = "scenario") -> dict:
    """Parse TOML text; a syntax error raises :class:`ScenarioError` with line/column."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([Problem(origin, NO_VALUE, "valid TOML (https://toml.io)",
                                     f"not valid TOML: {exc}")]) from None


def load(path: str | os.PathLike | None = None, *, text: str | None = None,
         preset: str | None = None, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Load and validate (field by field) a scenario.

    Parameters
    ----------
    path : path, optional
        A scenario TOML file.
    text : str, optional
        TOML text instead of a file.
    preset : str, optional
        Base preset when neither ``path`` nor ``text`` is given (default ``paper``).
    overrides : mapping, optional
        Dotted-key overrides applied last.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        With every problem found (unknown keys, wrong types, values out of range).
        Cross-field physics checks are :func:`hydroknee.validation.check`.
    """
    raw = raw_data(path, text, preset)
    res = resolve(raw, overrides, origin=str(path) if path is not None else "scenario")
    if res.problems:
        raise ScenarioError(res.problems)
    return res.scenario


def raw_data(path: str | os.PathLike | None = None, text: str | None = None,
             preset: str | None = None) -> dict:
    """Parsed scenario data from a file or a text (neither: empty), with the base preset
    ``preset`` set (refused if the file names another)."""
    if path is not None and text is not None:
        raise ValueError("give a path or a text, not both")
    if path is not None:
        raw = read_toml(path)
        anchor_table(raw, Path(path))
    elif text is not None:
        raw = parse_toml(text)
    else:
        raw = {}
    if preset is not None:
        if "preset" in raw and raw["preset"] != preset:
            raise ScenarioError([Problem("preset", raw["preset"], f"{preset!r} (from --preset)",
                                         "the scenario names another base preset")])
        raw["preset"] = preset
    return raw


def anchor_table(raw: dict, path: Path) -> None:
    """A relative ``reference.file``, ``human.file`` or ``input.file`` in the data ``raw``
    of the file ``path`` names a file beside it: make it absolute (the resolved scenario
    then runs from any working directory)."""
    for section in ("reference", "human", "input"):
        ref = raw.get(section)
        if isinstance(ref, dict) and isinstance(ref.get("file"), str) and ref["file"]:
            f = Path(ref["file"])
            if not f.is_absolute():
                ref["file"] = os.path.abspath(path.parent / f)


def from_preset(name: str = "paper") -> Scenario:
    """The complete scenario of a named preset."""
    return load(preset=name)


# ---- writing -------------------------------------------------------------------------------

def _toml_line(key: str, value: Any) -> str:
    return tomli_w.dumps({key: value}).rstrip("\n")


def _first_line(doc: str | None) -> str:
    return (doc or "").strip().splitlines()[0] if doc else ""


def to_toml(scenario: Scenario, *, comments: bool = True,
            header: tuple[str, ...] | list[str] = ()) -> str:
    """The scenario as TOML, optionally with every key documented in a comment; with
    comments it is a file of the layout :data:`~.records.SCHEMA_VERSION` (its first key
    says so), without them the canonical form (:meth:`Scenario.canonical_toml`)."""
    if not comments:
        return scenario.canonical_toml()
    data = scenario.to_data()
    lines = [f"# {h}" if h else "#" for h in header]
    if lines:
        lines.append("")
    lines.append(f"# {SCHEMA_VERSION_DOC}")
    lines.append(_toml_line("schema_version", SCHEMA_VERSION))
    for key in TOP_LEVEL:
        lines.append(f"# {TOP_LEVEL[key]}")
        lines.append(_toml_line(key, data[key]))
    for sec, record in SECTIONS.items():
        _table_lines(lines, sec, _first_line(record.__doc__), record, data[sec])
    return "\n".join(lines) + "\n"


def _table_lines(lines: list[str], table: str, doc: str, record, data: dict) -> None:
    """``[table]`` with its plain keys documented, then its sub-tables
    (``[controller.pid]``) the same way."""
    lines.append("")
    lines.append(f"[{table}]")
    if doc:
        lines[-1] += f"  # {doc}"
    free = [n for n in plain_fields(record) if isinstance(data[n], dict)]
    for name in [n for n in plain_fields(record) if n not in free] + free:
        text, unit = field_doc(record, name)
        rng = field_range(record, name)
        unit_part = f" [{unit}]" if unit else ""
        lines.append(f"# {text}{unit_part}; {rng}")
        if name in free:  # a free table (controller.python.params): its own [header]
            nested = data[name]
            for part in reversed(f"{table}.{name}".split(".")):
                nested = {part: nested}
            lines.append(tomli_w.dumps(nested).rstrip("\n"))
        else:
            lines.append(_toml_line(name, data[name]))
    for name in sub_tables(record):
        if name not in data:  # the table of a law that does not run
            continue
        sub = subrecord(record, name)
        _table_lines(lines, f"{table}.{name}", _first_line(sub.__doc__), sub, data[name])
