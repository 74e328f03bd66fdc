"""Faults during a run: each event stops the run, everything up to it is written (CSV,
metrics with the event, its time and state, provenance), the exit code is the event's,
and ``reproduce`` records the event for that controller and carries on."""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from hydroknee import runner
from hydroknee.cli import EVENT_EXIT_CODES, main
from hydroknee.plant.cylinder import stroke_limits
from hydroknee.plant.linkage import geometry
from hydroknee.scenario import load
from hydroknee.sim.results import read_csv

#: Leakage small enough for the step rule (dt * rate = 0.07) yet large enough that a
#: constant disturbance force drives the rod through its range within milliseconds.
LEAK = ["plant.internal_leakage=5e-11", "plant.external_leakage=5e-11"]

#: event -> (controller, --set items). Each run passes validation and stops within
#: 20 ms of simulated time.
FAULTS = {
    # 3000 N retracting the rod; chamber b smaller, so its end stop (-72.9 mm) comes
    # before the linkage's reach (-74.9 mm) and after the reference's -69.5 mm
    "end_stop_b": ("sf-noblf", LEAK + ["disturbance.fd_const=300", "plant.volume_b=51e-6"]),
    # 3000 N extending the rod to the end stop of chamber s (+23.3 mm)
    "end_stop_s": ("sf-noblf", LEAK + ["disturbance.fd_const=-300"]),
    # 3000 N retracting the rod past the linkage's reach (-74.9 mm)
    "out_of_reach": ("sf-noblf", LEAK + ["disturbance.fd_const=300"]),
    # the same extending force under the barrier law: |z1| reaches kb = 45 mm first
    "barrier_violation": ("sf", LEAK + ["disturbance.fd_const=-300", "controller.kb=0.045"]),
    # fd and fe cancel exactly, but m fd and m fe overflow to -inf and +inf: NaN
    "non_finite": ("sf", ["disturbance.fd_const=-1e308", "disturbance.fe_const=1e308"]),
}


def _simulate(tmp_path, event):
    controller, items = FAULTS[event]
    out = tmp_path / event
    args = ["simulate", "--controller", controller, "--duration", "0.1", "--quiet",
            "--out", str(out)]
    for item in items:
        args += ["--set", item]
    return CliRunner().invoke(main, args, catch_exceptions=False), out


@pytest.mark.parametrize("event", list(FAULTS))
def test_event_stops_the_run_and_everything_up_to_it_is_written(event, tmp_path):
    res, out = _simulate(tmp_path, event)
    assert res.exit_code == EVENT_EXIT_CODES[event], res.output
    assert f"stopped early: {event}" in res.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.json", "provenance.json", "scenario.toml", "timeseries.csv"]

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics == json.loads(res.stdout)
    assert metrics["stopped_early"] is True
    ev = metrics["event"]
    assert ev["type"] == event
    assert 0.0 <= ev["time"] < 0.02
    assert set(ev["state"]) == {"rod_position", "rod_velocity", "pressure_b", "pressure_s"}
    assert all(math.isfinite(v) for v in ev["state"].values())

    series = read_csv(out / "timeseries.csv")
    t = series["t"]
    assert t[-1] == pytest.approx(ev["time"], abs=1e-12)
    assert (t <= ev["time"] + 1e-12).all() and (t[1:] > t[:-1]).all()
    assert series["x1"][-1] == pytest.approx(ev["state"]["rod_position"], rel=1e-11, abs=1e-15)
    assert series["Pb"][-1] == pytest.approx(ev["state"]["pressure_b"], rel=1e-11)
    if event != "non_finite":
        assert len(t) > 5  # rows before the event
        assert metrics["steps"] > 100

    prov = json.loads((out / "provenance.json").read_text())
    assert prov["stopped_early"] is True and prov["event"] == ev
    assert prov["scenario_sha256"] == load(out / "scenario.toml").sha256()

    sc = load(out / "scenario.toml")
    pl = sc.plant
    xmin, xmax = stroke_limits(pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
    r_lo, r_hi = geometry(sc.kinematics).rod_range
    x = ev["state"]["rod_position"]
    if event == "end_stop_b":
        assert xmin < x < xmin + 1e-3
    elif event == "end_stop_s":
        # the step's start, within one step's travel (2.1 m/s * 1e-5 s = 21 um) of the
        # stop: the run sub-steps the stiffening chamber instead of diverging short of it
        # (test_an_end_stop_is_the_same_event_at_a_smaller_step below)
        assert xmax - 1e-4 < x < xmax
    elif event == "out_of_reach":
        assert r_lo < x < r_lo + 1e-3
    elif event == "barrier_violation":
        assert abs(series["z1"][-1]) >= 0.99 * sc.controller.kb
        assert metrics["first_violation_time"] == pytest.approx(ev["time"])


def test_rerun_from_the_written_scenario_stops_at_the_same_event(tmp_path):
    res, out = _simulate(tmp_path, "end_stop_s")
    again = tmp_path / "again"
    res2 = CliRunner().invoke(main, ["simulate", "--scenario", str(out / "scenario.toml"),
                                     "--quiet", "--out", str(again)])
    assert res2.exit_code == res.exit_code == EVENT_EXIT_CODES["end_stop_s"]
    assert (again / "timeseries.csv").read_bytes() == (out / "timeseries.csv").read_bytes()


def test_python_api_returns_and_writes_the_partial_run(tmp_path):
    controller, items = FAULTS["out_of_reach"]
    overrides = dict(item.split("=", 1) for item in items)
    sc = load(overrides={**overrides, "simulation.duration": "0.1"})
    result = runner.simulate(sc, controller, out=tmp_path / "api")
    assert result.stopped_early and result.metrics["event"]["type"] == "out_of_reach"
    written = read_csv(tmp_path / "api" / "timeseries.csv")
    assert len(written["t"]) == len(result.series["t"])


def test_validation_keeps_a_diverging_step_from_running(tmp_path):
    # forced past validation, dt = 1 ms makes the retuned loop leave the valid range;
    # the CLI refuses it before running
    sc = load(preset="retuned", overrides={"simulation.dt": 1e-3, "simulation.duration": 0.3,
                                           "disturbance.random_period": 1e-3})
    forced = runner.simulate(sc, "sf", validate=False)
    assert forced.stopped_early
    res = CliRunner().invoke(main, ["simulate", "--preset", "retuned", "--quiet",
                                    "--set", "simulation.dt=1e-3", "--duration", "0.3"])
    assert res.exit_code == 2 and "simulation.dt = 0.001" in res.stderr


def test_reproduce_records_events_and_carries_on(tmp_path):
    out = tmp_path / "study"
    res = CliRunner().invoke(main, [
        "reproduce", "--out", str(out), "--no-compare", "--quiet",
        "--set", "simulation.duration=0.6", "--set", "controller.kb=0.038"],
        catch_exceptions=False)
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text())
    runs = metrics["controllers"]
    stopped = {n for n, m in runs.items() if m["stopped_early"]}
    assert stopped == {"sf", "of", "sf-nodob", "of-nodob"}  # the barrier laws
    for name in stopped:
        ev = runs[name]["event"]
        assert ev["type"] in EVENT_EXIT_CODES and 0.3 < ev["time"] < 0.6
        series = read_csv(out / "runs" / f"{name}.csv")
        assert series["t"][-1] == pytest.approx(ev["time"])
        assert f"{name} stopped early: {ev['type']}" in res.stderr
    for name in ("sf-noblf", "of-noblf"):  # the others ran to the end
        assert runs[name]["event"] is None
        assert read_csv(out / "runs" / f"{name}.csv")["t"][-1] == pytest.approx(0.6)
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["command"] == "reproduce" and prov["compare"] is False
    assert prov["scenario_sha256"] == load(out / "scenario.toml").sha256()
    assert load(out / "scenario.toml").controller.kb == 0.038
    assert (out / "report.md").is_file()


