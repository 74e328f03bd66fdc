"""Disturbances of section 4 per unit mass and the seeded random term."""


import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.disturbance import (RandomPeriodError, disturbances, random_samples,
                                   steps_per_draw)
from hydroknee.params import DisturbanceParams

P = DisturbanceParams()


def dist(t, rand, params=P):
    return disturbances(t, rand, params.scale, params.frequency, params.fd_sin, params.fd_cos,
                        params.fd_random, params.fd_const, params.fe_sin, params.fe_cos,
                        params.fe_const)


def test_published_disturbances_hand_values():
    """Section 4: fd = 1.2 sin(2 pi t) + 2 cos(2 pi t) + 3 rand + 0.5,
    fe = 2 sin(2 pi t) + 8 cos(2 pi t) + 1, evaluated by hand at quarter periods and at
    t = 1/8 (sin = cos = sqrt(2)/2 = 0.70710678)."""
    # t = 0: fd = 1.2*0 + 2*1 + 3*0.4 + 0.5 = 3.7; fe = 2*0 + 8*1 + 1 = 9
    assert dist(0.0, 0.4) == pytest.approx((3.7, 9.0), abs=1e-12)
    # t = 1/4: fd = 1.2*1 + 2*0 + 3*0 + 0.5 = 1.7; fe = 2*1 + 8*0 + 1 = 3
    assert dist(0.25, 0.0) == pytest.approx((1.7, 3.0), abs=1e-12)
    # t = 1/2: fd = 1.2*0 + 2*(-1) + 3*0.999 + 0.5 = 1.497; fe = 8*(-1) + 1 = -7
    assert dist(0.5, 0.999) == pytest.approx((1.497, -7.0), abs=1e-12)
    # t = 3/4: fd = 1.2*(-1) + 3*0.5 + 0.5 = 0.8; fe = 2*(-1) + 1 = -1
    assert dist(0.75, 0.5) == pytest.approx((0.8, -1.0), abs=1e-12)
    # t = 1/8: fd = (1.2 + 2)*0.70710678 + 3*0.7 + 0.5 = 2.26274170 + 2.6 = 4.86274170;
    #          fe = (2 + 8)*0.70710678 + 1 = 8.0710678
    assert dist(0.125, 0.7) == pytest.approx((4.86274170, 8.0710678), abs=1e-7)
    # one period later, the same values (1 Hz)
    assert dist(1.125, 0.7) == pytest.approx(dist(0.125, 0.7), abs=1e-12)


def test_scale_multiplies_and_zero_turns_off():
    half = P.model_copy(update={"scale": 0.5})
    off = P.model_copy(update={"scale": 0.0})
    for t in (0.0, 0.3, 0.8):
        assert dist(t, 0.3, half) == pytest.approx(tuple(0.5 * v for v in dist(t, 0.3)))
        assert dist(t, 0.3, off) == (0.0, 0.0)


N = 100_000


def test_random_samples_are_seeded():
    """Same seed, same samples bit for bit; another seed, other samples."""
    a = random_samples(P, 1000, 1, seed=7)
    assert a.shape == (1000,)
    assert random_samples(P, 1000, 1, seed=7).tobytes() == a.tobytes()
    b = random_samples(P, 1000, 1, seed=8)
    assert np.count_nonzero(a == b) == 0  # continuous samples: no coincidence expected
    # a longer run starts with the same samples (a prefix, not a re-draw)
    assert random_samples(P, 5000, 1, seed=7)[:1000].tobytes() == a.tobytes()


def test_random_samples_are_uniform_on_the_unit_interval():
    """Statistics of n = 1e5 samples of U[0, 1) (fixed seed, so not flaky), each within
    five standard errors worked out for the uniform law:
    mean 1/2, standard error sqrt(1/(12 n)) = 9.13e-4 -> bound 4.6e-3;
    variance 1/12 = 0.0833333, Var((X - 1/2)^2) = 1/80 - 1/144 = 1/180, standard
    error sqrt(1/(180 n)) = 2.36e-4 -> bound 1.2e-3;
    ten equal bins, each count Binomial(n, 0.1): 1e4 +- 5 sqrt(9000) = 1e4 +- 474;
    lag-one correlation of independent samples ~ N(0, 1/n) -> bound 5/sqrt(n) = 0.0158."""
    a = random_samples(P, N, 1, seed=7)
    assert a.shape == (N,)
    assert a.min() >= 0.0 and a.max() < 1.0
    assert abs(a.mean() - 0.5) < 4.6e-3
    assert abs(np.mean((a - 0.5) ** 2) - 1 / 12) < 1.2e-3
    counts = np.histogram(a, bins=10, range=(0.0, 1.0))[0]
    assert np.all(np.abs(counts - N / 10) < 474), counts
    assert abs(np.corrcoef(a[:-1], a[1:])[0, 1]) < 0.0158


def test_one_draw_per_period():
    assert random_samples(P, 1000, 3, seed=7).shape == (334,)  # ceil(1000 / 3)
    assert random_samples(P, 999, 3, seed=7).shape == (333,)
    assert random_samples(P, 2, 3, seed=7).shape == (1,)
    assert random_samples(P, 0, 1, seed=7).shape == (1,)  # at least one


