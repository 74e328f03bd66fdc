"""``hydroknee reference show``: its files, its margins, and its refusal to overwrite."""

import json
import math
import os

import numpy as np
import pytest
from click.testing import CliRunner

from hydroknee.cli import main
from hydroknee.experiments.reference_show import reference_summary
from hydroknee.scenario import load

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
GAIT = os.path.join(ROOT, "scenarios", "gait", "gait-physical-2026a.toml")


def test_summary_of_the_paper_sine_matches_its_closed_form():
    """qd = 90 + 27 sin(2 pi t) deg: range 63..117 deg, peak speed 27 * 2 pi deg/s,
    peak acceleration 27 (2 pi)^2 deg/s^2, at t = 0.75 and 0.25 s."""
    s = reference_summary(load(preset="paper"))
    assert s["cycle"] == 1.0
    ka = s["knee_angle"]
    assert ka["min"] == pytest.approx(63.0, abs=1e-9) and ka["t_min"] == pytest.approx(0.75)
    assert ka["max"] == pytest.approx(117.0, abs=1e-9) and ka["t_max"] == pytest.approx(0.25)
    assert s["peak_knee_speed"] == pytest.approx(27 * 2 * math.pi, rel=1e-9)
    assert s["peak_knee_acceleration"] == pytest.approx(27 * (2 * math.pi) ** 2, rel=1e-5)
    assert s["rod"]["max"] == pytest.approx(0.008, abs=1e-12)  # d7 = L(117 deg) - 8 mm


def test_reference_show_writes_its_files_and_refuses_an_existing_output(tmp_path):
    out = tmp_path / "show"
    res = CliRunner().invoke(main, ["reference", "show", "--scenario", GAIT, "--out",
                                    str(out)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "margin at the peak" in res.stdout and "x1d(0)" in res.stdout
    for name in ("reference.png", "reference.pdf", "reference.csv", "margins.json",
                 "scenario.toml", "provenance.json"):
        assert (out / name).is_file(), name
    margins = json.loads((out / "margins.json").read_text())
    assert margins["flow"]["retract"]["min_margin"] > 1.0
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["reference_table"]["file"].endswith("synthetic_gait.csv")
    assert len(prov["reference_table"]["sha256"]) == 64
    # the scenario written beside the figure shows the same reference
    assert load(out / "scenario.toml").reference == load(GAIT).reference
    before = (out / "margins.json").read_bytes()
    again = CliRunner().invoke(main, ["reference", "show", "--scenario", GAIT, "--out",
                                      str(out)], catch_exceptions=False)
    assert again.exit_code == 2 and "--force" in again.stderr
    assert (out / "margins.json").read_bytes() == before  # nothing already written is lost
    data = np.genfromtxt(out / "reference.csv", delimiter=",", names=True)
    assert data["t"][-1] == pytest.approx(1.1)


def test_a_still_reference_needs_no_flow(tmp_path):
    """A reference that does not move (amplitude 0) needs no flow: the command reports
    an infinite margin (null in margins.json) instead of failing on an empty ratio."""
    out = tmp_path / "still"
    res = CliRunner().invoke(main, ["reference", "show", "--preset", "physical-2026a", "--set",
                                    "reference.amplitude=0", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "margin at the peak inf, smallest inf" in res.output
    flow = json.loads((out / "margins.json").read_text())["flow"]
    assert flow["extend"]["peak_need"] == 0.0
    assert flow["extend"]["min_margin"] is None and flow["retract"]["min_margin"] is None
