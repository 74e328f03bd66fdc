"""The paper's rung is unchanged, bit for bit, by the fidelity ladder.

Two comparisons:

- against the previous implementation (the kernel before the ladder's rungs existed,
  commit 376f18a): the SHA-256 of six logged series and exact metrics and final states of
  five runs, recorded with that implementation (float.hex, no rounding);
- within this one: a run with every new key set to a value at which its kernel is the
  identity (a command limit never reached, a pressure clamp whose bounds the pressures
  never reach, the paper's valve model) against the same run with the keys at their
  paper defaults (the dispatch's paper branch).
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee.sim import layout as L

#: Recorded with the implementation of commit 376f18a: (preset, controller, overrides),
#: sha256 (first 32 hex digits) of the series x1, Pb, Ps, u, u_valve, z1 concatenated as
#: float64 bytes, rms_z1 and max_abs_u, and four final state entries.
RECORDED = {
    "paper-sf": (("paper", "sf", {"sim.duration": 0.3}),
                 "0208761c87c9323b25c9b25a2a10a0d0", "0x1.fcd1026743c14p-7",
                 "0x1.3fbed3fac6f34p-2",
                 {"XP": "0x1.2182c992790d2p-12", "PB": "0x1.ce802c349b0b4p+20",
                  "ZHAT": "-0x1.a894adac8fcf0p+2", "W2": "0x0.0p+0"}),
    "retuned-of": (("retuned", "of", {"sim.duration": 0.5}),
                   "3628bb338e0a5d66ab68e2caa5357a56", "0x1.d5ec94823ca0ep-7",
                   "0x1.dc0c1d66cbf4dp+4",
                   {"XP": "-0x1.2835beeb5c4d7p-5", "PB": "0x1.11886117b2b0ap+20",
                    "ZHAT": "0x1.8f40d4203cf72p+2", "W2": "-0x1.2092ab3529970p-14"}),
    "retuned-sf-noblf-continuous": (
        ("retuned", "sf-noblf", {"sim.duration": 0.3, "controller.sample_period": 0.0}),
        "3cee089d7765f5fbe8e0a343569d16eb", "0x1.2fbdffc034b55p-6", "0x1.3d41699d55f89p+5",
        {"XP": "0x1.63dee57b6de94p-7", "PB": "0x1.c4096d6ffc25dp+20",
         "ZHAT": "-0x1.0c9759e447aedp+1", "W2": "0x0.0p+0"}),
    "retuned-of-10khz-delay-noise": (
        ("retuned", "of", {"sim.duration": 0.5, "controller.sample_period": 1e-4,
                           "controller.delay_samples": 1, "sensor.position_noise": 1e-6,
                           "sensor.pressure_noise": 1e4}),
        "56a38acb9aa98a25ef65e9a8de7144bc", "0x1.46e09d0ebdff2p-6", "0x1.ec344be0e4cc3p+14",
        {"XP": "0x1.1a3186c307a56p-6", "PB": "0x1.59f2e165e5124p+25",
         "ZHAT": "-0x1.d7d0f5eea77bcp+7", "W2": "0x1.2b32364da2b90p-9"}),
    "calibrated-of-nodob": (("calibrated", "of-nodob", {"sim.duration": 0.5}),
                            "a96c7372f7dac542822d11a11564e452", "0x1.11ca4f45cd158p-6",
                            "0x1.c557d7659c3bbp+0",
                            {"XP": "0x1.11a4a7672b2a4p-19", "PB": "0x1.6941e986381afp+21",
                             "ZHAT": "0x0.0p+0", "W2": "-0x1.1b4c8ce6e2852p-22"}),
}

SERIES = ("x1", "Pb", "Ps", "u", "u_valve", "z1")


def _digest(series) -> str:
    h = hashlib.sha256()
    for name in SERIES:
        h.update(np.asarray(series[name], dtype=np.float64).tobytes())
    return h.hexdigest()[:32]


@pytest.mark.parametrize("name", list(RECORDED))
def test_paper_rung_matches_the_previous_implementation(name):
    (preset, controller, overrides), digest, rms, max_u, state = RECORDED[name]
    # as recorded, whatever validation says (it refuses the 10 kHz output feedback now)
    r = simulate(apply_overrides(get(preset), overrides), controller, validate=False)
    assert _digest(r.series) == digest
    assert r.metrics["rms_z1"] == float.fromhex(rms)
    assert r.metrics["max_abs_u"] == float.fromhex(max_u)
    for key, value in state.items():
        assert r.final_state[getattr(L, key)] == float.fromhex(value), key
    # the paper's plant has no spool dynamics: the spool states stay at rest
    assert r.final_state[L.XSP] == 0.0 and r.final_state[L.VSP] == 0.0


def test_identity_settings_of_the_new_kernels_take_the_paper_branch():
    """The retuned state-feedback loop (pressures 0.8-14 MPa over this run) with a
    command limit of 1 kV, the pressure clamp at [0, 1 GPa] and zero friction: the same
    bits as with the keys at their paper defaults."""
    base = apply_overrides(get("retuned"), {"sim.duration": 0.4, "sim.log_every": 10})
    a = simulate(base, "sf")
    b = simulate(apply_overrides(base, {
        "plant.command_limit": 1e3, "plant.pressure_clamp": True, "plant.min_pressure": 0.0,
        "plant.max_pressure": 1e9, "plant.coulomb_friction": 0.0,
        "plant.stribeck_friction": 0.0}), "sf")
    assert a.metrics["min_pressure"] > 0.0 and a.metrics["max_pressure"] < 1e9
    assert a.metrics["max_abs_u"] < 1e3
    for name in a.series:
        np.testing.assert_array_equal(a.series[name], b.series[name], err_msg=name)
    np.testing.assert_array_equal(a.final_state, b.final_state)
    assert b.metrics["saturation_time"] == 0.0 and b.metrics["cavitation_time"] == {"b": 0.0,
                                                                                      "s": 0.0}
