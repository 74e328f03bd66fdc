"""The comparison's statistics against hand calculations, and its choice of gains."""

from __future__ import annotations

import math

import pytest

from hydroknee.experiments.compare import controller_config, tuned_preset
from hydroknee.stats import mean_interval
from hydroknee import presets
from hydroknee.presets import PRESETS


def test_mean_interval_of_two_values_is_the_cauchy_quantile():
    """With one degree of freedom Student's t is the Cauchy distribution, whose 97.5 %
    quantile is tan(pi (0.975 - 1/2)) = 12.706; for (1, 3): mean 2, s = sqrt 2, half-width
    12.706 sqrt(2)/sqrt(2)."""
    m, lo, hi = mean_interval([1.0, 3.0])
    h = math.tan(math.pi * 0.475)
    assert m == 2.0
    assert (lo, hi) == pytest.approx((2.0 - h, 2.0 + h), rel=1e-9)


def test_tuned_gains_come_from_the_controllers_preset():
    for plant in ("retuned", "physical-2026a"):
        for name in ("sf", "pid", "ladrc"):
            preset = tuned_preset(plant, name)
            assert preset == (f"{plant}-{name}" if f"{plant}-{name}" in PRESETS else plant)
            chosen, cfg = controller_config(plant, name)
            assert chosen == preset
            assert cfg.controller.kind == ("backstepping" if name == "sf" else name)
    with pytest.raises(ValueError, match="unknown controller 'lqr'"):
        controller_config("retuned", "lqr")


def test_name_at_preset_runs_that_presets_gains():
    chosen, cfg = controller_config("physical-2026a", "sf@retuned")
    assert chosen == "retuned"
    assert cfg.controller.backstepping.k1 == presets.get("retuned").controller.backstepping.k1
    assert cfg.plant == presets.get("retuned").plant
    with pytest.raises(ValueError, match="unknown preset 'nope'"):
        controller_config("retuned", "sf@nope")


def test_heldout_refuses_a_store_of_another_sweep_without_losing_it(tmp_path, capsys):
    """compare_heldout resumes its own stores; a store written by another spec (here a
    shorter horizon) is an error naming the store, exit 2, and the store is kept."""
    from tools.compare_heldout import main

    out = tmp_path / "heldout"
    args = ["--plant", "retuned", "--controllers", "pid", "--samples", "2", "--seeds", "10",
            "--out", str(out), "--json", str(tmp_path / "a.json")]
    assert main(args + ["--duration", "0.05"]) == 0
    before = sorted(p.name for p in (out / "pid.zarr").rglob("*"))
    capsys.readouterr()
    assert main(args[:-1] + [str(tmp_path / "b.json"), "--duration", "0.06"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "pid.zarr holds another sweep" in err
    assert sorted(p.name for p in (out / "pid.zarr").rglob("*")) == before
    assert not (tmp_path / "b.json").exists()
    assert main(["--plant", "retuned", "--controllers", "nope", "--samples", "2",
                 "--out", str(tmp_path / "c"), "--json", str(tmp_path / "c.json")]) == 2
    assert "controllers = 'nope': unknown controller" in capsys.readouterr().err


def test_the_command_line_default_is_the_comparison_default():
    """`hydroknee compare` without --controllers runs COMPARE_CONTROLLERS, every
    baseline included."""
    from hydroknee.cli.compare import compare
    from hydroknee.experiments.compare import COMPARE_CONTROLLERS
    from hydroknee.params import BASELINES

    option = next(p for p in compare.params if p.name == "controllers_text")
    assert tuple(option.default.split(",")) == COMPARE_CONTROLLERS
    assert set(BASELINES) <= set(COMPARE_CONTROLLERS)


def test_a_users_law_sits_in_the_comparison_table_beside_the_built_ins(monkeypatch):
    """examples/p_feedforward.py's law, named by its import path, runs in the comparison
    on the plant preset's scenario; its row is the run hydroknee.simulate makes of that
    configuration (a second path to the same numbers), beside the tuned PID's."""
    from pathlib import Path

    from hydroknee.experiments.compare import run_compare, table_rows
    from hydroknee.sim.simulate import simulate

    monkeypatch.chdir(Path(__file__).resolve().parents[2])  # examples/ is importable
    law = "examples.p_feedforward:PFeedForward"
    result = run_compare("physical-2026a", ["pid", law], seeds=[10], duration=1.5,
                         sample_periods=())
    rows = {r["controller"]: r for r in table_rows(result)}
    assert set(rows) == {"pid", law} and rows[law]["preset"] == "physical-2026a"
    cfg = result.configs[law]
    assert cfg.controller.kind == "python" and cfg.controller.python.path == law
    direct = simulate(cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
        update={"seed": 10})}))
    assert rows[law]["rms_z1_settled_mean"] == direct.metrics["rms_z1_settled"]
    assert rows["pid"]["rms_z1_settled_mean"] is not None


