"""The sweep spec: one TOML file that declares a sweep.

::

    preset = "retuned"            # or: scenario = "base.toml"; plus any [section] overrides
    controllers = ["sf", "of"]
    seeds = "0-99"                # seeds of the random disturbance: a dimension
    duration = 2.0                # simulation.duration [s]

    [grid]                        # cartesian product; each key is a dimension
    "controller.kb" = [0.04, 0.05]

    [random]                      # Monte Carlo: `samples` draws of each key, seeded
    samples = 200
    seed = 1
    "plant.mass" = { dist = "uniform", relative = 0.2 }

Top-level keys: ``preset`` or ``scenario`` (a scenario file, relative to the spec),
``description``, ``controllers`` (named controllers or users' laws by their import
paths, required), ``seeds`` (``"0-99"``,
``"1,2,5"``, an integer or a list; default ``0``), ``duration`` [s], ``chunk`` (runs per
chunk, the unit of work and of storage; default :data:`DEFAULT_CHUNK`), ``traces``
(store every run's time series too; small sweeps only). Sections ``[plant]`` ...
``[simulation]``, ``[validation]`` override the base scenario's keys, as in a scenario
file. The keys the sweep sets itself may not be given elsewhere: the controller switches
(``controllers``) and ``simulation.seed`` (``seeds``).

:func:`parse` checks the spec itself; :mod:`hydroknee.sweep.plan` expands it and checks
every point. ``docs/sweeps.md`` documents the format.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__
from ..control.registry import names_user_law
from ..params import FEEDBACK_CONTROLLERS as CONTROLLERS, warn_renamed
from ..scenario import (CONFIG_SECTIONS, NO_VALUE, SECTIONS, Problem, Scenario, ScenarioError,
                        canonical_key, parse_toml, read_toml, resolve, unrun_law_keys)
from ..scenario.toml_io import anchor_table
from ..scenario.keys import (dotted_items, free_entry, key_annotation, key_value,
                             renamed_key, unknown_key)
from ..scenario.per_law import unrun_law_tables
from ..scenario.resolve import renamed_tables
from . import distributions as D

#: Runs per chunk when the spec does not say.
DEFAULT_CHUNK = 128
#: Keys a sweep sets itself, and what sets them.
RESERVED_KEYS = {
    "controller.backstepping.output_feedback": "`controllers`",
    "controller.backstepping.disturbance_observer": "`controllers`",
    "controller.backstepping.barrier": "`controllers`",
    "simulation.seed": "`seeds`",
}
#: Top-level keys of a spec besides the scenario sections.
TOP_KEYS = {
    "preset": "base preset", "scenario": "base scenario file, relative to the spec",
    "description": "free text",
    "controllers": "list of named controllers or users' laws (package.module:Class)",
    "seeds": "disturbance seeds", "duration": "simulation.duration [s]",
    "chunk": "runs per chunk", "traces": "store the time series of every run",
    "grid": "[grid] table", "random": "[random] table",
}
#: Scenario sections a spec may contain (``[output]`` belongs to single runs).
SPEC_SECTIONS = tuple(s for s in SECTIONS if s != "output")
#: Largest number of problems a message lists.
MAX_LISTED = 40


class SweepError(ScenarioError):
    """A sweep spec that cannot run: every problem, each naming its key (and point)."""

    def message(self) -> str:
        n = len(self.problems)
        shown = self.problems[:MAX_LISTED]
        head = "invalid sweep" if n == 1 else f"invalid sweep ({n} problems)"
        text = head + ":\n  " + "\n  ".join(str(p) for p in shown)
        if n > len(shown):
            text += f"\n  ... and {n - len(shown)} more"
        return text


@dataclass(frozen=True)
class RandomSpec:
    """The Monte Carlo part of a spec.

    Attributes
    ----------
    samples : int
        Number of draws (the ``sample`` dimension).
    seed : int
        Seed of the draws (:func:`hydroknee.sweep.distributions.key_stream`).
    parameters : dict
        Canonical dotted key -> distribution, in the spec's order.
    """

    samples: int
    seed: int
    parameters: dict[str, D.Distribution]


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, field-valid sweep spec.

    Attributes
    ----------
    base : Scenario
        The base scenario (preset or file, the spec's sections, ``duration``); each run
        applies a controller's switches, its grid values, its sample and its seed to it.
    controllers : tuple of str
    seeds : tuple of int
    grid : dict
        Canonical dotted key -> tuple of values (the coordinates), in the spec's order.
    random : RandomSpec or None
    chunk : int
        Runs per chunk (target; a chunk is a block of the run array).
    traces : bool
        Store each run's logged time series.
    strict : bool
        Warnings are errors (``validation.strict`` or ``--strict``).
    text : str
        The spec as written.
    source : str
        Where it was read from.
    description : str
    """

    base: Scenario
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    grid: dict[str, tuple]
    random: RandomSpec | None
    chunk: int = DEFAULT_CHUNK
    traces: bool = False
    strict: bool = False
    text: str = field(default="", repr=False)
    source: str = ""
    description: str = ""

    def canonical(self) -> dict:
        """What identifies the sweep: every value that changes a run or the store's
        layout, and the version of hydroknee (and a table reference's SHA-256). Two
        specs with the same canonical form give the same store, value for value."""
        rnd = None
        if self.random is not None:
            rnd = {"samples": self.random.samples, "seed": self.random.seed,
                   "parameters": {k: d.to_dict() for k, d in self.random.parameters.items()}}
        out = {"format": 1, "hydroknee_version": __version__,
               "base_scenario_sha256": self.base.sha256(),
               "controllers": list(self.controllers), "seeds": list(self.seeds),
               "grid": {k: list(v) for k, v in self.grid.items()}, "random": rnd,
               "chunk": self.chunk, "traces": self.traces}
        if self.base.reference.kind == "table":  # the scenario names it; this its bytes
            from ..reference_table import load

            out["reference_table_sha256"] = load(self.base.reference)[0].sha256
        return out

    def sha256(self) -> str:
        """SHA-256 of :meth:`canonical` as sorted JSON."""
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


