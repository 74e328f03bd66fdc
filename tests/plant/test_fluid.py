"""Oil with entrained air (plant.fluid, docs/fluid.md): the effective modulus against the
formula worked by hand, its limits, a sealed compression against an independent
integration of dP/dV = -beta_e(P)/V and a closed form, and the content balance of a
cavitating chamber that is being refilled."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hydroknee import simulate
from hydroknee import layout as L
from hydroknee.plant.fluid import (P_ATMOSPHERE, air_constants, air_fraction, air_volume_from,
                                   air_volumes, effective_bulk_modulus, mixture_pressure_rate,
                                   mixture_rate)
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee.sim.packing import pack

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_pressure_clamp import _sealed  # noqa: E402  the sealed cylinder of the clamp's tests

P0 = 101325.0


def _beta_e(P, beta_l, x0, n):
    """docs/fluid.md's formula, written out again here: 1/beta_e = (1 - x)/beta_l + x/(n P),
    x = x0 (P0/P)^(1/n) / (x0 (P0/P)^(1/n) + 1 - x0)."""
    a = x0 * (P0 / P) ** (1.0 / n)
    x = a / (a + 1.0 - x0)
    return 1.0 / ((1.0 - x) / beta_l + x / (n * P))


def test_one_percent_air_at_one_megapascal_by_hand():
    """The issue's number: with 1 % air beta_e is about 0.5 GPa at 1 MPa.

    n = 1, beta_l = 0.9 GPa: P0/P = 0.101325, a = 0.01 x 0.101325 = 1.01325e-3,
    x = 1.01325e-3 / (1.01325e-3 + 0.99) = 1.02244e-3,
    1/beta_e = (1 - 1.02244e-3)/0.9e9 + 1.02244e-3/1e6 = 1.10998e-9 + 1.02244e-9
    = 2.13241e-9 1/Pa, beta_e = 0.46895 GPa.
    n = 1.4: a = 0.01 x 0.101325^(1/1.4) = 0.01 x 0.194894 = 1.94894e-3,
    x = 1.96475e-3, 1/beta_e = 1.10893e-9 + 1.96475e-3/1.4e6 = 1.10893e-9 + 1.40340e-9
    = 2.51232e-9, beta_e = 0.39804 GPa; with beta_l = 1.6 GPa (SPEC: mineral oil
    1.4-1.8 GPa) 1/beta_e = 0.62377e-9 + 1.40340e-9, beta_e = 0.49330 GPa."""
    assert P_ATMOSPHERE == 101325.0
    assert air_fraction(1e6, 0.01, 1.0) == pytest.approx(1.02244e-3, rel=1e-5)
    assert effective_bulk_modulus(1e6, 0.9e9, 0.01, 1.0) == pytest.approx(0.46895e9, rel=1e-5)
    assert air_fraction(1e6, 0.01, 1.4) == pytest.approx(1.96475e-3, rel=1e-5)
    assert effective_bulk_modulus(1e6, 0.9e9, 0.01, 1.4) == pytest.approx(0.39804e9, rel=1e-5)
    assert effective_bulk_modulus(1e6, 1.6e9, 0.01, 1.4) == pytest.approx(0.49330e9, rel=1e-5)


def test_limits_of_the_modulus():
    """No air is the liquid exactly; at high pressure the air is squeezed out of the
    balance and beta_e -> beta_l (at 100 MPa the air term x/(n P) is 5e-13 1/Pa against
    1.1e-9); towards 0 Pa beta_e -> 0; it rises with the pressure; at the atmosphere
    x = x0."""
    for P in (1e3, 1e5, 1e6, 3e7):
        assert effective_bulk_modulus(P, 0.9e9, 0.0, 1.4) == 0.9e9
    assert effective_bulk_modulus(1e8, 0.9e9, 0.01, 1.4) == pytest.approx(0.9e9, rel=1e-3)
    assert effective_bulk_modulus(1e8, 0.9e9, 0.01, 1.4) < 0.9e9
    assert effective_bulk_modulus(1e2, 0.9e9, 0.01, 1.4) < 1e3
    P = np.geomspace(1e3, 1e8, 60)
    b = np.array([effective_bulk_modulus(p, 0.9e9, 0.01, 1.4) for p in P])
    assert np.all(np.diff(b) > 0)
    np.testing.assert_allclose(b, _beta_e(P, 0.9e9, 0.01, 1.4), rtol=1e-13)
    assert air_fraction(P0, 0.05, 1.2) == pytest.approx(0.05, rel=1e-14)


def test_the_air_volume_from_the_runs_constants_is_the_power():
    """The plant's (F1), a(P) = exp(A - k ln P) with k = 1/n and A = ln x0 + ln(P0)/n
    computed once per run, against x0 (P0/P)^(1/n) taken as a power, over pressures from
    the lowest floor to 100 MPa and the exponents' range: equal within 1e-13 relative
    (the exponent k ln(P0/P) is at most 5 in size, so a few units in the last place);
    n = 1 takes the division and is the power exactly."""
    P = np.geomspace(1e3, 1e8, 301)
    for x0 in (1e-12, 1e-3, 0.01, 0.3):
        for n in (1.0, 1.05, 1.2, 1.4, 1.67):
            k, A = air_constants(x0, n)
            got = np.array([air_volume_from(p, x0, k, A) for p in P])
            direct = x0 * (P0 / P) ** (1.0 / n)
            np.testing.assert_allclose(got, direct, rtol=1e-13, atol=0)
            if n == 1.0:
                assert np.array_equal(got, x0 * P0 / P)
    assert air_constants(0.0, 1.4)[1] == -np.inf  # no air: a = 0


def test_the_packed_air_constants_are_the_formula():
    """pack's air slots: 1/n, ln x0 + ln(P0)/n, the floor (plant.min_pressure, at least
    1 kPa) and beta_e at the floor by the formula written out in this file; the packed
    rate (F3) is the one computed from the keys, on and below the floor. All 0 without
    air."""
    cfg = apply_overrides(get("physical-2026a"), {"plant.air_fraction": 0.02,
                                            "plant.polytropic_exponent": 1.3,
                                            "plant.min_pressure": 2e3,
                                            "simulation.dt": 1e-5})
    p = pack(cfg)
    assert p[L.AIR_K] == pytest.approx(1 / 1.3, rel=1e-15)
    assert p[L.AIR_A] == pytest.approx(math.log(0.02) + math.log(P0) / 1.3, rel=1e-14)
    assert p[L.AIR_FLOOR] == 2e3
    beta_l = cfg.plant.bulk_modulus
    assert p[L.AIR_BETA_F] == pytest.approx(_beta_e(2e3, beta_l, 0.02, 1.3), rel=1e-13)
    for S in (-5e3, 1e3, 2e3, 1e5, 3e6, 2e7):
        a, a2 = air_volumes(S, 5e6, 0.02, p[L.AIR_K], p[L.AIR_A], p[L.AIR_FLOOR])
        assert a2 == air_volume_from(5e6, 0.02, p[L.AIR_K], p[L.AIR_A])
        got = mixture_rate(S, a, 1e-6, 2e-7, 3e-5, beta_l, 0.02, 1.3, p[L.AIR_FLOOR],
                           p[L.AIR_BETA_F])
        assert got == mixture_pressure_rate(S, 1e-6, 2e-7, 3e-5, beta_l, 0.02, 1.3, 2e3)
        if S >= 2e3:
            assert got == pytest.approx(_beta_e(S, beta_l, 0.02, 1.3) / 3e-5 * 8e-7,
                                        rel=1e-13)
    low = pack(apply_overrides(cfg, {"plant.min_pressure": 0.0}))
    assert low[L.AIR_FLOOR] == 1e3
    none = pack(apply_overrides(get("physical-2026a"), {"simulation.dt": 1e-5}))
    assert none[L.AIR_X0] == 0.0
    assert [none[i] for i in (L.AIR_K, L.AIR_A, L.AIR_FLOOR, L.AIR_BETA_F)] == [0.0] * 4


def _state_of_volume(V_over_V0, S0, beta_l, x0, n, floor):
    """The sealed chamber's content state as a function of its volume: dS/dV = -beta/V
    integrated by scipy (in ln V) from (V0, S0) over the range asked for, with
    beta = beta_e(S) above the floor and beta_e(floor) below it (docs/fluid.md)."""
    lo, hi = np.log(V_over_V0.min()), np.log(V_over_V0.max())
    out = {}
    for end in (lo, hi):
        if end == 0.0:
            continue
        sol = solve_ivp(lambda u, P: [-_beta_e(max(P[0], floor), beta_l, x0, n)], (0.0, end),
                        [S0], method="LSODA", rtol=1e-11, atol=1e-6, dense_output=True)
        out[end > 0] = sol.sol
    u = np.log(V_over_V0)
    return np.array([out[v > 0](v)[0] if v != 0.0 else S0 for v in u])


def test_sealed_compression_follows_the_mixture_law_through_cavitation():
    """The sealed cylinder of the clamp's tests, 0.1 % air and a 1 kPa floor, driven by a
    9 kN force at 5 Hz: both chambers are compressed and expanded by the rod, chamber s
    from 1 kPa (cavitating 0.15 s) to 30 MPa. Sealed, each holds its content, so its
    state is the function of its volume that dP/dV = -beta_e(P)/V gives from its start,
    and the logged pressure is that state held at the floor: no mixture is created when a
    cavity collapses. The oracle integrates the formula written out in this file."""
    x0, n = 0.001, 1.4
    cfg = _sealed(True, **{"plant.air_fraction": x0, "plant.polytropic_exponent": n,
                           "plant.min_pressure": 1e3, "disturbance.fe_sin": 900.0})
    r = simulate(cfg)
    assert not r.stopped_early
    pl, s = cfg.plant, r.series
    Vb = (pl.volume_b + pl.area_b * s["x1"]) / pl.volume_b
    Vs = (pl.volume_s - pl.area_s * s["x1"]) / pl.volume_s
    Sb = _state_of_volume(Vb, cfg.initial.pressure_b, pl.bulk_modulus, x0, n, 1e3)
    Ss = _state_of_volume(Vs, cfg.initial.pressure_s, pl.bulk_modulus, x0, n, 1e3)
    np.testing.assert_allclose(s["Pb"], np.maximum(Sb, 1e3), rtol=2e-5, atol=1.0)
    np.testing.assert_allclose(s["Ps"], np.maximum(Ss, 1e3), rtol=2e-5, atol=1.0)
    # not vacuous: chamber s cavitated and refilled, and spanned the modulus' range
    assert r.metrics["cavitation_time"]["s"] > 0.05
    assert np.sum(np.diff((s["Ps"] == 1e3).astype(int)) == -1) >= 1
    assert s["Ps"].max() > 2e7
    # and the constant modulus would be far off
    constant = cfg.initial.pressure_s - pl.bulk_modulus * np.log(Vs)
    assert np.max(np.abs(np.maximum(constant, 1e3) - s["Ps"])) > 1e5


def test_rigid_liquid_limit_has_a_closed_form():
    """With a rigid liquid (beta_l = 1e290 Pa) only the air is compressed: a unit of mixture
    has the volume v(P) = 1 - x0 + x0 (P0/P)^(1/n), so a sealed chamber at (V0, S0) is at
    P = P0 (x0 / ((V/V0) v(S0) - 1 + x0))^n when its volume is V. The kernel's rate (F3)
    integrated in time under a prescribed piston motion V(t) = V0 (1 - 3e-4 sin(2 pi t))
    (no flow) lands on it."""
    x0, n, S0, V0 = 0.01, 1.2, 2e6, 1e-5

    def V(t):
        return V0 * (1.0 - 3e-4 * math.sin(2 * math.pi * t))

    def dV(t):
        return -V0 * 3e-4 * 2 * math.pi * math.cos(2 * math.pi * t)

    def rhs(t, y):
        return [mixture_pressure_rate(y[0], 0.0, dV(t), V(t), 1e290, x0, n, 1e3)]

    t = np.linspace(0.0, 1.0, 41)
    sol = solve_ivp(rhs, (0.0, 1.0), [S0], t_eval=t, rtol=1e-11, atol=1e-6)
    v0 = 1.0 - x0 + x0 * (P0 / S0) ** (1.0 / n)
    closed = P0 * (x0 / (np.array([V(ti) for ti in t]) / V0 * v0 - 1.0 + x0)) ** n
    np.testing.assert_allclose(sol.y[0], closed, rtol=1e-8)
    assert closed.max() > 3e6 and closed.min() < 1.5e6  # the motion did compress it


def test_refilling_a_cavity_conserves_the_content():
    """A chamber of fixed volume V, half of it vapour at the 1 kPa floor Pf (the mixture
    fills V_m = V/2), is fed q at the floor's pressure. Its mixture then fills
    V_m(t) = V/2 + q t, and its state, Pf - beta_f ln(V / V_m) below the floor
    (docs/fluid.md), is the closed form the rate (F3) must follow until the cavity is
    gone at t = V / (2 q); beta_f = beta_e(Pf), about 6.6 kPa for 1 % air. Without the
    inflow's factor r = V/V_m (the inflow counted at the cavity's mean density) the
    state would rise linearly, more slowly."""
    x0, n, Pf, V, q = 0.01, 1.4, 1e3, 1e-5, 1e-7
    bf = _beta_e(Pf, 0.9e9, x0, n)
    assert 6e3 < bf < 7e3
    S0 = Pf - bf * math.log(2.0)
    t = np.linspace(0.0, 0.99 * V / (2 * q), 12)
    sol = solve_ivp(lambda _, y: [mixture_pressure_rate(y[0], q, 0.0, V, 0.9e9, x0, n, Pf)],
                    (0.0, t[-1]), [S0], t_eval=t, rtol=1e-11, atol=1e-8)
    closed = Pf - bf * np.log(V / (V / 2 + q * t))
    np.testing.assert_allclose(sol.y[0], closed, rtol=1e-9, atol=1e-6)
    naive = S0 + bf * q / V * t[-1]
    assert naive < closed[-1] - 1e3
    # and a piston that empties the chamber at the same rate keeps the content: the
    # state follows Pf - beta_f ln(V(t) / V_m) with V_m = V/2 fixed
    dV = 1e-7
    sol = solve_ivp(lambda t, y: [mixture_pressure_rate(y[0], 0.0, -dV, V - dV * t, 0.9e9, x0,
                                                        n, Pf)],
                    (0.0, t[-1]), [S0], t_eval=t, rtol=1e-11, atol=1e-8)
    np.testing.assert_allclose(sol.y[0], Pf - bf * np.log((V - dV * t) / (V / 2)),
                               rtol=1e-9, atol=1e-6)


def test_tiny_air_tends_to_the_constant_modulus():
    """x0 -> 0 approaches the constant-modulus run (which takes the code path of (2)):
    1e-12 of air (beta_e 0.002 % below beta_l at the 1 kPa floor, where the air has
    expanded 27-fold) moves the sealed chamber's pressures by less than 10 Pa in MPa."""
    extra = {"plant.min_pressure": 1e3, "initial.pressure_b": 0.5e6}
    base = simulate(_sealed(True, **extra)).series
    tiny = simulate(_sealed(True, **extra, **{"plant.air_fraction": 1e-12})).series
    np.testing.assert_allclose(tiny["Pb"], base["Pb"], rtol=0, atol=10.0)
    np.testing.assert_allclose(tiny["Ps"], base["Ps"], rtol=0, atol=10.0)
    assert not np.array_equal(tiny["Pb"], base["Pb"])  # the air path did run


def test_the_docs_table_of_the_modulus_is_the_formula():
    """docs/fluid.md's table of x and beta_e against the pressure, recomputed from the
    formula written out in this file."""
    page = (Path(__file__).resolve().parents[2] / "docs" / "fluid.md").read_text()
    rows = [line.split("|")[1:-1] for line in page.splitlines()
            if line.startswith("| 0.") or line.startswith("| 1 |") or line.startswith("| 3 |")
            or line.startswith("| 7 |") or line.startswith("| 14 |")]
    assert len(rows) == 7
    for cells in rows:
        P, x, b14, b1, b16 = (float(c) for c in cells)
        P *= 1e6
        a = 0.01 * (P0 / P) ** (1 / 1.4)
        assert x == pytest.approx(100 * a / (a + 0.99), rel=5e-3)
        assert b14 * 1e9 == pytest.approx(_beta_e(P, 0.9e9, 0.01, 1.4), rel=5e-3)
        assert b1 * 1e9 == pytest.approx(_beta_e(P, 0.9e9, 0.01, 1.0), rel=5e-3)
        assert b16 * 1e9 == pytest.approx(_beta_e(P, 1.6e9, 0.01, 1.4), rel=5e-3)
