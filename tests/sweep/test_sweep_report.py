"""The report: the Wilson interval against a hand calculation, violation counts against
single runs, the sensitivity ranking on data whose answer is known by construction, and
the printed commands, whose `hydroknee simulate` metrics equal the stored ones."""

from __future__ import annotations

import json
import math
import shlex

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from hydroknee import simulate
from hydroknee.cli import main
from hydroknee.sweep import load, open_dataset, run
from hydroknee.sweep.report import (sensitivity_table, violation_table, wilson_interval)
from hydroknee.sweep.review import review_table

from sweeps_common import write_spec

# Started on the reference, so that small bounds can be run: at kb = 0.2 mm both laws
# reach the bound within 0.03 s, at 0.5 mm output feedback does and state feedback not.
VIOLATING = """\
preset = "retuned"
controllers = ["sf", "of"]
seeds = "0"
duration = 0.03
[initial]
rod_position = -0.03750626337718169
[grid]
"controller.kb" = [0.0002, 0.0005]
[random]
samples = 4
seed = 1
"plant.mass" = { dist = "uniform", relative = 0.2 }
"""


def test_wilson_interval_by_hand():
    """k = 3 of n = 10 at z = 1.96: p = 0.3, z^2/n = 0.38416, denominator 1.38416,
    centre (0.3 + 0.19208)/1.38416 = 0.355508..., half-width
    1.96 sqrt(0.3*0.7/10 + 3.8416/400)/1.38416 = 1.96 sqrt(0.030604)/1.38416."""
    lo, hi = wilson_interval(3, 10, z=1.96)
    centre = (0.3 + 0.19208) / 1.38416
    half = 1.96 * math.sqrt(0.030604) / 1.38416
    assert lo == pytest.approx(centre - half, rel=1e-12)
    assert hi == pytest.approx(centre + half, rel=1e-12)
    assert (round(lo, 4), round(hi, 4)) == (0.1078, 0.6032)
    # k = 0: the lower bound is 0 and the upper z^2 / (n + z^2) (the "rule of three"'s kin)
    lo, hi = wilson_interval(0, 20, z=1.96)
    assert lo == 0.0 and hi == pytest.approx(3.8416 / 23.8416, rel=1e-12)
    lo, hi = wilson_interval(20, 20, z=1.96)
    assert hi == 1.0 and lo == pytest.approx(20 / 23.8416, rel=1e-12)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_violations_counted_against_single_runs(tmp_path):
    plan, _ = load(write_spec(tmp_path, VIOLATING))
    run(plan, tmp_path / "v.zarr")
    ds = open_dataset(tmp_path / "v.zarr").load()
    rows = {(r["controller"], r["controller.kb"]): r for r in violation_table(ds)}
    for ci, c in enumerate(plan.spec.controllers):
        for ki, kb in enumerate(plan.spec.grid["controller.kb"]):
            k = sum(simulate(plan.config((ci, ki, s, 0)), c).metrics["first_violation_time"]
                    is not None for s in range(4))
            r = rows[(c, kb)]
            assert (r["violations"], r["runs"]) == (k, 4)
            assert (r["wilson_low"], r["wilson_high"]) == wilson_interval(k, 4)
    assert rows[("of", 0.0005)]["violations"] == 4 and rows[("sf", 0.0005)]["violations"] == 0


def test_sensitivity_ranking_known_by_construction():
    """The error is a monotone function of the first key and independent of the second:
    Spearman's rho is exactly 1 for the first, near 0 for the second, and the first ranks
    first."""
    rng = np.random.default_rng(0)
    n = 200
    mass = rng.uniform(8, 12, n)
    other = rng.uniform(0, 1, n)
    err = (mass - 7.0) ** 3  # monotone in the mass only
    ds = xr.Dataset(
        {"plant.mass": ("sample", mass), "plant.damping": ("sample", other),
         "rms_z1_settled": (("controller", "sample", "seed"), np.stack([err, 2 * err])[:, :, None]),
         "rms_z1": (("controller", "sample", "seed"), np.stack([err, 2 * err])[:, :, None]),
         "stopped_early": (("controller", "sample", "seed"), np.zeros((2, n, 1), bool))},
        coords={"controller": ["sf", "of"], "sample": np.arange(n), "seed": [0]},
        attrs={"sweep_dimensions": "controller sample seed"})
    metric, rows = sensitivity_table(ds)
    assert metric == "rms_z1_settled"
    assert [r["key"] for r in rows] == ["plant.mass", "plant.damping"]
    assert rows[0]["controllers"]["sf"]["rho"] == pytest.approx(1.0)
    assert abs(rows[1]["controllers"]["of"]["rho"]) < 5 / math.sqrt(n)  # sd of rho ~ 1/sqrt(n)