def test_an_end_stop_is_the_same_event_at_a_smaller_step_and_for_an_adaptive_solver():
    """The end_stop_s fault (3000 N extending the rod, leakage 5e-11 m^3/(s Pa)). Near
    the stop the chamber's leakage rate beta_e (Cli + Cle)/(Vs - As x1) grows without
    bound: at dt = 1e-5 s fixed-step RK4 leaves its stability region 1.5 mm short of the
    stop, where dt * rate = 2 (0.9e9 * 1e-10 * 1e-5 / 2 = 4.5e-7 m^3 of oil, 1.5 mm of
    stroke). There the step is cut into sub-steps (sim.closed_loop.halvings_needed),
    and the stop is met by states that did not diverge.

    Oracles: the same sampled controller (T = 1e-5 s) at dt and at dt/4 and dt/16, and
    the adaptive stiff solver LSODA (scipy's solve_ivp, rtol 1e-8) on the same plant
    right-hand side between samples (sim.scipy_path.solve_ivp_sampled). Each reports the
    start of the step or sample in which the rod reaches Vs/As, so the times must agree
    within one sample, 1e-5 s. The reported state is physical: pressures of the order of
    the load's (|P| < 10 MPa; the diverging integration reported Ps = 3.8e11 Pa) and
    the rod within one step's travel of the stop."""
    from hydroknee.params import with_controller
    from hydroknee.sim.scipy_path import solve_ivp_sampled

    controller, items = FAULTS["end_stop_s"]
    overrides = dict(item.split("=", 1) for item in items)
    events = []
    for dt in (1e-5, 2.5e-6, 6.25e-7):
        sc = load(overrides={**overrides, "simulation.duration": "0.02",
                             "simulation.dt": dt, "simulation.log_every": 1000})
        events.append(runner.simulate(sc, controller).metrics["event"])
    assert [ev["type"] for ev in events] == ["end_stop_s"] * 3, events
    sc = load(overrides={**overrides, "simulation.duration": "0.02"})
    ivp = solve_ivp_sampled(with_controller(sc, controller), method="LSODA",
                            rtol=1e-8)
    assert ivp.event == "end_stop_s"
    times = [ev["time"] for ev in events] + [float(ivp.t[-1])]
    assert max(times) - min(times) <= 1e-5 + 1e-12, times
    xmax = stroke_limits(sc.plant.area_b, sc.plant.area_s, sc.plant.volume_b,
                         sc.plant.volume_s)[1]
    for ev in events:
        state = ev["state"]
        assert abs(state["pressure_b"]) < 1e7 and abs(state["pressure_s"]) < 1e7, ev
        assert xmax - abs(state["rod_velocity"]) * 1e-5 < state["rod_position"] < xmax, ev
