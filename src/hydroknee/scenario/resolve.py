"""The one path from text to a resolved scenario: a base (a preset or a configuration),
a scenario file's values and dotted-key overrides on top, every problem collected."""

from __future__ import annotations

import copy
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from ..control.registry import LAW_TABLES
from ..params import RENAMED_SECTIONS, Config, warn_renamed
from ..preset_data import PRESET_OVERRIDES, PRESETS
from .keys import (canonical_key, choices, coerce, field_doc, field_range,
                   free_entry, free_value, key_annotation,
                   key_field, key_part, renamed_key, section_record, subrecord,
                   table_record, unknown_key, value_at)
from .problems import NO_VALUE, Problem, ScenarioError, did_you_mean
from .records import CONFIG_SECTIONS, SCHEMA_VERSION, SECTIONS, TOP_LEVEL, Scenario
from .law_tables import UNION_VERSION, file_version, legacy_controller, other_law_tables


def _field_of(loc: list[str]) -> tuple | None:
    """``(record, field)`` if ``loc`` names a key of a section (``controller.pid.kp``)."""
    if not loc or loc[0] not in SECTIONS:
        return None
    try:
        return key_field(".".join(loc))
    except KeyError:
        return None


def _problem_from_pydantic(err: dict) -> tuple[str, Problem]:
    loc = [str(p) for p in err["loc"]]
    key = ".".join(loc)
    value = err.get("input", NO_VALUE)
    etype = err["type"]
    found = _field_of(loc)
    if found is not None:
        record, name = found
        text, unit = field_doc(record, name)
        allowed = field_range(record, name)
    elif loc and loc[0] in SECTIONS and table_record(key) is not None:
        kind = "section" if len(loc) == 1 else "table"
        text, allowed = f"the [{key}] {kind}", f"a table [{key}]"
    elif len(loc) == 1 and loc[0] in TOP_LEVEL:
        text, allowed = TOP_LEVEL[loc[0]], ("one of " + ", ".join(PRESETS)
                                            if loc[0] == "preset" else "a string")
    else:
        text, allowed = "", ""
    if etype == "extra_forbidden":
        return key, unknown_key(key, value, loc[0] if len(loc) > 1 else None)
    if etype in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        reason = f"out of range ({text})" if text else "out of range"
    elif etype == "literal_error":
        options = choices(key) or ()
        reason = "not one of the choices" + (did_you_mean(value, options)
                                             if isinstance(value, str) else "")
    elif etype == "finite_number":
        reason = f"must be a finite number ({text})" if text else "must be a finite number"
    elif etype == "value_error":
        msg = str(err.get("ctx", {}).get("error", err["msg"]))
        reason = msg
        if loc[0] == "output":
            allowed = "a relative path inside the output directory (no '..', not absolute)"
    elif etype.endswith("_type") or etype.endswith("_parsing") or etype == "int_from_float":
        got = type(value).__name__ if value is not NO_VALUE else "nothing"
        if isinstance(value, dict):
            got = "a table"
        reason = f"wrong type: got {got} ({text})" if text else f"wrong type: got {got}"
    else:
        reason = err["msg"] + (f" ({text})" if text else "")
    return key, Problem(key, value, allowed, reason)


def _field_length(loc: tuple[str, ...]) -> int | None:
    """How many components of an error's ``loc`` name the key (``("simulation", "dt",
    "float")``: 2), or ``None`` if no prefix of it is a key."""
    for n in range(2, len(loc) + 1):
        if _field_of(list(loc[:n])) is not None:
            return n
    return None


def _one_error_per_field(errors: list[dict]) -> list[dict]:
    """pydantic reports a field of type ``number | Literal[...]`` once per member (the
    member's tag in ``loc``): keep one error per field, the number's for a number (its
    range), the choice's otherwise, with ``loc`` trimmed to the field."""
    out, seen = [], {}
    for err in errors:
        loc = tuple(str(p) for p in err["loc"])
        n = _field_length(loc) if loc and loc[0] in SECTIONS else None
        if n is not None and len(loc) > n:
            err = {**err, "loc": loc[:n]}
            numeric = isinstance(err.get("input"), (int, float)) and not isinstance(
                err.get("input"), bool)
            preferred = (err["type"] != "literal_error") == numeric
            if loc[:n] in seen:
                if preferred:
                    out[seen[loc[:n]]] = err
                continue
            seen[loc[:n]] = len(out)
        out.append(err)
    return out


