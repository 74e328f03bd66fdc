"""Properties of the ladder's rungs for any command sequence: on the orifice rung with the
pressure clamp the pressures stay within [min_pressure, max_pressure]; with a command
limit the valve never sees more than the limit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hydroknee import simulate
from hydroknee.plant.cylinder import chamber_pressure
from hydroknee.plant.servo_valve import relief_pressure
from hydroknee.plant.valve import command_saturation
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee import layout as L
from hydroknee.sim.closed_loop import plant_rhs, plant_steps
from hydroknee.sim.packing import initial_state, pack

#: The physical-2026a preset's plant, the rod started mid-stroke, the disturbance on, the plant
#: step 1e-5 s.
PLANT = apply_overrides(get("physical-2026a"), {"initial.rod_position": -0.026, "simulation.dt": 1e-5})
P = pack(PLANT)
LO, HI = PLANT.plant.min_pressure, relief_pressure(PLANT.plant)

commands = st.lists(st.floats(-40.0, 40.0, allow_nan=False), min_size=1, max_size=12)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(commands, st.integers(20, 400), st.floats(0.0, 0.999))
def test_orifice_pressures_stay_within_the_clamp_for_any_command_sequence(us, hold, rand):
    """Any sequence of commands, each held for ``hold`` steps of 1e-5 s: the physical-2026a
    pressures never leave [min_pressure, max_pressure] and the pressure states never
    exceed the relief pressure, until the run ends or the rod reaches an end stop."""
    X = initial_state(PLANT)
    r = np.full(1, rand)
    step = 0
    for u in us:
        st_ = plant_steps(X, u, P, r, step, hold, 10 ** 6, 10 ** 6)
        for i in (L.PB, L.PS):
            assert X[i] <= HI
            assert LO <= chamber_pressure(X[i], 1.0, LO, HI) <= HI
        if st_ != L.OK:
            break
        step += hold


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False), st.floats(0.1, 50.0),
       st.floats(-0.5, 0.5), st.floats(0.5e6, 13e6), st.floats(0.5e6, 13e6))
def test_the_valve_never_sees_more_than_the_limit(u, limit, vp, Pb, Ps):
    """With ``command_limit`` the plant's rates under any command equal those under the
    command clipped to the limit: the valve receives the clipped command, whatever it
    is asked for (on both valves)."""
    assert abs(command_saturation(u, limit)) <= limit
    for model in ("paper", "orifice"):
        cfg = apply_overrides(PLANT, {"plant.command_limit": limit, "plant.valve_model": model})
        p = pack(cfg)
        X = initial_state(cfg)
        X[L.VP], X[L.PB], X[L.PS] = vp, Pb, Ps
        dA, dB = np.zeros_like(X), np.zeros_like(X)
        plant_rhs(X, u, 0.3, -0.2, p, dA)
        plant_rhs(X, max(-limit, min(limit, u)), 0.3, -0.2, p, dB)
        np.testing.assert_array_equal(dA, dB)


def test_logged_valve_command_is_saturated_and_the_time_counted():
    """A law that asks for more than 10 V (the retuned gains on the paper's valve with
    a 10 V limit need 65 V): the logged u exceeds the limit, u_valve never does, and the
    saturation time is the time |u_valve before the clip| > 10 V."""
    cfg = apply_overrides(get("retuned"), {"plant.command_limit": 10.0, "simulation.duration": 0.3,
                                          "simulation.log_every": 1})
    r = simulate(cfg, "sf")
    s = r.series
    assert np.max(np.abs(s["u"])) > 10.0
    assert np.max(np.abs(s["u_valve"])) <= 10.0
    sat = np.sum(np.abs(s["u"][:-1]) > 10.0) * cfg.simulation.dt  # no delay: u_valve = u
    assert sat > 0.0
    assert r.metrics["saturation_time"] == pytest.approx(sat, rel=1e-9)
