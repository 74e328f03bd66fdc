"""Named, complete configurations.

- ``paper``: the published values exactly (Table 1, section 4); the quantities the
  paper leaves open as the SPEC's reconstruction chooses them; the control law as
  printed (``direction_aware_gain`` off).
- ``calibrated``: the published gains; only the open quantities (and the
  direction-aware gain, a named deviation) chosen by the systematic search of
  :mod:`hydroknee.experiments.search` for the setting in which most claims hold.
- ``retuned``: gains and adaptation rates re-chosen by the search of
  :mod:`hydroknee.experiments.search` against the settled RMS error with
  ``|z1| < kb`` as a hard constraint, on seeds other than the figures' seed.

``docs/reproduction.md`` gives the evidence for each choice.
"""

from __future__ import annotations

from .params import Config

#: Overrides of each preset relative to the ``paper`` defaults, as dotted keys.
PRESET_OVERRIDES: dict[str, dict[str, object]] = {
    "paper": {},
    "calibrated": {
        "plant.valve_gain": 3e-6,
        "controller.direction_aware_gain": True,
    },
    "retuned": {
        "plant.valve_gain": 3e-6,
        "controller.direction_aware_gain": True,
        "controller.k3": 3000.0,
        "controller.kd": 50.0,
    },
}

PRESETS = tuple(PRESET_OVERRIDES)

#: Section names of scenario files (:mod:`hydroknee.scenario`) accepted for Config's.
SECTION_ALIASES = {"simulation": "sim", "kinematics": "linkage"}


def apply_overrides(config: Config, overrides: dict[str, object]) -> Config:
    """Return ``config`` with dotted-key overrides applied and validated.

    Parameters
    ----------
    config : Config
        Base configuration.
    overrides : dict
        ``{"section.field": value}``; values are validated by the records' types.
        ``simulation.`` and ``kinematics.`` (the scenario files' names) are accepted for
        ``sim.`` and ``linkage.``.

    Raises
    ------
    KeyError
        For an unknown section or field.
    pydantic.ValidationError
        For a value of the wrong type or out of range.
    """
    data = config.model_dump()
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        section = SECTION_ALIASES.get(section, section)
        if section not in data or not isinstance(data[section], dict) or not name:
            raise KeyError(key)
        if name not in data[section]:
            raise KeyError(key)
        data[section][name] = value
    return Config.model_validate(data)


def get(name: str) -> Config:
    """The named preset (``paper``, ``calibrated`` or ``retuned``)."""
    if name not in PRESET_OVERRIDES:
        raise KeyError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")
    return apply_overrides(Config(), PRESET_OVERRIDES[name])
