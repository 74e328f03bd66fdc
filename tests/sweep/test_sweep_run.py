"""Running a sweep with the local scheduler: the store holds each run's metrics, equal to
a single simulation of the run's configuration; labelled dimensions; attrs; resume."""

from __future__ import annotations

import json
import tomllib
import textwrap
import math

import numpy as np
import pytest
from click.testing import CliRunner

from hydroknee import __version__, simulate
from hydroknee.cli import main
from hydroknee.sweep import load, open_dataset, progress_of, run
from hydroknee.sweep.store import EVENT_CODES, metric_schema

from sweeps_common import SMALL, write_spec


def _metric(value):
    return math.nan if value is None else value


def test_every_stored_run_equals_its_single_simulation(small_local):
    plan, out = small_local
    ds = open_dataset(out).load()
    assert ds.attrs["sweep_sha256"] == plan.spec.sha256()
    for c in range(plan.n_chunks):
        for index in plan.indices(c):
            controller, _, _ = plan.point(index)
            r = simulate(plan.config(index), controller)
            sel = ds.isel(dict(zip(plan.dims, index)))
            for name in ("rms_z1", "max_abs_z1", "rms_u", "max_abs_u", "min_pressure",
                         "max_pressure", "simulated_time", "kb"):
                got, want = float(sel[name]), _metric(r.metrics[name])
                assert got == want or (math.isnan(got) and math.isnan(want)), name
            assert int(sel["steps"]) == r.metrics["steps"]
            assert bool(sel["stopped_early"]) == r.metrics["stopped_early"]
            ev = r.metrics["event"]
            assert int(sel["event"]) == (EVENT_CODES[ev["type"]] if ev else 0)


def test_dataset_is_labelled(small_local):
    plan, out = small_local
    ds = open_dataset(out)
    assert tuple(ds["rms_z1"].dims) == ("controller", "controller.kb", "sample", "seed")
    assert list(ds["controller"].values) == ["sf", "of"]
    assert list(ds["controller.kb"].values) == [0.04, 0.05]
    assert ds["controller.kb"].attrs["units"] == "m"
    assert ds["plant.mass"].dims == ("sample",)
    assert np.array_equal(ds["plant.mass"].values, plan.samples["plant.mass"])
    assert json.loads(ds["plant.mass"].attrs["distribution"])["dist"] == "uniform"
    assert ds["rms_z1"].attrs["units"] == "m"
    # every metric of simulate is a variable
    names = {v.name for v in metric_schema(plan.base_config("sf"))}
    assert names <= set(ds.data_vars)
    assert {"rms_z1_settled", "first_violation_time", "event", "event_time",
            "violated"} <= names
    # attrs: the spec, the version, the scenario hashes, the provenance
    assert ds.attrs["hydroknee_version"] == __version__
    assert ds.attrs["sweep_spec"] == SMALL
    assert ds.attrs["scenario_sha256"] == plan.spec.base.sha256()
    by = json.loads(ds.attrs["scenario_sha256_by_controller"])
    assert by == {c: plan.spec.base.with_controller(c).sha256() for c in ("sf", "of")}
    prov = json.loads(ds.attrs["provenance"])
    assert prov["command"] == "sweep" and prov["sweep_sha256"] == plan.spec.sha256()
    # the layout the base scenario is written in, recorded three ways
    assert ds.attrs["scenario_schema_version"] == prov["scenario_schema_version"] == 3
    assert tomllib.loads(ds.attrs["scenario"])["schema_version"] == 3
    # the store holds metrics, not time series
    assert not any(v.startswith("series.") for v in ds.data_vars)


def test_partial_run_then_resume_equals_uninterrupted(small_local, tmp_path):
    plan, full = small_local
    out = tmp_path / "part.zarr"
    first = run(plan, out, max_chunks=3)
    assert not first.resumed and first.chunks_run == 3
    assert progress_of(out) == (3, 8)
    with pytest.raises(Exception, match="incomplete: 3 of 8"):
        open_dataset(out)
    second = run(plan, out)
    assert second.resumed and second.chunks_before == 3 and second.chunks_run == 5
    a, b = open_dataset(full).load(), open_dataset(out).load()
    assert a.identical(b)
    third = run(plan, out)
    assert third.chunks_run == 0


