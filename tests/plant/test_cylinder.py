"""Asymmetric cylinder: eqs (1), (2), (5) against hand-computed values, and the
state-space form (7)-(10) against the pressure dynamics (2)-(3) it is derived from."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydroknee.plant.cylinder import (
    chamber_volumes,
    f_drift,
    flow_factor,
    g_gain,
    h_leakage,
    input_map,
    leakage_flows,
    load_acceleration,
    pressure_rates,
    rod_acceleration,
    stroke_limits,
)
from hydroknee.plant.valve import deadband, valve_flows


def test_table1_derived_constants(plant):
    assert flow_factor(plant.area_b, plant.area_s) == pytest.approx(7.0 / 3.0, rel=1e-15)
    x_min, x_max = stroke_limits(plant.area_b, plant.area_s, plant.volume_b, plant.volume_s)
    assert x_max == pytest.approx(7.0 / 300.0, rel=1e-14)  # Vs/As = 7 cm^3 / 3 cm^2 = 23.3 mm
    assert x_min == pytest.approx(-0.92 / 7.0, rel=1e-14)  # -Vb/Ab = -92 cm^3 / 7 cm^2
    Vb, Vs = chamber_volumes(x_max, plant.area_b, plant.area_s, plant.volume_b, plant.volume_s)
    assert Vs == pytest.approx(0.0, abs=1e-20)
    assert Vb == pytest.approx(92e-6 + 7e-4 * 7.0 / 300.0, rel=1e-14)
    # the SPEC: x1 <= +8 mm keeps Vs - As x1 >= 4.6 cm^3
    assert chamber_volumes(0.008, 7e-4, 3e-4, 92e-6, 7e-6)[1] == pytest.approx(4.6e-6, rel=1e-12)


def test_leakage_flows_hand_values():
    Qli, Qle1, Qle2 = leakage_flows(5e6, 2e6, 1e-13, 1e-14)
    assert Qli == pytest.approx(3e-7, rel=1e-14)
    assert Qle1 == pytest.approx(5e-8, rel=1e-14)
    assert Qle2 == pytest.approx(2e-8, rel=1e-14)


def test_rod_acceleration_hand_value():
    # Pb Ab - Ps As = 3e6*7e-4 - 7e6*3e-4 = 0 N; c vp = 1000*0.01 = 10 N; Fd + Fe = 8 N
    assert rod_acceleration(3e6, 7e6, 0.01, 5.0, 3.0, 10.0, 1000.0, 7e-4, 3e-4) == pytest.approx(-1.8)
    # 4e6*7e-4 - 2e6*3e-4 = 2800 - 600 = 2200 N -> 220 m/s^2
    assert rod_acceleration(4e6, 2e6, 0.0, 0.0, 0.0, 10.0, 1000.0, 7e-4, 3e-4) == pytest.approx(220.0)


def test_load_acceleration_hand_value():
    assert load_acceleration(3e6, 7e6, 7e-4, 3e-4, 10.0) == pytest.approx(0.0, abs=1e-10)
    assert load_acceleration(4e6, 2e6, 7e-4, 3e-4, 10.0) == pytest.approx(220.0)


def test_pressure_rates_hand_values():
    # beta_e = 1e9 Pa, Vb = 1e-4 m^3, Ab = 1e-3 m^2, xp = 0: beta/Vb = 1e13 Pa/m^3
    # dPb = 1e13 (Qb - Ab vp - Qli - Qle1) = 1e13 (2e-5 - 1e-5 - 1e-6 - 0) = 9e7 Pa/s
    # Vs = 5e-5, As = 5e-4: beta/Vs = 2e13; dPs = 2e13 (As vp - Qs + Qli - Qle2)
    #    = 2e13 (5e-6 - 4e-6 + 1e-6 - 5e-7) = 3e7 Pa/s
    dPb, dPs = pressure_rates(0.0, 0.01, 1e6, 1e6, 2e-5, 4e-6, 1e-6, 0.0, 5e-7,
                              1e-3, 5e-4, 1e-4, 5e-5, 1e9)
    assert dPb == pytest.approx(9e7, rel=1e-12)
    assert dPs == pytest.approx(3e7, rel=1e-12)
    # a displaced rod changes the chamber volumes: xp = 0.02 -> Vb' = 1.2e-4, Vs' = 4e-5
    dPb, dPs = pressure_rates(0.02, 0.0, 1e6, 1e6, 1.2e-5, 4e-6, 0.0, 0.0, 0.0,
                              1e-3, 5e-4, 1e-4, 5e-5, 1e9)
    assert dPb == pytest.approx(1e9 / 1.2e-4 * 1.2e-5, rel=1e-12)  # 1e8
    assert dPs == pytest.approx(-1e9 / 4e-5 * 4e-6, rel=1e-12)  # -1e8


def test_f_g_h_hand_values(plant):
    p = plant
    tau = 7.0 / 3.0
    # at x1 = 0 the chamber volumes are Vb and Vs
    f = f_drift(0.0, 0.1, p.mass, p.area_b, p.area_s, p.volume_b, p.volume_s, p.bulk_modulus)
    f_hand = -(49e-8 * 0.9e9 * 0.1) / (10 * 92e-6) - (9e-8 * 0.9e9 * 0.1) / (10 * 7e-6)
    assert f == pytest.approx(f_hand, rel=1e-13)
    assert f == pytest.approx(-47934.783 - 115714.286, rel=1e-6)
    g = g_gain(0.0, p.mass, p.area_b, p.area_s, p.volume_b, p.volume_s, p.bulk_modulus,
               3e-5, tau)
    g_hand = 7e-4 * 0.9e9 * 3e-5 / (10 * 92e-6) + 3e-4 * 0.9e9 * 3e-5 / (10 * tau * 7e-6)
    assert g == pytest.approx(g_hand, rel=1e-13)
    h = h_leakage(0.0, 3e-7, 5e-8, 2e-8, p.mass, p.area_b, p.area_s, p.volume_b,
                  p.volume_s, p.bulk_modulus)
    h_hand = -7e-4 * 0.9e9 * 3.5e-7 / (10 * 92e-6) - 3e-4 * 0.9e9 * 2.8e-7 / (10 * 7e-6)
    assert h == pytest.approx(h_hand, rel=1e-13)
    assert f_drift(0.01, 0.0, p.mass, p.area_b, p.area_s, p.volume_b, p.volume_s,
                   p.bulk_modulus) == 0.0


def test_input_map_branches():
    assert input_map(2.0, 0.3, 7 / 3) == 2.0
    assert input_map(2.0, -0.3, 7 / 3) == pytest.approx(14 / 3)
    assert input_map(2.0, 0.0, 7 / 3) == 2.0


@settings(max_examples=200, deadline=None)
@given(
    xp=st.floats(-0.1, 0.02),
    vp=st.floats(0.001, 2.0),
    sign=st.sampled_from([1.0, -1.0]),
    Pb=st.floats(0.0, 2e7),
    Ps=st.floats(0.0, 2e7),
    u=st.floats(-20.0, 20.0),
    b_up=st.floats(0.0, 2.0),
    b_lo=st.floats(0.0, 2.0),
    kv=st.floats(1e-7, 1e-4),
)
def test_state_space_form_equals_pressure_dynamics(xp, vp, sign, Pb, Ps, u, b_up, b_lo, kv):
    """Independent derivation oracle: d/dt (Pb Ab - Ps As)/m computed from the
    pressure rates (2) with the valve (3)-(4) and the leakage model equals
    f(x1, x2) + g(x1) B(u) + h of eqs (7)-(10), for both velocity signs."""
    m, Ab, As, Vb, Vs, beta = 10.0, 7e-4, 3e-4, 92e-6, 7e-6, 0.9e9
    Cli, Cle = 1e-13, 1e-14
    tau = flow_factor(Ab, As)
    v = sign * vp
    xn = deadband(u, b_up, b_lo)
    Qb, Qs = valve_flows(xn, v, kv, tau)
    Qli, Qle1, Qle2 = leakage_flows(Pb, Ps, Cli, Cle)
    dPb, dPs = pressure_rates(xp, v, Pb, Ps, Qb, Qs, Qli, Qle1, Qle2, Ab, As, Vb, Vs, beta)
    lhs = (Ab * dPb - As * dPs) / m
    rhs = (f_drift(xp, v, m, Ab, As, Vb, Vs, beta)
           + g_gain(xp, m, Ab, As, Vb, Vs, beta, kv, tau) * input_map(xn, v, tau)
           + h_leakage(xp, Qli, Qle1, Qle2, m, Ab, As, Vb, Vs, beta))
    # the terms are individually up to ~1e7 m/s^3; compare on that scale
    scale = (abs(f_drift(xp, v, m, Ab, As, Vb, Vs, beta))
             + abs(g_gain(xp, m, Ab, As, Vb, Vs, beta, kv, tau) * tau * xn) + 1.0)
    assert lhs == pytest.approx(rhs, abs=1e-12 * scale)


def test_state_space_form_wrong_branch_differs():
    """The oracle above is not vacuous: using B(u) = E(u) while retracting is wrong
    by (tau - 1) g E(u)."""
    m, Ab, As, Vb, Vs, beta, kv = 10.0, 7e-4, 3e-4, 92e-6, 7e-6, 0.9e9, 3e-5
    tau = Ab / As
    xp, v, xn = 0.0, -0.1, 2.0
    Qb, Qs = valve_flows(xn, v, kv, tau)
    dPb, dPs = pressure_rates(xp, v, 3e6, 7e6, Qb, Qs, 0.0, 0.0, 0.0, Ab, As, Vb, Vs, beta)
    lhs = (Ab * dPb - As * dPs) / m
    g = g_gain(xp, m, Ab, As, Vb, Vs, beta, kv, tau)
    f = f_drift(xp, v, m, Ab, As, Vb, Vs, beta)
    assert lhs == pytest.approx(f + tau * g * xn, rel=1e-12)
    assert abs(lhs - (f + g * xn)) == pytest.approx((tau - 1) * g * xn, rel=1e-9)


def test_kernels_accept_arrays():
    xp = np.linspace(-0.05, 0.02, 5)
    Vb, Vs = chamber_volumes(xp, 7e-4, 3e-4, 92e-6, 7e-6)
    np.testing.assert_allclose(Vb, 92e-6 + 7e-4 * xp)
    np.testing.assert_allclose(Vs, 7e-6 - 3e-4 * xp)
