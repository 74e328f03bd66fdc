"""Shared configurations and helpers of the hydroknee test suite."""

from __future__ import annotations

import numpy as np
import pytest

from hydroknee.params import (
    Config,
    ControllerParams,
    DisturbanceParams,
    LinkageParams,
    PlantParams,
    SimParams,
)
from hydroknee.control.law import BacksteppingParams
from hydroknee.plant.linkage import geometry


def make_config(base: Config | None = None, **sections) -> Config:
    """``base`` (default: the paper preset) with fields of its sections replaced.

    ``make_config(plant={"valve_gain": 3e-6}, simulation={"duration": 0.1})``; a table
    of a section as a dict of its own, ``controller={"backstepping": {"k1": 5.0}}``.
    """
    config = base if base is not None else Config()
    update = {}
    for name, fields in sections.items():
        if name not in Config.model_fields:
            raise ValueError(f"no section {name!r}; sections: {', '.join(Config.model_fields)}")
        update[name] = _copy(getattr(config, name), fields, name)
    return config.model_copy(update=update)


def _copy(record, fields: dict, where: str):
    """``record`` with ``fields`` replaced (a dict for a sub-record); an unknown name is
    an error, not an attribute no code reads."""
    out = {}
    for key, value in fields.items():
        if key not in type(record).model_fields:
            raise ValueError(f"{where} has no field {key!r}")
        current = getattr(record, key)
        out[key] = (_copy(current, value, f"{where}.{key}")
                    if isinstance(value, dict) and hasattr(current, "model_copy") else value)
    return record.model_copy(update=out)


def nominal_config(duration=0.2, dt=1e-5, log_every=100, **sections) -> Config:
    """The nominal closed loop: no deadband, no disturbance, no leakage, continuous
    control, direction-aware gain, ``kv = 3e-6`` and the re-chosen gains of the
    earlier reconstruction's fifth finding (docs/reproduction.md) (``k3 = 3000``, ``kd = 50``).

    Under state feedback the right-hand side is then smooth across zero velocity: the
    command divides by ``tau g`` exactly when the valve delivers ``tau kv u``, so both
    flow branches of (3) give the same ``Qb`` and ``Qs``. The convergence and
    cross-check tests rely on that.
    """
    base = Config(
        plant=PlantParams(valve_gain=3e-6, deadband_upper=0.0, deadband_lower=0.0,
                          internal_leakage=0.0, external_leakage=0.0),
        disturbance=DisturbanceParams(scale=0.0),
        controller=ControllerParams(backstepping=BacksteppingParams(
            direction_aware_gain=True, k3=3000.0, kd=50.0), sample_period=0.0),
        simulation=SimParams(duration=duration, dt=dt, log_every=log_every),
    )
    return make_config(base, **sections)


def retuned_config(duration=0.2, dt=1e-5, log_every=100, **sections) -> Config:
    """The earlier reconstruction's fifth finding (docs/reproduction.md): the published plant (deadband, leakage, disturbance)
    with ``kv = 3e-6``, ``k3 = 3000``, ``kd = 50`` and the direction-aware gain."""
    base = Config(
        plant=PlantParams(valve_gain=3e-6),
        controller=ControllerParams(backstepping=BacksteppingParams(
            direction_aware_gain=True, k3=3000.0, kd=50.0)),
        simulation=SimParams(duration=duration, dt=dt, log_every=log_every),
    )
    return make_config(base, **sections)


@pytest.fixture(scope="session")
def geom():
    """Linkage geometry of the paper preset."""
    return geometry(LinkageParams())


@pytest.fixture(scope="session")
def plant():
    """Plant parameters of Table 1 (with the reconstruction's kv and leakage)."""
    return PlantParams()


@pytest.fixture
def rng():
    """A seeded generator for test inputs."""
    return np.random.default_rng(20220101)


@pytest.fixture(scope="session")
def make():
    """:func:`make_config` as a fixture."""
    return make_config


@pytest.fixture(scope="session")
def nominal():
    """:func:`nominal_config` as a fixture."""
    return nominal_config


@pytest.fixture(scope="session")
def retuned():
    """:func:`retuned_config` as a fixture."""
    return retuned_config


# CI explores the same property-test examples on every run (derandomize); local runs
# draw new ones, which is how edge cases are found.
import os as _os

from hypothesis import settings as _hyp_settings

_hyp_settings.register_profile("ci", derandomize=True, database=None)
if _os.environ.get("CI"):
    _hyp_settings.load_profile("ci")
