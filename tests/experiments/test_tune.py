"""Tuning any controller, a user's law included, by the fair comparison's search
(hydroknee.experiments.search.tune)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hydroknee.experiments.search.fair import TRAINING_SEEDS, FairObjective
from hydroknee.experiments.search.tune import (TuneError, parse_space, read_space, tune,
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
    obj = FairObjective("physical", LAW, space=space)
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
    a = tune("physical", LAW, space, start, budget=4, duration=1.5)
    assert a["rows"][0]["gains"] == start and a["evaluations"] == 4
    for row in a["rows"]:
        assert 200.0 <= row["gains"]["controller.python.params.kp"] <= 5000.0
        assert 5.0 <= row["gains"]["controller.python.params.kff"] <= 40.0
    best = a["best"]
    assert best is not None and best["cost"] == min(r["cost"] for r in a["rows"] if r["feasible"])
    obj = FairObjective("physical", LAW, duration=1.5, space=space)
    cfg = obj.config({**obj.fixed, **tuned_overrides(a)})
    assert cfg.controller.kind == "python" and cfg.controller.python.path == LAW
    assert cfg.controller.python.params == {
        k.rsplit(".", 1)[1]: v for k, v in best["gains"].items()}
    costs = []
    for seed in TRAINING_SEEDS:
        m = simulate(cfg, seed=seed).metrics
        costs.append(m["rms_z1_settled"])
    assert best["cost"] == pytest.approx(np.mean(costs), rel=1e-12)
    b = tune("physical", LAW, space, start, budget=4, duration=1.5)
    assert [r["gains"] for r in a["rows"]] == [r["gains"] for r in b["rows"]]
    assert [r["cost"] for r in a["rows"]] == [r["cost"] for r in b["rows"]]
    assert a["space"]["controller.python.params.kp"] == {"low": 200.0, "high": 5000.0,
                                                         "log": True}


def test_a_built_in_law_without_a_space_is_searched_in_its_declared_box():
    """The PID with no space file: its declared box and start, all keys on log10, the
    comparison's own search (its first trial is the law's declared start)."""
    from hydroknee.control.registry import LAWS

    r = tune("physical", "pid", budget=1, duration=1.0)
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
    ("physical", LAW, None, "--space"),
    ("physical", "mpc", None, "--controller"),
    ("physical", "pkg:", None, "--controller,--space"),
    ("physical", "pid", None, "--budget"),
])
def test_a_bad_tuning_request_is_refused_before_any_run(plant, controller, space, what):
    """Every problem at once, each naming its option."""
    with pytest.raises(TuneError) as err:
        tune(plant, controller, space, budget=0 if what == "--budget" else 3)
    assert [p.key for p in err.value.problems] == what.split(",")
