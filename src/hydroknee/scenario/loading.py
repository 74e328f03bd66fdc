"""Load a scenario and validate it in one call: the file or text, its preset and the
``--set`` overrides resolved (:func:`hydroknee.scenario.resolve`), then the cross-field
checks (:func:`hydroknee.validation.check`).

Above :mod:`hydroknee.validation` (which imports the rest of this package): the package's
``__init__`` does not import this module.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import Any

from ..control.registry import STUDY_CONTROLLERS, law_kind
from ..validation import check
from .law_tables import UNION_VERSION, file_version
from .per_law import unrun_law_keys, unrun_law_tables
from .problems import Problem, ScenarioError, split
from .records import Scenario
from .resolve import resolve
from .toml_io import raw_data


def load_validated(path: str | os.PathLike | None = None, *, text: str | None = None,
                   preset: str | None = None, overrides: Mapping[str, Any] | None = None,
                   controllers=None, strict: bool | None = None,
                   only: Iterable[str] | None = None) -> tuple[Scenario, list[Problem]]:
    """Load, resolve and fully validate a scenario: field checks and
    :func:`hydroknee.validation.check`.

    Parameters
    ----------
    path, text : optional
        A scenario file or TOML text; neither: the preset alone.
    preset : str, optional
        Base preset when the file does not name one (``paper``).
    overrides : mapping, optional
        Dotted-key overrides (``--set``), applied last.
    controllers : None, "study" or iterable of str
        Controllers the run will use (see
        :func:`hydroknee.analysis.rates.selected_controllers`). ``None``: the
        scenario's own, whose law's table is the only one the file and ``overrides``
        may give; named controllers: the table of each of their laws and of the
        scenario's own, and no other (per-law keys, :mod:`hydroknee.scenario.law_tables`).
    strict : bool, optional
        Treat warnings as errors; default the scenario's ``validation.strict``.
    only : iterable of str, optional
        The cross-field checks to run (see :func:`hydroknee.validation.check`);
        default all.

    Returns
    -------
    (Scenario, list of Problem)
        The scenario and its warnings.

    Raises
    ------
    ScenarioError
        With every error found, field-level and cross-field together.
    """
    raw = raw_data(path, text, preset)
    origin = str(path) if path is not None else "scenario"
    if controllers is None or (not isinstance(controllers, str) and not controllers):
        # the scenario's own law (or none runs): its table alone
        res = resolve(raw, overrides, origin=origin)
    else:  # the laws of the controllers the command runs: each may have its table
        names = (STUDY_CONTROLLERS if controllers == "study" else [controllers]
                 if isinstance(controllers, str) else controllers)
        laws = {law_kind(n) for n in names}
        res = resolve(raw, overrides, origin=origin, any_law=True)
        laws.add(res.scenario.controller.kind)  # the scenario's own law's table is its own
        if file_version(raw) >= UNION_VERSION:
            res.problems += unrun_law_tables(raw.get("controller"), laws)
        res.problems += unrun_law_keys(dict(overrides or {}), laws)
    cross = check(res.scenario, controllers, invalid=res.invalid, only=only)
    strict = bool(strict) or res.scenario.validation.strict
    errors, warnings = split(cross, strict)
    errors = res.problems + errors
    if errors:
        raise ScenarioError(errors, warnings)
    return res.scenario, warnings


__all__ = ["load_validated"]
