"""Results of a run: CSV round trip and atomic writes, series and metrics assembly."""

import math

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.params import Config
from hydroknee.plant.linkage import geometry, rod_position
from hydroknee import layout as L
from hydroknee.sim import results
from hydroknee.sim.packing import initial_state
from hydroknee.sim.results import CSV_COLUMNS, metrics_from, read_csv, series_from_log, write_csv


def sample_series(rng, n=50):
    return {
        "t": np.arange(n) * 1e-3,
        "x1": rng.normal(scale=0.02, size=n),
        "Pb": rng.uniform(1e6, 1e7, size=n),
        "tiny": rng.normal(scale=1e-300, size=n),
        "mixed": np.r_[0.0, -1.5, 1e20, rng.normal(size=n - 3)],
    }


def test_csv_round_trip(tmp_path, rng):
    s = sample_series(rng)
    path = write_csv(tmp_path / "run.csv", s)
    assert path.exists()
    back = read_csv(path)
    assert list(back) == list(s)  # column order kept
    for k in s:
        # 12 significant digits (%.12g)
        np.testing.assert_allclose(back[k], s[k], rtol=5e-12, atol=0)
    assert path.read_text().splitlines()[0] == "t,x1,Pb,tiny,mixed"


def test_csv_is_byte_deterministic_and_leaves_no_part_file(tmp_path, rng):
    s = sample_series(rng)
    a = write_csv(tmp_path / "a.csv", s).read_bytes()
    b = write_csv(tmp_path / "b.csv", s).read_bytes()
    assert a == b
    write_csv(tmp_path / "a.csv", s)  # overwrite in place
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.csv"]
    assert not list(tmp_path.glob("*.part"))


def test_interrupted_write_keeps_the_old_file_and_removes_the_temporary(tmp_path, rng,
                                                                        monkeypatch):
    s = sample_series(rng)
    target = tmp_path / "run.csv"
    write_csv(target, s)
    before = target.read_bytes()

    def failing_savetxt(fh, data, **kw):
        fh.write("1,2,3\n")  # a partial write, then the failure
        raise OSError("disk full")

    monkeypatch.setattr(results.np, "savetxt", failing_savetxt)
    with pytest.raises(OSError, match="disk full"):
        write_csv(target, {k: v * 2 for k, v in s.items()})
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]


def test_csv_into_a_missing_directory_is_refused_naming_it(tmp_path, rng):
    """Only the file is created: a mistyped directory is an error, and nothing appears."""
    from hydroknee.outputs import OutputPathError

    with pytest.raises(OutputPathError, match=f"the directory {tmp_path / 'typo'} does not"):
        write_csv(tmp_path / "typo" / "run.csv", sample_series(rng))
    assert list(tmp_path.iterdir()) == []


def test_single_row_round_trip(tmp_path):
    back = read_csv(write_csv(tmp_path / "one.csv", {"t": [0.0], "x1": [0.25]}))
    assert back["t"].shape == (1,) and back["x1"][0] == 0.25


def test_run_result_to_csv(tmp_path, nominal):
    r = simulate(nominal(duration=0.01, dt=1e-4, log_every=10), "sf")
    back = read_csv(r.to_csv(tmp_path / "r.csv"))
    assert list(back) == list(CSV_COLUMNS)
    for k in CSV_COLUMNS:
        np.testing.assert_allclose(back[k], r.series[k], rtol=5e-12, atol=1e-300)


def test_series_from_log_adds_knee_angles():
    cfg = Config()
    log = np.zeros((3, L.N_CHANNELS))
    log[:, L.L_T] = [0.0, 0.25, 0.75]
    deg = math.pi / 180
    geom = geometry(cfg.kinematics)
    log[:, L.L_X1] = rod_position(np.array([90.0, 117.0, 63.0]) * deg, geom)
    log[:, L.L_U] = [1.0, 2.0, 3.0]
    s = series_from_log(log, cfg)
    assert list(s) == list(CSV_COLUMNS)
    np.testing.assert_allclose(s["qd"], [90 * deg, 117 * deg, 63 * deg], atol=1e-12)
    np.testing.assert_allclose(s["q"], [90 * deg, 117 * deg, 63 * deg], atol=1e-12)
    np.testing.assert_array_equal(s["u"], [1.0, 2.0, 3.0])
    log[0, L.L_U] = 99.0  # the series are copies
    assert s["u"][0] == 1.0


