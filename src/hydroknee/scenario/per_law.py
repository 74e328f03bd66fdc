"""Per-law keys: how ``compare``, sweeps, batches and the commands that run several
controllers from one base apply their ``--set`` and sweep keys, the law's table being a
discriminated union on the law's name (:mod:`.law_tables`). A key every law shares
reaches every run, a key of a law's table the runs of that law, and a key of the table of
a law that no run uses is refused.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..params import Config
from ..control.registry import LAW_TABLES, law_table_of
from .keys import canonical_key, dotted_items
from .problems import Problem
from .resolve import apply_overrides


def for_law(overrides: Mapping[str, Any], kind: str | None) -> dict[str, Any]:
    """The overrides that apply to a run of the law ``kind``: every key but those of
    another law's table (``None``: the keys every law shares). ``compare`` and sweeps
    apply their ``--set`` and sweep keys so, entry by entry (per-law ``--set``)."""
    return {k: v for k, v in overrides.items()
            if law_table_of(canonical_key(str(k)) or str(k)) in (None, kind)}


def unrun_law_keys(overrides: Mapping[str, Any], kinds, where: str = "") -> list[Problem]:
    """Problems for the keys of a law's table whose law is none of ``kinds`` (the laws of
    the entries a command runs): such a key would change nothing."""
    kinds = set(kinds)
    problems = []
    for key, value in overrides.items():
        law = law_table_of(canonical_key(str(key)) or str(key))
        if law is not None and law not in kinds:
            problems.append(Problem(
                str(key), value, "a key of the table of a law that runs: "
                + ", ".join(f"[controller.{k}]" for k in sorted(kinds)),
                f"a key of the {law} law's table, and no controller {where}runs the {law} "
                "law"))
    return problems


def with_controller_overrides(config: Config, controller: str | None,
                              overrides: Mapping[str, Any], *,
                              per_law: bool = False) -> Config:
    """``config`` running the named ``controller`` (a user's law by its import path)
    with ``overrides``: the controller's switches first, so that its law's table takes
    the keys of that table, then the overrides (without ``controller.kind``, which the
    controller names; with ``per_law``, without the keys of other laws' tables,
    :func:`for_law`), then the switches again: a named controller's switches win over
    the overrides, as they do in every command. ``controller=None``: the overrides
    alone."""
    if controller is None:
        return apply_overrides(config, overrides)
    cfg = config.with_controller(controller)
    own = {k: v for k, v in overrides.items() if canonical_key(str(k)) != "controller.kind"}
    if per_law:
        own = for_law(own, cfg.controller.kind)
    return apply_overrides(cfg, own).with_controller(controller)


def unrun_law_tables(tables: Mapping, kinds, where: str = "") -> list[Problem]:
    """:func:`unrun_law_keys` for the keys of the law tables of a file's
    ``[controller]`` data ``tables`` (a sweep spec's own)."""
    given = {}
    for law, table in (tables if isinstance(tables, Mapping) else {}).items():
        if isinstance(table, Mapping) and law in LAW_TABLES:
            given.update(dotted_items(table, f"controller.{law}"))
    return unrun_law_keys(given, kinds, where)


__all__ = ["for_law", "unrun_law_keys", "unrun_law_tables", "with_controller_overrides"]
