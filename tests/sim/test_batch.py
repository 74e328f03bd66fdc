"""Parallel batches: every run equals its single run bit for bit, the decimated log is
every k-th row of the full one, and a process forked after a batch still works."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee.sim.batch import jobs, run_batch, simulate_many


@pytest.fixture(scope="module")
def base():
    return apply_overrides(get("retuned"), {"simulation.duration": 0.05})


def test_jobs_are_variations_times_seeds():
    assert jobs([3, 4], [{"a": 1}, {"a": 2}]) == [({"a": 1}, 3), ({"a": 1}, 4),
                                                  ({"a": 2}, 3), ({"a": 2}, 4)]
    assert jobs([0]) == [({}, 0)]


@pytest.mark.parametrize("threads", [1, 2])
def test_batch_runs_equal_single_runs_exactly(base, threads):
    variations = [{}, {"plant.valve_gain": 2e-6}, {"controller.backstepping.rbf_nodes": 5,
                                                   "simulation.duration": 0.03}]
    runs = run_batch(base, "of", seeds=[0, 7], variations=variations, keep_series=True,
                     threads=threads, chunk=3)
    assert len(runs) == 6
    for r in runs:
        single = simulate(apply_overrides(base, r.overrides), "of", seed=r.seed)
        assert r.metrics == single.metrics
        for key, values in single.series.items():
            assert np.array_equal(r.series[key], values, equal_nan=True), key


def test_batch_keeps_events_per_run(base):
    """One run of the batch hits an end stop; the others are unaffected."""
    stop = {"initial.rod_position": 0.023, "initial.rod_velocity": 2.0}
    runs = run_batch(base, "sf-noblf", seeds=[0], variations=[{}, stop, {}])
    assert [r.metrics["stopped_early"] for r in runs] == [False, True, False]
    assert runs[1].metrics["event"]["type"] == "end_stop_s"
    assert runs[0].metrics == runs[2].metrics
    assert all(r.series is None for r in runs)


def test_simulate_many_mixed_configurations(base):
    configs = [apply_overrides(base, {"simulation.duration": d}) for d in (0.01, 0.04, 0.02)]
    results = simulate_many(configs, ["sf", "sf", "sf"])
    assert [r.metrics["steps"] for r in results] == [1000, 4000, 2000]


@pytest.mark.parametrize("k", [7, 100])
def test_decimated_log_is_every_kth_row_of_the_full_log(base, k):
    full = simulate(apply_overrides(base, {"simulation.log_every": 1}), "sf")
    dec = simulate(apply_overrides(base, {"simulation.log_every": k}), "sf")
    n = len(full.series["t"])
    for key in full.series:
        assert np.array_equal(dec.series[key][:-1], full.series[key][:-1][::k]), key
        assert dec.series[key][-1] == full.series[key][-1]  # the final state is logged
    assert len(dec.series["t"]) == (n - 2) // k + 2
    assert dec.metrics == full.metrics  # metrics are accumulated at every step anyway


def test_a_process_forked_after_a_parallel_batch_still_runs():
    code = textwrap.dedent("""
        import multiprocessing as mp
        from hydroknee.presets import get
        from hydroknee.scenario import apply_overrides
        from hydroknee.sim.batch import run_batch
        cfg = apply_overrides(get("retuned"), {"simulation.duration": 0.01})
        first = run_batch(cfg, "sf", seeds=range(4))[1].metrics

        def again(seed):
            return run_batch(cfg, "sf", seeds=[seed])[0].metrics

        with mp.get_context("fork").Pool(2) as pool:
            assert pool.map(again, [1, 1]) == [first, first]
        print("ok")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_a_run_without_an_automatic_step_is_recorded_not_raised():
    """simulate() refuses a configuration whose automatic plant step cannot meet the
    tolerance (no step down to T/1024 estimates an error of 1e-15 m: RK4's error on a
    moving rod is far above it); a batch records that run as stopped at t = 0 by
    "no_plant_step", and its other runs equal their single runs."""
    from hydroknee.sim.step import StepError

    from hydroknee.params import with_controller

    base = apply_overrides(get("physical-2026a"), {"simulation.duration": 0.2})
    pid, sf = with_controller(base, "pid"), with_controller(base, "sf")
    bad = apply_overrides(pid, {"simulation.tolerance": 1e-15})
    with pytest.raises(StepError, match="no plant step"):
        simulate(bad)
    ok, refused, ok2 = simulate_many([pid, bad, sf], ["pid", "pid", "sf"])
    assert refused.metrics["stopped_early"] and refused.metrics["steps"] == 0
    assert refused.metrics["event"]["type"] == "no_plant_step"
    assert refused.metrics["event"]["time"] == 0.0 == refused.metrics["simulated_time"]
    assert "no plant step" in refused.metrics["event"]["message"]
    assert refused.metrics["rms_z1"] is None and refused.metrics["dt"] is None
    assert ok.metrics == simulate(pid).metrics
    assert ok2.metrics == simulate(sf).metrics
    assert set(refused.series) == set(ok.series) and refused.series["t"].size == 0
