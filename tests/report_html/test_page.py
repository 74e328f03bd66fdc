"""The page without a browser: self-contained, within its size budget, peaks kept,
written safely; the comparison's series and small multiples."""

from __future__ import annotations

import base64
import json
import re
import shutil

import numpy as np
import pytest
from click.testing import CliRunner

from hydroknee.cli import main
from hydroknee.report_html import PAGE_NAME, SIZE_BUDGET, build_page


def figures_of(page: str) -> list[dict]:
    """The figures' JSON embedded in a page."""
    m = re.search(r"const HK_FIGURES=(.*?);\nfor\(const f of HK_FIGURES\)", page, re.S)
    return json.loads(m.group(1).replace("<\\/", "</"))


def decode(a) -> np.ndarray:
    if isinstance(a, dict):
        return np.frombuffer(base64.b64decode(a["bdata"]), dtype="<f4").astype(float)
    return np.array([np.nan if v is None else v for v in a], dtype=float)


def test_every_kind_has_a_self_contained_page(result_dirs):
    """Each command wrote report.html; nothing in it is fetched from elsewhere: no
    script, stylesheet or image source and no link to another host outside the inlined
    plotly.js bundle (whose own strings name its project's site; the browser tests
    check that the page requests nothing)."""
    from hydroknee.report_html.page import plotly_js

    bundle = plotly_js()
    for kind, d in result_dirs.items():
        page = (d / PAGE_NAME).read_text()
        assert f'data-kind="{kind}"' in page
        assert page.count(bundle) == 1  # the bundle, inlined once
        page = page.replace(bundle, "")
        assert not re.search(r"<(script|img|iframe)[^>]*\ssrc=", page, re.I), kind
        assert not re.search(r"<link[^>]*href=", page, re.I), kind
        assert not re.search(r"\b(href|src)=[\"']?https?://", page, re.I), kind
        assert "<details><summary>Scenario" in page and "Provenance" in page


def test_report_command_refuses_an_existing_page(result_dirs, tmp_path):
    """``hydroknee report DIR`` writes the page after the fact; an existing page is
    replaced only with --force (exit 2 and the message otherwise, the page untouched);
    a directory no command wrote is refused."""
    d = tmp_path / "run"
    shutil.copytree(result_dirs["run"], d)
    (d / PAGE_NAME).unlink()
    runner = CliRunner()
    res = runner.invoke(main, ["report", str(d)])
    assert res.exit_code == 0, res.output
    first = (d / PAGE_NAME).read_text()
    assert first == build_page(d)  # from the files alone: the same page again
    (d / PAGE_NAME).write_text("old")
    res = runner.invoke(main, ["report", str(d)])
    assert res.exit_code == 2
    assert "report.html exists; pass --force" in res.output
    assert (d / PAGE_NAME).read_text() == "old"
    res = runner.invoke(main, ["report", str(d), "--force"])
    assert res.exit_code == 0 and (d / PAGE_NAME).read_text() == first
    res = runner.invoke(main, ["report", str(tmp_path)])
    assert res.exit_code == 2 and "no provenance.json" in res.output
    assert not list(d.glob(".report.html.*"))  # no temporary left


def test_html_needs_a_result_directory(tmp_path):
    """simulate --html with a NAME.csv output is refused before anything runs."""
    res = CliRunner().invoke(main, ["simulate", "--duration", "0.01", "--out",
                                    str(tmp_path / "a.csv"), "--html"])
    assert res.exit_code == 2
    assert "--html" in res.output and "NAME.csv" in res.output
    assert not list(tmp_path.iterdir())


def _ten_second_study(src, dst):
    """A study directory shaped like a 10 s run: the short study's files with each
    controller's series stretched to 10 s at the logging rate of 1 kHz (10001 rows; the
    page's size depends on the number of samples, not their values)."""
    from hydroknee.sim.results import read_csv, write_csv

    shutil.copytree(src, dst)
    rng = np.random.default_rng(0)
    for path in (dst / "runs").glob("*.csv"):
        cols = read_csv(path)
        t = np.arange(10001) * 1e-3
        write_csv(path, {k: (t if k == "t" else rng.normal(float(np.mean(v)), 1e-3 + float(
            np.std(v)), t.size)) for k, v in cols.items()})


def test_ten_second_study_fits_the_size_budget(result_dirs, tmp_path):
    """The page of a 10 s study (six runs of 10001 rows) is at most SIZE_BUDGET bytes
    (10 MB), and every trace has at most 2 * 2000 + 2 points."""
    d = tmp_path / "study10"
    _ten_second_study(result_dirs["study"], d)
    page = build_page(d)
    assert len(page.encode()) <= SIZE_BUDGET, len(page.encode())
    figs = figures_of(page)
    assert any(decode(tr["x"]).size > 3000 for f in figs for tr in f["data"])
    assert all(decode(tr["x"]).size <= 4002 for f in figs for tr in f["data"] if "x" in tr)


