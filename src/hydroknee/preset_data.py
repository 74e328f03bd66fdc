"""The presets' data: what each named configuration overrides, read from the package's
files (:mod:`hydroknee.presets` turns a name into a configuration).

- ``paper``, ``calibrated``, ``retuned``, ``physical-2026a``: one scenario-style TOML file each
  in ``hydroknee/data/presets/``, the overrides of the ``paper`` defaults with the
  reason for each value in its comments (docs/reproduction.md, docs/search.md and
  docs/fidelity.md give the evidence).
- ``<plant>-<controller>`` (``retuned-pid``, ``physical-2026a-sf``, ...): the ``retuned`` or
  ``physical-2026a`` preset with one controller's switches and the gains the fair tuning of the
  comparison chose for it, read from the compact copies of the search records in
  ``hydroknee/data/fair/<plant>.json`` (the full records are data/search/fair-<plant>.jsonl;
  ``python tools/fair_search.py --presets`` writes the copies from them).
"""

from __future__ import annotations

import json
import tomllib
from importlib import resources

from .control.registry import switch_keys
from .params import ALL_CONTROLLERS

#: The presets of the paper's plant, which ``hydroknee reproduce`` compares side by side;
#: the ``physical-2026a`` preset's plant is another one, climbed to by ``hydroknee ladder``.
STUDY_PRESETS = ("paper", "calibrated", "retuned")
#: The plant presets, each a file ``hydroknee/data/presets/<name>.toml``.
PLANT_PRESETS = (*STUDY_PRESETS, "physical-2026a", "physical")
#: The plants of the fair tuning, each a file ``hydroknee/data/fair/<plant>.json``.
FAIR_PLANTS = ("retuned", "physical-2026a", "physical")

#: What the fair tuning holds fixed on top of the plant's preset for the baselines with
#: a law of their own (the PID, the LADRC and the sliding mode): the deadband inverse.
BASELINE_FIXED: dict[str, object] = {"controller.deadband_inverse": True}


def _dotted(table: dict, prefix: str = "") -> dict[str, object]:
    """A TOML document's keys as dotted keys (``[plant] valve_gain`` -> ``plant.valve_gain``)."""
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(_dotted(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def _data(*parts: str):
    return resources.files(__package__).joinpath("data", *parts)


def _plant_overrides() -> dict[str, dict[str, object]]:
    return {name: _dotted(tomllib.loads(_data("presets", f"{name}.toml").read_text()))
            for name in PLANT_PRESETS}


def _fair_gains() -> dict[str, dict[str, dict[str, float]]]:
    out = {}
    for plant in FAIR_PLANTS:
        record = json.loads(_data("fair", f"{plant}.json").read_text())
        out[plant] = {name: dict(entry["gains"])
                      for name, entry in record["controllers"].items()}
    return out


#: The fair tuning's best gains (docs/search.md, section 4), by plant and controller.
FAIR_GAINS: dict[str, dict[str, dict[str, float]]] = _fair_gains()


def _fair_presets(plants: dict[str, dict[str, object]]) -> dict[str, dict[str, object]]:
    """``<plant>-<controller>``: a preset of the law's parameters. The plant's preset,
    the controller's switches (its :data:`hydroknee.params.ALL_CONTROLLERS` entry), for
    the PID, the LADRC and the sliding mode the deadband inverse
    (:data:`BASELINE_FIXED`, which their searches held on), and the searched gains: its
    file, dump and hash hold its law's table alone (``physical-pid``: ``[controller.pid]``),
    and the plant's tables of the other laws stay with it, for a switch of the law (the
    study's controllers on ``physical-pid`` run ``physical``'s backstepping gains)."""
    out = {}
    for plant, by_controller in FAIR_GAINS.items():
        for name, gains in by_controller.items():
            kind = ALL_CONTROLLERS[name]["kind"]
            switches = {f"controller.{k}": v
                        for k, v in switch_keys(ALL_CONTROLLERS[name]).items()}
            extra = BASELINE_FIXED if kind != "backstepping" else {}
            out[f"{plant}-{name}"] = {**plants[plant], **switches, **extra, **gains}
    return out



#: Overrides of each preset relative to the ``paper`` defaults, as dotted keys.
PRESET_OVERRIDES: dict[str, dict[str, object]] = _plant_overrides()
PRESET_OVERRIDES.update(_fair_presets(PRESET_OVERRIDES))

PRESETS = tuple(PRESET_OVERRIDES)

#: Each tuned preset's name to its ``(plant, controller)`` (``physical-2026a-sf-dbi`` to
#: ``("physical-2026a", "sf-dbi")``: a plant's name may hold a hyphen, so the name is not
#: split but looked up).
TUNED_PRESETS: dict[str, tuple[str, str]] = {
    f"{plant}-{name}": (plant, name) for plant, by_controller in FAIR_GAINS.items()
    for name in by_controller}


__all__ = ["STUDY_PRESETS", "PLANT_PRESETS", "FAIR_PLANTS", "BASELINE_FIXED", "FAIR_GAINS",
           "PRESET_OVERRIDES", "PRESETS", "TUNED_PRESETS"]
