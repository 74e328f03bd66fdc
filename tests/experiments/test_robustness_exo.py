"""Study 3 of docs/robustness.md, the fair-tuned controllers on the physical plant: its specs
are the comparison's held-out Monte Carlo but for the draws, seeds and horizon, and a
recorded run of its report comes back from its `hydroknee simulate` command."""

from __future__ import annotations

import json
import math
import shlex
from pathlib import Path

import pytest
from click.testing import CliRunner

from hydroknee import sweep
from hydroknee.cli import main
from hydroknee.experiments.compare_heldout import (HELDOUT_RANDOM_SEED, UNCERTAIN_KEYS,
                                                   heldout_spec)
from hydroknee.preset_data import FAIR_GAINS
from hydroknee.presets import get as get_preset

ROOT = Path(__file__).resolve().parents[2]
#: The plant of study 3 (the name of its presets and of its report directory).
PLANT = "physical"
SPECS = ROOT / "scenarios" / "sweeps" / f"robustness-{PLANT}"
REPORTS = ROOT / "docs" / "figures" / "robustness" / PLANT
CONTROLLERS = tuple(FAIR_GAINS[PLANT])


def test_one_spec_and_one_report_per_fair_tuned_controller():
    assert sorted(p.stem for p in SPECS.glob("*.toml")) == sorted(CONTROLLERS)
    assert sorted(p.name for p in REPORTS.iterdir() if p.is_dir()) == sorted(CONTROLLERS)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_spec_is_the_heldout_monte_carlo_with_its_own_draws_seeds_and_horizon(controller):
    """The same base configuration (tuned preset, the nominal model fixed), the same
    uncertain keys and distributions and the same seed of the draws as the comparison's
    held-out spec of this controller (hydroknee.experiments.compare_heldout) at this
    study's 500 draws, seeds 20-21 and 2 s; one sample of delay, settled after 1 s."""
    plan, _ = sweep.load(SPECS / f"{controller}.toml")
    theirs, _ = sweep.load(text=heldout_spec(PLANT, controller, samples=500, seeds="20-21",
                                             duration=2.0))
    assert plan.spec.controllers == theirs.spec.controllers == (controller,)
    cfg = plan.base_config(controller)
    mine = cfg.model_dump(exclude={"description"})
    assert mine == theirs.base_config(controller).model_dump(exclude={"description"})
    assert plan.spec.random == theirs.spec.random
    assert tuple(plan.spec.random.parameters) == UNCERTAIN_KEYS[PLANT]
    assert plan.spec.random.seed == HELDOUT_RANDOM_SEED
    nominal = get_preset(f"{PLANT}-{controller}")  # +-20 % around the preset's values
    for key, d in plan.spec.random.parameters.items():
        section, name = key.split(".")
        value = getattr(getattr(nominal, section), name)
        assert d.to_dict() == {"dist": "uniform", "low": pytest.approx(0.8 * value),
                               "high": pytest.approx(1.2 * value)}, key
    assert plan.spec.seeds == (20, 21) and plan.n_runs == 1000
    assert cfg.controller.delay_samples == 1
    assert (cfg.simulation.duration, cfg.simulation.settle_time) == (2.0, 1.0)
    assert isinstance(cfg.controller.mass, float)  # the nominal leg's, not the draw's


@pytest.mark.parametrize("controller", ["sf", "smc"])
def test_a_recorded_run_comes_back_from_its_command(controller, tmp_path, monkeypatch):
    """The report's command of the run with the largest settled error, run here from the
    repository's root, gives the metrics the report records for it. The sweep's batch
    equals a single run bit for bit on one machine; the tolerance, 1e-9 relative, leaves
    room for another processor's floating point only."""
    summary = json.loads((REPORTS / controller / "summary.json").read_text())
    item = next(c for c in summary["commands"] if "largest" in c["what"])
    argv = shlex.split(item["command"])
    assert argv[:2] == ["hydroknee", "simulate"]
    monkeypatch.chdir(ROOT)
    out = CliRunner().invoke(main, argv[1:] + ["--quiet", "--out", str(tmp_path / "run")])
    assert out.exit_code == 0, out.output
    metrics = json.loads(out.stdout)
    quantiles = {q["controller"]: q for q in summary["quantiles"]}
    assert item["metrics"]["rms_z1_settled"] == quantiles[controller]["max"]
    for name, stored in item["metrics"].items():
        if stored is None:
            assert metrics[name] is None, name
        else:
            assert metrics[name] == pytest.approx(stored, rel=1e-9, abs=0.0), name
    assert not math.isnan(metrics["chatter_velocity_rms"])
