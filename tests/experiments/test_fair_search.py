"""The fair tuning: the same budget for every controller, and the tuned presets equal the
best points of the recorded searches."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hydroknee import presets
from hydroknee.experiments.tuning.fair import (FAIR_PLANTS, POPULATION, FairObjective,
                                               fair_tune, initial_population)
from hydroknee.params import Config, with_controller
from hydroknee.scenario import apply_overrides
from hydroknee.search_records import read_record

ROOT = Path(__file__).resolve().parents[2]
RECORDS = ROOT / "data" / "search"


@pytest.mark.parametrize("optimiser", ["tpe", "de"])
def test_every_controller_gets_exactly_the_budget(optimiser):
    """Two generations' worth of evaluations, on a 0.2 s horizon: exactly the budget
    whatever the number of searched keys (3 for the LADRC, 7 for sf) and the optimiser;
    the first evaluation is the starting point; the best is the cheapest feasible one;
    an infeasible point costs more than any feasible one can (|z1| < kb = 50 mm)."""
    for name in ("ladrc", "sf"):
        rec = fair_tune("retuned", name, budget=2 * POPULATION, duration=0.2, seeds=(1,),
                        optimiser=optimiser)
        assert rec["evaluations"] == 2 * POPULATION == len(rec["rows"])
        assert [r["evaluation"] for r in rec["rows"]] == list(range(1, 2 * POPULATION + 1))
        obj = FairObjective("retuned", name, 0.2, (1,))
        np.testing.assert_allclose(rec["rows"][0]["x"], initial_population(obj)[0])
        feasible = [r for r in rec["rows"] if r["feasible"]]
        assert rec["best"]["cost"] == min(r["cost"] for r in feasible)
        assert all(r["cost"] >= 1.0 for r in rec["rows"] if not r["feasible"])
        assert all(r["cost"] < 0.05 for r in feasible)


def test_tpe_is_reproducible_and_stays_in_the_box():
    """Same seed, same trials, bit for bit; another seed, other trials; every trial
    inside the box (log10 bounds)."""
    runs = [fair_tune("retuned", "pid", budget=14, duration=0.2, seeds=(1,), seed=s)
            for s in (0, 0, 1)]
    assert runs[0]["rows"] == runs[1]["rows"]
    assert [r["x"] for r in runs[0]["rows"][1:]] != [r["x"] for r in runs[2]["rows"][1:]]
    bounds = runs[0]["bounds"]
    for row in runs[0]["rows"] + runs[2]["rows"]:
        for k, xi in zip(runs[0]["keys"], row["x"]):
            assert bounds[k][0] <= xi <= bounds[k][1]


def test_bad_optimiser_settings_are_refused():
    with pytest.raises(ValueError, match="optimiser 'cma'"):
        fair_tune("retuned", "pid", budget=12, optimiser="cma")
    with pytest.raises(ValueError, match="processes 2"):
        fair_tune("retuned", "pid", budget=12, processes=2)
    with pytest.raises(ValueError, match="budget 13: a multiple of 12"):
        fair_tune("retuned", "pid", budget=13, optimiser="de")


def test_the_tuned_presets_are_read_from_the_records_compact_copies(tmp_path):
    """hydroknee/data/fair/<plant>.json is what --presets writes from the records:
    writing them again into another folder gives the same files, and the presets'
    gains are the records' best points."""
    from tools.fair_search import write_presets

    records = [read_record(RECORDS / f"fair-{p}.jsonl")
               for p in FAIR_PLANTS]
    write_presets(records, tmp_path)
    shipped = Path(presets.__file__).parent / "data" / "fair"
    for p in FAIR_PLANTS:
        assert (tmp_path / f"{p}.json").read_text() == (shipped / f"{p}.json").read_text()
    for record in records:
        for name, search in record["searches"].items():
            if search["best"] is not None:
                assert presets.FAIR_GAINS[record["plant"]][name] == search["best"]["gains"]


def test_a_point_beyond_the_sampled_bound_is_infeasible_without_a_run():
    obj = FairObjective("physical-2026a", "pid")
    row = obj.details([np.log10(2000.0), 2.0, -2.0, -3.0])  # kp T = 2 at 1 kHz
    assert not row["feasible"] and row["failure"].startswith("validation")
    assert row["rms_mm"] == {}


@pytest.mark.parametrize("plant", FAIR_PLANTS)
def test_tuned_presets_are_the_recorded_best_points(plant):
    path = RECORDS / f"fair-{plant}.jsonl"
    record = read_record(path)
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
        got = with_controller(apply_overrides(cfg, {"simulation.duration": search["duration"]}),
                              name)
        assert got == expected, name
        # and the preset alone (no --controller) is that controller
        assert presets.get(f"{plant}-{name}").controller == expected.controller


@pytest.mark.parametrize("plant", FAIR_PLANTS)
def test_search_page_shows_the_recorded_searches(plant):
    from hydroknee.experiments.tuning.fair import search_table

    record = read_record(RECORDS / f"fair-{plant}.jsonl")
    assert search_table(record) in (ROOT / "docs" / "search.md").read_text()


