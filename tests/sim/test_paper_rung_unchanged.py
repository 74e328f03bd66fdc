"""The paper's rung is unchanged by the fidelity ladder.

Two comparisons:

- against the previous implementation (the kernel before the ladder's rungs existed,
  commit 376f18a): metrics, final states and the RMS of six logged series of five runs,
  recorded with that implementation, compared within a tolerance derived from the
  loop's own sensitivity (below). A recorded floating-point value is not portable bit
  for bit: another CPU's libm rounds a sine or an exponential the other way in the last
  bit, and the loop carries that difference on;
- within this one, bit for bit (same machine, one process): a run with every new key
  set to a value at which its kernel is the identity (a command limit never reached, a
  pressure clamp whose bounds the pressures never reach, the paper's valve model)
  against the same run with the keys at their paper defaults (the dispatch's paper
  branch).

The tolerance. Two runs that differ in the last bits are two runs of one loop from
slightly different states. How far such a difference travels is measured here, on the
machine that runs the test: each case is run again with its initial chamber pressure
``Pb(0)`` raised and ``Ps(0)`` lowered by a relative 1e-15 (about five units in the last
place), and ``s`` is the largest relative change this makes in any compared quantity or
in any logged series (relative to the series' largest magnitude), and at least 1e-15.
A CPU that rounds differently perturbs the run not once but at many of its N steps
(N = 30 000-50 000 here), each time by at most one unit in the last place (1.1e-16),
with signs that do not conspire: summed like a random walk this is sqrt(N) * 1.1e-16 =
2.5e-14 at most, 25 times the 1e-15 perturbation; a perturbation that enters after
the start is covered too, since the series' largest change is taken over the whole run.
The tolerance is ``TOLERANCE_FACTOR = 100`` times ``s``, four times that estimate:
measured, the values recorded on another machine differ from this one's by up to
0.97 s (retuned-of-10khz-delay-noise, ZHAT; retuned-of 0.69 s), while a relative change
of 1e-9 in the bulk modulus moves every case by 2.6 to 2000 times the tolerance. A
recorded value of exactly 0 (a state the controller does not have) must stay exactly 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee import layout as L
from hydroknee.control import law

#: Recorded with the implementation of commit 376f18a: (preset, controller, overrides);
#: rms_z1 and max_abs_u, four final state entries, and the RMS over the log of the series
#: x1, Pb, Ps, u, u_valve, z1 (float.hex, no rounding). The scalars were recorded on the
#: machine the commit was made on; the series' RMS by running that commit's code on
#: another, where its series, metrics and states were bit-identical to this code's.
RECORDED = {
    "paper-sf": (
        ("paper", "sf", {"simulation.duration": 0.3}),
        {"rms_z1": "0x1.fcd1026743c14p-7", "max_abs_u": "0x1.3fbed3fac6f34p-2"},
        {"XP": "0x1.2182c992790d2p-12", "PB": "0x1.ce802c349b0b4p+20",
         "ZHAT": "-0x1.a894adac8fcf0p+2", "W2": "0x0.0p+0"},
        {"x1": "0x1.57bbd9bcbce81p-13", "Pb": "0x1.2d598a82a3b77p+21",
         "Ps": "0x1.49f06dcdd8d6bp+22", "u": "0x1.8751ecb4b40dap-5",
         "u_valve": "0x1.8751ecb4b40dap-5", "z1": "0x1.fe7786526bab4p-7"}),
    "retuned-of": (
        ("retuned", "of", {"simulation.duration": 0.5}),
        {"rms_z1": "0x1.d5ec94823ca0ep-7", "max_abs_u": "0x1.dc0c1d66cbf4dp+4"},
        {"XP": "-0x1.2835beeb5c4d7p-5", "PB": "0x1.11886117b2b0ap+20",
         "ZHAT": "0x1.8f40d4203cf72p+2", "W2": "-0x1.2092ab3529970p-14"},
        {"x1": "0x1.c8e94414ca744p-7", "Pb": "0x1.0612fcc407d00p+21",
         "Ps": "0x1.2e86e41ecf602p+22", "u": "0x1.4d1366fd5d8b4p+4",
         "u_valve": "0x1.4d1366fd5d8b4p+4", "z1": "0x1.d70c29decce7fp-7"}),
    "retuned-sf-noblf-continuous": (
        ("retuned", "sf-noblf", {"simulation.duration": 0.3, "controller.sample_period": 0.0}),
        {"rms_z1": "0x1.2fbdffc034b55p-6", "max_abs_u": "0x1.3d41699d55f89p+5"},
        {"XP": "0x1.63dee57b6de94p-7", "PB": "0x1.c4096d6ffc25dp+20",
         "ZHAT": "-0x1.0c9759e447aedp+1", "W2": "0x0.0p+0"},
        {"x1": "0x1.72889e94661e5p-7", "Pb": "0x1.314ee87fed3bep+21",
         "Ps": "0x1.471250efde82cp+22", "u": "0x1.15c0e6887ec9bp+4",
         "u_valve": "0x1.15c0e6887ec9bp+4", "z1": "0x1.30481406e61c0p-6"}),
    "retuned-of-10khz-delay-noise": (
        ("retuned", "of", {"simulation.duration": 0.5, "controller.sample_period": 1e-4,
                           "controller.delay_samples": 1, "sensor.position_noise": 1e-6,
                           "sensor.pressure_noise": 1e4}),
        {"rms_z1": "0x1.46e09d0ebdff2p-6", "max_abs_u": "0x1.ec344be0e4cc3p+14"},
        {"XP": "0x1.1a3186c307a56p-6", "PB": "0x1.59f2e165e5124p+25",
         "ZHAT": "-0x1.d7d0f5eea77bcp+7", "W2": "0x1.2b32364da2b90p-9"},
        {"x1": "0x1.5314faf762e6ap-7", "Pb": "0x1.75611834ca7e4p+25",
         "Ps": "0x1.287b829641ae8p+28", "u": "0x1.519b82389082bp+11",
         "u_valve": "0x1.2559dd6e6cc64p+11", "z1": "0x1.49b8e9d644d66p-6"}),
    "calibrated-of-nodob": (
        ("calibrated", "of-nodob", {"simulation.duration": 0.5}),
        {"rms_z1": "0x1.11ca4f45cd158p-6", "max_abs_u": "0x1.c557d7659c3bbp+0"},
        {"XP": "0x1.11a4a7672b2a4p-19", "PB": "0x1.6941e986381afp+21",
         "ZHAT": "0x0.0p+0", "W2": "-0x1.1b4c8ce6e2852p-22"},
        {"x1": "0x1.6e7a2b3dc9b95p-18", "Pb": "0x1.70cb370432e77p+21",
         "Ps": "0x1.a4280705ea889p+22", "u": "0x1.1ea8761576687p-1",
         "u_valve": "0x1.1ea8761576687p-1", "z1": "0x1.12e5000a6e7a7p-6"}),
}

SERIES = ("x1", "Pb", "Ps", "u", "u_valve", "z1")
#: The perturbation of the initial pressures, relative (see the module docstring).
PERTURBATION = 1e-15
#: The tolerance in units of the measured sensitivity (see the module docstring).
TOLERANCE_FACTOR = 100.0


def _quantities(r) -> dict[str, float]:
    q = {"rms_z1": r.metrics["rms_z1"], "max_abs_u": r.metrics["max_abs_u"]}
    index = {"XP": L.XP, "PB": L.PB, "ZHAT": law.ZHAT, "W2": law.W2}
    q.update({key: float(r.final_state[i]) for key, i in index.items()})
    q.update({f"rms({name})": float(np.sqrt(np.mean(np.asarray(r.series[name]) ** 2)))
              for name in SERIES})
    return q


def _relative(a: float, b: float) -> float:
    return abs(a - b) / abs(b) if b != 0.0 else (0.0 if a == 0.0 else np.inf)


def sensitivity(config, controller, run) -> float:
    """``s`` of the module docstring: the largest relative change that perturbing the
    initial pressures by :data:`PERTURBATION` makes in the run (at least that)."""
    base = _quantities(run)
    s = 0.0
    for key, sign in (("pressure_b", 1.0), ("pressure_s", -1.0)):
        value = getattr(config.initial, key)
        moved = value * (1.0 + sign * PERTURBATION)
        assert moved != value  # the perturbation is not lost to rounding
        other = simulate(apply_overrides(config, {f"initial.{key}": moved}), controller,
                         validate=False)
        for name, v in _quantities(other).items():
            if base[name] != 0.0:
                s = max(s, _relative(v, base[name]))
        for name in SERIES:
            a, b = np.asarray(run.series[name]), np.asarray(other.series[name])
            assert a.shape == b.shape, name
            s = max(s, float(np.max(np.abs(a - b)) / np.max(np.abs(a))))
    assert s > 0.0  # the loop carries the perturbation on: the measurement is not vacuous
    return max(s, PERTURBATION)


@pytest.mark.parametrize("name", list(RECORDED))
def test_paper_rung_matches_the_previous_implementation(name):
    (preset, controller, overrides), metrics, state, series = RECORDED[name]
    config = apply_overrides(get(preset), overrides)
    # as recorded, whatever validation says (it refuses the 10 kHz output feedback now)
    r = simulate(config, controller, validate=False)
    tolerance = TOLERANCE_FACTOR * sensitivity(config, controller, r)
    got = _quantities(r)
    recorded = {**metrics, **state, **{f"rms({k})": v for k, v in series.items()}}
    for key, text in recorded.items():
        value = float.fromhex(text)
        if value == 0.0:
            assert got[key] == 0.0, key
        else:
            assert _relative(got[key], value) <= tolerance, (key, got[key], value, tolerance)
    # the paper's plant has no spool dynamics: the spool states stay at rest
    assert r.final_state[L.XSP] == 0.0 and r.final_state[L.VSP] == 0.0


def test_identity_settings_of_the_new_kernels_take_the_paper_branch():
    """The retuned state-feedback loop (pressures 0.8-14 MPa over this run) with a
    command limit of 1 kV, the pressure clamp at [0, 1 GPa] and zero friction: the same
    bits as with the keys at their paper defaults."""
    base = apply_overrides(get("retuned"), {"simulation.duration": 0.4, "simulation.log_every": 10})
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
