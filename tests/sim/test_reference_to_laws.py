"""Every law reads the reference the closed loop evaluates (``reference_at``): a table
that tabulates a sinusoid gives the run of that sinusoid, for every controller.

The oracle is the sine reference itself, whose derivatives are closed forms; the table
path's only difference is its spline's error, which falls as the table is refined. A law
that read anything but the table (e.g. the sine slots of the parameter vector, at their
default 1 Hz) would feed forward another acceleration, whatever the table's resolution.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroknee import presets, simulate
from hydroknee.scenario import apply_overrides

#: Frequency of the tabulated sinusoid [Hz]: not the default 1 Hz of reference.frequency
#: (nor the disturbances'), so that a law reading the sine slots is caught.
FREQ = 0.7
#: Rows per period of the three tables: the middle one is compared with the sine, the
#: coarser shows the convergence, the finer gives the Richardson estimate.
ROWS = (800, 1600, 3200)
DURATION = 0.5

#: Every kind of law: the baselines with the fair tuning's gains (their acceleration
#: feed-forward ka > 0) and the six backstepping laws of the study, on the retuned plant.
CASES = [("retuned-pid", None), ("retuned-ladrc", None), ("retuned-smc", None),
         ("retuned-sf-dbi", None)] + [("retuned", c) for c in
                                      ("sf", "of", "sf-nodob", "of-nodob", "sf-noblf",
                                       "of-noblf")]
CHANNELS = ("x1", "u", "z1")


def _write_table(path, rows_per_period):
    """qd = 90 + 27 sin(2 pi FREQ t) deg over one period, periodic, exact float text."""
    t = np.arange(rows_per_period + 1) / (FREQ * rows_per_period)
    q = 90.0 + 27.0 * np.sin(2 * math.pi * FREQ * t)
    with open(path, "w") as f:
        f.write("time,knee_angle\n")
        for a, b in zip(t, q):
            f.write(f"{float(a)!r},{float(b)!r}\n")


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    d = tmp_path_factory.mktemp("tables")
    out = {}
    for n in ROWS:
        _write_table(d / f"sine{n}.csv", n)
        out[n] = str(d / f"sine{n}.csv")
    return out


def _runs(preset, controller, tables):
    """The sine run at ``FREQ`` and the runs on the tables. The tables' configurations
    keep the preset's ``reference.frequency`` (1 Hz), which a table does not read."""
    base = apply_overrides(presets.get(preset), {"simulation.duration": DURATION,
                                                 "simulation.log_every": 10})
    assert base.reference.frequency != FREQ
    sine_cfg = apply_overrides(base, {"reference.frequency": FREQ})
    sine = simulate(sine_cfg, controller)
    table = {n: simulate(apply_overrides(base, {"reference.kind": "table",
                                                "reference.file": tables[n]}), controller)
             for n in ROWS}
    return sine_cfg, sine, table


@pytest.mark.parametrize("preset, controller", CASES)
def test_a_tabulated_sine_runs_as_the_sine(preset, controller, tables):
    """The run on the table of ``ROWS[1]`` rows per period against the sine run, channel
    by channel (rod position, command, tracking error over the log).

    Tolerance from the spline's error: the reference's errors are those of the periodic
    cubic spline, O(h^4), O(h^3), O(h^2) in value, slope and curvature (Hall & Meyer;
    ``tests/test_reference_table.py`` checks them), so the run's difference from the
    sine run, a smooth function of the reference over a finite horizon, is O(h^p) with
    p >= 2. Halving h then divides it by 2^p >= 4, and Richardson's estimate of the
    error of the table with spacing h is ``|run(h) - run(h/2)| 2^p/(2^p - 1) <= 4/3
    |run(h) - run(h/2)|``; the test allows twice the difference between the two finest
    tables. The convergence is checked too, in the RMS over the log: the coarsest table
    is at least twice as far from the sine as the middle one. (The largest difference
    sits at a single sample near the reference's reversal, where the command switches
    with the sign of the velocity, and falls irregularly from table to table; the RMS
    falls by 4 or more. At ``ROWS[1]`` rows the curvature's relative error is about
    1e-5, and coarser tables converge irregularly for that reason.)
    """
    base, sine, table = _runs(preset, controller, tables)
    assert sine.metrics["event"] is None
    for n in ROWS:
        assert table[n].metrics["event"] is None
        np.testing.assert_array_equal(table[n].series["t"], sine.series["t"])
    coarse, fine, finest = (table[n] for n in ROWS)
    for name in CHANNELS:
        err_fine = np.max(np.abs(fine.series[name] - sine.series[name]))
        richardson = np.max(np.abs(fine.series[name] - finest.series[name]))
        assert err_fine <= 2.0 * richardson, (name, err_fine, richardson)
        rms_fine = np.sqrt(np.mean((fine.series[name] - sine.series[name]) ** 2))
        rms_coarse = np.sqrt(np.mean((coarse.series[name] - sine.series[name]) ** 2))
        assert rms_coarse >= 2.0 * rms_fine, (name, rms_coarse, rms_fine)


@pytest.mark.parametrize("preset", ["retuned-pid", "retuned-ladrc", "retuned-smc"])
def test_the_tolerance_is_far_below_the_feedforward_it_checks(preset, tables):
    """Not vacuous: the table's run agrees with the sine's far more closely than the
    baseline's acceleration feed-forward moves it (the run with ka = 0), so a law that
    fed forward another acceleration than the table's could not pass. (Before the
    reference was evaluated in one place, the laws read the 1 Hz sine of the default
    reference.frequency on a table: an acceleration error of the order of the
    acceleration itself.)"""
    base, sine, table = _runs(preset, None, tables)
    law = base.controller.kind
    no_ka = simulate(apply_overrides(base, {f"controller.{law}.acceleration_feedforward": 0.0}))
    effect = np.max(np.abs(no_ka.series["u"] - sine.series["u"]))
    err = np.max(np.abs(table[ROWS[1]].series["u"] - sine.series["u"]))
    assert err < 1e-2 * effect, (err, effect)
