"""The fair tuning: the same budget for every controller, and the tuned presets equal the
best points of the recorded searches."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hydroknee import presets
from hydroknee.experiments.search.fair import (FAIR_PLANTS, POPULATION, FairObjective,
                                               fair_tune, initial_population)
from hydroknee.params import Config, with_controller
from hydroknee.scenario import apply_overrides

ROOT = Path(__file__).resolve().parents[2]


def test_every_controller_gets_exactly_the_budget():
    """Two generations of the population, on a 0.2 s horizon: 2 x POPULATION
    evaluations whatever the number of searched keys (3 for the LADRC, 7 for sf); the
    first evaluation is the starting point; the best is the cheapest feasible one."""
    for name in ("ladrc", "sf"):
        rec = fair_tune("retuned", name, budget=2 * POPULATION, duration=0.2, seeds=(1,),
                        processes=1)
        assert rec["evaluations"] == 2 * POPULATION == len(rec["rows"])
        obj = FairObjective("retuned", name, 0.2, (1,))
        np.testing.assert_allclose(rec["rows"][0]["x"], initial_population(obj)[0])
        feasible = [r for r in rec["rows"] if r["feasible"]]
        assert rec["best"]["cost"] == min(r["cost"] for r in feasible)
        assert all(r["cost"] >= 1.0 for r in rec["rows"] if not r["feasible"])


def test_a_point_beyond_the_sampled_bound_is_infeasible_without_a_run():
    obj = FairObjective("physical", "pid")
    row = obj.details([np.log10(2000.0), 2.0, -2.0, -3.0])  # kp T = 2 at 1 kHz
    assert not row["feasible"] and row["failure"].startswith("validation")
    assert row["rms_mm"] == {}


@pytest.mark.parametrize("plant", FAIR_PLANTS)
def test_tuned_presets_are_the_recorded_best_points(plant):
    path = ROOT / "docs" / "search" / f"fair-{plant}.json"
    record = json.loads(path.read_text())
    assert record["searches"], path
    for name, search in record["searches"].items():
        assert search["evaluations"] == search["budget"]
        best = search["best"]
        if best is None:  # no feasible point: no preset, the comparison uses the plant's
            assert search["n_feasible"] == 0 and f"{plant}-{name}" not in presets.PRESETS
            continue
        cfg = presets.get(f"{plant}-{name}")
        obj = FairObjective(plant, name, search["duration"], tuple(search["seeds"]))
        expected = obj.config(obj.overrides(best["x"]))
        got = with_controller(apply_overrides(cfg, {"sim.duration": search["duration"]}),
                              name)
        assert got == expected, name
        # and the preset alone (no --controller) is that controller
        assert presets.get(f"{plant}-{name}").controller == expected.controller


@pytest.mark.parametrize("plant", FAIR_PLANTS)
def test_search_page_shows_the_recorded_searches(plant):
    from hydroknee.experiments.search.fair import search_table

    record = json.loads((ROOT / "docs" / "search" / f"fair-{plant}.json").read_text())
    assert search_table(record) in (ROOT / "docs" / "search.md").read_text()


def test_comparison_page_shows_the_training_costs():
    from hydroknee.experiments.search.fair import training_table

    records = [json.loads((ROOT / "docs" / "search" / f"fair-{p}.json").read_text())
               for p in FAIR_PLANTS]
    assert training_table(records) in (ROOT / "docs" / "comparison.md").read_text()


@pytest.mark.parametrize("plant", FAIR_PLANTS)
def test_each_search_ran_on_the_plant_its_preset_names(plant):
    """The conditions a record says its search held fixed are those the code holds now:
    a change of the plant's preset (such as where the rod starts) that the searches did
    not see fails here."""
    from hydroknee.experiments.search.fair import fixed_overrides

    record = json.loads((ROOT / "docs" / "search" / f"fair-{plant}.json").read_text())
    for name, search in record["searches"].items():
        obj = FairObjective(plant, name, search["duration"], tuple(search["seeds"]))
        now = {k: v for k, v in fixed_overrides(plant, name).items() if k not in obj.keys}
        assert apply_overrides(Config(), search["fixed"]) == apply_overrides(Config(), now), \
            name


def test_the_comparison_on_the_physical_plant_starts_at_rest():
    """docs/comparison.md: every entry of the physical comparison starts at x1 = 0, the
    tuned presets and the entries with another preset's gains alike."""
    from hydroknee.experiments.compare import controller_config
    from hydroknee.experiments.compare_heldout import heldout_spec

    assert presets.get("physical").initial.rod_position != 0.0
    for entry in ("sf", "pid", "sf-dbi", "sf@physical"):
        _, cfg = controller_config("physical", entry)
        assert cfg.initial.rod_position == 0.0, entry
        assert "[initial]\nrod_position = 0.0" in heldout_spec(
            "physical", entry, samples=2, seeds="10", duration=0.1)
