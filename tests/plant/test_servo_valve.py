"""The critically lapped servo valve: its orifice flows against hand calculations, the
laminar transition, the opening, the steady rod speed at full command against the
solution of the steady equations, and the spool's step response against its closed
form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from hydroknee import simulate
from hydroknee.params import Config
from hydroknee.plant.servo_valve import (linearised_flow_gains, model_valve_gain, orifice_flows,
                                         reg_root, spool_opening, steady_pressures)
from hydroknee.scenario import apply_overrides
from hydroknee import layout as L
from hydroknee.sim.closed_loop import plant_steps
from hydroknee.sim.packing import initial_state, pack

QN = 20.0 / 60000.0  # 20 L/min [m^3/s]
DPN = 3.5e6
PSUP, PT = 14e6, 1e5


# ---- the orifice flows ------------------------------------------------------------------

def test_orifice_flows_against_a_hand_calculation():
    """QN = 20 L/min = 3.3333e-4 m^3/s per land at 3.5 MPa, Psup = 14 MPa, Pt = 0.1 MPa,
    with the laminar region negligible (delta = 1 Pa):

    extending, x = 0.5, Pb = 4 MPa, Ps = 1.5 MPa:
        Qb = 3.3333e-4 * 0.5 * sqrt(10 / 3.5)  = 1.66667e-4 * 1.690309 = 2.817181e-4
        Qs = 3.3333e-4 * 0.5 * sqrt(1.4 / 3.5) = 1.66667e-4 * 0.632456 = 1.054093e-4
    retracting, x = -0.25, Pb = 4 MPa, Ps = 1.5 MPa:
        Qb = -8.33333e-5 * sqrt(3.9 / 3.5)  = -8.33333e-5 * 1.055597 = -8.796642e-5
        Qs = -8.33333e-5 * sqrt(12.5 / 3.5) = -8.33333e-5 * 1.889822 = -1.574852e-4
    a reversed drop, chamber b above supply, x = 0.5, Pb = 15 MPa:
        Qb = -1.66667e-4 * sqrt(1 / 3.5) = -1.66667e-4 * 0.534522 = -8.908708e-5 (into supply)
    """
    inv = 1.0 / math.sqrt(DPN)
    Qb, Qs = orifice_flows(0.5, 4e6, 1.5e6, PSUP, PT, QN, inv, 1.0)
    assert Qb == pytest.approx(2.817181e-4, rel=1e-6)
    assert Qs == pytest.approx(1.054093e-4, rel=1e-6)
    Qb, Qs = orifice_flows(-0.25, 4e6, 1.5e6, PSUP, PT, QN, inv, 1.0)
    assert Qb == pytest.approx(-8.796642e-5, rel=1e-6)
    assert Qs == pytest.approx(-1.574852e-4, rel=1e-6)
    Qb, _ = orifice_flows(0.5, 15e6, 1.5e6, PSUP, PT, QN, inv, 1.0)
    assert Qb == pytest.approx(-8.908708e-5, rel=1e-6)
    # a closed valve passes nothing, whatever the pressures
    assert orifice_flows(0.0, 4e6, 1.5e6, PSUP, PT, QN, inv, 3e5) == (0.0, 0.0)


def test_laminar_transition_limits():
    """r(dp) = dp / (dp^2 + delta^2)^(1/4): odd; slope 1/sqrt(delta) at 0 (a laminar
    orifice); relative error 1 - (1 + (delta/dp)^2)^(-1/4) against the square root,
    i.e. below 1 % from dp = 5 delta and below 0.1 % from 16 delta."""
    delta = 3e5
    for dp in (1e3, 1e5, 3e5, 2e6):
        assert reg_root(-dp, delta) == -reg_root(dp, delta)
    h = 1e-3
    slope = (reg_root(h, delta) - reg_root(-h, delta)) / (2 * h)
    assert slope == pytest.approx(1.0 / math.sqrt(delta), rel=1e-9)
    assert 1 - reg_root(5 * delta, delta) / math.sqrt(5 * delta) < 0.01
    assert 1 - reg_root(16 * delta, delta) / math.sqrt(16 * delta) < 1e-3
    assert 1 - reg_root(3 * delta, delta) / math.sqrt(3 * delta) > 0.01  # not vacuous


@pytest.mark.parametrize("xs, expected", [
    (10.0, 1.0), (12.0, 1.0),      # full command opens fully; the stroke ends there
    (-10.0, -1.0), (-30.0, -1.0),
    (1.5, 0.0), (-1.2, 0.0),       # inside the overlap (the paper's deadband)
    (5.75, 0.5),                   # (5.75 - 1.5) / (10 - 1.5)
    (-4.0, -(4.0 - 2.0) / 8.0),    # asymmetric overlap: (u + b) / |E(-limit)|
])
def test_spool_opening(xs, expected):
    b_up, b_lo = 1.5, (2.0 if xs == -4.0 else 1.5)
    e_pos, e_neg = 10.0 - b_up, 10.0 - b_lo
    assert spool_opening(xs, b_up, b_lo, e_pos, e_neg) == pytest.approx(expected, abs=1e-15)


# ---- the steady rod speed at full command ------------------------------------------------

def _open_loop_config(u, x0, **extra):
    return apply_overrides(Config(), {
        "plant.valve_model": "orifice", "plant.command_limit": 10.0,
        "plant.supply_pressure": PSUP, "plant.tank_pressure": PT, "plant.rated_flow": QN,
        "plant.laminar_pressure": 1e4, "plant.internal_leakage": 0.0,
        "plant.external_leakage": 0.0, "disturbance.scale": 0.0,
        "controller.open_loop": True, "input.kind": "constant", "input.offset": u,
        "initial.rod_position": x0, "simulation.duration": 0.05, "simulation.log_every": 10, **extra})


@pytest.mark.parametrize("u, x0", [(10.0, -0.07), (-10.0, 0.015)])
def test_steady_speed_at_full_command_solves_the_steady_equations(u, x0):
    """At full opening the steady state solves three equations in (v, Pb, Ps): the flow
    balance of each chamber (the rod displaces what the land passes, no compression),
    Ab v = QN sqrt(dp_b/dpN) and As v = QN sqrt(dp_s/dpN) with the drops of the two
    active lands, and the force balance (1) Pb Ab - Ps As = c v. scipy's fsolve solves
    them; the simulated rod must reach that speed and those pressures."""
    cfg = _open_loop_config(u, x0)
    pl = cfg.plant
    Ab, As, c = pl.area_b, pl.area_s, pl.damping
    ext = u > 0

    def equations(z):
        v, Pb, Ps = z[0], z[1] * 1e6, z[2] * 1e6
        dpb = (PSUP - Pb) if ext else (Pb - PT)
        dps = (Ps - PT) if ext else (PSUP - Ps)
        s = 1.0 if ext else -1.0
        return [(Ab * v - s * QN * math.sqrt(max(dpb, 0.0) / DPN)) * 1e4,
                (As * v - s * QN * math.sqrt(max(dps, 0.0) / DPN)) * 1e4,
                (Pb * Ab - Ps * As - c * v) / 1e3]

    v, Pb, Ps = fsolve(equations, [0.5 if ext else -0.5, 5.0, 5.0], xtol=1e-13)
    assert max(abs(e) for e in equations([v, Pb, Ps])) < 1e-9
    # the narrow laminar region (close to the root the equations use) is stiffer than
    # validation's step rule allows at dt = 1e-5 s; the steady state is smooth
    r = simulate(cfg, validate=False)
    assert not r.stopped_early
    s = r.series
    late = s["t"] >= 0.04
    assert np.ptp(s["x2"][late]) < 1e-4 * abs(v)  # steady
    assert s["x2"][-1] == pytest.approx(v, rel=2e-5)
    assert s["Pb"][-1] == pytest.approx(Pb * 1e6, rel=1e-4)
    assert s["Ps"][-1] == pytest.approx(Ps * 1e6, rel=1e-4)


def test_steady_pressures_and_flow_gains_solve_their_equations():
    """steady_pressures: the drops of the two active lands in the ratio tau^2 and the
    force balance; linearised_flow_gains: dQ/dxn of the active land at those pressures."""
    cfg = _open_loop_config(0.0, 0.0)
    pl = cfg.plant
    Ab, As = pl.area_b, pl.area_s
    tau2 = (Ab / As) ** 2
    for F in (-300.0, 0.0, 400.0):
        Pb, Ps = steady_pressures(pl, F, True)
        assert PSUP - Pb == pytest.approx(tau2 * (Ps - PT), rel=1e-12)
        assert Pb * Ab - Ps * As == pytest.approx(F, abs=1e-6)
        Pb, Ps = steady_pressures(pl, F, False)
        assert Pb - PT == pytest.approx(tau2 * (PSUP - Ps), rel=1e-12)
        assert Pb * Ab - Ps * As == pytest.approx(F, abs=1e-6)
    kv_ext, kv_ret = linearised_flow_gains(pl, 30.0)
    Pb, _ = steady_pressures(pl, 30.0, True)
    _, Ps = steady_pressures(pl, 30.0, False)
    h = 1e-6
    x = 0.3
    inv = 1 / math.sqrt(DPN)
    dQb = (orifice_flows(x + h, Pb, 0.0, PSUP, PT, QN, inv, 1.0)[0]
           - orifice_flows(x - h, Pb, 0.0, PSUP, PT, QN, inv, 1.0)[0]) / (2 * h) / 8.5
    dQs = (orifice_flows(-x + h, 0.0, Ps, PSUP, PT, QN, inv, 1.0)[1]
           - orifice_flows(-x - h, 0.0, Ps, PSUP, PT, QN, inv, 1.0)[1]) / (2 * h) / 8.5
    assert kv_ext == pytest.approx(dQb, rel=1e-6)
    assert kv_ret == pytest.approx(dQs, rel=1e-6)
    # the controller's kv: their geometric mean at the expected load (here the
    # disturbance is off: no load), unless set; the paper valve's own kv
    kv_ext, kv_ret = linearised_flow_gains(pl, 0.0)
    assert model_valve_gain(cfg) == pytest.approx(math.sqrt(kv_ext * kv_ret), rel=1e-12)
    assert model_valve_gain(apply_overrides(cfg, {"controller.valve_gain": 2e-5})) == 2e-5
    assert model_valve_gain(Config()) == Config().plant.valve_gain


# ---- the spool --------------------------------------------------------------------------

@pytest.mark.parametrize("zeta", [0.4, 0.7, 1.5])
def test_spool_step_response_is_the_second_order_closed_form(zeta):
    """The spool position after a command step of 8 V from rest follows
    y(t) = 8 (1 - e^{-zeta w t} (cos(w_d t) + zeta/sqrt(1 - zeta^2) sin(w_d t))),
    w_d = w sqrt(1 - zeta^2) (underdamped), and
    y(t) = 8 (1 - (r2 e^{r1 t} - r1 e^{r2 t}) / (r2 - r1)), r1,2 = -w (zeta -+ sqrt(zeta^2 - 1))
    (overdamped); RK4 at dt = 1e-5 s with w = 2 pi 100 Hz is exact to ~1e-9 V."""
    f = 100.0
    cfg = apply_overrides(Config(), {"plant.spool_bandwidth": f, "plant.spool_damping": zeta,
                                     "disturbance.scale": 0.0, "simulation.duration": 0.03,
                                     "plant.deadband_upper": 20.0, "plant.deadband_lower": 20.0})
    p = pack(cfg)
    X = initial_state(cfg)
    rand = np.zeros(1)
    w = 2 * math.pi * f
    t, y = [], []
    for k in range(300):
        assert plant_steps(X, 8.0, p, rand, k * 10, 10, 3000, 3000) == L.OK
        t.append((k + 1) * 10 * 1e-5)
        y.append(X[L.XSP])
    t, y = np.array(t), np.array(y)
    if zeta < 1:
        wd = w * math.sqrt(1 - zeta ** 2)
        exact = 8 * (1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2)
                                                    * np.sin(wd * t)))
    else:
        r1 = -w * (zeta - math.sqrt(zeta ** 2 - 1))
        r2 = -w * (zeta + math.sqrt(zeta ** 2 - 1))
        exact = 8 * (1 - (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1))
    np.testing.assert_allclose(y, exact, atol=1e-8)
    # the -90 degree frequency is the bandwidth: overshoot exp(-pi zeta / sqrt(1 - zeta^2))
    if zeta < 1:
        overshoot = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
        assert y.max() / 8 - 1 == pytest.approx(overshoot, rel=1e-3)


def test_spool_at_rest_without_spool_dynamics():
    cfg = Config()
    p = pack(cfg)
    X = initial_state(cfg)
    plant_steps(X, 5.0, p, np.zeros(1), 0, 100, 1000, 1000)
    assert X[L.XSP] == 0.0 and X[L.VSP] == 0.0
