"""Asymmetric cylinder: eqs (1), (2), (5) against hand-computed values; f, g, h of the
state-space form (7)-(10) against the pressure dynamics (2)-(3) they are derived from
(finite differences, the leak-free steady flow, the leakage-only rate at rest, the
symmetric cylinder) and against numbers worked by hand from Table 1."""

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
    Qli, Qle1, Qle2 = leakage_flows(5e6, 2e6, 1e-13, 1e-14, 0.0)
    assert Qli == pytest.approx(3e-7, rel=1e-14)
    assert Qle1 == pytest.approx(5e-8, rel=1e-14)
    assert Qle2 == pytest.approx(2e-8, rel=1e-14)
    # surroundings at 1 bar: the seals leak by the pressure above it,
    # 1e-14 (5e6 - 1e5) = 4.9e-8 and 1e-14 (2e6 - 1e5) = 1.9e-8 m^3/s; Qli does not move
    Qli, Qle1, Qle2 = leakage_flows(5e6, 2e6, 1e-13, 1e-14, 1e5)
    assert Qli == pytest.approx(3e-7, rel=1e-14)
    assert Qle1 == pytest.approx(4.9e-8, rel=1e-14)
    assert Qle2 == pytest.approx(1.9e-8, rel=1e-14)


def test_a_chamber_at_the_surroundings_pressure_has_no_external_leakage():
    """Limit case: both chambers at the tank pressure (1 bar) leak neither to the
    surroundings nor to each other, so with the rod at rest and the valve closed the
    pressures stay where they are; the absolute-pressure law (Qle = Cle P) would drain
    them at beta_e/V Cle P = 1.3e14 * 1e-9 = 1.3e5 Pa/s (chamber s)."""
    P0 = 1e5
    Qli, Qle1, Qle2 = leakage_flows(P0, P0, 1e-13, 1e-14, P0)
    assert (Qli, Qle1, Qle2) == (0.0, 0.0, 0.0)
    dPb, dPs = pressure_rates(0.0, 0.0, P0, P0, 0.0, 0.0, Qli, Qle1, Qle2, AB, AS, VB, VS, BETA)
    assert (dPb, dPs) == (0.0, 0.0)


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


# Table 1: m = 10 kg, Ab = 7 cm^2, As = 3 cm^2, Vb = 92 cm^3, Vs = 7 cm^3, beta_e = 0.9 GPa
M, AB, AS, VB, VS, BETA = 10.0, 7e-4, 3e-4, 92e-6, 7e-6, 0.9e9
TAU = 7.0 / 3.0


def x3_rate(xp, vp, Pb, Ps, xn, kv, Cli=0.0, Cle=0.0, Ab=AB, As=AS, Vb=VB, Vs=VS, beta=BETA,
            m=M):
    """d/dt x3 = (Ab dPb/dt - As dPs/dt)/m from the plant kernels: valve (3), leakage
    and pressure dynamics (2), without the state-space functions f, g, h."""
    tau = flow_factor(Ab, As)
    Qb, Qs = valve_flows(xn, vp, kv, tau)
    Qli, Qle1, Qle2 = leakage_flows(Pb, Ps, Cli, Cle, 0.0)
    dPb, dPs = pressure_rates(xp, vp, Pb, Ps, Qb, Qs, Qli, Qle1, Qle2, Ab, As, Vb, Vs, beta)
    return (Ab * dPb - As * dPs) / m


def test_g_of_table1_by_hand():
    """g(0) of (8) with Table 1 and kv = 3e-5 m^3/(s V):
    Ab beta kv / (m Vb)       = 7e-4 * 0.9e9 * 3e-5 / (10 * 92e-6)       = 18.9 / 9.2e-4
                              = 20543.478
    As beta kv / (m tau Vs)   = 3e-4 * 0.9e9 * 3e-5 / (10 * 7/3 * 7e-6) = 8.1 / 1.63333e-4
                              = 49591.837
    g(0) = 70135.315 m/(s^3 V)."""
    g = g_gain(0.0, M, AB, AS, VB, VS, BETA, 3e-5, TAU)
    assert g == pytest.approx(70135.315, rel=1e-7)


