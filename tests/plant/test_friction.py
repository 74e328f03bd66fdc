"""Seal friction: its static (breakaway) and sliding limits, its regularisation at rest,
and its place in the rod's equation (1)."""

import math

import numpy as np
import pytest

from hydroknee.params import Config
from hydroknee.plant.friction import friction_force
from hydroknee.scenario import apply_overrides
from hydroknee import layout as L
from hydroknee.sim.closed_loop import plant_rhs
from hydroknee.sim.packing import initial_state, pack

FC, FS, VS, VF = 40.0, 20.0, 0.01, 1e-4


def test_sliding_limit_is_the_coulomb_force():
    """Well above the Stribeck velocity the Stribeck term has decayed
    (exp(-(0.1/0.01)^2) = e^-100) and tanh = 1: the force is Fc, opposing the motion."""
    for v in (0.1, 0.5, 2.0):
        assert friction_force(v, FC, FS, VS, VF) == pytest.approx(FC, rel=1e-12)
        assert friction_force(-v, FC, FS, VS, VF) == pytest.approx(-FC, rel=1e-12)


@pytest.mark.parametrize("fc", [FC, 0.0])
def test_the_stribeck_terms_zero_is_exps_own(fc):
    """Where (v/vs)^2 passes 1075 ln 2 = 745.13 the Stribeck term exp(-(v/vs)^2)
    underflows to 0.0; the kernel gives that 0.0 without calling exp from
    STRIBECK_ZERO = 746 on. Across the switch the force is the formula with Python's
    exp, bit for bit, also without Coulomb friction (where the subnormal Stribeck
    term below the switch is the whole force's difference from 0)."""
    for r2 in np.concatenate([np.linspace(700.0, 760.0, 241), [745.13, 746.0, 1e4, 1e8]]):
        for v in (VS * math.sqrt(r2), -VS * math.sqrt(r2)):
            r = v / VS
            expected = (fc + FS * math.exp(-r * r)) * math.tanh(v / VF)
            assert friction_force(v, fc, FS, VS, VF) == expected, r2


def test_static_limit_is_the_breakaway_force():
    """Just above the regularisation velocity and well below the Stribeck velocity
    (v = 20 vf = 2e-3 m/s: tanh(20) = 1 - 8e-18, exp(-(0.2)^2) = 0.96079) the force is
    the breakaway force Fc + Fs, less the start of the Stribeck decay."""
    v = 20 * VF
    expected = FC + FS * math.exp(-(v / VS) ** 2)
    assert friction_force(v, FC, FS, VS, VF) == pytest.approx(expected, rel=1e-12)
    assert friction_force(v, FC, FS, VS, VF) == pytest.approx(FC + FS * 0.9607894, rel=1e-6)
    # the peak over all velocities approaches Fc + Fs and never exceeds it
    vs = np.linspace(1e-6, 0.05, 200001)
    F = np.array([friction_force(x, FC, FS, VS, VF) for x in vs[::50]])
    assert F.max() < FC + FS
    assert F.max() > FC + FS - 0.1


def test_regularised_at_rest():
    """Odd, zero at rest, slope (Fc + Fs)/vf there: a stiff damper, not a jump."""
    assert friction_force(0.0, FC, FS, VS, VF) == 0.0
    for v in (1e-6, 1e-3, 0.02):
        assert friction_force(-v, FC, FS, VS, VF) == -friction_force(v, FC, FS, VS, VF)
    h = 1e-9
    slope = (friction_force(h, FC, FS, VS, VF) - friction_force(-h, FC, FS, VS, VF)) / (2 * h)
    assert slope == pytest.approx((FC + FS) / VF, rel=1e-6)


def test_friction_enters_the_rod_equation_as_a_force():
    """plant_rhs with friction: the rod's acceleration drops by F_f(v)/m, nothing else
    changes."""
    base = Config()
    fric = apply_overrides(base, {"plant.coulomb_friction": FC, "plant.stribeck_friction": FS,
                                  "plant.stribeck_velocity": VS, "plant.friction_velocity": VF})
    for v in (-0.2, -3e-4, 0.0, 5e-3, 0.3):
        X = initial_state(base)
        X[L.VP] = v
        dA, dB = np.zeros_like(X), np.zeros_like(X)
        assert plant_rhs(X, 3.0, 0.7, -0.4, pack(base), dA) == L.OK
        assert plant_rhs(X, 3.0, 0.7, -0.4, pack(fric), dB) == L.OK
        Ff = friction_force(v, FC, FS, VS, VF)
        assert dB[L.VP] == pytest.approx(dA[L.VP] - Ff / base.plant.mass, rel=1e-12, abs=1e-12)
        for i in (L.XP, L.PB, L.PS, L.XSP, L.VSP):
            assert dB[i] == dA[i]
