"""The dotted keys of a scenario: their documentation, allowed ranges, spellings,
did-you-mean hints and the conversion of ``--set`` text to their types."""

from __future__ import annotations

import difflib
from collections.abc import Mapping
import math
import re
from typing import Any, Literal, get_args, get_origin

import tomli_w
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel

from ..control.law import BacksteppingParams
from ..params import RENAMED_SECTIONS
from .problems import Problem
from .records import SECTIONS, TOP_LEVEL


_UNIT = re.compile(r"\[([^\[\]]*)\]")


def field_doc(record: type[BaseModel], name: str) -> tuple[str, str]:
    """``(text, unit)`` of a field's description; unit ``""`` for none or ``[-]``."""
    desc = record.model_fields[name].description or ""
    units = _UNIT.findall(desc)
    unit = units[-1].strip() if units else ""
    text = _UNIT.sub("", desc).replace("  ", " ").strip().rstrip(",;")
    if unit == "-":
        unit = ""
    return text, unit


def field_range(record: type[BaseModel], name: str) -> str:
    """The allowed values of a field, with its unit (``> 0 kg``, ``1 <= n <= 64``)."""
    info = record.model_fields[name]
    ann = info.annotation
    _, unit = field_doc(record, name)
    u = f" {unit}" if unit and ann in (float, int) else ""
    if ann is bool:
        return "true or false"
    if ann is str:
        return "a string"
    if get_origin(ann) is dict:
        return "a table of names and values (on the command line a TOML inline table, {kp = 30.0})"
    if get_origin(ann) is Literal:
        return "one of " + ", ".join(repr(c) for c in get_args(ann))
    if _numeric_or_choice(ann):
        number, choice = _numeric_or_choice(ann)
        return _number_range(number, unit) + " or " + " or ".join(repr(c) for c in choice)
    bounds = _bounds(info.metadata)
    kind = "an integer" if ann is int else "a number"
    if bounds:
        return f"{kind} {bounds}{u}"
    return f"any finite number{(', in ' + unit) if unit else ''}" if ann is float \
        else f"any integer{(', in ' + unit) if unit else ''}"


def _bounds(constraints) -> str:
    """``> 0 and <= 1`` from annotated-types bounds (``Gt``, ``Ge``, ``Lt``, ``Le``);
    empty without any."""
    lo = hi = None
    for c in constraints:
        if isinstance(c, Gt):
            lo = f"> {c.gt:g}"
        elif isinstance(c, Ge):
            lo = f">= {c.ge:g}"
        elif isinstance(c, Lt):
            hi = f"< {c.lt:g}"
        elif isinstance(c, Le):
            hi = f"<= {c.le:g}"
    return " and ".join(b for b in (lo, hi) if b)


def _numeric_or_choice(ann):
    """``(annotated number type, choices)`` of a ``number | Literal[...]`` field, else
    ``None``."""
    args = get_args(ann)
    if len(args) != 2:
        return None
    number = next((a for a in args if get_origin(a) is not Literal), None)
    choice = next((a for a in args if get_origin(a) is Literal), None)
    if number is None or choice is None:
        return None
    return number, get_args(choice)


def _number_range(number, unit: str) -> str:
    """``a number > 0 s`` for an ``Annotated[float, Field(gt=0)]``."""
    base = get_args(number)[0] if get_args(number) else number
    constraints = [c for m in getattr(number, "__metadata__", ())
                   for c in getattr(m, "metadata", [m])]
    kind = "an integer" if base is int else "a number"
    u = f" {unit}" if unit else ""
    bounds = _bounds(constraints)
    if bounds:
        return f"{kind} {bounds}{u}"
    return f"{kind} in {unit}" if unit else kind


def section_record(section: str) -> type[BaseModel]:
    """Record class of a scenario section."""
    return SECTIONS[section]


def subrecord(record: type[BaseModel], name: str) -> type[BaseModel] | None:
    """The record of a field that is a sub-table (``ControllerParams.pid``), else
    ``None``."""
    ann = record.model_fields[name].annotation
    return ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None


def plain_fields(record: type[BaseModel]) -> list[str]:
    """The fields of a record that are values, not sub-tables."""
    return [n for n in record.model_fields if subrecord(record, n) is None]


