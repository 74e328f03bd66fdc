"""Tiny-budget runs of the preset searches: structure, ranking and constraints; grids
and objectives whose best point is known by construction; the records and their JSON
files."""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydroknee import layout as L
from hydroknee.sim.packing import initial_state

from hydroknee import presets
from hydroknee.paper import search
from hydroknee.paper.search import common
from hydroknee.params import CONTROLLERS, Config
from hydroknee.scenario import apply_overrides
from hydroknee.search_records import read_record

ROOT = Path(__file__).resolve().parents[2]
RECORDS = ROOT / "data" / "search"
# the package re-exports the function retune under the name of its module
retune_module = importlib.import_module("hydroknee.paper.search.retune")

SPACE = {
    "kv": [("1e-06", {"plant.valve_gain": 1e-6}), ("3e-06", {"plant.valve_gain": 3e-6})],
    "direction_aware": [("off", {"controller.backstepping.direction_aware_gain": False}),
                        ("on", {"controller.backstepping.direction_aware_gain": True})],
}


def test_grid_is_the_full_product():
    points = search.grid(SPACE)
    assert len(points) == 4
    assert {tuple(p["labels"].values()) for p in points} == {
        ("1e-06", "off"), ("1e-06", "on"), ("3e-06", "off"), ("3e-06", "on")}
    for p in points:
        assert set(p["overrides"]) == {"plant.valve_gain", "controller.backstepping.direction_aware_gain"}


def test_calibration_may_not_touch_published_gains():
    with pytest.raises(ValueError, match="open quantities"):
        search.calibrate({"k3": [("3000", {"controller.backstepping.k3": 3000.0})]}, processes=1)


def test_calibrate_tiny(tmp_path):
    log = tmp_path / "cal.log"
    res = search.calibrate(SPACE, budget=3, duration=1.2, seeds=(1,), verify_top=2,
                           verify_duration=1.3, verify_seeds=(0, 1), processes=2, log=log)
    rows = res.rows
    assert res.settings["grid_size"] == 4 and len(rows) == 3
    keys = [search.rank_key(r) for r in rows]
    assert keys == sorted(keys)
    assert [r["rank"] for r in rows] == [1, 2, 3]
    for r in rows:
        assert 0 <= r["n_claims"] <= 4 and len(r["claims_held"]) == r["n_claims"]
        assert set(r["claims_held"]) <= set(r["claims_evaluate"]) <= {"C1", "C2", "C3", "C4"}
        stopped = {n for n, run in r["runs"]["1"].items() if run["event"]}
        for claim in r["claims_held"]:  # a held claim compares only completed runs
            assert not stopped & set(search.CLAIM_RUNS[claim])
        assert set(r["runs"]["1"]) == {"sf", "of", "sf-nodob", "of-nodob",
                                       "sf-noblf", "of-noblf"}
        # a stopped constrained run adds kb (2 - t/T) >= kb; a completed one less than kb
        # (its |z1| stayed below kb), so the cost tells the two kinds of setting apart
        kb = 0.05
        constrained = ("sf", "of", "sf-nodob", "of-nodob")
        n_stopped = sum(bool(r["runs"]["1"][n]["event"]) for n in constrained)
        assert n_stopped * kb <= r["cost"] < (n_stopped * 2 + (4 - n_stopped)) * kb
    verified = res.verified
    assert len(verified) == 2
    assert [search.rank_key(r) for r in verified] == sorted(search.rank_key(r) for r in verified)
    assert {r["screening_rank"] for r in verified} == {1, 2}
    for r in verified:  # claims count only if they hold on every verification seed
        held = set.intersection(*(set(v) for v in r["claims_by_seed"].values()))
        assert set(r["claims_held"]) == held
    assert res.best is verified[0]
    assert log.read_text().count("\n") >= 3 + 2
    out = search.save_record(res, tmp_path / "cal.jsonl")
    assert json.loads(out.read_text().splitlines()[0])["record"]["best"]["overrides"] == res.best["overrides"]
    # the file keeps everything but the full rows, which it holds as the table
    loaded = search.load_record(out)
    assert loaded == dataclasses.replace(res, rows=None)
    assert loaded.table == search.calibration_table(rows, list(SPACE))
    assert [row[0] for row in loaded.table["rows"]] == [1, 2, 3]
    _assert_resave_is_identical(out, tmp_path)