def test_another_spec_is_refused_without_force(small_local, tmp_path):
    _, full = small_local
    other = write_spec(tmp_path, SMALL.replace("seed = 7", "seed = 8"), "other.toml")
    runner = CliRunner()
    res = runner.invoke(main, ["sweep", "run", str(other), "--out", str(full), "--quiet"])
    assert res.exit_code == 2
    assert str(full) in res.output and "another sweep" in res.output and "random" in res.output
    # not a sweep store at all
    plain = tmp_path / "plain"
    plain.mkdir()
    res = runner.invoke(main, ["sweep", "run", str(other), "--out", str(plain), "--quiet"])
    assert res.exit_code == 2 and "not a sweep store" in res.output
    # --force replaces it
    res = runner.invoke(main, ["sweep", "run", str(other), "--out", str(plain), "--quiet",
                               "--force"])
    assert res.exit_code == 0, res.output
    ds = open_dataset(plain)
    assert json.loads(ds.attrs["sweep_canonical"])["random"]["seed"] == 8


def test_traces_are_an_option(tmp_path):
    text = ('preset = "retuned"\ncontrollers = ["sf"]\nseeds = "0-2"\nduration = 0.02\n'
            'traces = true\n[simulation]\nlog_every = 50\n')
    plan, _ = load(write_spec(tmp_path, text))
    run(plan, tmp_path / "t.zarr")
    ds = open_dataset(tmp_path / "t.zarr").load()
    assert ds["series.z1"].dims == ("controller", "seed", "time")
    r = simulate(plan.config((0, 2)), "sf")
    n = r.series["z1"].size
    assert np.array_equal(ds["series.z1"].values[0, 2, :n], r.series["z1"])
    assert np.array_equal(ds["time"].values[:n], r.series["t"])


def test_a_sweep_of_a_preset_with_the_automatic_plant_step_runs(tmp_path):
    """The physical-2026a preset chooses its plant step (simulation.dt = "auto"): its store's
    schema is built without a step, and each run's metrics carry the step it used."""
    from hydroknee import sweep

    text = ('preset = "physical-2026a"\ncontrollers = ["pid"]\nseeds = "0"\nduration = 0.02\n'
            '[random]\nsamples = 2\nseed = 1\n"plant.mass" = { dist = "uniform", relative = 0.2 }\n')
    plan, _ = sweep.load(text=text)
    sweep.run(plan, tmp_path / "s.zarr", scheduler="local", workers=1)
    ds = sweep.open_dataset(tmp_path / "s.zarr")
    assert ds["dt"].values.size == 2
    assert (ds["dt"].values > 0).all() and (ds["dt"].values <= 1e-3).all()


def test_a_grid_over_a_baselines_sub_table_key_is_a_labelled_dimension(tmp_path):
    """A [grid] over controller.pid.kp and a [random] key of [controller.pid]: the store's
    coordinate and variable are named by the three-part keys, each run is the single
    simulation with those gains, and the spec's [controller.pid] table sets the rest."""
    text = ('preset = "retuned-pid"\ncontrollers = ["pid"]\nseeds = "0"\nduration = 0.02\n'
            '[controller.pid]\nkd = 0.01\n'
            '[grid]\n"controller.pid.kp" = [15.0, 30.0]\n'
            '[random]\nsamples = 2\nseed = 3\n'
            '"controller.pid.ki" = { dist = "uniform", low = 100.0, high = 800.0 }\n')
    plan, _ = load(write_spec(tmp_path, text))
    assert plan.dims == ("controller", "controller.pid.kp", "sample", "seed")
    run(plan, tmp_path / "pid.zarr")
    ds = open_dataset(tmp_path / "pid.zarr").load()
    assert tuple(ds["rms_z1"].dims) == ("controller", "controller.pid.kp", "sample", "seed")
    assert list(ds["controller.pid.kp"].values) == [15.0, 30.0]
    assert ds["controller.pid.kp"].attrs["units"] == "1/s"
    assert ds["controller.pid.kp"].attrs["role"] == "grid key"
    assert ds["controller.pid.ki"].dims == ("sample",)
    assert ds["controller.pid.ki"].attrs["units"] == "1/s^2"
    for k in range(2):
        for s in range(2):
            cfg = plan.config((0, k, s, 0))
            assert cfg.controller.pid.kp == [15.0, 30.0][k]
            assert cfg.controller.pid.ki == float(ds["controller.pid.ki"].values[s])
            assert cfg.controller.pid.kd == 0.01
            r = simulate(cfg, "pid")
            assert float(ds["rms_z1"].values[0, k, s, 0]) == r.metrics["rms_z1"]