def test_steps_per_draw_is_the_period_in_whole_steps():
    """The default period is the default step (one draw per step, as before the period
    existed); 70 us at 10 us is 7 steps although 7e-5 / 1e-5 = 6.999999999999999 in
    binary floating point (and 10 ms 1000 steps, 1e-2 / 1e-5 = 999.9999999999999); T / N
    at the automatic step's candidates T / 2^k is exact."""
    assert P.random_period == 1e-5
    assert steps_per_draw(P, 1e-5) == 1
    assert 7e-5 / 1e-5 != 7.0 and 1e-2 / 1e-5 != 1000.0
    assert steps_per_draw(P.model_copy(update={"random_period": 7e-5}), 1e-5) == 7
    assert steps_per_draw(P.model_copy(update={"random_period": 1e-2}), 1e-5) == 1000
    ms = P.model_copy(update={"random_period": 1e-3})
    for k in range(11):
        assert steps_per_draw(ms, 1e-3 / 2 ** k) == 2 ** k


@pytest.mark.parametrize("period, dt", [(2.5e-5, 1e-5), (1e-5, 2e-5), (1e-5, 3e-6)])
def test_a_period_that_is_not_a_whole_number_of_steps_is_refused(period, dt):
    """A period shorter than the step, or one that would put a new draw inside a step."""
    with pytest.raises(RandomPeriodError) as err:
        steps_per_draw(P.model_copy(update={"random_period": period}), dt)
    text = str(err.value)
    assert "disturbance.random_period" in text and "simulation.dt" in text
    assert f"ratio {period / dt:.6g}" in text


def test_a_constant_random_term_has_no_period_to_check():
    """Not drawn (the mean 0.5 every step) or scaled to zero: the period changes nothing,
    so a step that does not divide it is not refused."""
    for update in ({"random": False}, {"scale": 0.0}, {"fd_random": 0.0}):
        assert steps_per_draw(P.model_copy(update={**update, "random_period": 1e-5}), 4e-5) == 1


def test_the_run_holds_each_draw_for_its_period(nominal, make):
    """Repetition structure in a run: with the periodic terms switched off, the logged
    total disturbance f_total = fd + fe is 3 rand alone; with random_period = 3e-5 s and
    dt = 1e-5 s it is constant over blocks of 3 consecutive steps starting at step 0,
    changes from block to block, and the blocks carry the seeded generator's draws in
    order (numpy's PCG64 drawn here, not through the package)."""
    zero = dict(fd_sin=0.0, fd_cos=0.0, fd_const=0.0, fe_sin=0.0, fe_cos=0.0, fe_const=0.0)
    cfg = make(nominal(duration=0.003, dt=1e-5, log_every=1),
               disturbance=dict(zero, scale=1.0, random_period=3e-5))
    r = simulate(cfg, "sf", seed=5)
    assert not r.stopped_early
    per_step = r.series["f_total"][:-1] / 3.0  # one row per step (the last is the end)
    assert per_step.size == 300
    blocks = per_step.reshape(100, 3)
    assert np.all(blocks == blocks[:, :1])  # held within a block
    assert np.all(blocks[1:, 0] != blocks[:-1, 0])  # a new draw every block
    np.testing.assert_allclose(blocks[:, 0], np.random.default_rng(5).random(100),
                               rtol=1e-15, atol=0)


def test_the_disturbance_does_not_depend_on_the_step(nominal, make):
    """Oracle independent of the implementation: rand is piecewise constant in time,
    draw j of numpy's PCG64 (seed 5) on [j T, (j + 1) T) with T = random_period = 30 us,
    so at t the total disturbance is, with w = 2 pi (1 Hz),
    fd + fe = (1.2 + 2) sin(w t) + (2 + 8) cos(w t) + 3 rand[floor(t / T)] + 0.5 + 1,
    the index worked out in exact rational arithmetic. The runs at dt = 10 us and at
    dt = 5 us (3 and 6 steps per draw) both log it at every step; at their common times
    they agree with it and with each other (to the rounding of sin and cos at times
    computed as step * dt)."""
    from fractions import Fraction

    draws = np.random.default_rng(5).random(400)
    period = Fraction("3e-5")
    runs = {}
    for dt, every in (("1e-5", 1), ("5e-6", 2)):
        cfg = make(nominal(duration=0.003, dt=float(dt), log_every=every),
                   disturbance=dict(scale=1.0, random_period=3e-5))
        r = simulate(cfg, "sf", seed=5)
        assert not r.stopped_early
        t, f = r.series["t"][:-1], r.series["f_total"][:-1]  # one row per 10 us
        assert t.size == 300
        k = np.arange(t.size)  # the row's time is k * 10 us exactly
        j = np.array([int(Fraction(int(i)) * Fraction("1e-5") // period) for i in k])
        w = 2 * np.pi * t
        expected = 3.2 * np.sin(w) + 10.0 * np.cos(w) + 3.0 * draws[j] + 1.5
        np.testing.assert_allclose(f, expected, rtol=0, atol=1e-12)
        runs[dt] = f
    np.testing.assert_allclose(runs["1e-5"], runs["5e-6"], rtol=0, atol=1e-12)
    assert len(set(np.round(runs["1e-5"] - runs["5e-6"], 9))) == 1  # the same draws


def test_random_false_gives_the_mean():
    c = random_samples(P.model_copy(update={"random": False}), 10, 1, seed=3)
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
