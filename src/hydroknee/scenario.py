"""Scenario files: one TOML file that fully describes a run.

A scenario has the sections ``[plant]``, ``[kinematics]``, ``[reference]``,
``[disturbance]``, ``[controller]``, ``[initial]``, ``[simulation]``, ``[output]`` and
``[validation]`` and the top-level keys ``preset`` (the named configuration that
supplies every key the file leaves out) and ``description``. The first seven sections
are the records of :class:`hydroknee.params.Config` (``kinematics`` is
``Config.linkage``, ``simulation`` is ``Config.sim``); every key's unit is in its
description, which :func:`to_toml` writes as a comment above the key.

Resolution order: the base preset, then the file, then ``--set KEY=VALUE`` overrides.
Values are validated strictly (a string where a number is expected is an error; a
``--set`` value is converted by the type of its key first). Every problem is collected,
so that one message reports all of them.

The hash of a scenario (:meth:`Scenario.sha256`) is the SHA-256 of its canonical form
(:meth:`Scenario.canonical_toml`): every key explicit, in a fixed order, no comments,
floats in their shortest round-trip representation. Two scenarios with the same hash
describe the same run.

``docs/scenarios.md`` documents the format; ``scenarios/paper.toml`` is a complete
example.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import os
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

import tomli_w
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator

from . import presets as preset_module
from .params import (CONTROLLERS, SCENARIO_SECTION_NAMES, Config, ControllerParams,
                     DisturbanceParams, InitialState, LinkageParams, PlantParams,
                     ReferenceParams, SimParams)

#: Files every result directory carries besides the results themselves.
SCENARIO_FILE = "scenario.toml"
PROVENANCE_FILE = "provenance.json"
RESERVED_NAMES = (SCENARIO_FILE, PROVENANCE_FILE)


# ---- problems ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario.

    Attributes
    ----------
    key : str
        Dotted key the problem is about (``plant.mass``), or a file name / option.
    value : object
        The value given (``None`` when there is none, e.g. an unreadable file).
    allowed : str
        What is allowed, with units (``> 0 kg``).
    reason : str
        Why the value is wrong.
    severity : str
        ``"error"`` or ``"warning"`` (a warning becomes an error with ``--strict`` or
        ``validation.strict = true``).
    depends : tuple of str
        Every key the check read (used to drop a cross-field check that read a key
        already reported as invalid).
    """

    key: str
    value: Any
    allowed: str
    reason: str
    severity: str = "error"
    depends: tuple[str, ...] = field(default=(), compare=False)

    def __str__(self) -> str:
        value = "" if self.value is _NO_VALUE else f" = {_show(self.value)}"
        allowed = f"; allowed: {self.allowed}" if self.allowed else ""
        return f"{self.key}{value}: {self.reason}{allowed}"

    def as_error(self, why: str) -> Problem:
        """This problem with severity ``error`` (a warning made an error by ``why``)."""
        return Problem(self.key, self.value, self.allowed, f"{self.reason} ({why})", "error",
                       self.depends)


class _NoValue:
    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return "<no value>"


_NO_VALUE = _NoValue()


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return "{...}"
    if isinstance(value, str):
        return repr(value)
    return repr(value)


class ScenarioError(ValueError):
    """A scenario that cannot be run; :attr:`problems` lists every reason."""

    def __init__(self, problems: list[Problem], warnings: list[Problem] | None = None):
        self.problems = list(problems)
        self.warnings = list(warnings or [])
        super().__init__(self.message())

    def message(self) -> str:
        """All problems, one per line."""
        n = len(self.problems)
        head = "invalid scenario" if n == 1 else f"invalid scenario ({n} problems)"
        return head + ":\n  " + "\n  ".join(str(p) for p in self.problems)


# ---- records of the scenario that are not part of Config ------------------------------

class _Section(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True,
                              allow_inf_nan=False)


