"""``reproduce`` end to end on a short horizon: every output exists and ``metrics.json``
agrees with the CSVs it sits beside."""

import json
import tomllib

import numpy as np
import pytest

from hydroknee import runner, scenario
from hydroknee.paper.claims import final_window_max
from hydroknee.params import CONTROLLERS
from hydroknee.sim.results import CSV_COLUMNS, read_csv

FIGURES = ("fig05_reference", "fig06_tracking_constrained", "fig07_error_constrained",
           "fig08_tracking_unconstrained", "fig09_error_unconstrained")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "study"
    sc = scenario.load(preset="retuned", overrides={"simulation.duration": 1.5})
    summary = runner.reproduce(sc, out, compare=True)
    return out, summary


def test_every_output_file_exists(study):
    out, _ = study
    for stem in FIGURES:
        assert (out / f"{stem}.png").stat().st_size > 1000, stem
    assert not list(out.glob("*.pdf"))  # PDF only with pdf=True (--pdf)
    for name in CONTROLLERS:
        assert (out / "runs" / f"{name}.csv").is_file()
    for name in ("metrics.json", "report.md", "scenario.toml", "provenance.json"):
        assert (out / name).is_file()
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]
    # the stored results name the layout their scenario is written in, and the
    # configuration in metrics.json is that scenario's, section for section
    assert tomllib.loads((out / "scenario.toml").read_text())["schema_version"] == 3
    assert json.loads((out / "provenance.json").read_text())["scenario_schema_version"] == 3
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["schema_version"] == 3
    written = scenario.load(out / "scenario.toml")
    assert metrics["config"] == written.model_dump(mode="json", include=set(
        metrics["config"]))
    assert set(metrics["config"]) == {"plant", "kinematics", "reference", "disturbance",
                                      "controller", "sensor", "input", "initial",
                                      "simulation", "leg", "human"}


def test_metrics_json_agrees_with_the_csvs(study):
    out, summary = study
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk["controllers"] == json.loads(json.dumps(summary["controllers"]))
    for name in CONTROLLERS:
        m = on_disk["controllers"][name]
        s = read_csv(out / "runs" / f"{name}.csv")
        assert list(s) == list(CSV_COLUMNS)
        z1 = s["z1"]
        # the metrics are accumulated at every step, the CSV is logged at 1 kHz: the CSV's
        # extreme cannot exceed the full-rate one, and misses it by at most one log period
        assert np.abs(z1).max() <= m["max_abs_z1"] * (1 + 1e-9)
        slope = np.abs(np.diff(z1)).max()
        assert m["max_abs_z1"] <= np.abs(z1).max() + slope + 1e-12
        rms_csv = np.sqrt(np.mean(z1[:-1] ** 2))
        assert rms_csv == pytest.approx(m["rms_z1"], rel=0.02)
        settled = s["t"] >= 1.0
        if m["rms_z1_settled"] is not None:
            assert np.sqrt(np.mean(z1[settled][:-1] ** 2)) == pytest.approx(
                m["rms_z1_settled"], rel=0.05)
        assert np.abs(s["u"][:-1]).max() <= m["max_abs_u"] * (1 + 1e-9)
        assert s["t"][-1] == pytest.approx(m["simulated_time"])
        assert m["kb"] == 0.05


def test_claims_in_metrics_json_follow_from_the_csvs(study):
    """C4's final-window maximum recomputed from the CSVs matches what was decided (the
    CSV's 12-digit times can move the sample at the window's edge in or out)."""
    out, summary = study
    for name in ("sf-noblf", "of-noblf"):
        s = read_csv(out / "runs" / f"{name}.csv")
        fin = summary["claims"]["C4"]["numbers"][name]["final_window_max_abs_z1"]
        narrow = final_window_max(s, window=1.0 - 1e-9)
        wide = final_window_max(s, window=1.0 + 1e-9)
        assert narrow * (1 - 1e-9) <= fin <= wide * (1 + 1e-9)


