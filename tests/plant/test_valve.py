"""Servo valve: the deadband pieces of eq (4) and the flow branches of eq (3)."""

import math

import pytest

from hydroknee.plant.valve import deadband, valve_flows

B_UP = 1.0  # b-bar [V]
B_LO = 2.5  # b [V], deliberately different from b-bar


@pytest.mark.parametrize(
    "u, expected",
    [
        (4.0, 3.0),          # u >= b-bar: u - b-bar
        (1.0 + 1e-9, 1e-9),  # just above the upper edge
        (1.0, 0.0),          # at the upper edge (first piece, value 0)
        (0.999999, 0.0),     # inside, just below the upper edge
        (0.0, 0.0),          # inside
        (-2.4999, 0.0),      # inside, just above the lower edge
        (-2.5, 0.0),         # at the lower edge (third piece, value 0)
        (-2.5 - 1e-9, -1e-9),  # just below the lower edge
        (-7.0, -4.5),        # u <= -b: u + b
    ],
)
def test_deadband_pieces_asymmetric(u, expected):
    assert deadband(u, B_UP, B_LO) == pytest.approx(expected, abs=1e-15)


def test_deadband_is_continuous_at_both_edges():
    for edge in (B_UP, -B_LO):
        for d in (1e-3, 1e-6, 1e-9):
            assert abs(deadband(edge + d, B_UP, B_LO) - deadband(edge - d, B_UP, B_LO)) <= d * (1 + 1e-6)


def test_deadband_slope_one_outside_the_band():
    for u in (3.0, 10.0, -4.0, -10.0):
        slope = (deadband(u + 1e-3, B_UP, B_LO) - deadband(u - 1e-3, B_UP, B_LO)) / 2e-3
        assert slope == pytest.approx(1.0, rel=1e-9)


def test_deadband_zero_widths_is_identity():
    for u in (-3.0, -1e-12, 0.0, 1e-12, 2.5):
        assert deadband(u, 0.0, 0.0) == u


def test_deadband_paper_widths():
    # Table 1: b-bar = b = 1.5 V
    assert deadband(2.0, 1.5, 1.5) == pytest.approx(0.5)
    assert deadband(-2.0, 1.5, 1.5) == pytest.approx(-0.5)
    assert deadband(1.49, 1.5, 1.5) == 0.0
    assert deadband(-1.49, 1.5, 1.5) == 0.0


KV = 3e-5
TAU = 7.0 / 3.0


def test_valve_flows_extending_branch():
    # vp > 0: Qb = kv xn, Qs = kv xn / tau
    Qb, Qs = valve_flows(2.0, 0.1, KV, TAU)
    assert Qb == pytest.approx(6e-5, rel=1e-14)
    assert Qs == pytest.approx(6e-5 * 3.0 / 7.0, rel=1e-14)


def test_valve_flows_retracting_branch():
    # vp < 0: Qb = tau kv xn, Qs = kv xn
    Qb, Qs = valve_flows(2.0, -0.1, KV, TAU)
    assert Qb == pytest.approx(6e-5 * 7.0 / 3.0, rel=1e-14)
    assert Qs == pytest.approx(6e-5, rel=1e-14)


def test_valve_flows_at_zero_velocity_uses_extending_branch():
    assert valve_flows(2.0, 0.0, KV, TAU) == valve_flows(2.0, 1e-300, KV, TAU)


def test_valve_flows_negative_opening_and_branch_ratio():
    # In both branches Qb/Qs = tau (the flow continuity of an asymmetric cylinder
    # moving without compression), and the flows change sign with xn.
    for vp in (0.2, -0.2):
        Qb, Qs = valve_flows(-1.5, vp, KV, TAU)
        assert Qb < 0 and Qs < 0
        assert Qb / Qs == pytest.approx(TAU, rel=1e-14)
    # the retracting branch carries tau times the flow of the extending one
    assert valve_flows(1.0, -1.0, KV, TAU)[0] / valve_flows(1.0, 1.0, KV, TAU)[0] == pytest.approx(TAU)
    assert math.isclose(valve_flows(0.0, -1.0, KV, TAU)[1], 0.0)
