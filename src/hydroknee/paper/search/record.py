"""Records of a search result: what was searched and how, the evaluations kept, the
chosen setting, how long it took and where it ran.

One frozen dataclass per search, :class:`CalibrationResult`
(:func:`~hydroknee.paper.search.calibration.calibrate`) and
:class:`RetuneResult` (:func:`~hydroknee.paper.search.retune.retune`). Their
fields are, in order, the keys of the JSON file
(:mod:`~hydroknee.paper.search.io`), after ``"search"``, the name of the
search. The rows themselves stay plain dicts, as
:func:`~hydroknee.paper.search.common.evaluate_setting` and
:meth:`~hydroknee.paper.search.retune.RetuneObjective.details` return them;
lengths and costs in them are in metres unless their key says ``_mm``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar, Self


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Record:
    """What both records share: conversion to and from the JSON file's content."""

    #: Name of the search, the file's ``"search"`` key.
    search: ClassVar[str]
    #: Fields held as tuples (lists in the file).
    _SEQUENCES: ClassVar[tuple[str, ...]] = ()
    #: Fields the file does not keep.
    _NOT_SAVED: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        for name in self._SEQUENCES:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, tuple(value))

    def to_dict(self) -> dict[str, Any]:
        """The content of the JSON file: ``"search"``, then the saved fields in order
        (``environment`` only when it is known)."""
        out: dict[str, Any] = {"search": self.search}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in self._NOT_SAVED or (f.name == "environment" and value is None):
                continue
            out[f.name] = list(value) if f.name in self._SEQUENCES else value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """The record of a JSON file's content (:meth:`to_dict`'s inverse)."""
        data = dict(data)
        search = data.pop("search", None)
        if search != cls.search:
            raise ValueError(f"not a {cls.search} result: search = {search!r}")
        saved = {f.name for f in dataclasses.fields(cls)} - set(cls._NOT_SAVED)
        unknown = set(data) - saved
        if unknown:
            raise ValueError(f"unknown keys in a {cls.search} result: {sorted(unknown)}")
        return cls(**data)


@dataclasses.dataclass(frozen=True, kw_only=True)
class CalibrationResult(_Record):
    """Result of :func:`~hydroknee.paper.search.calibration.calibrate`.

    Attributes
    ----------
    space : dict
        Axis name to its value labels, in grid order.
    fixed : str
        What stays published.
    objective : str
        The ranking, in words.
    settings : dict
        ``grid_size``, ``screened``, ``duration_s`` [s], ``seeds``, ``verify_top``,
        ``verify_duration_s`` [s], ``verify_seeds``, ``processes``, ``sample_seed``.
    rows : tuple of dict, optional
        Every screened point, ranked by
        :func:`~hydroknee.paper.search.calibration.rank_key` (``rank`` from 1),
        as :func:`~hydroknee.paper.search.common.evaluate_setting` returns
        it plus ``labels``. Not saved (``table`` is): ``None`` in a loaded record.
    verified : tuple of dict
        The re-checked rows, ranked, each with its ``screening_rank``.
    best : dict or None
        The first verified row (the first screened row when none was re-checked).
    elapsed_s : float
        Wall-clock time of the whole search [s].
    table : dict
        ``columns`` and ``rows`` of
        :func:`~hydroknee.paper.search.calibration.calibration_table`: every
        screened row, compactly.
    environment : dict, optional
        Interpreter and library versions (:func:`hydroknee.provenance.environment`);
        ``None`` for results recorded without them.
    """

    search: ClassVar[str] = "calibration"
    _SEQUENCES: ClassVar[tuple[str, ...]] = ("rows", "verified")
    _NOT_SAVED: ClassVar[tuple[str, ...]] = ("rows",)

    space: dict[str, list[str]]
    fixed: str
    objective: str
    settings: dict[str, Any]
    rows: tuple[dict, ...] | None = None
    verified: tuple[dict, ...]
    best: dict | None
    elapsed_s: float
    table: dict[str, list]
    environment: dict[str, str] | None = None


@dataclasses.dataclass(frozen=True, kw_only=True)
class RetuneResult(_Record):
    """Result of :func:`~hydroknee.paper.search.retune.retune`.

    Attributes
    ----------
    fixed : dict
        Dotted-key overrides held fixed (the open quantities).
    bounds_log10 : dict
        Dotted key to ``[log10 lower, log10 upper]`` of the search box.
    start : dict
        Gains placed in the initial population.
    objective : str
        The cost, in words.
    settings : dict
        Of differential evolution (``method``, ``budget``, ``popsize``,
        ``population``, ``generations``, ``de_seed``, ``mutation``,
        ``recombination``, ``init``, ``polish``) and of the runs (``duration_s``
        [s], ``seeds``, ``verify_top``, ``verify_duration_s`` [s], ``claims_seed``,
        ``max_flow_m3_per_s`` [m^3/s], ``processes``).
    n_evaluations : int
        Objective evaluations made.
    n_feasible : int
        Of which feasible.
    de_best_cost : float
        Best cost differential evolution reports [m].
    rows : tuple of dict
        The ``top`` best evaluations, ranked by cost (``rank`` from 1), as
        :meth:`~hydroknee.paper.search.retune.RetuneObjective.details`
        returns them plus ``evaluation`` (its number).
    verified : tuple of dict
        The best feasible points re-run on the full horizon, by cost, each with its
        ``search_rank`` and ``search_cost``.
    best : dict or None
        The chosen setting: the first verified row that stays feasible.
    claims : dict or None
        The study at the claims seed on the full horizon for ``best``
        (:func:`~hydroknee.paper.search.common.evaluate_setting`).
    rod_position_check : tuple of dict
        The same at other initial rod positions (``labels``: ``x1_0_mm``).
    elapsed_s : float
        Wall-clock time of the whole search [s].
    environment : dict, optional
        Interpreter and library versions (:func:`hydroknee.provenance.environment`);
        ``None`` for results recorded without them.
    """

    search: ClassVar[str] = "retune"
    _SEQUENCES: ClassVar[tuple[str, ...]] = ("rows", "verified", "rod_position_check")

    fixed: dict[str, object]
    bounds_log10: dict[str, list[float]]
    start: dict[str, float]
    objective: str
    settings: dict[str, Any]
    n_evaluations: int
    n_feasible: int
    de_best_cost: float
    rows: tuple[dict, ...]
    verified: tuple[dict, ...]
    best: dict | None
    claims: dict | None
    rod_position_check: tuple[dict, ...]
    elapsed_s: float
    environment: dict[str, str] | None = None


#: The record of each search, by the name its file gives.
RECORDS: dict[str, type[_Record]] = {cls.search: cls
                                     for cls in (CalibrationResult, RetuneResult)}

#: A search result, either record.
SearchResult = CalibrationResult | RetuneResult


def from_dict(data: Mapping[str, Any]) -> SearchResult:
    """The record of a search file's content, by its ``"search"`` key."""
    search = data.get("search")
    if not isinstance(search, str) or search not in RECORDS:
        raise ValueError(f"not a search result: search = {search!r}; "
                         f"expected one of {sorted(RECORDS)}")
    return RECORDS[search].from_dict(data)