def _safe_relative(value: str, *, allow_empty: bool) -> str:
    """``value`` if it is a relative path that stays inside its base directory."""
    if value == "":
        if allow_empty:
            return value
        raise ValueError("must not be empty")
    if "\x00" in value:
        raise ValueError("must not contain a NUL character")
    posix, windows = PurePosixPath(value), PureWindowsPath(value)
    if posix.is_absolute() or windows.is_absolute() or windows.drive or windows.root:
        raise ValueError("must be a relative path (it is absolute)")
    if ".." in posix.parts or ".." in windows.parts:
        raise ValueError("must not contain '..' (it would leave the output directory)")
    if value.startswith("~"):
        raise ValueError("must not start with '~'")
    return value


class OutputParams(_Section):
    """Where a run's files go, relative to the output directory chosen with --out."""

    directory: str = Field(
        "", description="subdirectory of --out that receives the results; empty: --out "
        "itself [relative path]")
    timeseries: str = Field(
        "timeseries.csv", description="time-series CSV of `simulate`, inside the result "
        "directory [relative path]")
    metrics: str = Field(
        "metrics.json", description="metrics JSON of `simulate`, inside the result "
        "directory [relative path]")

    @field_validator("directory")
    @classmethod
    def _directory(cls, value: str) -> str:
        return _safe_relative(value, allow_empty=True)

    @field_validator("timeseries", "metrics")
    @classmethod
    def _file(cls, value: str, info: ValidationInfo) -> str:
        _safe_relative(value, allow_empty=False)
        name = PurePosixPath(value)
        if str(name) in RESERVED_NAMES:
            raise ValueError(f"{value!r} is reserved for the run's provenance")
        if info.field_name == "metrics" and str(name) == str(
                PurePosixPath(info.data.get("timeseries", ""))):
            raise ValueError("must differ from output.timeseries")
        return value


class ValidationParams(_Section):
    """How strictly the scenario is checked before a run."""

    strict: bool = Field(
        False, description="treat warnings (the paper's stability conditions) as errors")


#: Scenario section -> (attribute of Config or None, record class).
SECTIONS: dict[str, tuple[str | None, type[BaseModel]]] = {
    "plant": ("plant", PlantParams),
    "kinematics": ("linkage", LinkageParams),
    "reference": ("reference", ReferenceParams),
    "disturbance": ("disturbance", DisturbanceParams),
    "controller": ("controller", ControllerParams),
    "initial": ("initial", InitialState),
    "simulation": ("sim", SimParams),
    "output": (None, OutputParams),
    "validation": (None, ValidationParams),
}

#: Config's section names, accepted as aliases in ``--set`` keys.
ALIASES = SCENARIO_SECTION_NAMES

#: Top-level keys and their descriptions.
TOP_LEVEL = {
    "preset": "named configuration that supplies every key this file leaves out "
              f"({', '.join(preset_module.PRESETS)})",
    "description": "free text describing the scenario",
}


class Scenario(_Section):
    """A complete, resolved scenario: a :class:`~hydroknee.params.Config` plus the
    output and validation settings and the name of the base preset."""

    preset: str = Field("paper", description=TOP_LEVEL["preset"])
    description: str = Field("", description=TOP_LEVEL["description"])
    plant: PlantParams = PlantParams()
    kinematics: LinkageParams = LinkageParams()
    reference: ReferenceParams = ReferenceParams()
    disturbance: DisturbanceParams = DisturbanceParams()
    controller: ControllerParams = ControllerParams()
    initial: InitialState = InitialState()
    simulation: SimParams = SimParams()
    output: OutputParams = OutputParams()
    validation: ValidationParams = ValidationParams()

    @field_validator("preset")
    @classmethod
    def _preset(cls, value: str) -> str:
        if value not in preset_module.PRESETS:
            raise ValueError(f"unknown preset{_did_you_mean(value, preset_module.PRESETS)}")
        return value

    # ---- conversions --------------------------------------------------------------------
    def config(self) -> Config:
        """The :class:`~hydroknee.params.Config` this scenario describes."""
        return Config(**{attr: getattr(self, sec) for sec, (attr, _) in SECTIONS.items()
                         if attr is not None})

    @classmethod
    def from_config(cls, config: Config, *, preset: str = "paper", description: str = "",
                    output: OutputParams | None = None,
                    validation: ValidationParams | None = None) -> Scenario:
        """A scenario running ``config`` (labelled with ``preset``)."""
        parts = {sec: getattr(config, attr) for sec, (attr, _) in SECTIONS.items()
                 if attr is not None}
        return cls(preset=preset, description=description, output=output or OutputParams(),
                   validation=validation or ValidationParams(), **parts)

    def with_controller(self, name: str) -> Scenario:
        """This scenario with the switches of the named study controller set."""
        if name not in CONTROLLERS:
            raise ValueError(f"unknown controller {name!r}; expected one of "
                             f"{', '.join(CONTROLLERS)}")
        return self.model_copy(update={
            "controller": self.controller.model_copy(update=CONTROLLERS[name])})

    @property
    def controller_name(self) -> str:
        """The study controller whose switches this scenario has, or ``custom``."""
        return controller_name(self.controller)

    # ---- serialisation ------------------------------------------------------------------
    def to_data(self) -> dict:
        """Plain nested dict, in the canonical key order."""
        return self.model_dump(mode="python")

    def canonical_toml(self) -> str:
        """The canonical form: every key, fixed order, no comments (what is hashed)."""
        return tomli_w.dumps(self.to_data())

    def sha256(self) -> str:
        """SHA-256 of :meth:`canonical_toml` (hex)."""
        return hashlib.sha256(self.canonical_toml().encode("utf-8")).hexdigest()

    def to_toml(self, *, comments: bool = True, header: tuple[str, ...] | list[str] = ()) -> str:
        """The scenario as TOML; with ``comments`` every key is preceded by its
        description (unit in brackets) and its allowed range."""
        return to_toml(self, comments=comments, header=header)


