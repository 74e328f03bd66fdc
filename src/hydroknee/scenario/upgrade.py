"""Scenario files of an older layout rewritten in the current one
(``hydroknee scenario upgrade``).

The rewrite is textual, line by line, so that the file's comments, order and spacing
stay: a table ``[sim]`` or ``[linkage]`` (and ``[sim.x]``, a dotted key ``sim.dt = ...``
or an inline table ``sim = {...}`` at the top level) takes its section's one name,
``[simulation]`` or ``[kinematics]``; a replaced ``disturbance.hold_steps`` becomes the
``disturbance.random_period`` it is read as; and the top-level ``schema_version`` is set
to :data:`~.records.SCHEMA_VERSION`. From layout 3 the law's table is a discriminated
union on its name: a key of the backstepping law given in ``[controller]`` (``k1 = ...``,
or ``controller.k1 = ...`` at the top level) becomes the dotted key
``backstepping.k1 = ...`` of its table, and a table of a law that does not run (the file's
``controller.kind``, else its preset's) is commented out, its lines kept. The result is parsed again and must hold exactly
the data the old file is read as; when the text defeats the line-by-line rewrite (a
multi-line string that spans a table header, say), the file is written from its data
instead, without its comments, and :func:`upgrade_text` says so.
"""

from __future__ import annotations

import re
import tomllib
import warnings
from dataclasses import dataclass

import tomli_w

from ..control.registry import LAW_TABLES
from ..params import RENAMED_SECTIONS
from .keys import MOVED_KEYS
from .problems import Problem, ScenarioError
from .records import SCHEMA_VERSION, SCHEMA_VERSION_DOC
from .toml_io import parse_toml

_HEADER = re.compile(r"^(\s*\[\[?\s*)(\"[^\"]*\"|'[^']*'|[A-Za-z0-9_-]+)(.*)$")
_KEY = re.compile(r"^(\s*)(\"[^\"]*\"|'[^']*'|[A-Za-z0-9_-]+)(\s*[.=].*)$")


@dataclass
class Upgrade:
    """Outcome of :func:`upgrade_text`."""

    #: The file in the current layout.
    text: str
    #: The layout the file had (1 when it named none).
    old_version: int
    #: Whether the comments and the layout of the text were kept.
    comments_kept: bool
    #: What was changed, one phrase each (empty: the file was current).
    changes: list[str]


def _bare(name: str) -> str:
    return name[1:-1] if name[:1] in "\"'" and name[-1:] == name[:1] else name


def _version(data: dict, origin: str) -> int:
    version = data.get("schema_version", 1)
    allowed = f"an integer from 1 to {SCHEMA_VERSION}"
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ScenarioError([Problem("schema_version", version, allowed,
                                     f"not a layout version (in {origin})")])
    if version > SCHEMA_VERSION:
        raise ScenarioError([Problem("schema_version", version, allowed,
                                     "written by a newer version of hydroknee (this one "
                                     f"reads up to {SCHEMA_VERSION}; in {origin})")])
    return version


def _expected(data: dict, origin: str) -> tuple[dict, list[str]]:
    """The data of the upgraded file, and what changed."""
    out: dict = {"schema_version": SCHEMA_VERSION}
    changes = []
    for key, value in data.items():
        if key == "schema_version":
            continue
        new = RENAMED_SECTIONS.get(key, key)
        if new != key:
            changes.append(f"[{key}] -> [{new}]")
        if new not in out:
            out[new] = value
            continue
        old = key if new != key else next(o for o, n in RENAMED_SECTIONS.items() if n == new)
        if not (isinstance(value, dict) and isinstance(out[new], dict)):
            raise ScenarioError([Problem(new, value, f"one table [{new}]",
                                         f"given as both [{old}] and [{new}] (in {origin})")])
        twice = sorted(set(value) & set(out[new]))
        if twice:
            raise ScenarioError([Problem(f"{new}.{n}", value[n], f"{new}.{n} once",
                                         f"given as both {old}.{n} and {new}.{n} (in "
                                         f"{origin})") for n in twice])
        out[new] = {**out[new], **value}
    return out, changes


def _resolved(data: dict, origin: str):
    """The file's scenario; a file that does not resolve raises :class:`ScenarioError`."""
    from .resolve import resolve

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        res = resolve(data, origin=origin)
    if res.problems:
        raise ScenarioError(res.problems)
    return res.scenario


def _random_period(data: dict, scenario) -> float | None:
    """The ``disturbance.random_period`` a file's ``hold_steps`` is read as (``None``
    without one)."""
    table = data.get("disturbance")
    if isinstance(table, dict) and "hold_steps" in table:
        return scenario.disturbance.random_period
    return None


def _union(expected: dict, kind: str, changes: list[str]) -> tuple[list[str], list[str]]:
    """Layout 3's ``[controller]`` in ``expected`` (in place): the backstepping law's keys
    into its table, the tables of the laws other than ``kind`` out. Returns the moved
    keys and the dropped laws."""
    table = expected.get("controller")
    if not isinstance(table, dict):
        return [], []
    table = dict(table)
    moved = [k for k in table if f"controller.{k}" in MOVED_KEYS]
    if moved:
        own = dict(table.get("backstepping") or {})
        for name in moved:
            own[name] = table.pop(name)
        table["backstepping"] = own
        changes.append("controller." + ", controller.".join(moved)
                       + " -> [controller.backstepping]")
    dropped = [k for k in table if k in LAW_TABLES and k != kind]
    for law in dropped:
        del table[law]
        changes.append(f"[controller.{law}] commented out (the run's law is {kind!r})")
    expected["controller"] = table
    return moved, dropped