def sub_tables(record: type[BaseModel]) -> list[str]:
    """The fields of a record that are sub-tables (``[controller.pid]``)."""
    return [n for n in record.model_fields if subrecord(record, n) is not None]


def leaf_keys(record: type[BaseModel], prefix: str) -> list[tuple[str, type[BaseModel], str]]:
    """``(dotted key, record, field)`` of every value under ``prefix``, the table's
    plain keys before its sub-tables (the order TOML writes them)."""
    out = [(f"{prefix}.{n}", record, n) for n in plain_fields(record)]
    for n in sub_tables(record):
        out += leaf_keys(subrecord(record, n), f"{prefix}.{n}")
    return out


def _lookup(parts: list[str]) -> tuple[type[BaseModel], str | None] | None:
    """What the components of a dotted key name: ``(record, field)`` for a key,
    ``(record, None)`` for a section or sub-table, ``None`` for nothing (the section
    may be spelt by its former name, :data:`~hydroknee.params.RENAMED_SECTIONS`)."""
    if not parts:
        return None
    sec = RENAMED_SECTIONS.get(parts[0], parts[0])
    if sec not in SECTIONS:
        return None
    record = section_record(sec)
    for i, part in enumerate(parts[1:], start=2):
        if part not in record.model_fields:
            return None
        sub = subrecord(record, part)
        if sub is None:
            return (record, part) if i == len(parts) else None
        record = sub
    return record, None


def key_field(key: str) -> tuple[type[BaseModel], str]:
    """``(record, field)`` of a dotted key (``controller.pid.kp``: ``(PidParams,
    "kp")``); ``KeyError`` for anything else."""
    found = _lookup(key.split("."))
    if found is None or found[1] is None:
        raise KeyError(key)
    return found  # type: ignore[return-value]


def table_record(table: str) -> type[BaseModel] | None:
    """The record of a section or sub-table (``controller.pid``), else ``None``."""
    found = _lookup(table.split("."))
    return found[0] if found is not None and found[1] is None else None


def table_of(key: str) -> str | None:
    """The innermost section or sub-table that holds, or would hold, ``key``
    (``controller.pid.kpp``: ``controller.pid``), canonically spelt; ``None`` if its
    section does not exist."""
    parts = key.split(".")
    for n in range(len(parts), 0, -1):
        if table_record(".".join(parts[:n])) is not None:
            return ".".join([RENAMED_SECTIONS.get(parts[0], parts[0]), *parts[1:n]])
    return None


def value_at(data: Any, parts) -> Any:
    """The value at the path ``parts`` (section, sub-tables, key) of nested dicts."""
    for part in parts:
        data = data[part]
    return data


def dotted_items(table: Mapping, prefix: str) -> list[tuple[str, Any]]:
    """``(dotted key, value)`` of every value in the table ``[prefix]`` of a scenario
    file's data, its sub-tables descended (``[controller.pid] kp`` is
    ``controller.pid.kp``)."""
    out = []
    for name, value in table.items():
        key = f"{prefix}.{name}"
        out += dotted_items(value, key) if isinstance(value, Mapping) else [(key, value)]
    return out


def key_value(scenario, key: str) -> Any:
    """The value of a canonical dotted key (or a section) in a
    :class:`~hydroknee.params.Config` or a :class:`~hydroknee.scenario.Scenario`."""
    value = scenario
    for part in key.split("."):
        value = getattr(value, part)
    return value


def all_keys() -> list[str]:
    """Every dotted key of a scenario, in canonical order."""
    keys = list(TOP_LEVEL)
    for sec, record in SECTIONS.items():
        keys += [k for k, _, _ in leaf_keys(record, sec)]
    return keys


#: The backstepping law's keys that layouts 1 and 2 gave in ``[controller]`` itself, to
#: their place in its table (``controller.k1`` -> ``controller.backstepping.k1``).
MOVED_KEYS: dict[str, str] = {f"controller.{name}": f"controller.backstepping.{name}"
                              for name in BacksteppingParams.model_fields}


def _flat(key: str) -> str:
    """The one-level spelling of a nested key: ``controller.pid.kp`` ->
    ``controller.pid_kp`` (how the baselines' keys were once spelt)."""
    sec, _, rest = key.partition(".")
    return f"{sec}.{rest.replace('.', '_')}"