def controller_name(controller: ControllerParams) -> str:
    """Name of the study controller with the switches of ``controller``, or ``custom``."""
    for name, switches in CONTROLLERS.items():
        if all(getattr(controller, k) == v for k, v in switches.items()):
            return name
    return "custom"


# ---- field documentation ----------------------------------------------------------------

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
    lo = hi = None
    for m in info.metadata:
        if isinstance(m, Gt):
            lo = f"> {m.gt:g}"
        elif isinstance(m, Ge):
            lo = f">= {m.ge:g}"
        elif isinstance(m, Lt):
            hi = f"< {m.lt:g}"
        elif isinstance(m, Le):
            hi = f"<= {m.le:g}"
    kind = "an integer" if ann is int else "a number"
    if lo and hi:
        return f"{kind} {lo} and {hi}{u}"
    if lo or hi:
        return f"{kind} {lo or hi}{u}"
    return f"any finite number{(', in ' + unit) if unit else ''}" if ann is float \
        else f"any integer{(', in ' + unit) if unit else ''}"


def section_record(section: str) -> type[BaseModel]:
    """Record class of a scenario section."""
    return SECTIONS[section][1]


def all_keys() -> list[str]:
    """Every dotted key of a scenario, in canonical order."""
    keys = list(TOP_LEVEL)
    for sec, (_, record) in SECTIONS.items():
        keys += [f"{sec}.{name}" for name in record.model_fields]
    return keys


def _did_you_mean(word: str, candidates) -> str:
    close = difflib.get_close_matches(str(word), list(candidates), n=3, cutoff=0.6)
    if not close:
        return ""
    return "; did you mean " + " or ".join(repr(c) for c in close) + "?"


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


def _part(name: str) -> str:
    """A key component as TOML writes it: bare if possible, else quoted."""
    return name if _BARE.fullmatch(name) else tomli_w.dumps({name: 0}).partition(" = ")[0]


def _unknown(key: str, value: Any, section: str | None = None) -> Problem:
    if section is not None and section in SECTIONS:
        known = ", ".join(section_record(section).model_fields)
        allowed = f"a key of [{section}]: {known}"
    else:
        allowed = "a section (" + ", ".join(SECTIONS) + ") or " + ", ".join(TOP_LEVEL)
    return Problem(key, value, allowed, "unknown key" + suggest_key(key))


# ---- value conversion for --set ---------------------------------------------------------

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


def _annotation(key: str):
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
    return text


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


# ---- resolution ---------------------------------------------------------------------------

