"""Named, complete configurations: ``paper``, ``calibrated``, ``retuned``, ``physical-2026a``
and the tuned ``<plant>-<controller>`` ones, whose data (the overrides of each) is read
from the package's files by :mod:`hydroknee.preset_data`; :func:`get` applies them to
the defaults with the one override applier.
"""

from __future__ import annotations

from .params import Config
from .preset_data import (BASELINE_FIXED, FAIR_GAINS, FAIR_PLANTS, PLANT_PRESETS,
                          PRESET_OVERRIDES, PRESETS, STUDY_PRESETS, TUNED_PRESETS)
from .scenario import apply_overrides


def get(name: str) -> Config:
    """The named preset as a configuration.

    Its overrides are applied to the defaults by the one override applier,
    :func:`hydroknee.scenario.apply_overrides`, tables of every law included: a plant's
    preset carries its parameters for each law it names (``physical``'s own PID gains,
    which ``--controller pid`` on it runs); a tuned preset's dump holds its law's table
    only.
    """
    if name not in PRESET_OVERRIDES:
        raise KeyError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")
    return apply_overrides(Config(), PRESET_OVERRIDES[name], any_law=True)


__all__ = ["get", "STUDY_PRESETS", "PLANT_PRESETS", "FAIR_PLANTS", "BASELINE_FIXED",
           "FAIR_GAINS", "PRESET_OVERRIDES", "PRESETS", "TUNED_PRESETS"]