def test_f_of_table1_is_minus_the_squared_hydraulic_frequency_times_x2():
    """f(0, x2) = -x2 beta/m (Ab^2/Vb + As^2/Vs) = -x2 omega_h^2:
    beta/m = 9e7; Ab^2/Vb = 49e-8/92e-6 = 5.326087e-3; As^2/Vs = 9e-8/7e-6 = 1.285714e-2;
    omega_h^2 = 9e7 * 1.8183230e-2 = 1636490.7 1/s^2, so f(0, 0.1) = -163649.07 m/s^3."""
    f = f_drift(0.0, 0.1, M, AB, AS, VB, VS, BETA)
    assert f == pytest.approx(-163649.07, rel=1e-7)
    assert f_drift(0.01, 0.0, M, AB, AS, VB, VS, BETA) == 0.0


@pytest.mark.parametrize("xp", [-0.07, -0.0375, 0.0, 0.008, 0.02])
@pytest.mark.parametrize("vp", [0.2, -0.2])
def test_g_is_the_flow_derivative_of_the_pressure_dynamics(xp, vp):
    """Finite-difference oracle: d x3'/d xn of the pressure dynamics (2) driven through
    the valve (3) is g(x1) while extending and tau g(x1) while retracting (8), (10).
    x3' is affine in xn, so the central difference is exact up to round-off."""
    kv, xn, d = 3e-6, 4.0, 1e-3
    slope = (x3_rate(xp, vp, 3e6, 7e6, xn + d, kv)
             - x3_rate(xp, vp, 3e6, 7e6, xn - d, kv)) / (2 * d)
    g = g_gain(xp, M, AB, AS, VB, VS, BETA, kv, TAU)
    expected = g if vp > 0 else TAU * g
    # x3' ~ 1e5 m/s^3 here: its round-off over 2 d is ~1e-11 / 2e-3 of g
    assert slope == pytest.approx(expected, rel=1e-7)


@pytest.mark.parametrize("xp", [-0.07, 0.0, 0.02])
def test_f_is_the_velocity_derivative_of_the_pressure_dynamics(xp):
    """Finite-difference oracle: with the valve closed and no leakage, x3' of (2) is
    linear in the rod velocity, and f(x1, x2) (7) is x2 times its slope."""
    d = 1e-4
    slope = (x3_rate(xp, d, 3e6, 7e6, 0.0, 3e-6) - x3_rate(xp, -d, 3e6, 7e6, 0.0, 3e-6)) / (2 * d)
    for x2 in (0.3, -0.05):
        assert f_drift(xp, x2, M, AB, AS, VB, VS, BETA) == pytest.approx(x2 * slope, rel=1e-8)


@pytest.mark.parametrize("vp", [0.15, -0.15])
@pytest.mark.parametrize("xp", [-0.05, 0.0, 0.015])
def test_leak_free_steady_flow(xp, vp):
    """Limit case: without leakage, a rod moving at the velocity the valve flow
    displaces (v = Qb/Ab = Qs/As, incompressible continuity) leaves both pressures
    constant, dPb = dPs = 0 in (2)-(3); the state-space form must then give
    f(x1, v) + g(x1) B(xn) = 0. Extending, v = kv xn/Ab; retracting, Qs = kv xn,
    so v = kv xn/As (and Qb = tau kv xn = Ab v)."""
    kv = 3e-6
    xn = vp * AB / kv if vp > 0 else vp * AS / kv
    Qb, Qs = valve_flows(xn, vp, kv, TAU)
    dPb, dPs = pressure_rates(xp, vp, 3e6, 7e6, Qb, Qs, 0.0, 0.0, 0.0, AB, AS, VB, VS, BETA)
    # each rate is the difference of terms of size beta/V * Ab |v| ~ 1e9 Pa/s
    assert abs(dPb) < 1e-6 * BETA / VB * AB * abs(vp)
    assert abs(dPs) < 1e-6 * BETA / VS * AS * abs(vp)
    f = f_drift(xp, vp, M, AB, AS, VB, VS, BETA)
    gB = g_gain(xp, M, AB, AS, VB, VS, BETA, kv, TAU) * input_map(xn, vp, TAU)
    assert f + gB == pytest.approx(0.0, abs=1e-9 * abs(f))