def test_cost_penalises_stopped_runs():
    kb = 0.05
    done = {"stopped_early": False, "rms_z1_settled": 0.004, "rms_z1": 0.01, "kb": kb,
            "event": None}
    stopped = {"stopped_early": True, "rms_z1_settled": None, "rms_z1": 0.02, "kb": kb,
               "event": {"time": 1.5}}
    all_done = {n: done for n in search.CONSTRAINED}
    one_stopped = {**all_done, "of": stopped}
    assert search.constrained_cost(all_done, 3.0) == pytest.approx(0.016)
    assert search.constrained_cost(one_stopped, 3.0) == pytest.approx(0.012 + 1.5 * kb)
    assert search.constrained_cost(one_stopped, 3.0) > search.constrained_cost(all_done, 3.0)


def test_retune_tiny(tmp_path):
    log = tmp_path / "retune.log"
    bounds = {"controller.backstepping.k3": (2.5, 3.7), "controller.backstepping.kd": (0.5, 2.0)}
    res = search.retune(bounds=bounds, budget=6, popsize=3, duration=1.2, seeds=(1,),
                        verify_top=2, verify_duration=1.3, claims_seed=0,
                        rod_positions=(-0.01,), processes=1, log=log)
    assert res.settings["population"] == 6 and res.settings["generations"] == 0
    assert res.n_evaluations == 6
    costs = [r["cost"] for r in res.rows]
    assert costs == sorted(costs)
    assert min(costs) == pytest.approx(res.de_best_cost)
    for r in res.rows:
        assert set(r["overrides"]) == {"plant.valve_gain", "controller.backstepping.direction_aware_gain",
                                       "controller.backstepping.k3", "controller.backstepping.kd"}
        lo, hi = bounds["controller.backstepping.k3"]
        assert 10 ** lo * 0.999 <= r["overrides"]["controller.backstepping.k3"] <= 10 ** hi * 1.001
        # feasible points cost less than every infeasible one
        assert (r["cost"] < search.INFEASIBLE) == r["feasible"]
    # the start point (k3 = 3000, kd = 50) is in the initial population
    assert any(r["overrides"]["controller.backstepping.k3"] == 3000.0 and r["overrides"]["controller.backstepping.kd"]
               == 50.0 for r in res.rows)
    best = res.best
    assert best["feasible"]
    for runs in best["runs"].values():
        for run in runs.values():
            assert run["event"] is None and run["max_abs_z1_mm"] < 50.0
            assert run["max_abs_u_V"] * 3e-6 <= search.RETUNE_MAX_FLOW
    assert set(res.claims["claims_by_seed"]) == {"0"}
    assert len(res.rod_position_check) == 1
    assert res.rod_position_check[0]["overrides"]["initial.rod_position"] == -0.01
    # save and load: the same record, value for value
    out = search.save_record(res, tmp_path / "retune.jsonl")
    assert search.load_record(out) == res
    _assert_resave_is_identical(out, tmp_path)


def test_retune_keeps_the_figure_seed_out():
    with pytest.raises(ValueError, match="claims seed"):
        search.retune(seeds=(0, 1), claims_seed=0, budget=1, processes=1)


