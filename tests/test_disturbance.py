"""Disturbances of section 4 per unit mass and the seeded random term."""

import math

import numpy as np
import pytest

from hydroknee.disturbance import disturbances, random_samples
from hydroknee.params import DisturbanceParams

P = DisturbanceParams()


def dist(t, rand, params=P):
    return disturbances(t, rand, params.scale, params.frequency, params.fd_sin, params.fd_cos,
                        params.fd_random, params.fd_const, params.fe_sin, params.fe_cos,
                        params.fe_const)


def test_published_disturbances_hand_values():
    # fd = 1.2 sin(2 pi t) + 2 cos(2 pi t) + 3 rand + 0.5; fe = 2 sin + 8 cos + 1
    fd, fe = dist(0.0, 0.4)
    assert fd == pytest.approx(2.0 + 1.2 + 0.5)
    assert fe == pytest.approx(8.0 + 1.0)
    fd, fe = dist(0.25, 0.0)
    assert fd == pytest.approx(1.2 + 0.5, abs=1e-12)
    assert fe == pytest.approx(2.0 + 1.0, abs=1e-12)
    fd, fe = dist(0.5, 0.999)
    assert fd == pytest.approx(-2.0 + 3 * 0.999 + 0.5, abs=1e-12)
    assert fe == pytest.approx(-8.0 + 1.0, abs=1e-12)
    t = 0.123
    fd, fe = dist(t, 0.7)
    w = 2 * math.pi * t
    assert fd == pytest.approx(1.2 * math.sin(w) + 2 * math.cos(w) + 2.1 + 0.5, rel=1e-14)
    assert fe == pytest.approx(2 * math.sin(w) + 8 * math.cos(w) + 1, rel=1e-14)


def test_scale_multiplies_and_zero_turns_off():
    half = P.model_copy(update={"scale": 0.5})
    off = P.model_copy(update={"scale": 0.0})
    for t in (0.0, 0.3, 0.8):
        assert dist(t, 0.3, half) == pytest.approx(tuple(0.5 * v for v in dist(t, 0.3)))
        assert dist(t, 0.3, off) == (0.0, 0.0)


def test_random_samples_are_seeded_uniform_and_held():
    a = random_samples(P, 1000, seed=7)
    assert a.shape == (1000,)
    np.testing.assert_array_equal(a, random_samples(P, 1000, seed=7))
    np.testing.assert_array_equal(a, np.random.default_rng(7).random(1000))  # PCG64
    assert not np.array_equal(a, random_samples(P, 1000, seed=8))
    assert a.min() >= 0.0 and a.max() < 1.0
    assert a.mean() == pytest.approx(0.5, abs=0.05)
    held = P.model_copy(update={"hold_steps": 3})
    b = random_samples(held, 1000, seed=7)
    assert b.shape == (334,)  # ceil(1000 / 3)
    assert random_samples(held, 2, seed=7).shape == (1,)
    assert random_samples(P, 0, seed=7).shape == (1,)  # at least one


def test_random_false_gives_the_mean():
    c = random_samples(P.model_copy(update={"random": False}), 10, seed=3)
    np.testing.assert_array_equal(c, np.full(10, 0.5))


def test_split_into_periodic_and_random_parts_is_exact():
    """The kernel evaluates the periodic part once per stage time and adds the held
    random term; the sum must be the disturbance of eq (6)."""
    from hydroknee.disturbance import periodic_disturbances, random_disturbance

    for t, r in [(0.0, 0.0), (0.31, 0.25), (0.77, 0.9)]:
        fd0, fe0 = periodic_disturbances(t, P.scale, P.frequency, P.fd_sin, P.fd_cos,
                                         P.fd_const, P.fe_sin, P.fe_cos, P.fe_const)
        fd, fe = dist(t, r)
        assert fd0 + random_disturbance(r, P.scale, P.fd_random) == pytest.approx(fd, rel=1e-15, abs=1e-15)
        assert fe0 == fe