def test_report_files_and_commands_reproduce_runs(small_local, tmp_path, monkeypatch):
    _, store = small_local
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    res = runner.invoke(main, ["sweep", "report", str(store), "--out", "rep"])
    assert res.exit_code == 0, res.output
    for name in ("report.md", "summary.json", "violation.csv", "quantiles.csv", "events.csv",
                 "sensitivity.csv", "review.csv", "scenario.toml", "provenance.json",
                 "figures/across_controller.kb.png", "figures/sensitivity.png"):
        assert (tmp_path / "rep" / name).is_file(), name
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "95 % Wilson" in md and "Spearman" in md and "hydroknee simulate" in md
    assert "What a reviewer reads" in md
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    commands = [line.strip() for line in res.output.splitlines()
                if line.strip().startswith("hydroknee simulate")]
    assert commands and len(commands) == len(summary["commands"])
    ds = open_dataset(store).load()
    for item, line in zip(summary["commands"], commands):
        argv = shlex.split(line)[1:] + ["--quiet"]
        out = runner.invoke(main, argv)
        assert out.exit_code == 0, out.output
        metrics = json.loads(out.stdout)
        sel = ds.sel(item["index"])
        for name in ("rms_z1", "max_abs_z1", "rms_u", "max_abs_u", "min_pressure",
                     "max_pressure", "steps", "kb"):
            assert metrics[name] == sel[name].values[()], name
        # the report records the stored metrics beside the command: the command's own
        assert item["metrics"] and all(metrics[k] == v for k, v in item["metrics"].items())
    # an existing report directory is kept without --force
    res = runner.invoke(main, ["sweep", "report", str(store), "--out", "rep"])
    assert res.exit_code == 2 and "rep" in res.output and "--force" in res.output


def test_report_of_an_incomplete_store_is_refused(small_local, tmp_path):
    plan, _ = small_local
    part = tmp_path / "part.zarr"
    run(plan, part, max_chunks=1)
    res = CliRunner().invoke(main, ["sweep", "report", str(part), "--out", str(tmp_path / "r")])
    assert res.exit_code == 2 and "incomplete" in res.output
    assert not (tmp_path / "r").exists()


def _review_dataset():
    """Two controllers x 4 samples x 1 seed with the reviewer's metrics set by hand."""
    dims = ("controller", "sample", "seed")

    def var(a, b):
        return (dims, np.array([a, b], dtype=float)[:, :, None])

    return xr.Dataset(
        {"stopped_early": (dims, np.array([[False, False, False, True],
                                           [False, False, False, False]])[:, :, None]),
         # sf: 1, 2, 3 mm/s over 10 mm/s (and 50 mm/s in the stopped run, not counted);
         # of: 5, 12 (a limit cycle: 12 > 0.1 x 100), 8 mm/s and one unresolved (NaN)
         "chatter_velocity_rms": var([1e-3, 2e-3, 3e-3, 5e-2], [5e-3, 1.2e-2, 8e-3, np.nan]),
         "reference_velocity_rms": var([0.01, 0.01, 0.01, 0.01], [0.1, 0.1, 0.1, 0.1]),
         "limit_cycle": (dims, np.array([[False, False, False, True],
                                         [False, True, False, False]])[:, :, None]),
         "cavitation_episodes.b": var([0, 0, 0, 9], [0, 3, 0, 1]),
         "cavitation_episodes.s": var([0, 0, 0, 0], [2, 0, 0, 0]),
         "supply_energy": var([10.0, 20.0, 30.0, 99.0], [1.0, 2.0, 3.0, 4.0])},
        coords={"controller": ["sf", "of"], "sample": np.arange(4), "seed": [0]},
        attrs={"sweep_dimensions": " ".join(dims)})


