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
    for name in table:  # as compare prints a number: fmt.sig
        assert cavitation[name] == (f"{sig(table[name]['cavitation_episodes_b'])} / "
                                    f"{sig(table[name]['cavitation_episodes_s'])}")
    labels = {"pid": "pid (`physical-pid`)", "sf": "sf (`physical-sf`)",
              LAW: "the tuned P + feed-forward law"}
    for name, label in labels.items():
        r = table[name]
        rms = (f"{sig(r['rms_z1_settled_mean'] * 1e3)} [{sig(r['rms_z1_settled_lo'] * 1e3)}, "
               f"{sig(r['rms_z1_settled_hi'] * 1e3)}]")
        cav = cavitation[name]
        assert f"| {label} | {rms} | {r['limit_cycle_runs']} of 10 | {cav} |" in PAGE, \
            (name, rms, cav)
        assert r["runs"] == 10 and r["events"] == 0


def test_the_pages_two_second_errors_are_those_of_the_runs(monkeypatch):
    """Section 4's settled RMS errors on the physical preset over 2 s (seed 0): the law
    with its defaults, with kp = 2000 V/m, the tuned PID, and the tuned law of the
    recorded scenario, each simulated here."""
    from hydroknee import presets
    from hydroknee.scenario import apply_overrides

    monkeypatch.chdir(REPO)  # examples/ is importable
    text = " ".join(PAGE.split())
    two = {"simulation.duration": 2.0, "simulation.seed": 0}
    law = presets.get("physical")

    def mm(config, controller=LAW):
        run = simulate(apply_overrides(config, two), controller)
        assert run.metrics["event"] is None
        return sig(run.metrics["rms_z1_settled"] * 1e3)

    default = mm(law)
    doubled = mm(apply_overrides(law, {"controller.python.params": {"kp": 2000.0,
                                                                   "kff": 17.6}}))
    pid = mm(presets.get("physical-pid"), "pid")
    tuned = mm(load(TUNED / "scenario.toml"))
    assert (f"settled RMS error (after the first second) of {default} mm with its "
            f"defaults") in text
    assert f"and {doubled} mm with `kp = 2000 V/m`" in text
    assert f"the tuned PID baseline of `physical-pid` gives {pid} mm" in text
    assert f"tuned, the law gives {tuned} mm over the same 2 s" in text


def test_the_examples_feed_forward_gains_are_the_plants_velocity_gains():
    """examples/p_feedforward.py derives kff = Ab / kv from each preset's model valve gain
    kv (the orifice valve linearised at the expected load,
    hydroknee.plant.servo_valve.model_valve_gain) and bore area Ab: the numbers its
    docstring quotes for both presets are those."""
    from hydroknee import presets
    from hydroknee.plant.servo_valve import model_valve_gain

    doc = " ".join((REPO / "examples" / "p_feedforward.py").read_text().split())
    old, new = presets.get("physical-2026a"), presets.get("physical")
    assert "kv / Ab = 3.98e-5 / 7e-4 = 0.0569 m/s per V" in doc
    assert f"{model_valve_gain(old):.3g}" == "3.98e-05" and old.plant.area_b == 7e-4
    assert f"{old.plant.area_b / model_valve_gain(old):.3g}" == "17.6"
    kv, Ab = model_valve_gain(new), new.plant.area_b
    assert (f"kv / Ab = {kv:.3g} / {Ab:.3g} = {kv / Ab:.3g} m/s per V".replace("e-06", "e-6")
            .replace("e-05", "e-5")) in doc
    assert f"kff = {Ab / kv:.3g} V s/m" in doc
    assert f"a loop gain of {1000.0 * kv / Ab:.0f} 1/s at the default" in doc