def test_a_point_without_an_automatic_step_is_a_recorded_event(tmp_path):
    """A sweep point whose automatic plant step cannot meet its tolerance (1e-15 m) is
    stored as stopped at t = 0 by "no_plant_step"; the sweep goes on, the other point
    equals its single simulation, and the report counts the event."""
    spec = tmp_path / "spec.toml"
    spec.write_text('preset = "physical-2026a"\ncontrollers = ["pid"]\nseeds = "0"\n'
                    'duration = 0.1\n\n[grid]\n"simulation.tolerance" = [1e-5, 1e-15]\n')
    plan, _ = load(spec)
    out = tmp_path / "s.zarr"
    run(plan, out, scheduler="local", workers=1)
    ds = open_dataset(out).load()
    sel = {"controller": "pid", "seed": 0}
    bad = ds.sel(**sel, **{"simulation.tolerance": 1e-15})
    good = ds.sel(**sel, **{"simulation.tolerance": 1e-5})
    assert int(bad["event"]) == EVENT_CODES["no_plant_step"]
    assert bool(bad["stopped_early"]) and int(bad["steps"]) == 0
    assert float(bad["simulated_time"]) == 0.0 and math.isnan(float(bad["rms_z1"]))
    configs = [plan.config(i) for c in range(plan.n_chunks) for i in plan.indices(c)]
    r = simulate(next(c for c in configs if c.simulation.tolerance == 1e-5))
    assert float(good["rms_z1"]) == r.metrics["rms_z1"] and int(good["event"]) == 0
    assert "no_plant_step" in ds["event"].attrs["flag_meanings"].split()
    report = tmp_path / "report"
    res = CliRunner().invoke(main, ["sweep", "report", str(out), "--out", str(report)])
    assert res.exit_code == 0, res.output
    events = (report / "events.csv").read_text()
    assert "no_plant_step" in events


def test_the_estimate_times_the_steps_a_run_takes_even_when_it_stops_early(tmp_path):
    """Output feedback from the reference (the kb sweep's base, scenarios/sweeps/
    robustness-kb.toml) stops at 1.3 ms on the barrier: both horizons of a two-batch
    fit took the same 130 steps, so their time difference divided by the nominal steps
    made its step look free (0 to 200 ns against 7 us for state feedback). The per-step
    cost is now the kernel's time over the steps actually integrated: the stopping
    controller's must be of the order of the running one's (the two laws differ by one
    observer update per step; the bound 1/10 is far outside timing noise and far inside
    the former error, a factor 35 or more)."""
    from hydroknee import sweep

    text = textwrap.dedent("""\
        preset = "retuned"
        controllers = ["sf", "of"]
        seeds = "0"
        duration = 0.2

        [initial]
        rod_position = -0.03750626337718169
        """)
    plan, _ = sweep.load(write_spec(tmp_path, text))
    stops = simulate(plan.base_config("of"))
    assert stops.stopped_early and stops.metrics["steps"] < 200  # the case in point
    est = sweep.estimate(plan, threads=1)
    per_step = est["seconds_per_step"]
    assert est["no_estimate"] is None and est["seconds"] > 0.0
    assert per_step["sf"] > 0.0 and per_step["of"] > per_step["sf"] / 10, per_step


def test_no_estimate_when_a_base_run_takes_no_step(tmp_path):
    """The barrier law with |z1(0)| = 37.5 mm >= kb = 0.03 stops before its first step
    (the run is refused by validation; the estimate's own measurement says why it has
    no number instead of printing one)."""
    from hydroknee.scenario import apply_overrides
    from hydroknee.presets import get
    from hydroknee.sim.simulate import seconds_per_step

    cfg = apply_overrides(get("retuned"), {"controller.kb": 0.03, "simulation.duration": 0.01})
    assert seconds_per_step(cfg, "sf") is None
    assert seconds_per_step(cfg, "sf-noblf", min_steps=2000) > 0.0


def test_the_estimate_counts_the_steps_of_the_automatic_plant_step(tmp_path):
    """`sweep check` of a preset that chooses its plant step (simulation.dt = "auto", the
    physical preset) stopped with a TypeError dividing the duration by "auto". The steps it
    counts now are the steps the runs take: the store's own count, run by run."""
    from hydroknee import sweep

    text = ('preset = "physical"\ncontrollers = ["sf"]\nseeds = "0-1"\nduration = 0.05\n')
    plan, _ = sweep.load(write_spec(tmp_path, text))
    est = sweep.estimate(plan, threads=1, calibrate=False)
    run(plan, tmp_path / "s.zarr", scheduler="local", workers=1)
    ds = open_dataset(tmp_path / "s.zarr").load()
    assert not ds["stopped_early"].values.any()
    assert est["steps"] == int(ds["steps"].values.sum()) > 2 * 50  # finer than T = 1 ms
    res = CliRunner().invoke(main, ["sweep", "check", str(tmp_path / "sweep.toml")])
    assert res.exit_code == 0, res.output
    assert f"steps: {est['steps']:.4g} " in res.output and "dt \"auto\"" in res.output
