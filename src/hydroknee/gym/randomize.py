"""Domain randomisation: an episode's parameters drawn from the sweep's distributions.

``reset(options={"randomize": spec})`` takes ``spec`` in the form of a sweep's
``[random]`` entries (:mod:`hydroknee.sweep.distributions`), one distribution per
dotted key::

    {"plant.mass": {"dist": "uniform", "relative": 0.2},
     "plant.bulk_modulus": {"dist": "lognormal", "median": 9e8, "sigma": 0.1},
     "sensor.velocity": {"dist": "choice", "values": ["exact", "difference"]}}

Each key is parsed by :func:`hydroknee.sweep.distributions.parse` against the
environment's base scenario (``relative`` bounds are around its value) and drawn once per
episode by :func:`hydroknee.sweep.distributions.draw` from the stream of the episode's
seed and the key: the same episode seed draws the same values, and a key's draw does not
depend on the other keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..scenario import CONFIG_SECTIONS, Problem, ScenarioError, canonical_key
from ..scenario.keys import key_annotation, key_value, unknown_key
from ..sweep import distributions as D

#: Keys an episode draws itself: the seed of its disturbance and noise.
RESERVED = {"simulation.seed": "the episode's seed (reset(seed=...)), or options['set']"}


def parse_spec(spec: Mapping[str, Any], base) -> list[tuple[str, D.Distribution]]:
    """The distributions of a randomisation spec, in the spec's order.

    Parameters
    ----------
    spec : mapping
        ``{dotted key: distribution table}``.
    base : Scenario
        The environment's base scenario.

    Returns
    -------
    list of (str, Distribution)
        Canonical keys and their distributions.

    Raises
    ------
    ScenarioError
        Every unknown key, reserved key and invalid distribution, each named
        ``randomize.<key>``.
    """
    if not isinstance(spec, Mapping):
        raise ScenarioError([Problem("randomize", spec, "a mapping {key: {dist = ...}}",
                                     "options['randomize'] must name distributions by key")])
    problems, out = [], []
    for raw_key, table in spec.items():
        key = canonical_key(str(raw_key))
        if key is None:
            sec = str(raw_key).partition(".")[0]
            problems.append(unknown_key(str(raw_key), table, sec if sec in CONFIG_SECTIONS
                                        else None).within("in options['randomize']"))
            continue
        if key.partition(".")[0] not in CONFIG_SECTIONS:
            problems.append(Problem(str(raw_key), table, "a key of the simulated "
                                    "configuration", "not a configuration key (in "
                                    "options['randomize'])"))
            continue
        if key in RESERVED:
            problems.append(Problem(str(raw_key), table, f"set it with {RESERVED[key]}",
                                    "the environment draws it per episode"))
            continue
        dist, errs = D.parse(key, table, key_value(base, key), key_annotation(key))
        problems += errs
        if dist is not None:
            out.append((key, dist))
    if problems:
        raise ScenarioError(problems)
    return out


def draw_values(parsed: list[tuple[str, D.Distribution]], seed: int) -> dict[str, Any]:
    """One draw of every key for the episode seed ``seed``, as ``--set``-style overrides
    (numbers as Python floats, choices as their values)."""
    out = {}
    for key, dist in parsed:
        value = D.draw(dist, 1, seed, key)[0]
        out[key] = float(value) if key_annotation(key) is float else _plain(value)
    return out


def _plain(value):
    return value.item() if hasattr(value, "item") else value


__all__ = ["parse_spec", "draw_values", "RESERVED"]