def test_a_one_sample_spike_survives_on_the_page(result_dirs, tmp_path):
    """10 s at 1 kHz of a 0.1 mm sine with one 5 mm spike of one sample: the page's
    error trace is decimated (fewer points than samples) and still reaches 5 mm."""
    from hydroknee.sim.results import read_csv, write_csv

    d = tmp_path / "run"
    shutil.copytree(result_dirs["run"], d)
    cols = read_csv(d / "timeseries.csv")
    t = np.arange(10001) * 1e-3
    new = {k: np.interp(t, cols["t"], v) if k != "t" else t for k, v in cols.items()}
    new["z1"] = 1e-4 * np.sin(2 * np.pi * t)
    new["z1"][7321] = 5e-3
    write_csv(d / "timeseries.csv", new)
    error = next(f for f in figures_of(build_page(d)) if f["layout"] and f["data"][0]["name"]
                 == "z1")
    y = decode(error["data"][0]["y"])
    assert y.size < t.size
    assert y.max() == pytest.approx(5.0, rel=1e-6)  # mm, float32


def test_compare_series_envelope(result_dirs):
    """series.parquet: per controller, the envelope over the seeds bounds the first
    seed's error, and at every time one seed's value is its lower and one its upper
    end (the runs are on one time grid)."""
    import pandas as pd

    df = pd.read_parquet(result_dirs["compare"] / "series.parquet")
    assert list(df["controller"].cat.categories) == ["sf", "pid", "ladrc"]
    for _, part in df.groupby("controller", observed=True):
        ok = np.isfinite(part["z1"])
        assert (part["z1_lo"][ok] <= part["z1"][ok]).all()
        assert (part["z1"][ok] <= part["z1_hi"][ok]).all()
        assert (part["z1_hi"] > part["z1_lo"]).any()  # two seeds differ somewhere


def test_compare_error_envelope_limit_cases():
    """One seed: the envelope is that seed's error; two seeds: their minimum and
    maximum, the shorter run counting up to its end."""
    from types import SimpleNamespace

    from hydroknee.experiments.compare import error_envelope

    a = SimpleNamespace(series={"t": np.arange(4.0), "z1": np.array([1.0, -2.0, 3.0, 0.5])})
    b = SimpleNamespace(series={"t": np.arange(3.0), "z1": np.array([2.0, -1.0, 4.0])})
    t, lo, hi = error_envelope([a])
    assert np.array_equal(lo, a.series["z1"]) and np.array_equal(hi, a.series["z1"])
    t, lo, hi = error_envelope([a, b])
    assert np.array_equal(t, np.arange(4.0))
    assert np.array_equal(lo, [1.0, -2.0, 3.0, 0.5])
    assert np.array_equal(hi, [2.0, -1.0, 4.0, 0.5])


def test_compare_tracking_figure_is_small_multiples(result_dirs):
    """tracking.png of compare: one row per controller, the whole run and one period
    of the 1 Hz reference side by side, all panels on one y axis (shared)."""
    from hydroknee.experiments.compare import run_compare, tracking_figure
    from hydroknee.experiments.plotting import plt

    result = run_compare("retuned", ["sf", "pid"], seeds=[0, 1], duration=1.2,
                         sample_periods=())
    fig = tracking_figure(result)
    try:
        axes = np.array(fig.axes).reshape(2, 2)
        ys = axes[0, 0].get_shared_y_axes()
        assert all(ys.joined(axes[0, 0], ax) for ax in axes.flat)
        lo, hi = axes[0, 1].get_xlim()
        assert 1.0 <= hi - lo < 1.2  # one period (1 s) and margins, not the whole run
        lo, hi = axes[0, 0].get_xlim()
        assert hi - lo >= 1.2
        assert [ax.get_ylabel() for ax in axes[:, 0]] == ["sf", "pid"]
        assert all(ax.collections for ax in axes.flat)  # the envelope band
    finally:
        plt.close(fig)


def test_docs_state_the_size_budget():
    """docs/html-report.md states the budget the size test checks."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "html-report.md").read_text()
    assert SIZE_BUDGET == 10_000_000
    assert "within 10 MB for a 10 s study" in doc


def test_without_chromium_the_reason_is_given(monkeypatch, tmp_path):
    """Where the browser is missing, the browser tests are skipped with a reason that
    says how to install it, and launching it raises that reason."""
    from hydroknee.report_html import browser

    monkeypatch.setenv("HYDROKNEE_CHROMIUM", str(tmp_path / "no-such-chromium"))
    assert browser.chromium_path() is None
    reason = browser.why_no_browser()
    assert "apt-get install chromium" in reason and "HYDROKNEE_CHROMIUM" in reason
    with pytest.raises(RuntimeError, match="no Chromium"):
        with browser.chromium():
            pass


def test_simulate_html_with_plot_writes_both(tmp_path):
    """simulate --plot --html: run.png and report.html in the result directory, and the
    message names both."""
    out = tmp_path / "run"
    res = CliRunner().invoke(main, ["simulate", "--preset", "retuned", "--duration", "0.02",
                                    "--out", str(out), "--plot", "--html", "--quiet"])
    assert res.exit_code == 0, res.output
    assert (out / "run.png").is_file() and (out / PAGE_NAME).is_file()
    assert "(run.png and report.html with the results)" in res.stderr
