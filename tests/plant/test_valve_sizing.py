"""The sized valve's two keys: the null leakage of a zero-lapped spool (its flow at null and
its pressure gain against the hand calculation of the underlapped orifice bridge) and the
spool's slew rate (a large step ramps at the rate)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from hydroknee import layout as L
from hydroknee import simulate
from hydroknee.params import Config
from hydroknee.plant.servo_valve import (null_pressure_gain, orifice_flows, underlap,
                                         underlapped_flows)
from hydroknee.scenario import apply_overrides
from hydroknee.sim.closed_loop import plant_steps
from hydroknee.sim.packing import initial_state, pack

QN = 2.0 / 60000.0  # 2 L/min per land [m^3/s]
DPN = 3.5e6
PSUP, PT = 7e6, 1e5
QL = 0.2 / 60000.0  # 0.2 L/min at null [m^3/s]
INV = 1.0 / math.sqrt(DPN)


def _plant(**extra):
    keys = {"plant.valve_model": "orifice", "plant.command_limit": 10.0,
            "plant.supply_pressure": PSUP, "plant.tank_pressure": PT,
            "plant.rated_flow": QN, "plant.rated_pressure_drop": DPN,
            "plant.deadband_upper": 0.0, "plant.deadband_lower": 0.0,
            "plant.null_leakage": QL}
    keys.update(extra)
    return apply_overrides(Config(), keys)


def test_underlap_by_hand():
    """u0 = QL / (2 QN sqrt((Psup - Pt)/(2 dpN))): QL = 0.2 L/min, QN = 2 L/min per land,
    Psup - Pt = 6.9 MPa, dpN = 3.5 MPa: sqrt(6.9 / 7) = 0.9928310, so
    u0 = 0.05 / 0.9928310 = 0.05036103; without leakage 0."""
    assert underlap(_plant().plant) == pytest.approx(0.05036103, rel=1e-6)
    assert underlap(_plant(**{"plant.null_leakage": 0.0}).plant) == 0.0


def test_flow_at_null_is_the_null_leakage():
    """Spool centred, both chambers at mid-pressure 3.55 MPa, laminar region negligible
    (delta = 1 Pa): each of the two paths supply -> chamber -> tank passes
    QN u0 sqrt(3.45 MPa / 3.5 MPa), the two together QL; no flow into either chamber."""
    u0 = underlap(_plant().plant)
    mid = 0.5 * (PSUP + PT)
    Qb, Qs, Qsup = underlapped_flows(0.0, u0, mid, mid, PSUP, PT, QN, INV, 1.0)
    assert Qsup == pytest.approx(QL, rel=1e-9)
    assert abs(Qb) < 1e-12 * QL and abs(Qs) < 1e-12 * QL
    # by hand: 2 * 3.33333e-5 * 0.0503610 * sqrt(3.45 / 3.5) = 3.33333e-6 m^3/s
    assert Qsup == pytest.approx(2 * QN * 0.05036103 * math.sqrt(3.45 / 3.5), rel=1e-6)


def test_pressure_gain_at_null_against_the_hand_calculation():
    """Blocked chambers (Qb = Qs = 0) at a small opening x: the bridge's pressure
    Pb(x) solves (u0 + x) sqrt(Psup - Pb) = (u0 - x) sqrt(Pb - Pt); its slope at null is
    (Psup - Pt)/u0 = 6.9 MPa / 0.0503610 = 137.01 MPa per unit opening, the load
    pressure's twice that, and per volt (E(limit) = 10 V) 27.40 MPa/V."""
    u0 = underlap(_plant().plant)
    h = 1e-4 * u0

    def blocked(x, side):
        def f(P):
            Qb, Qs, _ = underlapped_flows(x, u0, P, P, PSUP, PT, QN, INV, 1.0)
            return Qb if side == "b" else Qs
        return brentq(f, PT + 1.0, PSUP - 1.0, xtol=1e-6)

    dPb = (blocked(h, "b") - blocked(-h, "b")) / (2 * h)
    dPs = (blocked(h, "s") - blocked(-h, "s")) / (2 * h)
    assert dPb == pytest.approx(137.01e6, rel=1e-4)
    assert dPs == pytest.approx(-137.01e6, rel=1e-4)
    assert (dPb - dPs) / 10.0 == pytest.approx(27.40e6, rel=1e-3)
    assert null_pressure_gain(_plant().plant) == pytest.approx((dPb - dPs) / 10.0, rel=1e-4)
    assert null_pressure_gain(_plant(**{"plant.null_leakage": 0.0}).plant) == math.inf


