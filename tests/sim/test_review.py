"""The metrics a reviewer reads (hydroknee.sim.review): chatter, cavitation episodes, the
command's variation, the supply energy, each against an oracle of its own."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.params import Config
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee import layout as L
from hydroknee.sim.closed_loop import init_accumulators
from hydroknee.sim.packing import initial_state, pack
from hydroknee.sim.results import metrics_from
from hydroknee.sim.review import (EPISODE_GAP, accumulate_review, count_episode,
                                  highpass_coefficients, highpass_gain, highpass_step)

DT = 1e-5
FC = 50.0


def _acc():
    acc = np.zeros(L.N_ACC)
    init_accumulators(acc)
    return acc


def test_highpass_coefficients_are_scipys_butterworth():
    """A second method: scipy.signal.butter designs the same filter (bilinear transform
    with the cut-off prewarped)."""
    from scipy.signal import butter, freqz

    b0, a1, a2 = highpass_coefficients(FC, DT)
    b, a = butter(2, FC, btype="highpass", fs=1.0 / DT)
    np.testing.assert_allclose(b, [b0, -2 * b0, b0], rtol=1e-12)
    np.testing.assert_allclose(a, [1.0, a1, a2], rtol=1e-9, atol=1e-15)
    for f in (1.0, 50.0, 165.0, 2000.0):
        _, h = freqz(b, a, worN=[f], fs=1.0 / DT)  # (cancellation near z = 1: 1e-8)
        assert highpass_gain(f, FC, DT) == pytest.approx(abs(h[0]), rel=1e-7)
    assert highpass_gain(FC, FC, DT) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


def test_a_known_high_frequency_part_gives_its_rms():
    """v = 0.2 sin(2 pi 1 t) + 0.05 sin(2 pi 165 t) [m/s] through the filter at every
    step of 1e-5 s; over 1 s after 0.5 s (whole periods of both, the start's transient
    decayed: its time constant is 1/(sqrt(2) pi 50 Hz) = 4.5 ms) the output's RMS is
    sqrt((A_h |H(165)|)^2 + (A_l |H(1)|)^2) / sqrt(2), to 1e-4; the high part alone
    gives 0.05/sqrt(2) |H(165)| = 0.03383 m/s."""
    b0, a1, a2 = highpass_coefficients(FC, DT)
    acc = _acc()
    n = 150_000
    t = np.arange(n) * DT
    v = 0.2 * np.sin(2 * np.pi * t) + 0.05 * np.sin(2 * np.pi * 165.0 * t)
    y = np.array([highpass_step(acc, x, b0, a1, a2) for x in v])
    rms = math.sqrt(np.mean(y[50_000:] ** 2))
    g_h, g_l = highpass_gain(165.0, FC, DT), highpass_gain(1.0, FC, DT)
    expected = math.sqrt((0.05 * g_h) ** 2 + (0.2 * g_l) ** 2) / math.sqrt(2)
    assert rms == pytest.approx(expected, rel=1e-4)
    assert expected == pytest.approx(0.05 / math.sqrt(2) * g_h, rel=1e-5)


def test_the_kernels_chatter_metrics_of_a_synthetic_velocity():
    """The same velocity fed to accumulate_review as the state's x2 at every step, the
    reference velocity a constant 0.1 m/s, a settle time of 0.5 s: the chatter RMS as
    above, its peak frequency the zero-crossing rate, 165 Hz (330 crossings in 1 s, to
    one crossing), and a limit cycle (0.034 > 0.1 x 0.1 m/s)."""
    cfg = apply_overrides(Config(), {"simulation.duration": 1.5, "simulation.settle_time": 0.5})
    p = pack(cfg)
    X = initial_state(cfg)
    acc = _acc()
    n = 150_000
    for k in range(n):
        t = k * DT
        X[L.VP] = 0.2 * math.sin(2 * math.pi * t) + 0.05 * math.sin(2 * math.pi * 165.0 * t)
        acc[L.A_N] += 1.0
        if t >= 0.5:
            acc[L.A_N_AFTER] += 1.0
        accumulate_review(acc, t, 0.0, False, 0.1, X, 3e6, 7e6, 0.0, p, 0.5, DT)
    m = metrics_from(acc, L.OK, cfg, X)
    g_h, g_l = highpass_gain(165.0, FC, DT), highpass_gain(1.0, FC, DT)
    expected = math.sqrt((0.05 * g_h) ** 2 + (0.2 * g_l) ** 2) / math.sqrt(2)
    assert m["chatter_velocity_rms"] == pytest.approx(expected, rel=1e-4)
    assert abs(m["chatter_peak_frequency"] - 165.0) <= 1.0
    assert m["reference_velocity_rms"] == pytest.approx(0.1, rel=1e-12)
    assert m["limit_cycle"] is True
    assert m["supply_energy"] is None  # the paper's valve has no supply
    assert m["command_variation"] is None  # continuous control


def test_cavitation_episodes_on_a_hand_built_sequence():
    """Steps of 0.1 ms: at the floor from the start (the history before the run is above
    it: an episode), 2 ms above, 3 steps at it (an episode), 0.5 ms above, at it (not:
    less than 1 ms above), exactly 1 ms above (10 steps), at it (an episode), 0.9 ms
    above, at it (not), then above to the end: 3 episodes."""
    h = 1e-4
    seq = ([1] * 2 + [0] * 20 + [1] * 3 + [0] * 5 + [1] + [0] * 10 + [1] * 2 + [0] * 9 + [1]
           + [0] * 30)
    acc = _acc()
    for at_floor in seq:
        count_episode(acc, L.A_ABOVE_B, L.A_EPISODES_B, bool(at_floor), h)
    assert acc[L.A_EPISODES_B] == 3
    assert EPISODE_GAP == 1e-3
    # the same sequence of chamber-b pressure states through the kernel's accumulator
    cfg = apply_overrides(get("physical-2026a"), {"simulation.dt": h, "controller.sample_period": h})
    p = pack(cfg)
    X = initial_state(cfg)
    acc = _acc()
    for k, at_floor in enumerate(seq):
        X[L.PB] = -1e5 if at_floor else 2e6  # the liquid content below the 0 Pa floor
        accumulate_review(acc, k * h, 0.0, False, 0.0, X, 0.0, 7e6, 0.0, p, 1.0, h)
    assert acc[L.A_EPISODES_B] == 3 and acc[L.A_EPISODES_S] == 0


def test_command_variation_on_a_hand_built_command_sequence():
    """Samples every 3 steps of 1e-4 s with commands 5, 0, 1, -1, 2, 2 V at t = 0, 0.3,
    ..., 1.5 ms and a settle time of 0.6 ms: the samples at or after it are 1, -1, 2, 2
    (each with a predecessor), so the variation is (|1 - 0| + |-1 - 1| + |2 + 1| + 0) / 4
    = 1.5 V; the steps between samples (a held command of 99 V) do not count."""
    h = 1e-4
    cfg = apply_overrides(get("physical-2026a"), {"simulation.dt": h, "controller.sample_period": 3 * h,
                                            "simulation.settle_time": 6e-4})
    p = pack(cfg)
    X = initial_state(cfg)
    acc = _acc()
    commands = [5.0, 0.0, 1.0, -1.0, 2.0, 2.0]
    for k in range(3 * len(commands)):
        new = k % 3 == 0
        u = commands[k // 3] if new else 99.0
        accumulate_review(acc, k * h, u, new, 0.0, X, 3e6, 7e6, 0.0, p, 6e-4, h)
    m = metrics_from(acc, L.OK, cfg, X)
    assert m["command_variation"] == pytest.approx(1.5, rel=1e-15)


def test_supply_energy_of_a_steady_open_loop_extension():
    """The orifice valve opened by a constant 3 V (overlap 1.5 V), no leakage, no
    pressure clamp, 60 ms: everything the supply delivers went into chamber b, so
    int Q_supply dt = Ab dx1 + int (Vb + Ab x1)/beta_e dPb (the volume the chamber's
    compression takes, by the trapezoid rule on the series logged at every step). The
    supply energy is (Psup - Ptank) times it, to 1e-3 (the kernel's left Riemann sum
    over a flow that rises from 0 with the spool: about h/2 Q_end, 1e-4 of the total)."""
    cfg = apply_overrides(get("physical-2026a"), {
        "simulation.duration": 0.06, "simulation.dt": 1e-5, "simulation.log_every": 1,
        "plant.internal_leakage": 0.0, "plant.external_leakage": 0.0,
        "plant.pressure_clamp": False, "input.kind": "constant", "input.offset": 3.0})
    r = simulate(cfg, "open-loop", validate=False)
    m, s, pl = r.metrics, r.series, cfg.plant
    assert not m["stopped_early"]
    assert 0.0 < m["min_pressure"] and m["max_pressure"] < pl.supply_pressure
    dx = s["x1"][-1] - s["x1"][0]
    assert dx > 5e-3  # it extends
    vb = pl.volume_b + pl.area_b * s["x1"]
    compression = np.sum(0.5 * (vb[1:] + vb[:-1]) / pl.bulk_modulus * np.diff(s["Pb"]))
    volume = pl.area_b * dx + compression
    assert abs(compression) > 1e-3 * pl.area_b * dx  # the compression term matters here
    expected = (pl.supply_pressure - pl.tank_pressure) * volume
    assert m["supply_energy"] == pytest.approx(expected, rel=1e-3)
    assert m["efficiency"] == pytest.approx(m["mechanical_work_positive"] / m["supply_energy"])
    assert 0.0 < m["efficiency"] < 1.0


def test_the_chatter_frequency_must_be_below_the_steps_nyquist_frequency():
    """With dt = 1e-5 s the Nyquist frequency is 50 kHz: 50 kHz is refused, naming the
    key and the range; with the automatic step, a cut-off above the Nyquist frequency of
    the sample period (500 Hz at 1 kHz) is a warning, and a step that cannot resolve it
    gives no chatter metrics; a cut-off of 0 is refused by the field."""
    from hydroknee.scenario import load, resolve
    from hydroknee.validation import check

    def from_preset(name, overrides):
        return load(preset=name, overrides=overrides)

    bad = from_preset("paper", {"simulation.chatter_frequency": 5e4})
    (problem,) = [q for q in check(bad) if q.key == "simulation.chatter_frequency"]
    assert problem.severity == "error" and "< 50000 Hz" in problem.allowed
    assert not [q for q in check(from_preset("paper", {"simulation.chatter_frequency": 4.9e4}))
                if q.key == "simulation.chatter_frequency"]
    auto = from_preset("physical-2026a", {"simulation.chatter_frequency": 600.0})
    (problem,) = [q for q in check(auto) if q.key == "simulation.chatter_frequency"]
    assert problem.severity == "warning" and "< 500 Hz" in problem.allowed
    cfg = apply_overrides(get("physical-2026a"), {"simulation.dt": 1e-3,
                                            "simulation.chatter_frequency": 600.0})
    acc = _acc()
    acc[L.A_N] = acc[L.A_N_AFTER] = 10.0
    m = metrics_from(acc, L.OK, cfg, initial_state(cfg))
    assert m["chatter_velocity_rms"] is None and m["limit_cycle"] is False
    assert any(q.key == "simulation.chatter_frequency"
               for q in resolve(None, {"simulation.chatter_frequency": 0.0}).problems)


def test_the_physical_preset_is_flagged_in_its_limit_cycle():
    """Issue 18: the physical-2026a preset oscillates near 165 Hz with a sub-millimetre error.
    Its 10 s run (seed 0) has 94.7 mm/s RMS of velocity above 50 Hz at a zero-crossing
    frequency of 168 Hz, against 178 mm/s RMS of reference velocity: a limit cycle; the
    error the tables showed, 0.74 mm RMS, does not show it. Chamber b cavitates in
    hundreds of episodes."""
    m = simulate(get("physical-2026a"), validate=False).metrics
    assert m["limit_cycle"] is True
    assert 150.0 < m["chatter_peak_frequency"] < 185.0
    assert m["chatter_velocity_rms"] > 0.3 * m["reference_velocity_rms"]
    assert m["rms_z1_settled"] < 1e-3
    assert m["cavitation_episodes"]["b"] > 100