def test_calibrate_finds_the_setting_whose_runs_complete():
    # With the printed law and x1(0) = +8 mm (45.5 mm from the reference) every run
    # stops within milliseconds, each constrained one adding more than kb to the cost;
    # with the direction-aware gain from x1(0) = 0 every run completes, each
    # constrained one adding less than kb. Neither holds a claim, so the second is best.
    space = {"setting": [
        ("stops", {"plant.valve_gain": 3e-6, "controller.backstepping.direction_aware_gain": False,
                   "initial.rod_position": 0.008}),
        ("completes", {"plant.valve_gain": 3e-6, "controller.backstepping.direction_aware_gain": True,
                       "initial.rod_position": 0.0}),
    ]}
    res = search.calibrate(space, duration=1.2, seeds=(1,), verify_top=2,
                           verify_duration=1.3, verify_seeds=(1,), processes=1)
    assert [r["labels"]["setting"] for r in res.rows] == ["completes", "stops"]
    assert res.best["labels"]["setting"] == "completes"
    assert res.best["overrides"]["initial.rod_position"] == 0.0
    completed, stopped = res.rows[0]["runs"]["1"], res.rows[1]["runs"]["1"]
    assert all(run["event"] is None for run in completed.values())
    assert all(run["event"] is not None and run["event_s"] < 0.05 for run in stopped.values())
    kb = Config().controller.kb
    assert res.rows[0]["cost"] < 4 * kb < res.rows[1]["cost"]
    assert res.rows[0]["n_claims"] == res.rows[1]["n_claims"] == 0
    assert res.table["rows"][1][-1].split() == [f"{n}@{stopped[n]['event_s']:g}s"
                                                for n in CONTROLLERS]


def _fake_row(overrides, duration, seeds, claims=(), cost=0.05):
    """A row shaped as evaluate_setting returns it."""
    run = {"rms_settled_mm": cost * 250, "max_abs_z1_mm": 40.0, "final_window_max_mm": 30.0,
           "first_violation_s": None, "max_abs_u_V": 10.0, "event": None, "event_s": None}
    return {"overrides": dict(overrides), "n_claims": len(claims),
            "claims_held": sorted(claims),
            "claims_by_seed": {str(s): sorted(claims) for s in seeds},
            "claims_evaluate": sorted(claims), "cost": cost,
            "runs": {str(s): {n: dict(run) for n in CONTROLLERS} for s in seeds}}


def test_calibrate_ranks_claims_then_cost_then_departures(monkeypatch):
    # kv = 5e-6 holds a claim: it ranks first despite its larger cost. beta1 does not
    # change the screening cost, so beta1 = 2 (the paper's value, one departure
    # fewer) ranks first; on the verification horizon beta1 = 2 costs more, so the
    # chosen setting is beta1 = 4.
    calls = []

    def fake(overrides, duration, seeds):
        calls.append((duration, tuple(seeds)))
        kv, beta1 = overrides["plant.valve_gain"], overrides["controller.backstepping.observer_beta1"]
        claims = ("C2",) if kv == 5e-6 else ()
        cost = (0.10 if claims else 0.05) + (0.001 if duration == 1.3 and beta1 == 2.0
                                              else 0.0)
        return _fake_row(overrides, duration, seeds, claims, cost)

    monkeypatch.setattr(common, "evaluate_setting", fake)
    space = {"kv": [(f"{kv:g}", {"plant.valve_gain": kv}) for kv in (1e-6, 5e-6, 2e-6)],
             "beta1": [(f"{b:g}", {"controller.backstepping.observer_beta1": b}) for b in (4.0, 2.0)]}
    res = search.calibrate(space, duration=1.2, seeds=(1,), verify_top=3,
                           verify_duration=1.3, verify_seeds=(0, 2), processes=1)
    ranked = [(r["labels"]["kv"], r["labels"]["beta1"]) for r in res.rows]
    assert ranked == [("5e-06", "2"), ("5e-06", "4"), ("1e-06", "2"), ("2e-06", "2"),
                      ("1e-06", "4"), ("2e-06", "4")]
    assert calls == [(1.2, (1,))] * 6 + [(1.3, (0, 2))] * 3
    assert [(r["labels"]["kv"], r["labels"]["beta1"], r["screening_rank"])
            for r in res.verified] == [("5e-06", "4", 2), ("5e-06", "2", 1),
                                       ("1e-06", "2", 3)]
    assert res.best is res.verified[0]
    assert res.best["overrides"] == {"plant.valve_gain": 5e-6,
                                     "controller.backstepping.observer_beta1": 4.0}
    assert res.settings["verify_top"] == 3 and res.table["rows"][0][:4] == [1, "5e-06", "2",
                                                                            "C2"]