def _merge_table(data: dict, table: Mapping, record, prefix: str, problems: list[Problem],
                 invalid: set[str]) -> None:
    """Put the keys of a scenario file's table ``[prefix]`` (a section or a sub-table
    such as ``[controller.pid]``) into ``data``, reporting unknown keys and sub-tables
    given as values by their full dotted names."""
    fields = record.model_fields
    for name, v in table.items():
        dotted = f"{prefix}.{key_part(str(name))}"
        if name not in fields:
            problems.append(unknown_key(dotted, v, prefix.partition(".")[0]))
            continue
        sub = subrecord(record, name)
        if sub is None:
            data[name] = v
        elif not isinstance(v, dict):
            problems.append(Problem(dotted, v, f"a table [{dotted}] of keys",
                                    f"[{dotted}] must be a table, not a value"))
            invalid.add(dotted)
        else:
            _merge_table(data[name], v, sub, dotted, problems, invalid)


#: A key that was replaced: scenario files and ``--set`` may still give it.
HOLD_STEPS = "disturbance.hold_steps"


def _pop_hold_steps(raw: dict, overrides: dict) -> tuple[bool, Any, bool]:
    """Take the replaced ``disturbance.hold_steps`` out of a file's ``[disturbance]`` and
    the overrides (an override wins): ``(given, value, random_period_given)``."""
    given, value = False, None
    table = raw.get("disturbance")
    period_given = False
    if isinstance(table, dict):
        period_given = "random_period" in table
        if "hold_steps" in table:
            table = dict(table)
            given, value = True, table.pop("hold_steps")
            raw["disturbance"] = table
    for dotted in list(overrides):
        key = str(dotted).strip()
        if key == HOLD_STEPS:
            given, value = True, overrides.pop(dotted)
        elif canonical_key(key) == "disturbance.random_period":
            period_given = True
    return given, value, period_given


def _convert_hold_steps(data: dict, value: Any, period_given: bool) -> Problem | None:
    """``disturbance.random_period = hold_steps * simulation.dt`` in ``data``, with a
    ``FutureWarning`` naming the new key; a problem when that cannot be done."""
    new = "disturbance.random_period"
    if isinstance(value, str):
        try:
            value = int(value.strip())
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        return Problem(HOLD_STEPS, value, "an integer >= 1 (or, better, "
                       f"{new} in seconds)", f"{HOLD_STEPS} was replaced by {new} [s]; an old "
                       "value is converted as hold_steps * simulation.dt")
    if period_given:
        return Problem(HOLD_STEPS, value, f"{new} alone",
                       f"{HOLD_STEPS} was replaced by {new} [s]: give only {new}")
    dt = data["simulation"].get("dt")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)):
        return Problem(HOLD_STEPS, value, f"{new} = <seconds>",
                       f"{HOLD_STEPS} was replaced by {new} [s]; with simulation.dt = {dt!r} "
                       "the held time hold_steps * dt is not known: write "
                       f"{new} instead")
    period = float(f"{value * float(dt):.15g}")  # 3 * 1e-5 is 3.0000000000000004e-05
    data["disturbance"]["random_period"] = period
    warnings.warn(f"{HOLD_STEPS} = {value} is deprecated: it is read as {new} = {period!r} s "
                  f"(hold_steps * simulation.dt); write {new} = {period!r} instead",
                  FutureWarning, stacklevel=3)
    return None


def _base_data(preset: str) -> dict:
    """The named preset's data as a scenario's (its overrides on the defaults)."""
    return Scenario(**dict(apply_overrides(Config(), PRESET_OVERRIDES[preset], any_law=True)),
                    preset=preset).to_data(every_law=True)


