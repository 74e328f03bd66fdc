"""The entries of a comparison, a margins run or a ladder's list of controllers: a
controller's name, or ``NAME@PRESET`` for that controller with a named preset's gains."""

from __future__ import annotations

from ..control.registry import is_user_law
from ..control.registry import law_kind
from ..params import Config, with_controller
from ..scenario import ScenarioError, unrun_law_keys
from ..preset_data import FAIR_GAINS
from ..presets import get as get_preset
from ..scenario.keys import key_value


def check_laws(entries, overrides: dict) -> None:
    """Refuse (:class:`~hydroknee.scenario.ScenarioError`) the keys of a law's table
    that none of ``entries`` runs, nor the law ``overrides`` name (a scenario file's
    own): per-law ``--set`` would change nothing with them."""
    laws = {law_kind(split_name(n)[0]) for n in entries} | {
        v for k, v in overrides.items() if str(k).strip() == "controller.kind"}
    unrun = unrun_law_keys(overrides, laws, "of the comparison ")
    if unrun:
        raise ScenarioError(unrun)


def split_name(entry: str) -> tuple[str, str | None]:
    """``"sf@physical-2026a"`` to ``("sf", "physical-2026a")``: a controller with the gains of a named
    preset; ``"sf"`` to ``("sf", None)``."""
    name, _, preset = entry.partition("@")
    return name, (preset or None)


def gains_label(preset: str, config: Config, entry: str) -> str:
    """A comparison table's "gains (preset)" for ``entry`` run as ``config``: the preset
    its gains come from, and the searched gain keys (those the fair tuning searches for
    its law) where ``config`` differs from that preset's values, set by ``--set`` or a
    ``--scenario`` file, which then run instead of the preset's."""
    base, _ = split_name(entry)
    if is_user_law(base):
        return preset
    keys = sorted({k for by_controller in FAIR_GAINS.values()
                   for k in by_controller.get(base, {})})
    named = with_controller(get_preset(preset), base)
    changed = [k for k in keys if key_value(config, k) != key_value(named, k)]
    if not changed:
        return preset
    return f"{preset}, with {', '.join(changed)} from --set or the scenario"