def _first_key(table: str) -> str:
    return next(k for k, _, _ in leaf_keys(table_record(table), table))


def suggest_key(key: str) -> str:
    """A did-you-mean hint for an unknown dotted key."""
    parts = key.split(".")
    parts[0] = RENAMED_SECTIONS.get(parts[0], parts[0])
    canon = ".".join(parts)
    if canon in MOVED_KEYS:
        return (f"; the backstepping law's keys are in its table (scenario layout 3): "
                f"did you mean {MOVED_KEYS[canon]}?")
    keys = all_keys()
    if table_record(canon) is not None:
        kind = "a section" if len(parts) == 1 else "a table"
        return f"; [{canon}] is {kind}: name a key inside it, e.g. {_first_key(canon)}"
    nested = {_flat(k).lower(): k for k in keys if k.count(".") > 1}
    if canon.lower() in nested:
        return f"; did you mean {nested[canon.lower()]}?"
    table = table_of(canon) if len(parts) > 1 else None
    if table is not None:
        inner = [k[len(table) + 1:] for k in keys if k.startswith(table + ".")]
        rest = canon[len(table) + 1:]
        same = [f for f in inner if f.lower() == rest.lower()]
        if same:
            return f"; did you mean {table}.{same[0]}?"
        close = difflib.get_close_matches(rest, inner, n=3, cutoff=0.6)
        if close:
            return "; did you mean " + " or ".join(f"{table}.{c}" for c in close) + "?"
    leaf = parts[-1]
    elsewhere = [k for k in keys if k.rpartition(".")[2] == leaf and k != key]
    if elsewhere:
        return "; did you mean " + " or ".join(elsewhere) + "?"
    if len(parts) == 1:
        close = difflib.get_close_matches(parts[0], list(SECTIONS) + list(TOP_LEVEL), n=3,
                                          cutoff=0.6)
        if close:
            return "; did you mean " + " or ".join(close) + "?"
    close = difflib.get_close_matches(key, keys, n=3, cutoff=0.6)
    if close:
        return "; did you mean " + " or ".join(close) + "?"
    leaves = {k.rpartition(".")[2]: k for k in keys}
    close = difflib.get_close_matches(leaf, list(leaves), n=3, cutoff=0.6)
    if close:
        return "; did you mean " + " or ".join(leaves[c] for c in close) + "?"
    return ""


_BARE = re.compile(r"[A-Za-z0-9_-]+")


def key_part(name: str) -> str:
    """A key component as TOML writes it: bare if possible, else quoted."""
    return name if _BARE.fullmatch(name) else tomli_w.dumps({name: 0}).partition(" = ")[0]


def unknown_key(key: str, value: Any, section: str | None = None) -> Problem:
    """The problem of an unknown dotted key; ``section``: the section it is in (the
    listing of known keys is then of its innermost existing table)."""
    table = (table_of(key) or section) if section is not None else None
    if table is not None and table_record(table) is not None:
        record = table_record(table)
        allowed = f"a key of [{table}]: " + ", ".join(plain_fields(record))
        subs = sub_tables(record)
        if subs:
            allowed += "; tables " + ", ".join(f"[{table}.{n}]" for n in subs)
    else:
        allowed = "a section (" + ", ".join(SECTIONS) + ") or " + ", ".join(TOP_LEVEL)
    return Problem(key, value, allowed, "unknown key" + suggest_key(key))


# ---- value conversion for --set ---------------------------------------------------------

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


def key_annotation(key: str):
    """The type of a canonical dotted key (``str`` for the top-level keys; ``object``
    for an entry of a free table, :func:`free_entry`)."""
    if "." not in key:
        return str
    if free_entry(key) is not None:  # (a free entry is never a key of its own)
        return object
    record, name = key_field(key)
    return record.model_fields[name].annotation


