"""The shared slots that hold a scenario key's value as it is (hydroknee.layout.KEYED),
the one table sim.packing.pack fills them from."""

from __future__ import annotations

import math

import pytest

from hydroknee import layout as L
from hydroknee.params import Config
from hydroknee.scenario import ScenarioError, apply_overrides
from hydroknee.scenario.keys import all_keys, key_annotation
from hydroknee.sim.packing import pack


def test_every_keyed_slot_is_a_shared_slot_of_one_scenario_key():
    keys = set(all_keys())
    assert [k for k in L.KEYED.values() if k not in keys] == []
    assert len(set(L.KEYED.values())) == len(L.KEYED)  # no key in two slots
    assert all(0 <= slot < L.LAW0 for slot in L.KEYED)


def _candidates(key, value):
    """Values of ``key`` other than its default: a bool flipped, an integer plus one, a
    number scaled up or down or, from 0, a small positive one (the first its range
    accepts is used)."""
    if isinstance(value, bool):
        return [not value]
    if key_annotation(key) is int:
        return [value + 1]
    return [0.0137] if value == 0 else [value * 1.37, value * 0.73]


@pytest.mark.parametrize("slot, key", sorted(L.KEYED.items()), ids=lambda x: str(x))
def test_pack_puts_each_keys_value_in_its_own_slot(slot, key):
    """Changing the key moves its slot to the new value: pack reads each keyed slot from
    its key and from nothing else (the derived values after it do not overwrite one).
    Which physical quantity each slot is, is the kernels' tests' to show."""
    base = Config().model_copy(update={"simulation": Config().simulation.model_copy(
        update={"dt": 1e-5})})
    section, _, name = key.partition(".")
    value = getattr(getattr(base, section), name)
    extra = {"simulation.dt": 1e-5}
    candidates = _candidates(key, value)
    if key == "simulation.dt":
        candidates, extra = [2e-5], {}
    if key == "controller.delay_samples":
        extra["controller.sample_period"] = 1e-4
    for new in candidates:
        try:
            cfg = apply_overrides(base, {**extra, key: new})
            break
        except ScenarioError:
            continue
    else:
        pytest.fail(f"no other value of {key} is accepted: {candidates}")
    p = pack(cfg)
    assert p[slot] == float(new), (key, p[slot], new)
    assert math.isfinite(p[slot])
