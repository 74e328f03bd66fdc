"""The cavitation floor and the relief valve: a sealed chamber's pressure against the
closed form of mass conservation, the floor never crossed, the relief never exceeded."""

import math

import numpy as np

from hydroknee import simulate
from hydroknee.params import Config
from hydroknee.plant.cylinder import chamber_pressure, relief_rate
from hydroknee.scenario import apply_overrides

BETA = 0.9e9


def _sealed(clamp, **extra):
    """A sealed cylinder: the orifice valve held closed at 0 V (inside its overlap), no
    leakage, a 5 Hz force of 3 kN amplitude on the rod (fe_sin = 300 m/s^2 x 10 kg),
    chamber b starting at 0.5 MPa (Ps in equilibrium with it)."""
    return apply_overrides(Config(), {
        "plant.valve_model": "orifice", "plant.command_limit": 10.0,
        "plant.supply_pressure": 14e6, "plant.tank_pressure": 1e5,
        "plant.rated_flow": 3.3333e-4, "plant.internal_leakage": 0.0,
        "plant.external_leakage": 0.0, "plant.pressure_clamp": clamp,
        "plant.max_pressure": 1e9,
        "disturbance.fd_sin": 0.0, "disturbance.fd_cos": 0.0, "disturbance.fd_random": 0.0,
        "disturbance.fd_const": 0.0, "disturbance.fe_sin": 300.0, "disturbance.fe_cos": 0.0,
        "disturbance.fe_const": 0.0, "disturbance.frequency": 5.0,
        "initial.pressure_b": 0.5e6, "initial.pressure_s": 0.5e6 * 7.0 / 3.0,
        "controller.open_loop": True, "input.kind": "constant", "input.offset": 0.0,
        "simulation.duration": 0.4, "simulation.log_every": 10, **extra})


def test_sealed_chamber_follows_mass_conservation_and_never_crosses_the_floor():
    """Sealed chamber b holds a fixed liquid mass. Its pressure state obeys (2) with no
    flow, dP/dt = -beta Ab v / (Vb + Ab x), i.e. P* = P0 - beta ln(V(x)/V0): a function of
    the rod position alone. The physical pressure is max(P*, 0): whenever the chamber has
    expanded past the point where P* reaches 0 it holds vapour, and when it contracts the
    pressure rises only once the vapour is gone. So at every logged instant
    Pb = max(P0 - beta ln((Vb + Ab x)/(Vb + Ab x0)), 0): the clamp created no liquid."""
    cfg = _sealed(True)
    r = simulate(cfg)
    assert not r.stopped_early
    s = r.series
    pl = cfg.plant
    V = pl.volume_b + pl.area_b * s["x1"]
    V0 = pl.volume_b + pl.area_b * cfg.initial.rod_position
    star = 0.5e6 - BETA * np.log(V / V0)
    expected = np.maximum(star, 0.0)
    np.testing.assert_allclose(s["Pb"], expected, rtol=0, atol=2e2)  # [Pa] of ~MPa
    assert np.all(s["Pb"] >= 0.0) and np.all(s["Ps"] >= 0.0)
    # not vacuous: the chamber did cavitate, several times, and refilled in between
    m = r.metrics
    assert m["cavitation_time"]["b"] > 0.05 and m["first_cavitation_time"] is not None
    assert np.sum(np.diff((s["Pb"] == 0.0).astype(int)) == -1) >= 1
    assert m["min_pressure"] == 0.0


def test_a_plain_clamp_of_the_state_would_create_liquid():
    """Without the clamp the pressure goes negative (no vapour, liquid in tension); the
    liquid-content state returns the same pressure at the same rod position. Clamping
    the state itself at 0 instead (Hopsan's way) gives, after a cavity collapses, a
    pressure above the mass-conserving one: the step below shows the size of that
    error, which the implemented clamp does not have."""
    free = simulate(_sealed(False))
    s = free.series
    assert s["Pb"].min() < -1e5  # it would have been in tension
    # the liquid-content state is the unclamped pressure, bit for bit the same trajectory
    # as long as nothing else differs: compare the positions while P* >= 0
    clamped = simulate(_sealed(True)).series
    first = int(np.argmax((s["Pb"] < 0.0) | (s["Ps"] < 0.0)))
    assert first > 10
    np.testing.assert_array_equal(clamped["x1"][:first], s["x1"][:first])
    # the naive clamp: integrate dP = -beta dV/V from 0 after the cavity collapses
    V = 92e-6 + 7e-4 * clamped["x1"]
    naive = np.empty_like(V)
    P = 0.5e6
    naive[0] = P
    for k in range(1, V.size):
        P = max(P - BETA * math.log(V[k] / V[k - 1]), 0.0)
        naive[k] = P
    assert np.max(naive - clamped["Pb"]) > 1e5  # it would have created liquid


def test_relief_valve_holds_the_ceiling():
    """A 1.5 kN force with chamber b cavitated needs 5 MPa in chamber s; with the relief
    at 4.5 MPa chamber s never exceeds it (in the log and in the metrics), spends time at
    it, and the rod yields (the relief's flow leaves chamber s)."""
    cfg = _sealed(True, **{"plant.max_pressure": 4.5e6, "disturbance.fe_sin": 150.0})
    # validation refuses a relief below the supply (it bleeds the supply); here that is
    # the point: the sealed cylinder's chamber s must meet the ceiling
    r = simulate(cfg, validate=False)
    assert not r.stopped_early
    assert r.series["Ps"].max() <= 4.5e6
    assert r.metrics["max_pressure"] <= 4.5e6
    assert r.metrics["relief_time"]["s"] > 0.01
    # without the relief the same run stays sealed: the rod returns to where it started
    sealed = simulate(_sealed(True, **{"disturbance.fe_sin": 150.0}))
    assert sealed.series["Ps"].max() > 4.5e6
    assert abs(r.series["x1"][-1]) > 10 * abs(sealed.series["x1"][-1])


def test_clamp_kernels():
    assert chamber_pressure(-5.0, 0.0, 0.0, 1.0) == -5.0       # no clamp: the state itself
    assert chamber_pressure(-5.0, 1.0, 0.0, 10.0) == 0.0
    assert chamber_pressure(12.0, 1.0, 0.0, 10.0) == 10.0
    assert chamber_pressure(4.0, 1.0, 0.0, 10.0) == 4.0
    assert relief_rate(10.0, 3.0, 1.0, 10.0) == 0.0            # at the ceiling, rising
    assert relief_rate(10.0, -3.0, 1.0, 10.0) == -3.0          # falling away from it
    assert relief_rate(10.0, 3.0, 0.0, 10.0) == 3.0            # no clamp