def coerce(text: str, annotation) -> Any:
    """Convert a ``--set`` string to the type of its key; ``ValueError`` if impossible."""
    s = text.strip()
    if annotation is bool:
        if s.lower() in _TRUE:
            return True
        if s.lower() in _FALSE:
            return False
        raise ValueError("expected true or false")
    if annotation is int:
        try:
            return int(s)
        except ValueError:
            pass
        try:
            f = float(s)
        except ValueError:
            raise ValueError("expected an integer") from None
        if math.isfinite(f) and f.is_integer():
            return int(f)
        raise ValueError("expected an integer")
    if annotation is float:
        try:
            return float(s)
        except ValueError:
            raise ValueError("expected a number") from None
    if get_origin(annotation) is dict:
        import tomllib

        try:
            value = tomllib.loads(f"value = {s}")["value"]
        except tomllib.TOMLDecodeError:
            value = None
        if not isinstance(value, dict):
            raise ValueError("expected a TOML inline table, e.g. {kp = 30.0, name = \"a\"}")
        return value
    either = _numeric_or_choice(annotation)
    if either:
        number, choice = either
        if s in choice:
            return s
        base = get_args(number)[0] if get_args(number) else number
        try:
            return coerce(s, base)
        except ValueError:
            raise ValueError("expected a number or " + " or ".join(repr(c) for c in choice)
                             ) from None
    return text


def choices(key: str) -> tuple | None:
    """The allowed values of a key with a fixed set of choices, else ``None``."""
    try:
        ann = key_annotation(key)
    except KeyError:
        return None
    return get_args(ann) if get_origin(ann) is Literal else None


def canonical_key(key: str) -> str | None:
    """The scenario's spelling of a dotted key (``controller.pid.kp``; the sections'
    former names ``sim.`` and ``linkage.`` mapped to ``simulation.`` and
    ``kinematics.``, silently: :func:`renamed_key` tells them), or ``None`` if there is
    no such key (a section or a sub-table such as ``controller.pid`` is not a key)."""
    key = key.strip()
    if key in TOP_LEVEL:
        return key
    parts = key.split(".")
    found = _lookup(parts)
    if found is None or found[1] is None:
        return None
    return ".".join([RENAMED_SECTIONS.get(parts[0], parts[0]), *parts[1:]])


def free_entry(key: str) -> tuple[str, str] | None:
    """``(table key, entry)`` of a dotted key into a free table (a field whose value is
    a table of any keys, such as ``controller.python.params``): ``--set
    controller.python.params.kp=2000`` sets the entry ``kp`` of that table; ``None`` for
    any other key."""
    table, dot, entry = key.strip().rpartition(".")
    if not dot or not entry.isidentifier():
        return None
    found = canonical_key(table)
    if found is None or get_origin(key_annotation(found)) is not dict:
        return None
    return found, entry


def free_value(text: str) -> Any:
    """A ``--set`` string for an entry of a free table: its TOML value where it is one
    (``2000``, ``true``, ``"a"``, ``[1, 2]``), else the text itself."""
    import tomllib

    try:
        return tomllib.loads(f"value = {text.strip()}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def renamed_key(key: str) -> str | None:
    """The new spelling of a dotted key, section or table given by a section's former
    name (``sim.dt``: ``simulation.dt``; ``linkage``: ``kinematics``), else ``None``."""
    sec, dot, rest = key.strip().partition(".")
    new = RENAMED_SECTIONS.get(sec)
    return None if new is None else new + dot + rest


def key_table() -> str:
    """The Markdown table of every key of a scenario: its default in the ``paper``
    preset, its allowed values and its meaning (``docs/scenarios.md`` shows it, and a
    test keeps the two equal)."""
    from .records import SCHEMA_VERSION, SCHEMA_VERSION_DOC, Scenario

    data = Scenario().to_data(every_law=True)
    rows = ["| key | default (`paper`) | allowed | meaning [unit] |", "|---|---|---|---|",
            f"| `schema_version` | `{SCHEMA_VERSION}` | an integer from 1 to "
            f"{SCHEMA_VERSION} | {SCHEMA_VERSION_DOC} |",
            f"| `preset` | `{data['preset']!r}` | a preset name | {TOP_LEVEL['preset']} |",
            f"| `description` | `{data['description']!r}` | a string | "
            f"{TOP_LEVEL['description']} |"]
    for sec, record in SECTIONS.items():
        for key, rec, name in leaf_keys(record, sec):
            default = tomli_w.dumps({"v": value_at(data, key.split("."))}).partition(" = ")[2].strip()
            meaning = (rec.model_fields[name].description or "").replace("|", "\\|")
            rows.append(f"| `{key}` | `{default}` | {field_range(rec, name)} | "
                        f"{meaning} |")
    return "\n".join(rows) + "\n"
