"""The dotted keys of a scenario: their documentation, allowed ranges, spellings,
did-you-mean hints and the conversion of ``--set`` text to their types."""

from __future__ import annotations

import difflib
import math
import re
from typing import Any, Literal, get_args, get_origin

import tomli_w
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel

from .problems import Problem
from .records import ALIASES, SECTIONS, TOP_LEVEL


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
    return f"{kind} {bounds}{u}" if bounds else f"{kind}{u}"


def section_record(section: str) -> type[BaseModel]:
    """Record class of a scenario section."""
    return SECTIONS[section][1]


def all_keys() -> list[str]:
    """Every dotted key of a scenario, in canonical order."""
    keys = list(TOP_LEVEL)
    for sec, (_, record) in SECTIONS.items():
        keys += [f"{sec}.{name}" for name in record.model_fields]
    return keys


def suggest_key(key: str) -> str:
    """A did-you-mean hint for an unknown dotted key."""
    sec, _, name = key.partition(".")
    sec = ALIASES.get(sec, sec)
    keys = all_keys()
    if not name and sec in SECTIONS:
        first = next(iter(section_record(sec).model_fields))
        return f"; [{sec}] is a section: name a key inside it, e.g. {sec}.{first}"
    if name and sec in SECTIONS:
        fields = list(section_record(sec).model_fields)
        same = [f for f in fields if f.lower() == name.lower()]
        if same:
            return f"; did you mean {sec}.{same[0]}?"
        close = difflib.get_close_matches(name, fields, n=3, cutoff=0.6)
        if close:
            return "; did you mean " + " or ".join(f"{sec}.{c}" for c in close) + "?"
    leaf = name or sec
    elsewhere = [k for k in keys if k.rpartition(".")[2] == leaf and k != key]
    if elsewhere:
        return "; did you mean " + " or ".join(elsewhere) + "?"
    if not name:
        close = difflib.get_close_matches(sec, list(SECTIONS) + list(TOP_LEVEL), n=3,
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
    if section is not None and section in SECTIONS:
        known = ", ".join(section_record(section).model_fields)
        allowed = f"a key of [{section}]: {known}"
    else:
        allowed = "a section (" + ", ".join(SECTIONS) + ") or " + ", ".join(TOP_LEVEL)
    return Problem(key, value, allowed, "unknown key" + suggest_key(key))


# ---- value conversion for --set ---------------------------------------------------------

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


def key_annotation(key: str):
    sec, _, name = key.partition(".")
    if not name:
        return str
    return section_record(sec).model_fields[name].annotation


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
    ann = key_annotation(key)
    return get_args(ann) if get_origin(ann) is Literal else None


def canonical_key(key: str) -> str | None:
    """The scenario's spelling of a dotted key (aliases ``sim.``, ``linkage.`` mapped),
    or ``None`` if there is no such key."""
    key = key.strip()
    if key in TOP_LEVEL:
        return key
    sec, _, name = key.partition(".")
    sec = ALIASES.get(sec, sec)
    if sec in SECTIONS and name in section_record(sec).model_fields:
        return f"{sec}.{name}"
    return None


def key_table() -> str:
    """The Markdown table of every key of a scenario: its default in the ``paper``
    preset, its allowed values and its meaning (``docs/scenarios.md`` shows it, and a
    test keeps the two equal)."""
    from .records import Scenario

    data = Scenario().to_data()
    rows = ["| key | default (`paper`) | allowed | meaning [unit] |", "|---|---|---|---|",
            f"| `preset` | `{data['preset']!r}` | a preset name | {TOP_LEVEL['preset']} |",
            f"| `description` | `{data['description']!r}` | a string | "
            f"{TOP_LEVEL['description']} |"]
    for sec, (_, record) in SECTIONS.items():
        for name, info in record.model_fields.items():
            default = tomli_w.dumps({"v": data[sec][name]}).partition(" = ")[2].strip()
            meaning = (info.description or "").replace("|", "\\|")
            rows.append(f"| `{sec}.{name}` | `{default}` | {field_range(record, name)} | "
                        f"{meaning} |")
    return "\n".join(rows) + "\n"
