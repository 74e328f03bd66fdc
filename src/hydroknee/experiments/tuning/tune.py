"""Tune any controller, a user's law included, as the comparison's controllers were
tuned (``hydroknee tune``; docs/your-controller.md).

The search is the fair comparison's (:mod:`.fair`): Optuna's TPE with the same budget,
the same objective (the mean settled RMS error over the training seeds on a 3 s
horizon) and the same constraints (no event, ``|z1| < kb``, the plant's command bound,
validation's errors), on one of the comparison's plants. What is searched is a box of
dotted keys, a space file::

    [space]
    "controller.python.params.kp" = {low = 100.0, high = 10000.0, log = true}
    "controller.python.params.kff" = {low = 5.0, high = 50.0}

    [start]                       # optional: the first trial (default: the box's centre)
    "controller.python.params.kp" = 1000.0

A built-in law without a space file is searched in its own declared box, which is the
comparison's search itself.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping

from ...control.registry import FEEDBACK_CONTROLLERS, import_path_ok, is_import_path
from ...scenario import ScenarioError
from ...scenario.keys import canonical_key, free_entry, key_annotation
from ...scenario.problems import NO_VALUE, Problem
from ...scenario.toml_io import raw_data
from .fair import FAIR_BUDGET, FAIR_PLANTS, OPTIMISER, TRAINING_SEEDS, fair_tune
from .plumbing import SEARCH_DURATION

#: A key's box: ``(low, high, log)`` in the key's units.
Box = tuple[float, float, bool]


class TuneError(ValueError):
    """A bad tuning request: every problem, each naming its key, value and range."""

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__("invalid tuning:\n" + "\n".join(f"  {p}" for p in problems))


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _searchable(key: str) -> bool:
    """Whether ``key`` is a number key of a scenario or an entry of a free table (a
    user's law's ``params``)."""
    found = canonical_key(key)
    if found is None:
        return free_entry(key) is not None
    if found.startswith("simulation.seed") or "." not in found:
        return False
    return key_annotation(found) in (float, int)


def parse_space(data: Mapping) -> tuple[dict[str, Box], dict[str, float], list[Problem]]:
    """The boxes and starting values of a space table (the module docstring's form), and
    every problem with them."""
    problems: list[Problem] = []
    space: dict[str, Box] = {}
    start: dict[str, float] = {}
    unknown = sorted(set(data) - {"space", "start"})
    for name in unknown:
        problems.append(Problem(name, data[name], "the tables [space] and [start]",
                                "unknown table or key of a space file"))
    table = data.get("space")
    if not isinstance(table, dict) or not table:
        problems.append(Problem("space", table if table is not None else NO_VALUE,
                                'a table [space] of "KEY" = {low = ..., high = ..., log = '
                                "true|false}", "the space names no key to search"))
        table = {}
    for key, box in table.items():
        where = f"space.{key}"
        if not _searchable(key):
            problems.append(Problem(where, box, "a number key of a scenario (plant.mass, "
                                    "controller.pid.kp) or an entry of "
                                    "controller.python.params",
                                    "not a key that a search can set"))
            continue
        if not isinstance(box, dict) or set(box) - {"low", "high", "log"} \
                or not {"low", "high"} <= set(box):
            problems.append(Problem(where, box, "{low = ..., high = ..., log = true|false}",
                                    "a key's box is an inline table with low and high"))
            continue
        lo, hi, log = box["low"], box["high"], box.get("log", False)
        if not (_number(lo) and _number(hi) and lo < hi):
            problems.append(Problem(where, box, "finite numbers low < high",
                                    "the box is empty or not numbers"))
            continue
        if not isinstance(log, bool):
            problems.append(Problem(f"{where}.log", log, "true or false",
                                    "whether the key is searched on a log scale"))
            continue
        if log and lo <= 0:
            problems.append(Problem(f"{where}.low", lo, "> 0 with log = true",
                                    "a log scale needs positive values"))
            continue
        space[key] = (float(lo), float(hi), log)
    first = data.get("start", {})
    if not isinstance(first, dict):
        problems.append(Problem("start", first, 'a table [start] of "KEY" = value',
                                "the first trial's values"))
        first = {}
    for key, value in first.items():
        if key not in space:
            problems.append(Problem(f"start.{key}", value, "a key of [space]",
                                    "the start is a point of the box"))
        elif not (_number(value) and space[key][0] <= value <= space[key][1]):
            lo, hi, _ = space[key]
            problems.append(Problem(f"start.{key}", value, f"a number in [{lo:g}, {hi:g}]",
                                    "the start is a point of the box"))
        else:
            start[key] = float(value)
    return space, start, problems


def read_space(path: str | os.PathLike) -> tuple[dict[str, Box], dict[str, float]]:
    """The boxes and start of a space file; :class:`TuneError` with every problem."""
    try:
        data = raw_data(str(path))
    except ScenarioError as exc:
        raise TuneError(list(exc.problems)) from None
    space, start, problems = parse_space(data)
    if problems:
        raise TuneError(problems)
    return space, start


def tune(plant: str, controller: str, space: Mapping[str, Box] | None = None,
         start: Mapping[str, float] | None = None, *, budget: int = FAIR_BUDGET,
         seed: int = 0, duration: float = SEARCH_DURATION,
         seeds=TRAINING_SEEDS, log: str | os.PathLike | None = None,
         progress=None) -> dict:
    """Tune ``controller`` on ``plant`` by the fair comparison's search.

    Parameters
    ----------
    plant : str
        One of :data:`~.fair.FAIR_PLANTS`.
    controller : str
        A named feedback controller, or a user's law by its import path (which needs a
        ``space``).
    space, start : mapping, optional
        The box of each searched key and the first trial (:func:`parse_space`).
    budget, seed, duration, seeds, log, progress
        As :func:`~.fair.fair_tune`.

    Returns
    -------
    dict
        :func:`~.fair.fair_tune`'s record, with ``space`` (the boxes in the keys' units,
        or ``None`` for a law's own box).

    Raises
    ------
    TuneError
        An unknown plant or controller, a user's law without a space, a budget below 1.
    """
    problems = []
    if plant not in FAIR_PLANTS:
        problems.append(Problem("--preset", plant, "one of " + ", ".join(FAIR_PLANTS),
                                "the plants the comparison tunes on"))
    if is_import_path(controller):
        if not import_path_ok(controller):
            problems.append(Problem("--controller", controller, "package.module:Class",
                                    "not an import path"))
        if not space:
            problems.append(Problem("--space", NO_VALUE, "a space file",
                                    "a user's law declares no search box: give its keys'"))
    elif controller not in FEEDBACK_CONTROLLERS:
        problems.append(Problem("--controller", controller, "one of "
                                + ", ".join(FEEDBACK_CONTROLLERS)
                                + ", or a user's law as package.module:Class",
                                "unknown controller"))
    if budget < 1:
        problems.append(Problem("--budget", budget, ">= 1", "evaluations of the search"))
    if problems:
        raise TuneError(problems)
    record = fair_tune(plant, controller, budget=budget, optimiser=OPTIMISER,
                       duration=duration, seeds=seeds, log=log, seed=seed,
                       space=dict(space) if space else None, start=start,
                       progress=progress)
    record["space"] = ({k: {"low": lo, "high": hi, "log": lg}
                        for k, (lo, hi, lg) in space.items()} if space else None)
    return record


def tuned_overrides(record: Mapping) -> dict[str, object]:
    """The dotted keys of a tuning record's best point (empty without a feasible one)."""
    best = record.get("best")
    return dict(best["gains"]) if best else {}


__all__ = ["Box", "TuneError", "parse_space", "read_space", "tune", "tuned_overrides"]