def test_review_table_by_hand():
    """The reviewer's table over the completed runs, against the values by hand; the
    stopped run of sf (its 50 mm/s chatter, its limit cycle, its 9 episodes) is not one
    of them."""
    rows = {r["controller"]: r for r in review_table(_review_dataset(), ["controller"])}
    sf, of = rows["sf"], rows["of"]
    assert sf["completed"] == 3 and of["completed"] == 4
    assert sf["chatter_velocity_rms_q50"] == pytest.approx(2e-3)
    assert sf["chatter_velocity_rms_q95"] == pytest.approx(2e-3 + 0.9 * 1e-3)  # linear
    assert sf["chatter_velocity_rms_max"] == pytest.approx(3e-3)
    assert sf["chatter_ratio_max"] == pytest.approx(0.3)
    assert (sf["limit_cycle_runs"], sf["cavitation_runs"]) == (0, 0)
    assert (sf["cavitation_episodes_b_max"], sf["cavitation_episodes_s_max"]) == (0, 0)
    assert sf["supply_energy_q05"] == pytest.approx(11.0)
    assert sf["supply_energy_q50"] == pytest.approx(20.0)
    assert of["chatter_velocity_rms_q50"] == pytest.approx(8e-3)  # of 5, 8, 12 mm/s
    assert of["chatter_ratio_max"] == pytest.approx(0.12)
    assert (of["limit_cycle_runs"], of["cavitation_runs"]) == (1, 3)
    assert (of["cavitation_episodes_b_max"], of["cavitation_episodes_s_max"]) == (3, 2)
    assert of["supply_energy_q95"] == pytest.approx(3.85)


def test_review_table_of_a_store_without_the_metrics():
    """A store written before the reviewer's metrics existed: the columns are NaN, the
    run counts stay."""
    ds = _review_dataset()[["stopped_early"]]
    ds.attrs["sweep_dimensions"] = "controller sample seed"
    (row, _) = review_table(ds, ["controller"])
    assert row["completed"] == 3
    assert all(math.isnan(v) for k, v in row.items() if k not in ("controller", "completed"))


def test_review_table_equals_the_single_runs(tmp_path):
    """On the physical preset (the orifice valve, its supply and its cavitation floor) the
    reviewer's table of a small sweep is what the single runs' metrics give."""
    text = ('preset = "physical"\ncontrollers = ["sf", "pid"]\nseeds = "0"\nduration = 0.12\n'
            '[simulation]\nsettle_time = 0.06\n'
            '[random]\nsamples = 3\nseed = 5\n'
            '"plant.rated_flow" = { dist = "uniform", relative = 0.2 }\n')
    plan, _ = load(write_spec(tmp_path, text))
    run(plan, tmp_path / "r.zarr", scheduler="local", workers=1)
    ds = open_dataset(tmp_path / "r.zarr").load()
    rows = {r["controller"]: r for r in review_table(ds, ["controller"])}
    for ci, c in enumerate(plan.spec.controllers):
        ms = [simulate(plan.config((ci, s, 0)), c).metrics for s in range(3)]
        done = [m for m in ms if m["event"] is None]
        r = rows[c]
        assert r["completed"] == len(done) == 3
        assert r["chatter_velocity_rms_max"] == max(m["chatter_velocity_rms"] for m in done)
        assert r["chatter_ratio_max"] == pytest.approx(max(
            m["chatter_velocity_rms"] / m["reference_velocity_rms"] for m in done), rel=1e-12)
        assert r["limit_cycle_runs"] == sum(m["limit_cycle"] for m in done)
        assert r["cavitation_episodes_b_max"] == max(m["cavitation_episodes"]["b"] for m in done)
        assert r["supply_energy_q50"] == sorted(m["supply_energy"] for m in done)[1]
        assert r["supply_energy_q50"] > 0.0