def _schema_version(raw: dict) -> Problem | None:
    """Take the file's ``schema_version`` out of ``raw``; a problem if it is not a
    version this package reads."""
    if "schema_version" not in raw:
        return None
    version = raw.pop("schema_version")
    allowed = f"an integer from 1 to {SCHEMA_VERSION}"
    if isinstance(version, bool) or not isinstance(version, int):
        return Problem("schema_version", version, allowed, "expected an integer")
    if version > SCHEMA_VERSION:
        return Problem("schema_version", version, allowed,
                       "written by a newer version of hydroknee (this one reads up to "
                       f"{SCHEMA_VERSION})")
    if version < 1:
        return Problem("schema_version", version, allowed, "no such layout")
    return None


def renamed_tables(raw: dict, problems: list[Problem], invalid: set[str],
                    origin: str) -> None:
    """Read the sections given by their former names (``[sim]``, ``[linkage]``) as the
    new ones, each with a ``FutureWarning``; a key given under both names is a problem."""
    for old, new in RENAMED_SECTIONS.items():
        if old not in raw:
            continue
        value = raw.pop(old)
        where = f" in {origin}" if origin != "scenario" else ""
        warn_renamed(f"[{old}]{where}", f"[{new}]", stacklevel=4,
                     hint=" (hydroknee scenario upgrade FILE rewrites a file)")
        if new not in raw:
            raw[new] = value
        elif isinstance(value, dict) and isinstance(raw[new], dict):
            twice = sorted(set(value) & set(raw[new]))
            for name in twice:
                problems.append(Problem(f"{new}.{name}", value[name], f"{new}.{name} once",
                                        f"given as both {old}.{name} and {new}.{name}"))
                invalid.add(f"{new}.{name}")
            raw[new] = {**value, **raw[new]}
        else:
            problems.append(Problem(new, value, f"one table [{new}]",
                                    f"given as both [{old}] and [{new}]"))
            invalid.add(new)


@dataclass
class Resolution:
    """Outcome of :func:`resolve`: the scenario and the field-level problems.

    When there are problems, :attr:`scenario` has every invalid key replaced by the base
    preset's value, so that cross-field checks can still run on the rest.
    """

    scenario: Scenario
    problems: list[Problem]
    invalid: set[str]


def _parent(data: dict, base: dict, parts: list[str]) -> dict:
    """The table of ``data`` that holds the key ``parts`` (its section, then any
    sub-table such as ``controller.pid``), each taken as a copy of ``base``'s where
    ``data`` has none of its own yet."""
    node, base_node = data, base
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = copy.deepcopy(base_node[part])
        node, base_node = node[part], base_node[part]
    return node