def test_calibrate_budget_screens_a_seeded_subset(monkeypatch):
    monkeypatch.setattr(common, "evaluate_setting",
                        lambda o, d, s: _fake_row(o, d, s, cost=o["plant.valve_gain"]))
    space = {"kv": [(str(i), {"plant.valve_gain": float(i)}) for i in range(1, 7)]}
    res = search.calibrate(space, budget=4, sample_seed=3, verify_top=0, processes=1)
    keep = np.sort(np.random.default_rng(3).choice(6, size=4, replace=False)) + 1
    assert sorted(int(r["labels"]["kv"]) for r in res.rows) == list(keep)
    assert res.settings["grid_size"] == 6 and res.settings["screened"] == 4
    assert res.verified == () and res.best is res.rows[0]
    assert res.best["labels"]["kv"] == str(keep[0])


def test_retune_keeps_the_start_point_when_it_is_the_minimum(monkeypatch):
    # cost: squared distance of x from the start point; kd above 100 is infeasible
    bounds = {"controller.backstepping.k3": (2.5, 3.7), "controller.backstepping.kd": (0.5, 2.0)}
    centre = np.log10([search.RETUNE_START[k] for k in bounds])

    def details(self, x):
        x = np.asarray(x, dtype=float)
        feasible = bool(x[1] <= 1.8)
        cost = float(np.sum((x - centre) ** 2)) * 1e-3 if feasible else 1.5
        return {"overrides": self.overrides(x), "x": [float(v) for v in x],
                "feasible": feasible, "cost": cost, "failure": None, "runs": {}}

    def claims(overrides, duration, seeds):
        return _fake_row(overrides, duration, seeds, ("C1",))

    monkeypatch.setattr(search.RetuneObjective, "details", details)
    monkeypatch.setattr(retune_module, "evaluate_setting", claims)
    monkeypatch.setattr(common, "evaluate_setting", claims)
    res = search.retune(bounds=bounds, budget=18, popsize=3, duration=1.2, seeds=(1,),
                        verify_top=3, verify_duration=1.3, rod_positions=(-0.01, 0.005),
                        processes=1, top=100)
    assert res.n_evaluations == 18 and res.settings["generations"] == 2
    assert res.de_best_cost == 0.0 and res.rows[0]["cost"] == 0.0
    assert res.best["overrides"]["controller.backstepping.k3"] == 3000.0
    assert res.best["overrides"]["controller.backstepping.kd"] == 50.0
    assert res.n_feasible == sum(r["feasible"] for r in res.rows)
    feasible = [r for r in res.rows if r["feasible"]]
    assert [r["search_rank"] for r in res.verified] == [r["rank"] for r in feasible[:3]]
    assert all(r["feasible"] for r in res.verified)
    assert res.claims["claims_held"] == ["C1"]
    assert [r["labels"]["x1_0_mm"] for r in res.rod_position_check] == [-10.0, 5.0]
    assert [r["overrides"]["initial.rod_position"] for r in res.rod_position_check] == [
        -0.01, 0.005]


def _assert_resave_is_identical(path, tmp_path):
    again = search.save_record(search.load_record(path), tmp_path / "again.jsonl")
    assert again.read_bytes() == Path(path).read_bytes()