def _problem_from_pydantic(err: dict) -> tuple[str, Problem]:
    loc = [str(p) for p in err["loc"]]
    key = ".".join(loc)
    value = err.get("input", _NO_VALUE)
    etype = err["type"]
    if len(loc) == 2 and loc[0] in SECTIONS and loc[1] in section_record(loc[0]).model_fields:
        record = section_record(loc[0])
        text, unit = field_doc(record, loc[1])
        allowed = field_range(record, loc[1])
    elif len(loc) == 1 and loc[0] in SECTIONS:
        text, allowed = f"the [{loc[0]}] section", f"a table [{loc[0]}]"
    elif len(loc) == 1 and loc[0] in TOP_LEVEL:
        text, allowed = TOP_LEVEL[loc[0]], ("one of " + ", ".join(preset_module.PRESETS)
                                            if loc[0] == "preset" else "a string")
    else:
        text, allowed = "", ""
    if etype == "extra_forbidden":
        return key, _unknown(key, value, loc[0] if len(loc) > 1 else None)
    if etype in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        reason = f"out of range ({text})" if text else "out of range"
    elif etype == "finite_number":
        reason = f"must be a finite number ({text})" if text else "must be a finite number"
    elif etype == "value_error":
        msg = str(err.get("ctx", {}).get("error", err["msg"]))
        reason = msg
        if loc[0] == "output":
            allowed = "a relative path inside the output directory (no '..', not absolute)"
    elif etype.endswith("_type") or etype.endswith("_parsing") or etype == "int_from_float":
        got = type(value).__name__ if value is not _NO_VALUE else "nothing"
        if isinstance(value, dict):
            got = "a table"
        reason = f"wrong type: got {got} ({text})" if text else f"wrong type: got {got}"
    else:
        reason = err["msg"] + (f" ({text})" if text else "")
    return key, Problem(key, value, allowed, reason)


def _base_data(preset: str) -> dict:
    return Scenario.from_config(preset_module.get(preset), preset=preset).to_data()


@dataclass
class Resolution:
    """Outcome of :func:`resolve`: the scenario and the field-level problems.

    When there are problems, :attr:`scenario` has every invalid key replaced by the base
    preset's value, so that cross-field checks can still run on the rest.
    """

    scenario: Scenario
    problems: list[Problem]
    invalid: set[str]


