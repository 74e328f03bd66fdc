"""A user's Python law in a sweep, by its import path: on the local scheduler and on a
real Dask LocalCluster whose worker processes import it by that path; its own gains
(``controller.python.params.*``) as grid keys. The oracle is hydroknee.simulate of the
same configuration, a second path to the same numbers."""

from __future__ import annotations

import json
import logging
import textwrap

import numpy as np
import pytest

from hydroknee import presets, simulate
from hydroknee.params import with_controller
from hydroknee.scenario import apply_overrides
from hydroknee.sweep import load, open_dataset, run

LAW = "sweeplaw_p:P"

SPEC = f"""\
description = "a user's P law, its gain swept"
preset = "physical-2026a"
controllers = ["pid", "{LAW}"]
seeds = "3"
duration = 0.2

[grid]
"controller.python.params.kp" = [800.0, 1600.0]
"""


@pytest.fixture
def law_dir(tmp_path, monkeypatch):
    """A directory holding the law's module, made the current directory (the module
    is found from it, as from a user's project)."""
    (tmp_path / "sweeplaw_p.py").write_text(textwrap.dedent("""\
        class P:
            def __init__(self, params, sample_period):
                self.kp = float(params.get("kp", 1000.0))

            def reset(self, seed):
                pass

            def step(self, t, y):
                return self.kp * (y["x1d"] - y["x1"]) + 17.6 * y["dx1d"]
        """))
    (tmp_path / "spec.toml").write_text(SPEC)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _direct(kp: float) -> dict:
    cfg = apply_overrides(with_controller(presets.get("physical-2026a"), LAW),
                          {"controller.python.params.kp": kp, "simulation.duration": 0.2,
                           "simulation.seed": 3})
    return simulate(cfg).metrics


def test_a_users_law_and_its_gain_in_a_sweep_equal_simulate(law_dir):
    plan, problems = load(law_dir / "spec.toml")
    assert [p for p in problems if p.severity == "error"] == []
    run(plan, law_dir / "local.zarr")
    ds = open_dataset(law_dir / "local.zarr").load()
    assert list(ds["controller"].values) == ["pid", LAW]
    got = ds["rms_z1"].sel(controller=LAW).values[:, 0]
    want = [_direct(kp)["rms_z1"] for kp in (800.0, 1600.0)]
    assert got.tolist() == want
    assert want[1] < want[0]  # a stiffer loop tracks closer: the gain reached the law
    record = json.loads(ds.attrs["provenance"])
    [user] = record["user_controllers"]
    assert user["path"] == LAW and user["module_file"].endswith("sweeplaw_p.py")
    assert len(user["sha256"]) == 64


def test_dask_workers_import_a_users_law_by_its_path(law_dir):
    """Worker processes started here import the law from the current directory: the
    cluster's store equals the local scheduler's, and the runs ran in the workers."""
    import os

    from distributed import LocalCluster

    plan, _ = load(law_dir / "spec.toml")
    run(plan, law_dir / "local.zarr")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as c:
        result = run(plan, law_dir / "cluster.zarr", scheduler=c.scheduler_address)
    assert os.getpid() not in {pid for _, _, pid in result.tasks}
    a = open_dataset(law_dir / "local.zarr").load()
    b = open_dataset(law_dir / "cluster.zarr").load()
    for name in a.data_vars:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_a_malformed_import_path_in_a_spec_is_refused_by_name(law_dir):
    from hydroknee.sweep.spec import SweepError

    (law_dir / "bad.toml").write_text(SPEC.replace(LAW, "sweeplaw_p:"))
    with pytest.raises(SweepError) as err:
        load(law_dir / "bad.toml")
    [p] = err.value.problems
    assert p.key == "controllers" and p.value == "sweeplaw_p:"
    assert "package.module:Class" in p.allowed