@pytest.mark.parametrize("name", ["calibration", "retune"])
def test_recorded_results_are_what_the_writer_writes(name, tmp_path):
    path = RECORDS / f"{name}.jsonl"
    record = search.load_record(path)
    assert record.search == name and record.environment is None
    assert read_record(path) == record.to_dict()
    _assert_resave_is_identical(path, tmp_path)


@pytest.mark.parametrize("name, preset", [("calibration", "calibrated"),
                                          ("retune", "retuned")])
def test_presets_are_the_recorded_best(name, preset):
    best = search.load_record(RECORDS / f"{name}.jsonl").best
    assert apply_overrides(Config(), best["overrides"]) == presets.get(preset)


def test_writer_turns_numpy_and_non_finite_numbers_into_json(tmp_path):
    res = search.load_record(RECORDS / "retune.jsonl")
    row = {**res.rows[0], "cost": np.float64(0.5), "x": [math.inf, np.int64(2)]}
    out = search.save_record(dataclasses.replace(res, rows=(row,)), tmp_path / "r.jsonl")
    line = json.loads(out.read_text().splitlines()[1])  # the first row's line
    assert line["at"] == ["rows"]
    saved = line["row"]
    assert saved["cost"] == 0.5 and saved["x"] == [None, 2]
    assert type(saved["x"][1]) is int


def test_records_refuse_other_content():
    data = search.load_record(RECORDS / "retune.jsonl").to_dict()
    with pytest.raises(ValueError, match="unknown keys"):
        search.RetuneResult.from_dict({**data, "extra": 1})
    with pytest.raises(ValueError, match="not a calibration result"):
        search.CalibrationResult.from_dict(data)
    with pytest.raises(ValueError, match="not a search result"):
        search.record.from_dict({**data, "search": "grid"})
    with pytest.raises(dataclasses.FrozenInstanceError):
        search.load_record(RECORDS / "retune.jsonl").best = None


def test_command_line_names_both_searches():
    script = Path(__file__).resolve().parents[2] / "tools" / "search.py"
    out = subprocess.run([sys.executable, str(script), "--help"],
                         capture_output=True, text=True, check=True).stdout
    assert "python tools/search.py" in out
    assert "{calibrate,retune,both,physical-2026a}" in out


# ---- the physical-2026a preset's search --------------------------------------------------------

def test_physical_objective_refuses_what_validation_refuses_without_running_it():
    """k3 = 2000 1/s at 1 kHz is kT = 2, beyond the refusal limit 1.2: infeasible at the
    maximal cost, with the validation's reason, and no run simulated."""
    keys = tuple(search.PHYSICAL_BOUNDS)
    obj = search.RetuneObjective(keys, search.physical_fixed(), 0.2, (1,), None, 10.0, True,
                                 "settled")
    x = [math.log10(search.PHYSICAL_START[k]) for k in keys]
    x[keys.index("controller.backstepping.k3")] = math.log10(2000.0)
    d = obj.details(x)
    assert not d["feasible"] and d["cost"] == 2 * search.INFEASIBLE and d["runs"] == {}
    assert d["failure"]["reason"].startswith("validation: error controller.sample_period")


def test_physical_objective_bounds_the_command():
    """The start point at 0.3 s: feasible without a command limit; with 1 V over the
    whole run infeasible for max_command (its progress the ratio of limit to command)."""
    keys = tuple(search.PHYSICAL_BOUNDS)
    x = [math.log10(search.PHYSICAL_START[k]) for k in keys]
    free = search.RetuneObjective(keys, search.physical_fixed(), 0.3, (1,), None, None, True)
    assert free.details(x)["feasible"]
    tight = search.RetuneObjective(keys, search.physical_fixed(), 0.3, (1,), None, 1.0, True,
                                   "run")
    d = tight.details(x)
    assert not d["feasible"] and d["failure"]["reason"] == "max_command"
    u = d["runs"]["1"]["sf"]["max_abs_u_V"]
    assert d["cost"] == pytest.approx(search.INFEASIBLE * (2 - (1.0 / u) / 4), rel=1e-3)