def resolve(raw: Mapping[str, Any] | None = None,
            overrides: Mapping[str, Any] | None = None, *,
            base: Scenario | Config | None = None, origin: str = "scenario",
            any_law: bool = False) -> Resolution:
    """Resolve a scenario from parsed TOML data and dotted-key overrides.

    This is the one place where values are applied on top of a base: scenario files,
    ``--set`` options, batch variations, sweep points and the Python API
    (:func:`apply_overrides`) all come through it, so every problem is reported the
    same way (key, value, allowed range, reason).

    Parameters
    ----------
    raw : mapping, optional
        Parsed TOML (sections as dicts, plus ``preset`` / ``description``).
    overrides : mapping, optional
        ``{"section.key": value}`` applied on top; string values are converted by the
        key's type (the former ``sim.`` and ``linkage.`` are read as ``simulation.`` and
        ``kinematics.``, with a ``FutureWarning``).
    base : Scenario or Config, optional
        What the file and the overrides apply to; default the preset that ``raw``
        names (``paper`` when it names none). A ``raw`` with a ``preset`` key and a
        ``base`` are exclusive.
    origin : str
        Name of the source used in messages about the file as a whole.
    any_law : bool
        Let ``raw`` and ``overrides`` set the tables of laws that do not run (a preset's
        parameters for each law, a sweep's base for each of its controllers); otherwise
        a table of another law than the one ``controller.kind`` names, in the file or
        by a key of ``overrides``, is a problem.

    Returns
    -------
    Resolution
    """
    raw = dict(raw or {})
    overrides = dict(overrides or {})
    problems: list[Problem] = []
    invalid: set[str] = set()
    legacy = bool(raw) and file_version(raw) < UNION_VERSION
    if legacy:
        legacy_controller(raw, origin)
    file_tables = [k for k in (raw.get("controller") or {}) if k in LAW_TABLES] \
        if isinstance(raw.get("controller"), dict) else []
    version_problem = _schema_version(raw)
    if version_problem is not None:
        problems.append(version_problem)
        invalid.add("schema_version")
    renamed_tables(raw, problems, invalid, origin)
    for dotted in list(overrides):
        new = renamed_key(str(dotted))
        if new is not None and canonical_key(new) is not None:
            warn_renamed(str(dotted).strip(), new, stacklevel=3)
            value = overrides.pop(dotted)
            overrides[new] = value
    hold_given, hold_value, period_given = _pop_hold_steps(raw, overrides)

    if base is not None:
        if "preset" in raw:
            raise ValueError("give a base or a raw scenario naming a preset, not both")
        if not isinstance(base, Scenario):
            base = Scenario(**dict(base))
        data, base = base.to_data(every_law=True), base.to_data(every_law=True)
    else:
        preset = raw.get("preset", "paper")
        if not isinstance(preset, str) or preset not in PRESETS:
            problems.append(Problem(
                "preset", preset, "one of " + ", ".join(PRESETS),
                "unknown preset" + (did_you_mean(preset, PRESETS)
                                    if isinstance(preset, str) else " (expected a string)")))
            invalid.add("preset")
            preset = "paper"
        data = _base_data(preset)
        base = _base_data(preset)

    for key, value in raw.items():
        if key == "preset":
            continue
        if key in TOP_LEVEL:
            data[key] = value
        elif key in SECTIONS:
            if not isinstance(value, dict):
                problems.append(Problem(key, value, f"a table [{key}] of keys",
                                        f"the [{key}] section must be a table, not a value"))
                invalid.add(key)
                continue
            _merge_table(data[key], value, section_record(key), key, problems, invalid)
        else:
            problems.append(unknown_key(key_part(str(key)), value))

    file_kind = data["controller"].get("kind") if isinstance(data.get("controller"), dict) \
        else None  # the file's law (or its preset's), before --set and --controller
    for dotted, value in overrides.items():
        free = free_entry(str(dotted))
        if free is not None:  # an entry of a free table: controller.python.params.kp
            table, entry = free
            parts = table.split(".")
            node = _parent(data, base, parts)
            node[parts[-1]] = {**(node.get(parts[-1]) or {}),
                               entry: free_value(value) if isinstance(value, str) else value}
            continue
        key = canonical_key(str(dotted))
        if key is None:
            sec = str(dotted).partition(".")[0]
            sec = RENAMED_SECTIONS.get(sec, sec)
            problems.append(unknown_key(str(dotted).strip() or '""', value,
                                     sec if sec in SECTIONS else None))
            continue
        if key == "preset":
            problems.append(Problem("preset", value, "--preset NAME or the file's preset key",
                                    "the base preset cannot be overridden with --set"))
            continue
        if isinstance(value, str):
            ann = key_annotation(key)
            try:
                value = coerce(value, ann)
            except ValueError as exc:
                allowed = field_range(*key_field(key)) if "." in key else "a string"
                problems.append(Problem(key, value, allowed, f"{exc} (from --set)"))
                invalid.add(key)
                continue
        parts = key.split(".")
        _parent(data, base, parts)[parts[-1]] = value

    for sec in SECTIONS:
        if not isinstance(data.get(sec), dict):
            data[sec] = copy.deepcopy(base[sec])
    kind = data["controller"].get("kind")
    if isinstance(kind, str) and kind in LAW_TABLES and not any_law:
        keys = [canonical_key(str(k)) or str(k) for k in overrides]
        file_kind = file_kind if file_kind in LAW_TABLES else kind
        found = other_law_tables(file_kind, kind, file_tables, keys, legacy, origin)
        problems += found
        invalid.update(p.key for p in found)
    if hold_given:
        problem = _convert_hold_steps(data, hold_value, period_given)
        if problem is not None:
            problems.append(problem)
            invalid.add(HOLD_STEPS)

    for _ in range(3):
        try:
            scenario = Scenario.model_validate(data, strict=True)
            break
        except ValidationError as exc:
            for err in _one_error_per_field(exc.errors()):
                key, problem = _problem_from_pydantic(err)
                problems.append(problem)
                invalid.add(key)
                loc = [str(p) for p in err["loc"]]
                if len(loc) >= 2 and loc[0] in SECTIONS:
                    # the base's value stands in (a whole sub-table if the error is one)
                    parent, base_parent = value_at(data, loc[:-1]), value_at(base, loc[:-1])
                    if loc[-1] in base_parent:
                        parent[loc[-1]] = copy.deepcopy(base_parent[loc[-1]])
                    else:
                        parent.pop(loc[-1], None)
                elif loc and loc[0] in SECTIONS:
                    data[loc[0]] = copy.deepcopy(base[loc[0]])
                elif loc and loc[0] in base:
                    data[loc[0]] = base[loc[0]]
    else:  # pragma: no cover - the base values always validate
        scenario = Scenario.model_validate(base)
    return Resolution(scenario=scenario, problems=_dedupe(problems), invalid=invalid)