def resolve(raw: Mapping[str, Any] | None = None,
            overrides: Mapping[str, Any] | None = None, *, origin: str = "scenario") -> Resolution:
    """Resolve a scenario from parsed TOML data and dotted-key overrides.

    Parameters
    ----------
    raw : mapping, optional
        Parsed TOML (sections as dicts, plus ``preset`` / ``description``).
    overrides : mapping, optional
        ``{"section.key": value}`` applied on top; string values are converted by the
        key's type (``sim.`` and ``linkage.`` are accepted for ``simulation.`` and
        ``kinematics.``).
    origin : str
        Name of the source used in messages about the file as a whole.

    Returns
    -------
    Resolution
    """
    raw = dict(raw or {})
    overrides = dict(overrides or {})
    problems: list[Problem] = []
    invalid: set[str] = set()

    preset = raw.get("preset", "paper")
    if not isinstance(preset, str) or preset not in preset_module.PRESETS:
        problems.append(Problem(
            "preset", preset, "one of " + ", ".join(preset_module.PRESETS),
            "unknown preset" + (_did_you_mean(preset, preset_module.PRESETS)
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
            fields = section_record(key).model_fields
            for name, v in value.items():
                if name not in fields:
                    problems.append(_unknown(f"{key}.{_part(str(name))}", v, key))
                    continue
                data[key][name] = v
        else:
            problems.append(_unknown(_part(str(key)), value))

    for dotted, value in overrides.items():
        key = canonical_key(str(dotted))
        if key is None:
            sec = str(dotted).partition(".")[0]
            sec = ALIASES.get(sec, sec)
            problems.append(_unknown(str(dotted).strip() or '""', value,
                                     sec if sec in SECTIONS else None))
            continue
        if key == "preset":
            problems.append(Problem("preset", value, "--preset NAME or the file's preset key",
                                    "the base preset cannot be overridden with --set"))
            continue
        if isinstance(value, str):
            ann = _annotation(key)
            try:
                value = coerce(value, ann)
            except ValueError as exc:
                sec, _, name = key.partition(".")
                allowed = field_range(section_record(sec), name) if name else "a string"
                problems.append(Problem(key, value, allowed, f"{exc} (from --set)"))
                invalid.add(key)
                continue
        sec, _, name = key.partition(".")
        if name:
            if not isinstance(data.get(sec), dict):
                data[sec] = dict(base[sec])
            data[sec][name] = value
        else:
            data[key] = value

    for sec in SECTIONS:
        if not isinstance(data.get(sec), dict):
            data[sec] = dict(base[sec])

    for _ in range(3):
        try:
            scenario = Scenario.model_validate(data, strict=True)
            break
        except ValidationError as exc:
            for err in exc.errors():
                key, problem = _problem_from_pydantic(err)
                problems.append(problem)
                invalid.add(key)
                loc = [str(p) for p in err["loc"]]
                if len(loc) >= 2 and loc[0] in SECTIONS:
                    data[loc[0]][loc[1]] = base[loc[0]].get(loc[1])
                    if loc[1] not in base[loc[0]]:
                        data[loc[0]].pop(loc[1], None)
                elif loc and loc[0] in SECTIONS:
                    data[loc[0]] = dict(base[loc[0]])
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


def read_toml(path: str | os.PathLike) -> dict:
    """Parse a TOML file; unreadable or malformed files raise :class:`ScenarioError`."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ScenarioError([Problem(str(path), _NO_VALUE, "an existing TOML file",
                                     "scenario file not found")]) from None
    except IsADirectoryError:
        raise ScenarioError([Problem(str(path), _NO_VALUE, "a TOML file",
                                     "is a directory, not a scenario file")]) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError([Problem(str(path), _NO_VALUE, "UTF-8 text",
                                     f"not UTF-8 text ({exc.reason} at byte {exc.start})")]
                            ) from None
    except OSError as exc:
        raise ScenarioError([Problem(str(path), _NO_VALUE, "a readable file",
                                     f"cannot be read ({exc.strerror})")]) from None
    return parse_toml(text, origin=str(path))


def parse_toml(text: str, origin: str = "scenario") -> dict:
    """Parse TOML text; a syntax error raises :class:`ScenarioError` with line/column."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([Problem(origin, _NO_VALUE, "valid TOML (https://toml.io)",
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
    raw = _raw(path, text, preset)
    res = resolve(raw, overrides, origin=str(path) if path is not None else "scenario")
    if res.problems:
        raise ScenarioError(res.problems)
    return res.scenario


def _raw(path, text, preset) -> dict:
    if path is not None and text is not None:
        raise ValueError("give a path or a text, not both")
    if path is not None:
        raw = read_toml(path)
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
    """The scenario as TOML, optionally with every key documented in a comment."""
    if not comments:
        return scenario.canonical_toml()
    data = scenario.to_data()
    lines = [f"# {h}" if h else "#" for h in header]
    if lines:
        lines.append("")
    for key in TOP_LEVEL:
        lines.append(f"# {TOP_LEVEL[key]}")
        lines.append(_toml_line(key, data[key]))
    for sec, (attr, record) in SECTIONS.items():
        lines.append("")
        doc = _first_line(record.__doc__)
        if attr and attr != sec:
            doc = f"{doc} (Config.{attr})"
        lines.append(f"[{sec}]")
        if doc:
            lines[-1] += f"  # {doc}"
        for name in record.model_fields:
            text, unit = field_doc(record, name)
            rng = field_range(record, name)
            unit_part = f" [{unit}]" if unit else ""
            lines.append(f"# {text}{unit_part}; {rng}")
            lines.append(_toml_line(name, data[sec][name]))
    return "\n".join(lines) + "\n"


__all__ = ["Scenario", "OutputParams", "ValidationParams", "Problem", "ScenarioError",
           "SECTIONS", "ALIASES", "TOP_LEVEL", "load", "resolve", "from_preset", "to_toml",
           "read_toml", "parse_toml", "controller_name", "all_keys", "canonical_key",
           "suggest_key", "field_range", "field_doc", "SCENARIO_FILE", "PROVENANCE_FILE"]
