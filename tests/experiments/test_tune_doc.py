"""docs/your-controller.md's tuning numbers against the recorded run
(docs/tune/p-feedforward/, docs/tune/p-feedforward-compare/), and the recorded best
point against a second path: hydroknee.simulate of the recorded tuned scenario."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.fmt import sig
from hydroknee.scenario import load

REPO = Path(__file__).resolve().parents[2]
TUNED = REPO / "docs" / "tune" / "p-feedforward"
COMPARED = REPO / "docs" / "tune" / "p-feedforward-compare"
PAGE = (REPO / "docs" / "your-controller.md").read_text()
LAW = "examples.p_feedforward:PFeedForward"


@pytest.fixture(scope="module")
def tuned():
    return json.loads((TUNED / "metrics.json").read_text())


def test_the_page_states_the_recorded_search(tuned):
    best = tuned["best"]
    kp = best["gains"]["controller.python.params.kp"]
    kff = best["gains"]["controller.python.params.kff"]
    assert tuned["evaluations"] == tuned["budget"] == 798
    assert f"Of its 798 evaluations {tuned['n_feasible']} were" in PAGE
    assert f"at evaluation {best['evaluation']}, is `kp = {kp:g} V/m`" in PAGE
    assert f"`kff = {kff:g} V s/m`" in PAGE
    assert f"training cost of\n{sig(best['cost'] * 1e3)} mm against " \
           f"{sig(tuned['start']['cost'] * 1e3)} mm at the start" in PAGE
    assert f"({tuned['wall_s']:.0f} s of wall time" in PAGE
    assert f"--set controller.python.params.kp={kp!r} " \
           f"--set controller.python.params.kff={kff!r}" in PAGE


def test_the_recorded_best_point_costs_what_the_record_says(tuned):
    """The recorded tuned scenario, simulated on the training seeds over the training
    horizon: the mean settled RMS is the record's best cost (on another CPU within
    1e-6, the floating-point digest is not portable)."""
    sc = load(TUNED / "scenario.toml")
    assert sc.controller.python.path == LAW
    assert sc.controller.python.params == {
        k.rsplit(".", 1)[1]: v for k, v in tuned["best"]["gains"].items()}
    sc = sc.model_copy(update={"simulation": sc.simulation.model_copy(
        update={"duration": tuned["duration"]})})
    costs = [simulate(sc, seed=s).metrics["rms_z1_settled"] for s in tuned["seeds"]]
    assert float(np.mean(costs)) == pytest.approx(tuned["best"]["cost"], rel=1e-6)


def test_the_pages_comparison_table_is_the_recorded_one():
    table = {r["controller"]: r for r in json.loads(
        (COMPARED / "metrics.json").read_text())["table"]}
    assert set(table) == {"pid", "sf", LAW}
    assert json.loads((COMPARED / "provenance.json").read_text())["seeds"] == list(range(10, 20))
    # the recorded report's cavitation column, as compare formats it
    lines = (COMPARED / "report.md").read_text().splitlines()
    header = next(line for line in lines if line.startswith("| controller | gains"))
    def cells_of(line):  # a Markdown row's cells ("\|" is a pipe inside a cell)
        return [c.strip() for c in re.split(r"(?<!\\)\|", line)]

    col = cells_of(header).index("cavitation episodes b / s")
    cavitation = {}
    for line in lines:
        cells = cells_of(line)
        if len(cells) > col and cells[1] in table:
            cavitation[cells[1]] = cells[col]
    assert cavitation["pid"] == (f"{table['pid']['cavitation_episodes_b']:.2f} / "
                                 f"{table['pid']['cavitation_episodes_s']:.0f}")
    labels = {"pid": "pid (`physical-2026a-pid`)", "sf": "sf (`physical-2026a-sf`)",
              LAW: "the tuned P + feed-forward law"}
    for name, label in labels.items():
        r = table[name]
        rms = (f"{sig(r['rms_z1_settled_mean'] * 1e3)} [{sig(r['rms_z1_settled_lo'] * 1e3)}, "
               f"{sig(r['rms_z1_settled_hi'] * 1e3)}]")
        cav = cavitation[name]
        assert f"| {label} | {rms} | {r['limit_cycle_runs']} of 10 | {cav} |" in PAGE, \
            (name, rms, cav)
        assert r["runs"] == 10 and r["events"] == 0