def parse_seeds(value: Any) -> list[int]:
    """Seeds from ``"0-99"``, ``"1,2,5"``, ``"0-3,10"``, an integer or a list of
    integers; ``ValueError`` naming the part that is wrong."""
    if isinstance(value, bool):
        raise ValueError("expected seeds, e.g. \"0-99\", got a boolean")
    if isinstance(value, int):
        value = [value]
    if isinstance(value, list):
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in value):
            raise ValueError("a list of seeds must hold integers")
        seeds = list(value)
    elif isinstance(value, str):
        seeds = []
        for part in value.split(","):
            part = part.strip()
            if not part:
                continue
            lo, sep, hi = part.partition("-")
            try:
                if sep:
                    a, b = int(lo), int(hi)
                    if b < a:
                        raise ValueError
                    seeds += list(range(a, b + 1))
                else:
                    seeds.append(int(part))
            except ValueError:
                raise ValueError(f"{part!r}: expected a seed (integer >= 0) or a range A-B "
                                 "with A <= B") from None
    else:
        raise ValueError(f"expected seeds such as \"0-99\" or [1, 2], got {type(value).__name__}")
    if not seeds:
        raise ValueError("no seed given")
    if any(s < 0 for s in seeds):
        raise ValueError("seeds must be >= 0")
    if len(set(seeds)) != len(seeds):
        raise ValueError("a seed is repeated")
    return seeds


def _field_problems(base: Scenario, key: str, value: Any, where: str) -> list[Problem]:
    # a key of another law's table than the base's is checked by its field here; which
    # controllers it applies to, by parse (per-law keys)
    res = resolve(None, {key: value}, base=base, any_law=True)
    return [p.within(where) for p in res.problems]


