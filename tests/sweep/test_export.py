"""Exports round-trip: the NetCDF and .mat values equal the Zarr values, the Parquet
table has one row per run with the same values; existing files need --force."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import xarray as xr
from click.testing import CliRunner
from scipy.io import loadmat

from hydroknee.cli import main
from hydroknee.sweep import load, open_dataset, run
from hydroknee.sweep.export import mat_name, run_variables

from sweeps_common import write_spec


def _export(store, target, *extra):
    return CliRunner().invoke(main, ["sweep", "export", str(store), "--to", str(target), *extra])


def test_netcdf_round_trip(small_local, tmp_path):
    _, store = small_local
    res = _export(store, tmp_path / "r.nc")
    assert res.exit_code == 0, res.output
    z = open_dataset(store).load()
    n = xr.open_dataset(tmp_path / "r.nc", engine="scipy").load()
    assert z.identical(n)  # values, dtypes (bool, int64 read back), coordinates, attrs


def test_mat_round_trip(small_local, tmp_path):
    _, store = small_local
    assert _export(store, tmp_path / "r.mat").exit_code == 0
    z = open_dataset(store).load()
    m = loadmat(tmp_path / "r.mat")
    dims = [str(d[0][0]) for d in m["dims"]]
    assert dims == z.attrs["sweep_dimensions"].split()
    names = {str(a[0]): str(b[0]) for a, b in m["names"]}
    data, coords = m["data"][0, 0], m["coords"][0, 0]
    for name in z.data_vars:
        got = data[mat_name(name)]
        want = z[name].values
        if want.ndim == 1:
            got = got.ravel()
        assert names[mat_name(name)] == name
        assert np.array_equal(got.astype(want.dtype), want, equal_nan=want.dtype.kind == "f")
    assert [str(c[0]) for c in coords["controller"].ravel()] == list(z["controller"].values)
    assert np.array_equal(coords["controller_kb"].ravel(), z["controller.kb"].values)
    assert str(m["attrs"][0, 0]["sweep_sha256"][0]) == z.attrs["sweep_sha256"]


def test_parquet_is_one_row_per_run(small_local, tmp_path):
    plan, store = small_local
    assert _export(store, tmp_path / "r.parquet").exit_code == 0
    table = pd.read_parquet(tmp_path / "r.parquet")
    z = open_dataset(store).load()
    assert len(table) == plan.n_runs
    assert list(table.columns[:4]) == ["controller", "controller.kb", "sample", "seed"]
    for _, row in table.sample(6, random_state=0).iterrows():
        sel = z.sel(controller=row["controller"], sample=row["sample"], seed=row["seed"],
                    **{"controller.kb": row["controller.kb"]})
        for name in run_variables(z):
            a, b = sel[name].values[()], row[name]
            assert a == b or (np.isnan(a) and np.isnan(b))
        assert row["plant.mass"] == z["plant.mass"].values[row["sample"]]
        assert row["event_name"] == "none"
    import pyarrow.parquet as pq

    meta = json.loads(pq.read_schema(tmp_path / "r.parquet").metadata[b"hydroknee"])
    assert meta["sweep_sha256"] == z.attrs["sweep_sha256"]


def test_export_refuses_existing_file_and_incomplete_store(small_local, tmp_path):
    plan, store = small_local
    target = tmp_path / "r.nc"
    target.write_text("old")
    res = _export(store, target)
    assert res.exit_code == 2 and str(target) in res.output and "--force" in res.output
    assert target.read_text() == "old"
    assert _export(store, target, "--force").exit_code == 0
    assert target.read_bytes()[:3] == b"CDF"
    assert _export(store, tmp_path / "r.csv").exit_code == 2
    part = tmp_path / "part.zarr"
    run(plan, part, max_chunks=2)
    res = _export(part, tmp_path / "p.nc")
    assert res.exit_code == 2 and "incomplete: 2 of 8" in res.output
    assert not (tmp_path / "p.nc").exists()
    res = _export(tmp_path / "nowhere.zarr", tmp_path / "q.nc")
    assert res.exit_code == 2 and "no such sweep store" in res.output


def test_export_with_traces_and_a_string_grid(tmp_path):
    text = ('preset = "retuned"\ncontrollers = ["sf"]\nduration = 0.02\ntraces = true\n'
            '[simulation]\nlog_every = 100\n[grid]\n"sensor.velocity" = ["exact", "difference"]\n')
    plan, _ = load(write_spec(tmp_path, text))
    run(plan, tmp_path / "t.zarr")
    for suffix in ("nc", "mat", "parquet"):
        assert _export(tmp_path / "t.zarr", tmp_path / f"t.{suffix}").exit_code == 0
    z = open_dataset(tmp_path / "t.zarr").load()
    n = xr.open_dataset(tmp_path / "t.nc", engine="scipy").load()
    assert z.identical(n)
    table = pd.read_parquet(tmp_path / "t.parquet")
    assert list(table["sensor.velocity"]) == ["exact", "difference"]
    assert not any(c.startswith("series.") for c in table.columns)
