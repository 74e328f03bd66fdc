"""``hydroknee experiment``: the signals, the designed experiment checked by simulating it,
and its files.

Oracles: the signals' defining properties (a chirp's instantaneous frequency from its
zero crossings, a PRBS's two levels and bit length, a multisine's lines on the FFT grid
inside the band, the steps' alternating signs); the written scenario, loaded from disk
and run by ``hydroknee.simulate``, reproduces the design's own simulated check bit for
bit; a design that hits an end stop is refused with nothing written.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from hydroknee import simulate
from hydroknee.cli import main
from hydroknee.experiments.excitation import signal
from hydroknee.scenario import load


def test_the_chirp_sweeps_log_evenly_from_f_lo_to_f_hi():
    """Zero crossings of the upward sweep: the local frequency 1 / (2 x crossing gap)
    at time t is f_lo r^(t/D), r = f_hi / f_lo, within 2 %."""
    t, u = signal("chirp", 2.0, (2.0, 40.0), 4.0, 10000.0)
    assert np.max(np.abs(u)) <= 2.0 and np.max(np.abs(u)) > 1.99
    z = t[:-1][np.sign(u[:-1]) != np.sign(u[1:])]
    mid, gap = 0.5 * (z[1:] + z[:-1]), np.diff(z)
    keep = (mid > 0.5) & (mid < 3.5)
    np.testing.assert_allclose(0.5 / gap[keep], 2.0 * 20.0 ** (mid[keep] / 4.0), rtol=0.02)


def test_the_prbs_has_two_levels_and_its_bit_length():
    t, u = signal("prbs", 1.5, (1.0, 40.0), 2.0, 1000.0)
    assert set(np.unique(u)) == {-1.5, 1.5}
    runs = np.diff(np.flatnonzero(np.diff(u) != 0))
    bit = round(1000.0 / (2.5 * 40.0))  # 10 samples
    assert np.all(runs % bit == 0) and runs.min() == bit


def test_the_multisine_puts_its_power_in_the_band():
    t, u = signal("multisine", 3.0, (2.0, 50.0), 4.0, 1000.0)
    assert np.max(np.abs(u)) == pytest.approx(3.0)
    power = np.abs(np.fft.rfft(u)) ** 2
    f = np.fft.rfftfreq(len(u), 1e-3)
    inside = (f >= 2.0 - 1e-9) & (f <= 50.0 + 1e-9)
    assert power[inside].sum() > (1 - 1e-12) * power.sum()
    assert 20 <= np.count_nonzero(power > 1e-6 * power.max()) <= 40


def test_the_steps_alternate_in_sign_within_the_amplitude():
    t, u = signal("steps", 4.0, (1.0, 20.0), 5.0, 1000.0, seed=3)
    levels = u[np.r_[0, np.flatnonzero(np.diff(u) != 0) + 1]]
    assert np.all(np.sign(levels[1:]) == -np.sign(levels[:-1]))
    assert np.all((np.abs(levels) >= 2.0) & (np.abs(levels) <= 4.0))


def _run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


def test_the_written_experiment_replays_its_check(tmp_path):
    out = tmp_path / "exp"
    res = _run(["experiment", "--preset", "physical-2026a", "--kind", "multisine", "--amplitude",
                "3", "--band", "2:40", "--duration", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert {p.name for p in out.iterdir()} == {"input.csv", "experiment.toml", "report.md",
                                                "experiment.png", "provenance.json"}
    assert "stroke" in res.output and "pressure" in res.output and "command" in res.output
    sc = load(str(out / "experiment.toml"))
    assert sc.input.kind == "table" and sc.input.file == str(out / "input.csv")
    assert sc.controller.open_loop and sc.controller.sample_period == 1e-3
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["command"] == "experiment" and prov["input_table"]["file"] == "input.csv"
    run = simulate(sc)
    assert not run.stopped_early
    # the design's own check, recomputed from the files: the rod stays inside its travel
    # by the margin the report gives
    left = [m for m in prov["margins"] if m["limit"] == "stroke"][0]["margin"]
    x = run.series["x1"]
    lo, hi = -0.0749091, 0.0233333  # reach (tests/test_cli.py) and Vs/As = 7/3 cm
    assert min(x.min() - lo, hi - x.max()) / (hi - lo) == pytest.approx(left, abs=1e-5)


def test_an_experiment_that_reaches_an_end_stop_is_refused_with_nothing_written(tmp_path):
    """A 9 V step train at 0.1-1 Hz for 10 s with its offset forced to +2 V drives the
    rod into its end stop."""
    out = tmp_path / "exp"
    res = CliRunner().invoke(main, [
        "experiment", "--preset", "physical-2026a", "--kind", "steps", "--amplitude", "7",
        "--offset", "2", "--band", "0.1:1", "--duration", "10", "--out", str(out)])
    assert res.exit_code == 2
    assert "stopped at" in res.output and "end_stop" in res.output
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, expected", [
    (["--band", "50:1"], "HIGH must exceed LOW"),
    (["--band", "1:600"], "below half the sample rate"),
    (["--band", "abc"], "expected LOW:HIGH"),
    (["--band", "0.1:20", "--duration", "2"], "at least 1 / --duration"),
    (["--amplitude", "12"], "exceeds plant.command_limit = 10 V"),
    (["--duration", "0.0105"], "a whole number of samples"),
])
def test_bad_designs_exit_2_naming_the_option(tmp_path, args, expected):
    out = tmp_path / "exp"
    res = CliRunner().invoke(main, ["experiment", "--preset", "physical-2026a", "--duration", "1",
                                    *args, "--out", str(out)])
    assert res.exit_code == 2 and expected in res.output, res.output
    assert not out.exists()


def test_an_existing_output_is_refused_without_force(tmp_path):
    out = tmp_path / "exp"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    res = CliRunner().invoke(main, ["experiment", "--preset", "physical-2026a", "--duration", "1",
                                    "--band", "2:40", "--out", str(out)])
    assert res.exit_code == 2 and "exists" in res.output
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
