"""Scenario files: one TOML file that fully describes a run.

A scenario has the sections ``[plant]``, ``[kinematics]``, ``[reference]``,
``[disturbance]``, ``[controller]``, ``[sensor]``, ``[input]``, ``[initial]``,
``[simulation]``, ``[output]`` and ``[validation]`` and the top-level keys
``schema_version`` (the layout of the file, :data:`SCHEMA_VERSION`), ``preset`` (the
named configuration that supplies every key the file leaves out) and ``description``.
:class:`Scenario` is a :class:`hydroknee.params.Config`, whose attributes are the first
nine sections by the same names, plus the last two and the top-level keys; every key's
unit is in its description, which :func:`to_toml` writes as a comment above the key.
The sections' former names ``[sim]`` and ``[linkage]`` (and keys ``sim.dt``,
``linkage.d1``) are still read, with a ``FutureWarning`` naming the new key;
:func:`upgrade_text` rewrites a file of an older layout. A field of a
record that is itself a record is a sub-table (``[controller.pid]``, whose dotted keys
have three parts: ``controller.pid.kp``); every function here takes keys of any depth.

Resolution order (:func:`resolve`, the one path for every caller): the base preset,
then the file, then ``--set KEY=VALUE`` overrides.
Values are validated strictly (a string where a number is expected is an error; a
``--set`` value is converted by the type of its key first). Every problem is collected,
so that one message reports all of them.

The hash of a scenario (:meth:`Scenario.sha256`) is the SHA-256 of its canonical form
(:meth:`Scenario.canonical_toml`): every key explicit, in a fixed order, no comments,
floats in their shortest round-trip representation. Two scenarios with the same hash
describe the same run.

``docs/scenarios.md`` documents the format; ``scenarios/paper.toml`` is a complete
example.

The package is split by job: :mod:`.problems` (what is wrong), :mod:`.records` (the
record), :mod:`.keys` (key documentation, hints, ``--set`` conversion),
:mod:`.resolve` (the one override applier), :mod:`.law_tables` (the law's table, a
discriminated union on the law's name), :mod:`.per_law` (per-law keys), :mod:`.toml_io` (files),
:mod:`.upgrade` (files of an older layout rewritten) and
:mod:`.loading` (a file loaded and fully validated in one call, above
:mod:`hydroknee.validation`; not imported here).
"""

from .keys import (all_keys, canonical_key, coerce, field_doc, field_range, section_record,
                   suggest_key)
from .problems import NO_VALUE, Problem, ScenarioError, ScenarioWarning, split
from .records import (CONFIG_SECTIONS, PROVENANCE_FILE, RESERVED_NAMES, SCENARIO_FILE,
                      SCHEMA_VERSION, SECTIONS, TOP_LEVEL, OutputParams, Scenario,
                      ValidationParams, controller_name)
from .resolve import Resolution, apply_overrides, resolve
from .per_law import for_law, unrun_law_keys, with_controller_overrides
from .toml_io import from_preset, load, parse_toml, raw_data, read_toml, to_toml
from .upgrade import upgrade_text

__all__ = ["Scenario", "OutputParams", "ValidationParams", "Problem", "ScenarioError",
           "ScenarioWarning", "split", "Resolution", "NO_VALUE", "SECTIONS", "CONFIG_SECTIONS",
           "SCHEMA_VERSION", "TOP_LEVEL", "upgrade_text", "load", "resolve",
           "apply_overrides", "from_preset", "to_toml", "read_toml", "parse_toml", "raw_data",
           "controller_name", "all_keys", "canonical_key", "coerce", "section_record",
           "suggest_key", "field_range", "field_doc", "SCENARIO_FILE", "PROVENANCE_FILE",
           "RESERVED_NAMES", "for_law", "unrun_law_keys", "with_controller_overrides"]