@pytest.mark.parametrize("x", [0.3, -0.6, 1.0])
def test_beyond_the_underlap_the_flows_are_the_critically_lapped_valves(x):
    """With |x| >= u0 the return land of each path is shut: the flows are
    :func:`orifice_flows`' (here to the round-off of a different product order); the
    supply port's flow is the flow into b extending, out of s (-Qs) retracting."""
    u0 = 0.05
    Qb, Qs, Qsup = underlapped_flows(x, u0, 4e6, 1.5e6, PSUP, PT, QN, INV, 3e5)
    rb, rs = orifice_flows(min(x + u0, 1.0) if x > 0 else max(x - u0, -1.0),
                           4e6, 1.5e6, PSUP, PT, QN, INV, 3e5)
    assert Qb == pytest.approx(rb, rel=1e-14) and Qs == pytest.approx(rs, rel=1e-14)
    assert Qsup == pytest.approx(Qb if x > 0 else -Qs, rel=1e-14)
    zero = underlapped_flows(x, 0.0, 4e6, 1.5e6, PSUP, PT, QN, INV, 3e5)
    np.testing.assert_allclose(zero[:2], orifice_flows(x, 4e6, 1.5e6, PSUP, PT, QN, INV, 3e5),
                               rtol=1e-14)


def test_the_supply_energy_at_null_is_the_leakage_power():
    """Open loop at 0 V, equal areas (a through rod) at mid-pressure, no seal leakage, no
    disturbance: the rod stays at rest, the chambers at mid-pressure, and the supply
    delivers QL at Psup - Pt throughout: E = 6.9 MPa * 3.3333e-6 m^3/s * 0.2 s = 4.6 J
    (the laminar width 3e5 Pa lowers each land's flow by 1 - (1 + (0.3/3.45)^2)^(-1/4),
    0.19 %)."""
    mid = 0.5 * (PSUP + PT)
    cfg = _plant(**{"plant.area_s": 7e-4, "plant.volume_s": 92e-6,
                    "plant.internal_leakage": 0.0, "plant.external_leakage": 0.0,
                    "disturbance.scale": 0.0, "controller.sample_period": 1e-3,
                    "initial.pressure_b": mid, "initial.pressure_s": mid,
                    "input.kind": "constant", "input.offset": 0.0,
                    "simulation.duration": 0.2})
    r = simulate(cfg, "open-loop", validate=False)
    m = r.metrics
    assert not m["stopped_early"]
    laminar = (1 + (3e5 / 3.45e6) ** 2) ** -0.25
    assert m["supply_energy"] == pytest.approx(6.9e6 * QL * 0.2 * laminar, rel=1e-6)
    assert np.ptp(r.series["Pb"]) < 1.0 and np.ptp(r.series["x1"]) < 1e-12


def _spool_step(rate, u=8.0, f=200.0, zeta=0.7, steps=2000):
    """The spool's position after a command step of ``u`` V from rest, every 1e-5 s."""
    cfg = apply_overrides(Config(), {"plant.spool_bandwidth": f, "plant.spool_damping": zeta,
                                     "plant.spool_slew_rate": rate, "disturbance.scale": 0.0,
                                     "plant.deadband_upper": 20.0,
                                     "plant.deadband_lower": 20.0})
    p = pack(cfg)
    X = initial_state(cfg)
    t, y, v = [], [], []
    for k in range(steps):
        assert plant_steps(X, u, p, np.zeros(1), k, 1, 3000, 3000) == L.OK
        t.append((k + 1) * 1e-5)
        y.append(X[L.XSP])
        v.append(X[L.VSP])
    return np.array(t), np.array(y), np.array(v)


def test_a_large_step_ramps_at_the_slew_rate():
    """Spool at 200 Hz, zeta = 0.7, 8 V step, slew rate 2000 V/s: unlimited, the spool
    would reach about 0.6 x 8 V x 2 pi 200 Hz = 6000 V/s. Limited, it accelerates to
    2000 V/s within 8 V w^2 t = 2000 V/s, t = 0.16 ms, then ramps at exactly that rate
    (xs(t2) - xs(t1) = 2000 V/s (t2 - t1)) until the lag's restoring term w^2 (u - xs)
    falls below its damping 2 zeta w 2000 V/s, i.e. 8 V - xs < 2.23 V; it reaches half
    the step at 4 V / 2000 V/s = 2 ms plus half the acceleration time, and settles at
    8 V without wind-up."""
    t, y, v = _spool_step(2000.0)
    ramp = (t > 0.5e-3) & (t < 2.5e-3)
    slope = np.diff(y[ramp]) / np.diff(t[ramp])
    np.testing.assert_allclose(slope, 2000.0, rtol=1e-9)
    t50 = t[np.argmax(y >= 4.0)]
    assert 2e-3 < t50 < 2e-3 + 0.2e-3
    assert np.max(np.abs(np.diff(y) / 1e-5)) <= 2000.0 * (1 + 1e-9)
    assert y[-1] == pytest.approx(8.0, abs=1e-3)
    assert y.max() < 8.0 * 1.05  # the unlimited lag overshoots by 4.6 %


def test_a_small_step_is_below_the_slew_rate():
    """A 0.1 V step peaks at about 0.6 x 0.1 V x 1257 rad/s = 76 V/s, below 2000 V/s:
    the limit does not act, and the response is the unlimited lag's bit for bit."""
    _, y, _ = _spool_step(2000.0, u=0.1, steps=300)
    _, y0, _ = _spool_step(0.0, u=0.1, steps=300)
    np.testing.assert_array_equal(y, y0)