def test_metrics_from_hand_accumulators():
    cfg = Config()
    acc = np.zeros(L.N_ACC)
    acc[L.A_N] = 4
    acc[L.A_SUM_Z1SQ] = 4 * 0.01 ** 2
    acc[L.A_MAX_Z1] = 0.02
    acc[L.A_N_AFTER] = 0
    acc[L.A_FIRST_VIOLATION] = -1.0
    acc[L.A_SUM_USQ] = 4 * 9.0
    acc[L.A_MAX_U] = 5.0
    acc[L.A_EVENT_T] = -1.0
    X = initial_state(cfg)
    m = metrics_from(acc, L.OK, cfg, X)
    assert m["rms_z1"] == pytest.approx(0.01)
    assert m["max_abs_z1"] == 0.02
    assert m["rms_z1_settled"] is None and m["max_abs_z1_settled"] is None
    assert m["first_violation_time"] is None
    assert m["rms_u"] == pytest.approx(3.0) and m["max_abs_u"] == 5.0
    assert m["steps"] == 4 and m["simulated_time"] == pytest.approx(4 * cfg.simulation.dt)
    assert m["stopped_early"] is False and m["event"] is None
    # a barrier event with no earlier recorded violation reports the event time
    acc[L.A_EVENT_T] = 3e-5
    m = metrics_from(acc, L.BARRIER, cfg, X)
    assert m["first_violation_time"] == 3e-5
    assert m["event"] == {"type": "barrier_violation", "time": 3e-5,
                          "state": {"rod_position": 0.0, "rod_velocity": 0.0,
                                    "pressure_b": 3e6, "pressure_s": 7e6}}
    assert m["stopped_early"] is True


# ---- to_pandas, to_xarray: the same values, a unit per variable -------------------------

def _documented_units() -> dict[str, str]:
    """The unit of every series as README.md's table of the paper's symbols documents it
    (its rows naming ``series `NAME```), spelled as the CSV header's units (``m/s^2``,
    ``-``); ``t`` [s] and ``u_valve`` [V] (docs/fidelity.md: ``u_valve = clip(u, ...)``)
    are stated here."""
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    units = {"t": "s", "u_valve": "V"}
    for row in readme.splitlines():
        if not row.startswith("|") or "series `" not in row:
            continue
        cells = [c.strip() for c in row.strip("|").split("|")]
        part = cells[2].split("series", 1)[1].split(";")[0].split("=")[0]
        names = re.findall(r"`([^`]+)`", part)
        given = [u.strip().replace("²", "^2").replace("–", "-")
                 for u in cells[3].split(",")]
        for i, name in enumerate(names):
            units[name] = given[i] if len(given) == len(names) else given[0]
    return units


def test_the_readme_documents_a_unit_for_every_series():
    assert set(_documented_units()) == set(CSV_COLUMNS)


def test_to_pandas_holds_the_series_with_their_documented_units(nominal):
    r = simulate(nominal(duration=0.02, dt=1e-4, log_every=10), "sf")
    df = r.to_pandas()
    assert df.index.name == "t" and np.array_equal(df.index.to_numpy(), r.series["t"])
    assert list(df.columns) == [k for k in CSV_COLUMNS if k != "t"]
    for name in df.columns:
        assert np.array_equal(df[name].to_numpy(), r.series[name]), name
    assert df.attrs["units"] == _documented_units()
    assert df.attrs["controller"] == "sf" and df.attrs["stopped_early"] == 0
    assert df.attrs["simulated_time"] == pytest.approx(0.02)


def test_to_xarray_holds_the_series_with_their_documented_units(nominal, tmp_path):
    import xarray as xr

    r = simulate(nominal(duration=0.02, dt=1e-4, log_every=10), "of")
    ds = r.to_xarray()
    assert np.array_equal(ds["t"].to_numpy(), r.series["t"])
    assert set(ds.data_vars) == set(CSV_COLUMNS) - {"t"}
    units = _documented_units()
    for name in CSV_COLUMNS:
        assert np.array_equal(ds[name].to_numpy(), r.series[name]), name
        assert ds[name].attrs["units"] == units[name], name
        assert ds[name].attrs["long_name"]
    # the attributes are NetCDF's kinds (strings, numbers): it round-trips
    path = tmp_path / "run.nc"
    ds.to_netcdf(path, engine="scipy")
    back = xr.open_dataset(path, engine="scipy").load()
    assert back["x1"].attrs["units"] == "m" and back.attrs["controller"] == "of"
    assert np.array_equal(back["z1"].to_numpy(), r.series["z1"])


def test_a_stopped_run_says_so_and_a_run_without_series_is_refused():
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    # the paper preset leaves the linkage's reach at 0.55 s (README)
    r = simulate(apply_overrides(get("paper"), {"simulation.duration": 0.7}), "sf")
    assert r.to_xarray().attrs["event"] == "out_of_reach"
    assert r.to_pandas().attrs["stopped_early"] == 1
    from hydroknee.sim.results import RunResult

    bare = RunResult(config=r.config, controller="sf", series=None, metrics=r.metrics,
                     final_state=r.final_state)
    with pytest.raises(ValueError, match="kept no time series"):
        bare.to_pandas()