def _as_type(value: Any, annotation) -> Any:
    if annotation is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _sweep_key(raw_key: Any, value: Any, table: str) -> tuple[str | None, list[Problem]]:
    """The canonical key of a [grid] or [random] entry, or the problems with it; an
    entry of a free table (``controller.python.params.kp``, a user's law's gain) is one
    too."""
    free = free_entry(str(raw_key))
    if free is not None:
        return ".".join(free), []
    key = canonical_key(str(raw_key))
    if key is not None and renamed_key(str(raw_key)) is not None:
        warn_renamed(f"{str(raw_key).strip()} (in [{table}])", key, stacklevel=3)
    if key is None:
        sec = str(raw_key).partition(".")[0]
        return None, [unknown_key(str(raw_key), value, sec if sec in SECTIONS else None)
                      .within(f"in [{table}]")]
    sec = key.partition(".")[0]
    if "." not in key or sec not in CONFIG_SECTIONS:
        return None, [Problem(str(raw_key), value, "a key of [plant], [kinematics], "
                              "[reference], [disturbance], [controller], [sensor], [initial] "
                              "or [simulation]", f"not a key of the simulated configuration "
                              f"(in [{table}])")]
    if key in RESERVED_KEYS:
        return None, [Problem(str(raw_key), value, f"set it with {RESERVED_KEYS[key]}",
                              f"the sweep sets {key} itself (in [{table}])")]
    return key, []