def test_compare_refuses_a_malformed_import_path():
    from hydroknee.cli.common import InputError
    from hydroknee.cli.compare import parse_controllers

    assert parse_controllers("pid,examples.p_feedforward:PFeedForward") == [
        "pid", "examples.p_feedforward:PFeedForward"]
    with pytest.raises(InputError, match="package.module:Class"):
        parse_controllers("pid,examples.p_feedforward:")


def test_compare_reads_a_resolved_scenario_file_with_its_schema_version(tmp_path):
    """A scenario written by hydroknee (scenario.toml, fitted.toml: a top-level
    schema_version) is read by compare --scenario; its values become dotted keys."""
    from hydroknee import presets, provenance
    from hydroknee.cli.compare import scenario_overrides
    from hydroknee.scenario import Scenario, apply_overrides

    sc = Scenario(**dict(apply_overrides(presets.get("physical-2026a"),
                                         {"plant.bulk_modulus": 1.25e9})), preset="physical-2026a")
    path = tmp_path / "fitted.toml"
    path.write_text(provenance.scenario_text(sc))
    assert "schema_version" in path.read_text()
    preset, values = scenario_overrides(str(path))
    assert preset == "physical-2026a" and values["plant.bulk_modulus"] == 1.25e9
    assert "schema_version" not in values


def test_compare_runs_a_resolved_scenario_file_without_its_output_and_validation(tmp_path):
    """A resolved scenario (fitted.toml of hydroknee identify, a result's scenario.toml)
    carries [output] and [validation], which are no keys of the simulated configuration:
    compare --scenario leaves them out and runs, and the entry's configuration is the
    file's own scenario (every key resolved, so the run hydroknee.simulate makes of the
    file is the same run: a second path); validation.strict = true is refused with
    exit 2, naming the key."""
    from click.testing import CliRunner

    from hydroknee import presets, provenance
    from hydroknee.cli import main
    from hydroknee.cli.compare import scenario_overrides
    from hydroknee.experiments.compare import run_compare, table_rows
    from hydroknee.scenario import Scenario, apply_overrides, load
    from hydroknee.sim.simulate import simulate

    sc = Scenario(**dict(apply_overrides(presets.get("physical-2026a"),
                                         {"plant.bulk_modulus": 1.25e9,
                                          "simulation.duration": 0.2,
                                          "simulation.settle_time": 0.1})),
                  preset="physical-2026a")
    path = tmp_path / "fitted.toml"
    path.write_text(provenance.scenario_text(sc))
    assert "[output]" in path.read_text() and "[validation]" in path.read_text()
    preset, values = scenario_overrides(str(path))
    assert not [k for k in values if k.startswith(("output.", "validation."))]
    # the file's law's entry runs the file's table (per-law keys): the same run
    result = run_compare(preset, ["sf"], seeds=[0], overrides=values, sample_periods=())
    row = table_rows(result)[0]
    direct = simulate(load(path), "sf").metrics
    assert row["rms_z1_settled_mean"] == direct["rms_z1_settled"] > 0.0
    # another law's entry runs its tuned table, with the file's shared keys
    pid = run_compare(preset, ["pid"], seeds=[0], overrides=values, sample_periods=())
    tuned = presets.get("physical-2026a-pid").controller.pid
    assert pid.configs["pid"].controller.pid == tuned
    assert pid.configs["pid"].plant.bulk_modulus == 1.25e9
    strict = tmp_path / "strict.toml"
    strict.write_text(path.read_text().replace("strict = false", "strict = true"))
    res = CliRunner().invoke(main, ["compare", "--quiet", "--scenario", str(strict),
                                    "--controllers", "pid", "--out", str(tmp_path / "c")])
    assert res.exit_code == 2 and "validation.strict = True" in res.output, res.output
    assert not (tmp_path / "c").exists()


def test_a_set_of_a_laws_table_reaches_the_entries_of_that_law_only():
    """Per-law ``--set``: controller.pid.kp changes the PID entry, not the state feedback's
    configuration, which is its tuned preset's (apart from the shared key also set)."""
    from hydroknee.experiments.compare import run_compare
    from hydroknee.scenario import ScenarioError

    values = {"controller.pid.kp": 123.0, "controller.kb": 0.04}
    _, pid = controller_config("physical", "pid", overrides=values)
    _, sf = controller_config("physical", "sf", overrides=values)
    assert pid.controller.pid.kp == 123.0 and pid.controller.kind == "pid"
    tuned_sf = presets.get("physical-sf")
    assert sf.controller.kb == 0.04 == pid.controller.kb  # a shared key: every entry
    assert sf.controller.backstepping == tuned_sf.controller.backstepping
    assert sf.controller.pid == tuned_sf.controller.pid  # the inactive table untouched
    # a key of a law no entry runs changes nothing, and is refused before any run
    with pytest.raises(ScenarioError, match="no controller of the comparison runs the smc"):
        run_compare("physical", ["sf", "pid"], seeds=[0], duration=0.01,
                    overrides={"controller.smc.switching_gain": 0.1}, sample_periods=())