def _dedupe(problems: list[Problem]) -> list[Problem]:
    seen, out = set(), []
    for p in problems:
        ident = (p.key, str(p))
        if ident not in seen:
            seen.add(ident)
            out.append(p)
    return out


def not_configuration_keys(overrides: Mapping[str, Any]) -> list[Problem]:
    """Problems for the keys of ``overrides`` that a :class:`~hydroknee.params.Config`
    does not hold (``[output]``, ``[validation]``, the top-level keys)."""
    problems = []
    for key in overrides:
        canon = canonical_key(str(key))
        if canon is not None and canon.partition(".")[0] not in CONFIG_SECTIONS:
            problems.append(Problem(
                str(key), overrides[key], "keys of [plant], [kinematics], [reference], "
                "[disturbance], [controller], [initial], [simulation]",
                "not a key of the simulated configuration"))
    return problems


def apply_overrides(config: Config, overrides: Mapping[str, Any], *,
                    any_law: bool = True) -> Config:
    """``config`` with dotted-key overrides applied and validated field by field.

    The Python API's face of :func:`resolve`: the same keys, conversions and messages
    as scenario files and ``--set``. Cross-field physics checks are
    :func:`hydroknee.validation.check`.

    Parameters
    ----------
    config : Config or Scenario
        Base configuration.
    overrides : mapping
        ``{"section.field": value}`` (the former ``sim.`` and ``linkage.`` are read as
        ``simulation.`` and ``kinematics.``, with a ``FutureWarning``); a
        :class:`~hydroknee.params.Config` refuses keys of ``[output]`` and
        ``[validation]``, which it does not hold.
    any_law : bool
        Also set the tables of laws that do not run (the default of the Python API: a
        configuration keeps each law's table, which changes nothing in its run until a
        switch to that law, :meth:`~hydroknee.params.Config.with_controller`); false
        refuses them, as a scenario file and ``--set`` do (:func:`resolve`).

    Returns
    -------
    Config or Scenario
        Of the type of ``config``.

    Raises
    ------
    ScenarioError
        With every unknown key and invalid value.
    """
    scenario = isinstance(config, Scenario)
    problems = [] if scenario else not_configuration_keys(overrides)
    res = resolve(None, overrides, base=config, any_law=any_law)
    problems += res.problems
    if problems:
        raise ScenarioError(problems)
    if scenario:
        return res.scenario
    return type(config)(**{sec: getattr(res.scenario, sec) for sec in CONFIG_SECTIONS})