def test_report_has_tables_figures_and_the_preset_comparison(study):
    out, summary = study
    report = (out / "report.md").read_text()
    for stem in FIGURES:
        assert f"]({stem}.png)" in report
    for cid in ("C1", "C2", "C3", "C4"):
        assert f"| {cid} |" in report
    assert "## All presets side by side" in report
    assert set(summary["comparison"]) == {"paper", "calibrated", "retuned"}
    for preset in ("paper", "calibrated"):
        assert f"`{preset}`" in report


# ---- Fig. 10: the paper's study only; stopped runs at their event's time ---------------

def test_the_papers_study_draws_fig10_and_says_so(study):
    out, summary = study
    assert summary["fig10"]["drawn"] is True
    assert (out / "fig10_sample_rate.png").is_file()
    assert "fig10_sample_rate.png" in summary["figures"]
    assert sorted(summary["figures"]) == sorted(p.name for p in out.glob("fig*"))


def test_a_scenario_of_its_own_gets_no_fig10_and_the_report_and_command_say_so(tmp_path):
    """A scenario that is not a preset of the paper's study (here the retuned preset
    with another valve gain): Fig. 10 is of the retuned preset, so it is not drawn; the
    report and the command's message say which figures were written and why not 10."""
    from click.testing import CliRunner

    from hydroknee.cli import main

    out = tmp_path / "mine"
    res = CliRunner().invoke(main, ["reproduce", "--preset", "retuned", "--no-compare",
                                    "--quiet", "--set", "simulation.duration=0.05",
                                    "--set", "plant.valve_gain=2.9e-6", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert not list(out.glob("fig10*"))
    assert sorted(p.name for p in out.glob("fig*.png")) == [f"{s}.png" for s in FIGURES]
    assert "fig05-fig09 .png" in res.stdout and "fig10" not in res.stdout
    assert "Fig. 10" in res.stderr and "paper's study only" in res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fig10"]["drawn"] is False and "sampled_rates" not in metrics
    report = (out / "report.md").read_text()
    assert "drawn for the paper's study only" in report
    assert "Sampled-data control at lower rates" not in report


def test_the_paper_preset_at_its_own_horizon_and_seed_is_the_papers_study():
    from hydroknee.paper.reproduce import is_paper_study
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    for name in ("paper", "calibrated", "retuned"):
        assert is_paper_study(apply_overrides(get(name), {"simulation.duration": 2.0,
                                                          "simulation.seed": 7}), name)
    assert not is_paper_study(get("physical-2026a"), "physical-2026a")
    assert not is_paper_study(apply_overrides(get("paper"), {"controller.backstepping.k3": 3000.0}),
                              "paper")
    assert not is_paper_study(get("retuned"), "paper")  # its label is not its content


def _metrics(rms=None, event_time=None, horizon=1.0):
    stopped = event_time is not None
    return {"stopped_early": stopped, "rms_z1_settled": None if stopped else rms,
            "simulated_time": event_time if stopped else horizon,
            "event": {"type": "barrier_violation", "time": event_time} if stopped else None}


def test_fig10_marks_a_stopped_run_at_its_events_time_with_a_legend_entry():
    """Hand-made rows: sf completes at 10 kHz (0.07 mm) and stops at 1 kHz at 7 ms; of
    stops at both. The bottom panel's crosses sit at the events' times, the circles at
    the horizon, and both markers have a legend entry; the top panel has sf's error."""
    from hydroknee.paper import fig10_sample_rate as f10
    from matplotlib import pyplot as plt

    rates = {
        "sf@10000": {"controller": "sf", "rate": 1e4, "metrics": _metrics(rms=0.07e-3)},
        "sf@1000": {"controller": "sf", "rate": 1e3, "metrics": _metrics(event_time=0.007)},
        "of@10000": {"controller": "of", "rate": 1e4, "metrics": _metrics(event_time=0.43)},
        "of@1000": {"controller": "of", "rate": 1e3, "metrics": _metrics(event_time=0.0127)},
    }
    fig = f10.figure(rates, {})
    top, bottom = fig.axes
    crosses = {(round(x, -1), y) for ln in bottom.lines if ln.get_marker() == "x"
               for x, y in zip(ln.get_xdata(), ln.get_ydata())}
    circles = {(round(x, -2), y) for ln in bottom.lines if ln.get_marker() == "o"
               for x, y in zip(ln.get_xdata(), ln.get_ydata())}
    # rates shifted side by side by at most 4.5 %: sf (i = 0) by 0.955, of (i = 1) by 0.985
    assert crosses == {(round(1e3 * 0.955, -1), 0.007), (round(1e3 * 0.985, -1), 0.0127),
                       (round(1e4 * 0.985, -1), 0.43)}
    assert circles == {(round(1e4 * 0.955, -2), 1.0)}
    labels = [t.get_text() for t in bottom.get_legend().get_texts()]
    assert labels == ["completed (1 s)", "stopped at an event, at its time"]
    top_points = [(x, y) for ln in top.lines for x, y in zip(ln.get_xdata(), ln.get_ydata())]
    assert top_points == [(1e4, pytest.approx(0.07))]
    assert "output feedback (OF) (no run completed)" in \
        [t.get_text() for t in top.get_legend().get_texts()]
    plt.close(fig)


# ---- cheap figures: PDF only when asked, series drawn through their envelope ----------

def test_pdf_is_written_only_when_asked(tmp_path):
    from click.testing import CliRunner

    from hydroknee.cli import main

    args = ["reproduce", "--preset", "retuned", "--no-compare", "--quiet", "--set",
            "simulation.duration=0.05"]
    res = CliRunner().invoke(main, [*args, "--pdf", "--out", str(tmp_path / "with")])
    assert res.exit_code == 0, res.output
    stems = [*FIGURES, "fig10_sample_rate"]
    assert sorted(p.name for p in (tmp_path / "with").glob("fig*")) == \
        sorted(f"{s}.{e}" for s in stems for e in ("png", "pdf"))
    assert "fig05-fig10 .png/.pdf" in res.stdout
    res = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "without")])
    assert sorted(p.name for p in (tmp_path / "without").glob("fig*")) == \
        sorted(f"{s}.png" for s in stems)
    assert "fig05-fig10 .png," in res.stdout


