"""Tuning any controller, a user's law included, by the fair comparison's search
(hydroknee.experiments.tuning.tune)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hydroknee.experiments.tuning.fair import TRAINING_SEEDS, FairObjective
from hydroknee.experiments.tuning.tune import (TuneError, parse_space, read_space, tune,
                                               tuned_overrides)
from hydroknee.sim.simulate import simulate

LAW = "examples.p_feedforward:PFeedForward"
SPACE = {"space": {"controller.python.params.kp": {"low": 200.0, "high": 5000.0, "log": True},
                   "controller.python.params.kff": {"low": 5.0, "high": 40.0}}}


@pytest.fixture
def repo(monkeypatch):
    monkeypatch.chdir(Path(__file__).resolve().parents[2])  # examples/ is importable


def test_a_space_without_a_start_begins_at_the_centre_of_its_box():
    """The first trial is the box's centre: the geometric mean of a log key's bounds,
    sqrt(200 x 5000) = 1000, and the mean of a linear key's, (5 + 40) / 2 = 22.5 (by
    hand); the search coordinates are log10 of a log key and the value itself."""
    space, start, problems = parse_space(SPACE)
    assert problems == [] and start == {}
    obj = FairObjective("physical-2026a", LAW, space=space)
    assert obj.start == {"controller.python.params.kp": pytest.approx(1000.0, rel=1e-12),
                         "controller.python.params.kff": 22.5}
    assert obj.bounds["controller.python.params.kp"] == (math.log10(200.0), math.log10(5000.0))
    assert obj.bounds["controller.python.params.kff"] == (5.0, 40.0)
    assert obj.overrides([3.0, 10.0])["controller.python.params.kp"] == 1000.0
    assert obj.overrides([3.0, 10.0])["controller.python.params.kff"] == 10.0


def test_a_tuned_users_law_reproduces_its_cost_and_the_search_its_rows(repo):
    """Oracles: the first trial is the start given; the best point's cost is the mean
    settled RMS of hydroknee.simulate of that configuration over the training seeds (a
    second path to the number); the same seed gives the same rows, bit for bit; no
    trial leaves the box."""
    space, _, _ = parse_space(SPACE)
    start = {"controller.python.params.kp": 1000.0, "controller.python.params.kff": 17.6}
    a = tune("physical-2026a", LAW, space, start, budget=4, duration=1.5)
    assert a["rows"][0]["gains"] == start and a["evaluations"] == 4
    for row in a["rows"]:
        assert 200.0 <= row["gains"]["controller.python.params.kp"] <= 5000.0
        assert 5.0 <= row["gains"]["controller.python.params.kff"] <= 40.0
    best = a["best"]
    assert best is not None and best["cost"] == min(r["cost"] for r in a["rows"] if r["feasible"])
    obj = FairObjective("physical-2026a", LAW, duration=1.5, space=space)
    cfg = obj.config({**obj.fixed, **tuned_overrides(a)})
    assert cfg.controller.kind == "python" and cfg.controller.python.path == LAW
    assert cfg.controller.python.params == {
        k.rsplit(".", 1)[1]: v for k, v in best["gains"].items()}
    costs = []
    for seed in TRAINING_SEEDS:
        m = simulate(cfg, seed=seed).metrics
        costs.append(m["rms_z1_settled"])
    assert best["cost"] == pytest.approx(np.mean(costs), rel=1e-12)
    b = tune("physical-2026a", LAW, space, start, budget=4, duration=1.5)
    assert [r["gains"] for r in a["rows"]] == [r["gains"] for r in b["rows"]]
    assert [r["cost"] for r in a["rows"]] == [r["cost"] for r in b["rows"]]
    assert a["space"]["controller.python.params.kp"] == {"low": 200.0, "high": 5000.0,
                                                         "log": True}


def test_a_built_in_law_without_a_space_is_searched_in_its_declared_box():
    """The PID with no space file: its declared box and start, all keys on log10, the
    comparison's own search (its first trial is the law's declared start)."""
    from hydroknee.control.registry import LAWS

    r = tune("physical-2026a", "pid", budget=1, duration=1.0)
    assert r["space"] is None
    assert r["bounds"] == {k: list(v) for k, v in LAWS["pid"].search_box.items()}
    assert r["rows"][0]["gains"] == {k: float(f"{v:.4g}")
                                     for k, v in LAWS["pid"].search_start.items()}


@pytest.mark.parametrize("data, key, allowed", [
    ({"space": {"plant.nope": {"low": 1, "high": 2}}}, "space.plant.nope", "number key"),
    ({"space": {"controller.kind": {"low": 1, "high": 2}}}, "space.controller.kind",
     "number key"),
    ({"space": {"plant.mass": {"low": 3, "high": 2}}}, "space.plant.mass", "low < high"),
    ({"space": {"plant.mass": {"low": 0.0, "high": 2, "log": True}}}, "space.plant.mass.low",
     "> 0 with log"),
    ({"space": {"plant.mass": {"low": 1, "high": 2, "log": "yes"}}}, "space.plant.mass.log",
     "true or false"),
    ({"space": {"plant.mass": 3.0}}, "space.plant.mass", "{low = ..."),
    ({"space": {"plant.mass": {"low": 1, "high": 2}}, "start": {"plant.mass": 5}},
     "start.plant.mass", "in [1, 2]"),
    ({"space": {"plant.mass": {"low": 1, "high": 2}}, "start": {"plant.bulk_modulus": 5}},
     "start.plant.bulk_modulus", "a key of [space]"),
    ({"space": {}}, "space", "a table [space]"),
    ({"space": {"plant.mass": {"low": 1, "high": 2}}, "grid": {}}, "grid", "[space] and"),
])
def test_a_bad_space_names_the_key_its_value_and_the_range(data, key, allowed):
    _, _, problems = parse_space(data)
    assert [p.key for p in problems] == [key]
    assert allowed in problems[0].allowed


def test_a_space_file_is_read_and_a_bad_one_refused(tmp_path):
    good = tmp_path / "space.toml"
    good.write_text('[space]\n"controller.python.params.kp" = {low = 100.0, high = 1e4, '
                    'log = true}\n[start]\n"controller.python.params.kp" = 500.0\n')
    assert read_space(good) == ({"controller.python.params.kp": (100.0, 1e4, True)},
                                {"controller.python.params.kp": 500.0})
    bad = tmp_path / "bad.toml"
    bad.write_text("[space\n")
    with pytest.raises(TuneError):
        read_space(bad)


@pytest.mark.parametrize("plant, controller, space, what", [
    ("paper", "pid", None, "--preset"),
    ("physical-2026a", LAW, None, "--space"),
    ("physical-2026a", "mpc", None, "--controller"),
    ("physical-2026a", "pkg:", None, "--controller,--space"),
    ("physical-2026a", "pid", None, "--budget"),
])
def test_a_bad_tuning_request_is_refused_before_any_run(plant, controller, space, what):
    """Every problem at once, each naming its option."""
    with pytest.raises(TuneError) as err:
        tune(plant, controller, space, budget=0 if what == "--budget" else 3)
    assert [p.key for p in err.value.problems] == what.split(",")


# ---- the command ---------------------------------------------------------------------

def _tune_cli(args):
    from click.testing import CliRunner

    from hydroknee.cli import main
    return CliRunner().invoke(main, ["tune", *args])


def test_hydroknee_tune_writes_a_record_a_scenario_and_the_next_command(repo, tmp_path):
    """The command on the example law: its scenario.toml runs the best point, whose
    training cost (metrics.json) is the mean settled RMS of hydroknee.simulate of that
    scenario over the training seeds (a second path); an existing output is refused
    without --force and replaced with it."""
    import json

    from hydroknee.scenario import load

    (tmp_path / "space.toml").write_text(
        '[space]\n"controller.python.params.kp" = {low = 500.0, high = 4000.0, log = true}\n')
    out = tmp_path / "tuned"
    args = ["--controller", LAW, "--space", str(tmp_path / "space.toml"), "--budget", "3",
            "--duration", "1.5", "--out", str(out), "--quiet"]
    res = _tune_cli(args)
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["evaluations"] == 3 and metrics["controller"] == LAW
    assert len((out / "evaluations.csv").read_text().splitlines()) == 4  # a header, 3 rows
    record = json.loads((out / "record.json").read_text())
    assert [r["evaluation"] for r in record["rows"]] == [1, 2, 3]
    sc = load(out / "scenario.toml")
    assert sc.controller.kind == "python" and sc.controller.python.path == LAW
    kp = metrics["best"]["gains"]["controller.python.params.kp"]
    assert sc.controller.python.params["kp"] == kp
    costs = [simulate(sc.model_copy(update={"simulation": sc.simulation.model_copy(
        update={"duration": 1.5})}), seed=s).metrics["rms_z1_settled"] for s in TRAINING_SEEDS]
    assert metrics["best"]["cost"] == pytest.approx(np.mean(costs), rel=1e-12)
    report = (out / "report.md").read_text()
    # the default plant is the sized leg plant, physical
    assert metrics["plant"] == "physical"
    assert "hydroknee compare --preset physical --controllers pid,sf," + LAW in report
    assert f"--set controller.python.params.kp={kp!r}" in report
    assert (out / "convergence.png").stat().st_size > 0
    before = (out / "metrics.json").read_text()
    again = _tune_cli(args)
    assert again.exit_code == 2 and "--force" in again.output
    assert (out / "metrics.json").read_text() == before
    assert _tune_cli([*args, "--force"]).exit_code == 0


@pytest.mark.parametrize("args, what", [
    (["--controller", LAW], "--space"),
    (["--controller", "mpc"], "--controller"),
    (["--controller", "pid", "--budget", "0"], "--budget"),
    (["--controller", "pid", "--preset", "paper"], "--preset"),
])
def test_hydroknee_tune_refuses_bad_input_by_name(repo, tmp_path, args, what):
    res = _tune_cli([*args, "--out", str(tmp_path / "t")])
    assert res.exit_code == 2 and what in res.output and "Traceback" not in res.output
    assert not (tmp_path / "t").exists()


def test_hydroknee_tune_refuses_a_bad_space_file_by_key(repo, tmp_path):
    (tmp_path / "space.toml").write_text('[space]\n"plant.mass" = {low = 3.0, high = 2.0}\n')
    res = _tune_cli(["--controller", "pid", "--space", str(tmp_path / "space.toml"),
                     "--out", str(tmp_path / "t")])
    assert res.exit_code == 2 and "space.plant.mass" in res.output and "low < high" in res.output
    assert not (tmp_path / "t").exists()


def test_the_tune_command_offers_every_plant_of_the_fair_tuning():
    """--preset takes exactly the plants the fair tuning has a record of: the files
    src/hydroknee/data/fair/<plant>.json (read from the package's directory here, not from
    the constant the command reads); another preset is refused, naming each plant."""
    fair = Path(__file__).resolve().parents[2] / "src" / "hydroknee" / "data" / "fair"
    plants = sorted(p.stem for p in fair.glob("*.json"))
    assert "physical" in plants and "physical-2026a" in plants
    res = _tune_cli(["--controller", "pid", "--preset", "paper", "--out", "never", "--quiet"])
    assert res.exit_code == 2 and "--preset" in res.output, res.output
    assert all(f"'{p}'" in res.output for p in plants), res.output
    assert not Path("never").exists()