def test_physical_search_is_recorded_and_is_the_preset(tmp_path):
    path = RECORDS / "retune_physical.jsonl"
    record = search.load_record(path)
    assert record.search == "retune" and isinstance(record.environment, dict)
    assert read_record(path) == record.to_dict()
    _assert_resave_is_identical(path, tmp_path)
    s = record.settings
    assert s["max_command_V"] == search.PHYSICAL_MAX_COMMAND == 10.0
    assert s["command_window"] == "run" and s["validate"] and s["max_flow_m3_per_s"] is None
    assert record.bounds_log10 == {k: list(v) for k, v in search.PHYSICAL_BOUNDS.items()}
    # the preset is the search's best, its automatic plant step included (the search
    # ran with it)
    assert record.best["overrides"]["simulation.dt"] == "auto"
    # the record predates disturbance.random_period (it drew the random term once per
    # automatic step); the preset draws it once per control period, the only key added.
    # The record's start is the number x1d(0), which the preset now names "reference"
    # (the same value, test_the_physical_preset_starts_the_rod_at_the_reference)
    assert "disturbance.random_period" not in record.best["overrides"]
    assert apply_overrides(Config(), {**record.best["overrides"],
                                      "disturbance.random_period": 1e-3,
                                      "initial.rod_position": "reference"}) == \
        presets.get("physical-2026a")
    assert record.fixed["initial.rod_position"] == initial_state(
        presets.get("physical-2026a"))[L.XP]
    assert record.best["feasible"]
    for runs in record.best["runs"].values():
        for run in runs.values():
            assert run["event"] is None and run["max_abs_z1_mm"] < 50.0
            assert run["max_abs_u_V"] <= 10.0  # the bound holds over the whole run


def test_the_physical_preset_starts_the_rod_at_the_reference():
    """x1(0) = x1d(0): the reference's qd(0) = 90 deg through the linkage, computed here
    by the law of cosines on the triangle d5, d6 (not by the simulator's kernel)."""
    from hydroknee.plant.linkage import geometry

    cfg = presets.get("physical-2026a")
    assert cfg.initial.rod_position == "reference"
    g = geometry(cfg.kinematics)
    q2 = cfg.reference.mean_angle - g.q_offset  # sin(0) = 0: qd(0) is the mean angle
    length = math.sqrt(g.d5 ** 2 + g.d6 ** 2 - 2.0 * g.d5 * g.d6 * math.cos(q2))
    assert initial_state(cfg)[L.XP] == pytest.approx(length - g.d7, abs=1e-12)


def test_the_earlier_physical_search_is_recorded_and_is_the_start_point(tmp_path):
    """Pilot 4 of docs/search.md: the same search from x1(0) = 0 with the command bounded
    after the settle time. Its best gains are the recorded search's start point."""
    path = RECORDS / "retune_physical_settled.jsonl"
    record = search.load_record(path)
    _assert_resave_is_identical(path, tmp_path)
    assert record.settings["command_window"] == "settled"
    assert "initial.rod_position" not in record.fixed
    best = record.best["overrides"]
    assert {k: best[k] for k in search.PHYSICAL_START} == search.PHYSICAL_START


def test_search_page_shows_the_recorded_physical_search():
    from tools.pages import doc_blocks
    from hydroknee.paper.search.tables import doc_tables

    text = (ROOT / "docs" / "search.md").read_text()
    page = dict(doc_blocks(text))
    record = search.load_record(RECORDS / "retune_physical.jsonl")
    for name, table in doc_tables(record, "retune_physical").items():
        assert page.get(name) == table, f"docs/search.md block {name} is not the record's"
    assert (f"{record.n_feasible} of the {record.n_evaluations} evaluations were feasible"
            in text)
    assert record.best["search_rank"] == 1 and record.rows[0]["evaluation"] == 1  # "none
    # improved on the start point"