def upgrade_text(text: str, origin: str = "scenario") -> Upgrade:
    """A scenario file's text in the current layout (:data:`~.records.SCHEMA_VERSION`).

    Parameters
    ----------
    text : str
        The file's TOML text.
    origin : str
        Its name, for messages.

    Returns
    -------
    Upgrade

    Raises
    ------
    ScenarioError
        The text is not TOML, names a layout this version does not read, gives a key
        under both its old and its new name, or does not resolve (an unknown key, a
        value out of range: the message names each).
    """
    data = parse_toml(text, origin)
    old_version = _version(data, origin)
    expected, changes = _expected(data, origin)
    scenario = _resolved(data, origin)
    period = _random_period(data, scenario)
    moved, dropped = ([], []) if old_version >= 3 else _union(
        expected, scenario.controller.kind, changes)
    if period is not None:
        hold = data["disturbance"]["hold_steps"]
        expected["disturbance"] = {("random_period" if k == "hold_steps" else k):
                                   (period if k == "hold_steps" else v)
                                   for k, v in expected["disturbance"].items()}
        changes.append(f"disturbance.hold_steps = {hold!r} -> disturbance.random_period = "
                       f"{period!r}")
    if old_version != SCHEMA_VERSION:
        changes.insert(0, f"schema_version {old_version} -> {SCHEMA_VERSION}")
    new = _rewrite(text, "schema_version" in data, period, moved, dropped)
    try:
        kept = tomllib.loads(new) == expected
    except tomllib.TOMLDecodeError:
        kept = False
    if not kept:
        new = tomli_w.dumps(expected)
    return Upgrade(text=new, old_version=old_version, comments_kept=kept, changes=changes)


def _law_of_table(name: str, rest: str) -> str | None:
    """The law of a table header ``[controller.<law>...]`` (its first name ``name`` and
    what follows it), else ``None``."""
    match = re.match(r"\s*\.\s*([A-Za-z0-9_-]+)", rest)
    return match.group(1) if name == "controller" and match else None


def _rewrite(text: str, has_version: bool, period: float | None, moved=(),
             dropped=()) -> str:
    """The line-by-line rewrite (checked by the caller against the data)."""
    lines = text.splitlines(keepends=True)
    out, table, inserted, muted = [], None, has_version, False
    for line in lines:
        stripped = line.strip()
        header = _HEADER.match(line) if stripped.startswith("[") else None
        if header is not None:
            if not inserted:
                out.append(_version_lines())
                inserted = True
            first = _bare(header.group(2))
            name = RENAMED_SECTIONS.get(first, first)
            table = name
            if name != first:
                line = header.group(1) + name + header.group(3) + _eol(line)
            muted = _law_of_table(name, header.group(3)) in dropped
            if muted:
                out.append("# (layout 3: the table of a law that does not run)\n")
            out.append(("# " + line) if muted else line)
            continue
        if muted:
            out.append(("# " + line) if stripped else line)
            continue
        key = _KEY.match(line) if stripped and not stripped.startswith("#") else None
        if key is not None:
            first = _bare(key.group(2))
            rest = key.group(3)
            law = re.match(r"\s*\.\s*([A-Za-z0-9_-]+)", rest)
            if table == "controller" and first in moved:
                line = f"{key.group(1)}backstepping.{first}{rest}{_eol(line)}"
            elif table == "controller" and first in dropped and law is not None:
                line = "# " + line
            elif table is None and first == "controller" and law is not None \
                    and law.group(1) in moved and re.match(r"\s*\.\s*[A-Za-z0-9_-]+\s*=", rest):
                line = f"{key.group(1)}controller.backstepping{rest}{_eol(line)}"
            elif table is None and first == "controller" and law is not None \
                    and law.group(1) in dropped:
                line = "# " + line
            elif table is None and first == "schema_version":
                line = f"{key.group(1)}schema_version = {SCHEMA_VERSION}{_eol(line)}"
            elif table is None and first in RENAMED_SECTIONS:
                line = key.group(1) + RENAMED_SECTIONS[first] + key.group(3) + _eol(line)
            elif period is not None and _is_hold_steps(table, first, key.group(3)):
                prefix = "" if table == "disturbance" else "disturbance."
                line = (f"{key.group(1)}{prefix}random_period = {period!r}  # was "
                        f"{stripped}{_eol(line)}")
            if not inserted and table is None:
                out.append(_version_lines())
                inserted = True
        out.append(line)
    if not inserted:
        out.append(("\n" if out and not out[-1].endswith("\n") else "") + _version_lines())
    return "".join(out)


def _is_hold_steps(table: str | None, first: str, rest: str) -> bool:
    if table == "disturbance":
        return first == "hold_steps" and rest.lstrip().startswith("=")
    return table is None and first == "disturbance" and re.match(
        r"\s*\.\s*hold_steps\s*=", rest) is not None


def _eol(line: str) -> str:
    return line[len(line.rstrip("\r\n")):] or ""


def _version_lines() -> str:
    return f"# {SCHEMA_VERSION_DOC}\nschema_version = {SCHEMA_VERSION}\n"


__all__ = ["Upgrade", "upgrade_text"]
