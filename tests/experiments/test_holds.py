"""The physical plant's holds (docs/comparison.md, "Holding still"): the page's table is the
one its record generates, entries of the record re-run to the same metrics, and the
prose quotes the record.

Oracle for the re-runs: the record's values, written by an earlier run of the same
holds, compared within a relative 1e-6 (a recorded floating-point result is not
portable bit for bit across processors); the prose numbers are computed here from the
record by the rule the prose states (an oscillation: chatter RMS above 1 mm/s).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hydroknee.fmt import sig
from tools import holds
from tools.pages import doc_blocks

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "comparison.md"
#: The chatter RMS above which the prose calls a hold an oscillation [m/s].
OSCILLATING = 1e-3


@pytest.fixture(scope="module")
def record() -> dict:
    return json.loads(holds.RECORD.read_text())


def _flat(text: str) -> str:
    return " ".join(text.split())


def test_the_page_shows_the_records_table(record):
    blocks = dict(doc_blocks(PAGE.read_text()))
    assert blocks["comparison:holds-physical"] == holds.table(record)


def test_the_record_holds_every_controller_at_every_angle(record):
    assert [(h["controller"], h["angle_deg"]) for h in record["holds"]] == [
        (c, a) for c in holds.CONTROLLERS for a in holds.ANGLES_DEG]
    assert record["duration"] == holds.DURATION


@pytest.mark.parametrize("controller, angle", [("sf", 99.0), ("pid", 63.0), ("smc", 117.0),
                                               ("sf@physical", 81.0)])
def test_a_hold_re_run_gives_the_recorded_metrics(record, controller, angle):
    recorded = next(h for h in record["holds"]
                    if h["controller"] == controller and h["angle_deg"] == angle)
    now = holds.run_hold(controller, angle)
    for key in holds.METRICS:
        assert now[key] == pytest.approx(recorded[key], rel=1e-6), key


def test_the_prose_quotes_the_record(record):
    text = _flat(PAGE.read_text().split("#### Holding still")[1].split("\n## ")[0])
    fair = [h for h in record["holds"] if "@" not in h["controller"]]
    oscillating = {}
    for h in fair:
        if h["chatter_velocity_rms"] > OSCILLATING:
            oscillating.setdefault(h["controller"], []).append(h["angle_deg"])
    assert set(oscillating) == {"sf", "of", "pid", "ladrc", "smc"}
    assert oscillating["sf"] == oscillating["of"] == [81.0, 99.0, 117.0]
    assert oscillating["pid"] == oscillating["ladrc"] == oscillating["smc"] == [81.0, 117.0]
    worst = max(fair, key=lambda h: h["rms_z1_settled"])
    loudest = max(fair, key=lambda h: h["chatter_velocity_rms"])
    freqs = [h["chatter_peak_frequency"] for h in fair
             if h["chatter_velocity_rms"] > OSCILLATING]
    for quote in (f"settled RMS errors up to {sig(worst['rms_z1_settled'] * 1e6)} µm "
                  f"(`{worst['controller']}` at {worst['angle_deg']:.0f}°)",
                  f"chatter up to {sig(loudest['chatter_velocity_rms'] * 1e3)} mm/s "
                  f"(`{loudest['controller']}` at {loudest['angle_deg']:.0f}°)",
                  f"at {min(freqs):.0f}-{max(freqs):.0f} Hz"):
        assert quote in text, quote
    grid_sf = [h for h in record["holds"] if h["controller"] == "sf@physical"]
    assert all(h["chatter_velocity_rms"] < OSCILLATING for h in grid_sf)
    assert (f"chatter at most {sig(max(h['chatter_velocity_rms'] for h in grid_sf) * 1e3)} "
            f"mm/s) with a steady error of up to "
            f"{sig(max(h['rms_z1_settled'] for h in grid_sf) * 1e6)} µm") in text
    grid_pid = {h["angle_deg"]: h for h in record["holds"] if h["controller"] == "pid@physical"}
    assert f"{sig(grid_pid[63.0]['rms_z1_settled'] * 1e6)} µm at 63°" in text
    assert [a for a, h in grid_pid.items() if h["chatter_velocity_rms"] > OSCILLATING] == [81.0]


def test_the_grid_gains_hold_caveat_quotes_the_record(record):
    """The README and docs/exoskeleton.md, where they say the preset's grid PID and state
    feedback track the swing, add that held still the PID oscillates at 81 deg and the state
    feedback at none of the angles: computed here from the record by the prose's rule."""
    grid = {(h["controller"], h["angle_deg"]): h for h in record["holds"]
            if h["controller"] in ("pid@physical", "sf@physical")}
    pid81 = grid[("pid@physical", 81.0)]
    assert pid81["chatter_velocity_rms"] > OSCILLATING
    assert all(h["chatter_velocity_rms"] <= OSCILLATING
               for (c, _), h in grid.items() if c == "sf@physical")
    rms = f"{sig(pid81['rms_z1_settled'] * 1e6)} µm RMS"
    chatter = f"chatter {sig(pid81['chatter_velocity_rms'] * 1e3)} mm/s RMS"
    readme = _flat((ROOT / "README.md").read_text())
    assert f"held still at 81° the grid PID oscillates instead ({rms}, {chatter}" in readme
    exo = _flat((ROOT / "docs" / "exoskeleton.md").read_text())
    assert (f"held still at 81° instead, the grid PID sustains an oscillation ({rms}, chatter "
            f"{sig(pid81['chatter_velocity_rms'] * 1e3)} mm/s RMS") in exo