def test_zero_velocity_zero_flow_leaves_leakage_only():
    """Limit case: rod at rest, valve closed. Table 1 at x1 = 0 with Pb = 3 MPa,
    Ps = 7 MPa, Cli = 1e-13, Cle = 1e-14 m^3/(s Pa):
    Qli = 1e-13 (3e6 - 7e6) = -4e-7, Qle1 = 3e-8, Qle2 = 7e-8 m^3/s;
    dPb = -beta/Vb (Qli + Qle1) = -9.7826087e12 * (-3.7e-7) = 3.6195652e6 Pa/s;
    dPs = beta/Vs (Qli - Qle2)  = 1.2857143e14 * (-4.7e-7) = -6.0428571e7 Pa/s;
    x3' = (7e-4 * 3.6195652e6 + 3e-4 * 6.0428571e7)/10 = (2533.696 + 18128.571)/10
        = 2066.2267 m/s^3, which is h of (9)."""
    Qli, Qle1, Qle2 = leakage_flows(3e6, 7e6, 1e-13, 1e-14, 0.0)
    Qb, Qs = valve_flows(deadband(1.0, 1.5, 1.5), 0.0, 3e-5, TAU)  # inside the deadband
    assert (Qb, Qs) == (0.0, 0.0)
    dPb, dPs = pressure_rates(0.0, 0.0, 3e6, 7e6, Qb, Qs, Qli, Qle1, Qle2, AB, AS, VB, VS, BETA)
    assert dPb == pytest.approx(3.6195652e6, rel=1e-7)
    assert dPs == pytest.approx(-6.0428571e7, rel=1e-7)
    h = h_leakage(0.0, Qli, Qle1, Qle2, M, AB, AS, VB, VS, BETA)
    assert h == pytest.approx(2066.2267, rel=1e-7)
    # and at another rod position h is still what the leakage alone does to x3
    for xp in (-0.06, 0.02):
        assert h_leakage(xp, Qli, Qle1, Qle2, M, AB, AS, VB, VS, BETA) == pytest.approx(
            x3_rate(xp, 0.0, 3e6, 7e6, 0.0, 3e-5, Cli=1e-13, Cle=1e-14), rel=1e-12)


def test_symmetric_cylinder_hand_values():
    """Limit case Ab = As = A (tau = 1): the two flow branches of (3) coincide, B(u) =
    E(u) in both directions, and with A = 5 cm^2, Vb = Vs = 50 cm^3, beta = 1 GPa,
    m = 10 kg, kv = 1e-5 at x1 = 0:
    g = 2 A beta kv/(m V) = 2 * 5e-4 * 1e9 * 1e-5 / (10 * 5e-5) = 2 * 5 / 5e-4 = 2e4;
    f(0, 0.1) = -2 A^2 beta x2/(m V) = -2 * 2.5e-7 * 1e9 * 0.1 / 5e-4 = -2 * 25 / 5e-4
              = -1e5 m/s^3."""
    A, V, beta, m, kv = 5e-4, 5e-5, 1e9, 10.0, 1e-5
    tau = flow_factor(A, A)
    assert tau == 1.0
    for xn in (-3.0, 0.5, 2.0):
        assert valve_flows(xn, 0.2, kv, tau) == valve_flows(xn, -0.2, kv, tau)
        assert input_map(xn, 0.2, tau) == input_map(xn, -0.2, tau) == xn
    assert g_gain(0.0, m, A, A, V, V, beta, kv, tau) == pytest.approx(2e4, rel=1e-14)
    assert f_drift(0.0, 0.1, m, A, A, V, V, beta) == pytest.approx(-1e5, rel=1e-14)
    # the rate of x3 of (2) agrees in both directions
    for v in (0.1, -0.1):
        assert x3_rate(0.0, v, 1e6, 1e6, 2.0, kv, Ab=A, As=A, Vb=V, Vs=V, beta=beta, m=m) \
            == pytest.approx(-1e5 * v / 0.1 + 2e4 * 2.0, rel=1e-12)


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
    Qli, Qle1, Qle2 = leakage_flows(Pb, Ps, Cli, Cle, 0.0)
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
