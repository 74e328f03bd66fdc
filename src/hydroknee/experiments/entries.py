"""The entries of a comparison, a margins run or a ladder's list of controllers: a
controller's name, or ``NAME@PRESET`` for that controller with a named preset's gains."""

from __future__ import annotations


def split_name(entry: str) -> tuple[str, str | None]:
    """``"sf@physical-2026a"`` to ``("sf", "physical-2026a")``: a controller with the gains of a named
    preset; ``"sf"`` to ``("sf", None)``."""
    name, _, preset = entry.partition("@")
    return name, (preset or None)