def test_figures_draw_every_extreme_but_the_csvs_keep_every_sample(study):
    """The study's 1.5 s runs logged at 1 kHz (1501 rows) are drawn through at most
    2 * DRAW_BUCKETS + 2 points when longer than that; here the CSVs hold every row, and
    Fig. 7's line of sf reaches the CSV's largest and smallest error exactly."""
    from matplotlib import pyplot as plt

    from hydroknee.experiments import plotting
    from hydroknee.paper.claims import CONSTRAINED

    out, _ = study
    s = read_csv(out / "runs" / "sf.csv")
    assert s["t"].size == 1501 and s["t"][-1] == pytest.approx(1.5)
    runs = {name: _from_csv(out, name) for name in CONSTRAINED}
    fig = plotting.error_figure(runs, CONSTRAINED, "test", settle=1.0)
    top = fig.axes[0]
    sf = next(ln for ln in top.lines if ln.get_label().startswith("state feedback"))
    y = np.asarray(sf.get_ydata())
    assert y.max() == pytest.approx(s["z1"].max() * 1e3, rel=1e-12)
    assert y.min() == pytest.approx(s["z1"].min() * 1e3, rel=1e-12)
    plt.close(fig)


def _from_csv(out, name):
    from hydroknee.presets import get
    from hydroknee.sim.results import RunResult

    metrics = json.loads((out / "metrics.json").read_text())["controllers"][name]
    return RunResult(config=get("retuned"), controller=name,
                     series=read_csv(out / "runs" / f"{name}.csv"), metrics=metrics,
                     final_state=np.zeros(1))


def test_the_presets_side_by_side_run_the_scenarios_horizon_and_seed(study):
    """The fixture's scenario runs 1.5 s: every preset of the side-by-side table does too
    (each run's horizon is 1.5 s or its event's time), with the same seed."""
    _, summary = study
    for preset, column in summary["comparison"].items():
        for name, m in column["controllers"].items():
            end = m["event"]["time"] if m["stopped_early"] else 1.5
            assert m["simulated_time"] == pytest.approx(end, abs=1e-9), (preset, name)