def parse(path: str | os.PathLike | None = None, *, text: str | None = None,
          overrides: dict | None = None) -> tuple[SweepSpec | None, list[Problem]]:
    """Parse a sweep spec and check it field by field.

    Parameters
    ----------
    path : path, optional
        The spec file (``scenario`` is relative to its directory).
    text : str, optional
        The spec's TOML text instead of a file.
    overrides : dict, optional
        Dotted-key overrides of the base scenario, applied after the spec's sections.

    Returns
    -------
    (SweepSpec or None, list of Problem)
        The spec (``None`` when the base scenario cannot be built) and every problem
        found; the points are checked by :func:`hydroknee.sweep.plan.expand`.
    """
    if (path is None) == (text is None):
        raise ValueError("give a path or a text")
    origin = str(path) if path is not None else "sweep spec"
    try:
        if path is not None:
            text = Path(path).read_bytes().decode("utf-8", errors="strict") \
                if Path(path).is_file() else None
            raw = read_toml(path)
        else:
            raw = parse_toml(text, origin)
    except ScenarioError as exc:
        return None, list(exc.problems)
    except UnicodeDecodeError as exc:  # read_toml reports it first; kept for safety
        return None, [Problem(origin, NO_VALUE, "UTF-8 text", f"not UTF-8 text ({exc.reason})")]
    here = Path(path).parent if path is not None else Path(".")
    problems: list[Problem] = []
    renamed_tables(raw, problems, set(), origin)  # [sim], [linkage]: with a warning

    for key, value in raw.items():
        if key not in TOP_KEYS and key not in SECTIONS:
            problems.append(Problem(key, value, "a spec key (" + ", ".join(TOP_KEYS)
                                    + ") or a scenario section", "unknown key in the sweep "
                                    "spec" + _hint(key)))
        elif key == "output":
            problems.append(Problem("output", value, "no [output] section", "a sweep writes a "
                                    "store, not result directories: [output] does not apply"))
    sections = {k: v for k, v in raw.items() if k in SPEC_SECTIONS}
    anchor_table(sections, here / "spec.toml")  # a table beside the spec
    for sec, table in sections.items():
        if isinstance(table, dict):
            for key, value in dotted_items(table, sec):
                if key in RESERVED_KEYS:
                    problems.append(Problem(key, value, "set it with " + RESERVED_KEYS[key],
                                            f"the sweep sets {key} itself"))

    # ---- the base scenario --------------------------------------------------------------
    if "scenario" in raw:
        file = raw["scenario"]
        if not isinstance(file, str):
            problems.append(Problem("scenario", file, "a path to a scenario file",
                                    "expected a string"))
            merged = {}
        else:
            try:
                merged = read_toml(here / file)
                anchor_table(merged, here / file)  # a table beside the base scenario
            except ScenarioError as exc:
                return None, problems + list(exc.problems)
            if "preset" in raw and merged.get("preset", "paper") != raw["preset"]:
                problems.append(Problem("preset", raw["preset"], f"{merged.get('preset', 'paper')!r}"
                                        f" (the preset of {file})", "the scenario file names "
                                        "another base preset; give one of them"))
        for sec, table in sections.items():
            if isinstance(table, dict) and isinstance(merged.get(sec, {}), dict):
                merged[sec] = _merged_tables(merged.get(sec, {}), table)
            else:
                merged[sec] = table
    else:
        merged = dict(sections)
        if "preset" in raw:
            merged["preset"] = raw["preset"]
    if "description" in raw:
        merged["description"] = raw["description"]
    extra = dict(overrides or {})
    duration = raw.get("duration")
    if duration is not None:
        if not (isinstance(duration, (int, float)) and not isinstance(duration, bool)):
            problems.append(Problem("duration", duration, "a number > 0 s", "expected a number"))
        else:
            extra["simulation.duration"] = float(duration)
    # the base may hold the table of each law its controllers run (checked below)
    res = resolve(merged, extra, origin=origin, any_law=True)
    problems += res.problems
    base = res.scenario

    # ---- controllers, seeds, chunk, traces -----------------------------------------------
    controllers = raw.get("controllers")
    names: list[str] = []
    if controllers is None:
        problems.append(Problem("controllers", "(missing)", "a list of " + ", ".join(CONTROLLERS),
                                "the spec names no controller"))
    elif not isinstance(controllers, list) or not controllers \
            or not all(isinstance(c, str) for c in controllers):
        problems.append(Problem("controllers", controllers, "a non-empty list of "
                                + ", ".join(CONTROLLERS), "expected a list of controller names"))
    else:
        known = [c for c in controllers if c in CONTROLLERS or names_user_law(c)]
        for c in controllers:
            if c not in known:
                problems.append(Problem("controllers", c, "one of " + ", ".join(CONTROLLERS)
                                        + ", or a user's law as package.module:Class",
                                        "unknown controller"))
        if len(set(controllers)) != len(controllers):
            problems.append(Problem("controllers", controllers, "distinct names",
                                    "a controller is repeated"))
        names = list(dict.fromkeys(known))
    try:
        seeds = parse_seeds(raw.get("seeds", 0))
    except ValueError as exc:
        problems.append(Problem("seeds", raw.get("seeds"), "seeds >= 0 such as \"0-99\", "
                                "\"1,2,5\" or [1, 2]", str(exc)))
        seeds = [0]
    chunk = raw.get("chunk", DEFAULT_CHUNK)
    if not (isinstance(chunk, int) and not isinstance(chunk, bool) and chunk >= 1):
        problems.append(Problem("chunk", chunk, "an integer >= 1", "runs per chunk"))
        chunk = DEFAULT_CHUNK
    traces = raw.get("traces", False)
    if not isinstance(traces, bool):
        problems.append(Problem("traces", traces, "true or false", "expected a boolean"))
        traces = False

    # ---- [grid] --------------------------------------------------------------------------
    grid: dict[str, tuple] = {}
    if "grid" in raw:
        table = raw["grid"]
        if not isinstance(table, dict):
            problems.append(Problem("grid", table, "a table [grid] of KEY = [values]",
                                    "expected a table"))
        elif not table:
            problems.append(Problem("grid", {}, "at least one KEY = [v1, v2, ...]",
                                    "the grid is empty (leave [grid] out for no grid)"))
        else:
            for raw_key, values in table.items():
                key, errs = _sweep_key(raw_key, values, "grid")
                problems += errs
                if key is None:
                    continue
                if key in grid:
                    problems.append(Problem(str(raw_key), values, "each key once",
                                            f"{key} is given twice in [grid]"))
                    continue
                if not isinstance(values, list) or not values:
                    problems.append(Problem(key, values, "a non-empty list of values",
                                            "a grid key needs at least one value (in [grid])"))
                    continue
                ann = key_annotation(key)
                values = [_as_type(v, ann) for v in values]
                bad = False
                for i, v in enumerate(values):
                    errs = _field_problems(base, key, v, f"grid value {i + 1} of {key}")
                    problems += errs
                    bad = bad or bool(errs)
                if len({repr(v) for v in values}) != len(values):
                    problems.append(Problem(key, values, "distinct values",
                                            "a grid value is repeated (in [grid])"))
                    bad = True
                if not bad:
                    grid[key] = tuple(values)

    # ---- [random] ------------------------------------------------------------------------
    rnd = None
    if "random" in raw:
        table = raw["random"]
        if not isinstance(table, dict):
            problems.append(Problem("random", table, "a table [random]", "expected a table"))
        else:
            samples = table.get("samples")
            if not (isinstance(samples, int) and not isinstance(samples, bool) and samples >= 1):
                problems.append(Problem("random.samples", samples if samples is not None
                                        else "(missing)", "an integer >= 1",
                                        "the number of draws of the Monte Carlo"))
                samples = None
            rseed = table.get("seed", 0)
            if not (isinstance(rseed, int) and not isinstance(rseed, bool) and rseed >= 0):
                problems.append(Problem("random.seed", rseed, "an integer >= 0",
                                        "the seed of the draws"))
                rseed = None
            params: dict[str, D.Distribution] = {}
            grid_named = ({canonical_key(str(k)) for k in raw["grid"]}
                          if isinstance(raw.get("grid"), dict) else set())
            entries = {k: v for k, v in table.items() if k not in ("samples", "seed")}
            if not entries:
                problems.append(Problem("random", table, "at least one KEY = { dist = ... }",
                                        "[random] names no parameter"))
            for raw_key, dist_table in entries.items():
                key, errs = _sweep_key(raw_key, dist_table, "random")
                problems += errs
                if key is None:
                    continue
                if key in params:
                    problems.append(Problem(str(raw_key), dist_table, "each key once",
                                            f"{key} is given twice in [random]"))
                    continue
                if key in grid or key in grid_named:
                    problems.append(Problem(key, dist_table, "a key in [grid] or in [random], "
                                            "not both", "duplicate key: it is in [grid] too"))
                    continue
                dist, errs = D.parse(key, dist_table, key_value(base, key),
                                     key_annotation(key))
                problems += errs
                if dist is not None:
                    params[key] = dist
            if samples is not None and rseed is not None and params \
                    and len(params) == len(entries):
                rnd = RandomSpec(samples, rseed, params)
    kinds = {base.with_controller(n).controller.kind for n in names}  # per-law keys
    if kinds and not any(p.key == "controllers" for p in problems):  # its tables and dimensions
        problems += unrun_law_tables(sections.get("controller"), kinds, "of the sweep ") \
            + unrun_law_keys({**grid, **(rnd.parameters if rnd else {})}, kinds, "of the sweep ")
    spec = SweepSpec(base=base, controllers=tuple(names), seeds=tuple(seeds), grid=grid,
                     random=rnd, chunk=chunk, traces=traces,
                     strict=base.validation.strict, text=text or "", source=origin,
                     description=base.description)
    return spec, problems


def _merged_tables(under: dict, over: dict) -> dict:
    """The spec's table ``over`` on top of the base scenario file's ``under``, sub-table
    by sub-table (``[controller.pid]`` of both keeps the keys of each)."""
    out = dict(under)
    for name, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(name), dict):
            out[name] = _merged_tables(out[name], value)
        else:
            out[name] = value
    return out


def _hint(key: str) -> str:
    import difflib

    close = difflib.get_close_matches(key, list(TOP_KEYS) + list(SPEC_SECTIONS), n=2,
                                      cutoff=0.6)
    return ("; did you mean " + " or ".join(repr(c) for c in close) + "?") if close else ""


__all__ = ["SweepSpec", "RandomSpec", "SweepError", "parse", "parse_seeds", "DEFAULT_CHUNK",
           "RESERVED_KEYS", "TOP_KEYS"]