def test_comparison_page_shows_the_training_costs():
    from hydroknee.experiments.tuning.fair import training_table

    records = [read_record(RECORDS / f"fair-{p}.jsonl")
               for p in FAIR_PLANTS]
    assert training_table(records) in (ROOT / "docs" / "comparison.md").read_text()


@pytest.mark.parametrize("plant", FAIR_PLANTS)
def test_each_search_ran_on_the_plant_its_preset_names(plant):
    """The conditions a record says its search held fixed are those the code holds now:
    a change of the plant's preset (such as where the rod starts) that the searches did
    not see fails here."""
    from hydroknee.experiments.tuning.fair import fixed_overrides

    record = read_record(RECORDS / f"fair-{plant}.jsonl")
    for name, search in record["searches"].items():
        obj = FairObjective(plant, name, search["duration"], tuple(search["seeds"]))
        now = {k: v for k, v in fixed_overrides(plant, name).items() if k not in obj.keys}
        assert apply_overrides(Config(), search["fixed"]) == apply_overrides(Config(), now), \
            name


def test_the_comparison_on_the_physical_plant_starts_where_its_preset_starts():
    """docs/comparison.md: every entry of the physical-2026a comparison, tuned presets and
    entries with another preset's gains alike, starts the rod at the physical-2026a preset's
    x1(0) = x1d(0), the wearer's knee."""
    from hydroknee.experiments.compare import controller_config
    from hydroknee.experiments.compare_heldout import heldout_spec
    from hydroknee.sweep import load

    x0 = presets.get("physical-2026a").initial.rod_position
    assert x0 != 0.0
    for entry in ("sf", "pid", "sf-dbi", "sf@physical-2026a"):
        _, cfg = controller_config("physical-2026a", entry)
        assert cfg.initial.rod_position == x0, entry
        plan, _ = load(text=heldout_spec("physical-2026a", entry, samples=2, seeds="10",
                                         duration=0.1))
        configs = [plan.config(i) for c in range(plan.n_chunks) for i in plan.indices(c)]
        assert len(configs) == 2
        assert all(c.initial.rod_position == x0 for c in configs), entry


@pytest.mark.parametrize("plant", FAIR_PLANTS)
def test_the_heldout_draws_are_model_errors_for_every_controller(plant):
    """Equal knowledge: in every held-out run each controller's model of the plant is
    the nominal plant's, whatever the draw (and the draws do move the plant)."""
    from hydroknee.experiments.compare_heldout import UNCERTAIN_KEYS, heldout_spec
    from hydroknee.plant.leg import model_mass
    from hydroknee.plant.servo_valve import model_valve_gain
    from hydroknee.scenario.keys import key_value
    from hydroknee import layout as L
    from hydroknee.sim.packing import pack
    from hydroknee.sweep import load

    for entry in ("sf", "pid", "ladrc"):
        plan, _ = load(text=heldout_spec(plant, entry, samples=3, seeds="10", duration=0.1))
        nominal = presets.get(f"{plant}-{entry}")
        configs = [plan.config(i) for c in range(plan.n_chunks) for i in plan.indices(c)]
        for cfg in configs:
            # the kernel's own parameter vector, at a fixed step (physical-2026a's is "auto")
            p = pack(apply_overrides(cfg, {"simulation.dt": cfg.controller.sample_period / 10}))
            if nominal.controller.mass == "leg":  # the nominal leg's equivalent mass
                assert p[L.M_CTRL] == model_mass(nominal) != model_mass(cfg)
            else:
                assert p[L.M_CTRL] == nominal.plant.mass
            assert p[L.BETA_CTRL] == nominal.plant.bulk_modulus
            assert p[L.B_UP_CTRL] == nominal.plant.deadband_upper
            assert p[L.B_LO_CTRL] == nominal.plant.deadband_lower
            assert p[L.KV_CTRL] == model_valve_gain(nominal)
        for key in UNCERTAIN_KEYS[plant]:
            drawn = {key_value(c, key) for c in configs}
            assert len(drawn) == 3 and key_value(nominal, key) not in drawn, key


def test_training_table_tolerates_a_controller_a_record_has_not_searched():
    """A controller of FAIR_CONTROLLERS that no record has searched yet (smc before its
    tuning) is left out of the table; one that only some records have is "not tuned"
    in the others."""
    from hydroknee.experiments.tuning.fair import FAIR_CONTROLLERS, training_table

    best = {"best": {"cost": 1e-4}}
    a = {"plant": "retuned", "searches": {"pid": best, "ladrc": best}}
    b = {"plant": "physical-2026a", "searches": {"pid": best}}
    assert "smc" in FAIR_CONTROLLERS
    table = training_table([a, b])
    assert table.splitlines()[0] == "| plant | pid | ladrc |"
    assert table.splitlines()[3] == "| physical-2026a | 0.100 mm | not tuned |"
    assert "smc" not in training_table([a, b])
    with_smc = {"plant": "retuned", "searches": {"pid": best, "smc": {"best": None}}}
    assert training_table([with_smc, b]).splitlines()[3] == \
        "| physical-2026a | 0.100 mm | not tuned |"
    assert training_table([with_smc]).splitlines()[2] == \
        "| retuned | 0.100 mm | no feasible point |"
