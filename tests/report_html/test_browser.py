"""Each kind of page in a real browser (Debian's Chromium driven by Playwright): it loads
from disk without a console error or a request elsewhere, every plot is drawn with its
traces, its tables carry the numbers of the directory's metrics.json (summary.json,
response.csv), and dragging a zoom box or clicking a legend entry changes the view.

The expected trace counts are counted by hand from the commands of conftest.COMMANDS;
the table numbers are read back from the rendered page and compared with the JSON the
command wrote, to the 3-4 significant digits the reports print."""

from __future__ import annotations

import csv
import json
import math
import re

import pytest

from hydroknee.report_html import PAGE_NAME

KINDS = ("run", "study", "ladder", "compare", "bode", "sweep")

#: Traces per plot, by hand: simulate (physical-2026a preset, one run: its 10 V command
#: limit, supply, tank and cavitation floor), reproduce (six controllers: four
#: constrained, two without the BLF), ladder (sf and pid; max error adds kb), compare
#: (three controllers, two seeds, retuned plant: no command limit, no levels; five
#: traces per small-multiple panel, 3 x 2 panels), bode (measured, model, phase twice,
#: coherence; the chirp run's u and x2), sweep (two controllers; one event kind).
TRACES = {
    "run": {"tracking": 2, "error": 3, "command": 3, "pressures": 5, "spectrum": 1},
    "study": {"tracking": 5, "error": 6, "noblf-tracking": 3, "noblf-error": 4,
              "all-command": 6, "all-pressures": 12, "all-spectrum": 6},
    "ladder": {"settled-error": 2, "max-error": 3, "max-command": 2, "min-pressure": 2},
    "compare": {"tracking": 4, "error-panels": 30, "command": 3, "pressures": 6,
                "spectrum": 3, "violation": 1, "sample-rate": 3},
    "bode": {"bode": 5, "chirp": 2},
    "sweep": {"violation": 2, "quantiles": 2, "events": 1, "sensitivity": 2},
}

_PLOTS = """() => [...document.querySelectorAll('.hk-plot')].map(d => ({
    name: d.dataset.name, declared: +d.dataset.traces,
    drawn: d._fullData ? d._fullData.length : -1,
    svg: d.querySelectorAll('.main-svg').length,
    points: (d.calcdata || []).map(c => c.length)}))"""

_TABLES = """() => [...document.querySelectorAll('table')].map(t => {
    let h = t.previousElementSibling;
    while (h && !/^H[1-3]$/.test(h.tagName)) h = h.previousElementSibling;
    return {heading: h ? h.innerText.trim() : '',
            head: [...t.querySelectorAll('thead th')].map(c => c.innerText.trim()),
            rows: [...t.querySelectorAll('tbody tr')].map(r =>
                [...r.children].map(c => c.innerText.trim()))}; })"""

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def number(cell: str) -> float | None:
    """The first number of a cell; ``None`` for the reports' dash of a missing value."""
    if cell.strip() in ("–", "-", "n/a", ""):
        return None
    m = _NUMBER.search(cell.replace("−", "-"))
    assert m, f"no number in {cell!r}"
    return float(m.group())


def same(cell: str, value) -> bool:
    """A cell shows ``value`` to the printed digits (3 significant: within 0.5 %)."""
    shown = number(cell)
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return shown is None or not math.isfinite(shown)
    return shown is not None and shown == pytest.approx(value, rel=5.1e-3, abs=1e-12)


@pytest.fixture(scope="module")
def pages(browser, result_dirs, artifacts):
    """``{kind: (page, console messages, requests)}``, each page loaded from disk once
    and its full-page screenshot saved to the artefacts."""
    from hydroknee.report_html.browser import open_page

    out = {}
    for kind in KINDS:
        out[kind] = open_page(browser, result_dirs[kind] / PAGE_NAME)
        out[kind][0].screenshot(path=str(artifacts / f"report-{kind}.png"), full_page=True)
    yield out
    for page, _, _ in out.values():
        page.close()


@pytest.mark.parametrize("kind", KINDS)
def test_page_loads_offline_without_console_errors(pages, result_dirs, kind):
    page, messages, requests = pages[kind]
    bad = [m for m in messages if m[0] in ("error", "warning", "pageerror")
           or "WARN" in m[1]]
    assert not bad, bad
    assert requests == [(result_dirs[kind] / PAGE_NAME).as_uri()]  # nothing else fetched


@pytest.mark.parametrize("kind", KINDS)
def test_every_plot_is_drawn_with_its_traces(pages, result_dirs, kind):
    plots = pages[kind][0].evaluate(_PLOTS)
    expected = dict(TRACES[kind])
    if kind == "study":  # Fig. 10's controllers, as many as metrics.json's sampled runs
        rates = json.loads((result_dirs[kind] / "metrics.json").read_text())["sampled_rates"]
        expected["sample-rate"] = len({v["controller"] for v in rates.values()})
    assert {p["name"]: p["drawn"] for p in plots} == expected
    for p in plots:
        assert p["declared"] == p["drawn"] and p["svg"] >= 1, p["name"]
        assert all(n >= 1 for n in p["points"]), p["name"]


def _tables(page) -> list[dict]:
    return page.evaluate(_TABLES)


def _find(tables, first_header: str, contains: str) -> dict:
    found = [t for t in tables if t["head"] and t["head"][0] == first_header
             and any(contains in h for h in t["head"])]
    assert found, f"no table with {first_header!r} and {contains!r}"
    return found[0]


def _check_columns(table, rows_of, columns):
    """Every row of ``table``, its columns ``{header: (key, scale)}``, against the
    record ``rows_of(row)``."""
    head = table["head"]
    checked = 0
    for row in table["rows"]:
        record = rows_of(row)
        for header, (key, scale) in columns.items():
            value = record.get(key)
            value = None if value is None else value * scale
            cell = row[head.index(header)]
            assert same(cell, value), (header, row[0], cell, value)
            checked += 1
    assert checked >= len(columns)


def test_run_table_equals_metrics_json(pages, result_dirs):
    metrics = json.loads((result_dirs["run"] / "metrics.json").read_text())
    table = _find(_tables(pages["run"][0]), "metric", "metrics.json key")
    scale = {"mm": 1e3, "mm/s": 1e3, "s": 1.0, "V": 1.0, "MPa": 1e-6, "Hz": 1.0, "J": 1.0,
             "": 1.0}
    rows = [r for r in table["rows"] if r[3] != "event"]
    assert {r[3] for r in rows} >= {"rms_z1", "max_abs_z1", "rms_u", "min_pressure",
                                    "chatter_velocity_rms", "limit_cycle"}
    for label, cell, unit, key in rows:
        value = metrics[key]
        if isinstance(value, bool):  # a flag
            assert cell == ("yes" if value else "no"), key
        elif isinstance(value, dict):  # per chamber
            assert cell == f"{value['b']} / {value['s']}", key
        else:
            assert same(cell, None if value is None else value * scale[unit]), key
    event = next(r for r in table["rows"] if r[3] == "event")
    assert event[1] == ("completed" if metrics["event"] is None else event[1])


def test_study_table_equals_metrics_json(pages, result_dirs):
    metrics = json.loads((result_dirs["study"] / "metrics.json").read_text())["controllers"]
    table = _find(_tables(pages["study"][0]), "controller", "RMS z1 [mm]")
    assert sorted(r[0] for r in table["rows"]) == sorted(metrics)
    _check_columns(table, lambda row: metrics[row[0]], {
        "RMS z1 [mm]": ("rms_z1", 1e3), "max abs z1 [mm]": ("max_abs_z1", 1e3),
        "RMS z1 after 1 s [mm]": ("rms_z1_settled", 1e3),
        "RMS u [V]": ("rms_u", 1.0), "max abs u [V]": ("max_abs_u", 1.0),
        "min pressure [MPa]": ("min_pressure", 1e-6)})


def test_ladder_table_equals_metrics_json(pages, result_dirs):
    rows = json.loads((result_dirs["ladder"] / "metrics.json").read_text())["rows"]
    by = {(r["rung"], r["controller"]): r for r in rows}
    table = _find(_tables(pages["ladder"][0]), "rung", "max abs z1 [mm]")
    assert len(table["rows"]) == len(rows) == 22  # the physical ladder: 11 rungs x 2 controllers
    _check_columns(table, lambda row: by[(re.sub(r"^\d+\.\s*", "", row[0]), row[1])], {
        "settled RMS z1 [mm]": ("rms_z1_settled", 1e3), "max abs z1 [mm]": ("max_abs_z1", 1e3),
        "RMS u [V]": ("rms_u", 1.0), "max abs u [V]": ("max_abs_u", 1.0),
        "saturated [s]": ("saturation_time", 1.0)})


def test_compare_tables_equal_metrics_json(pages, result_dirs):
    metrics = json.loads((result_dirs["compare"] / "metrics.json").read_text())
    tables = _tables(pages["compare"][0])
    by = {r["controller"]: r for r in metrics["table"]}
    table = _find(tables, "controller", "RMS u [V]")
    assert [r[0] for r in table["rows"]] == ["sf", "pid", "ladrc"]
    _check_columns(table, lambda row: by[row[0]], {
        "settled RMS [mm], mean [95 % CI]": ("rms_z1_settled_mean", 1e3),
        "max settled |z1| [mm]": ("max_abs_z1_settled", 1e3),
        "P(|z1| >= kb) [95 % CI]": ("p_violation", 1.0), "RMS u [V]": ("rms_u", 1.0),
        "max |u| [V]": ("max_abs_u", 1.0), "effort int u^2 dt [V^2 s]": ("effort", 1.0)})
    rate = _find(tables, "controller", "100000 Hz")
    checked = 0
    for row in rate["rows"]:
        for header, cell in zip(rate["head"][1:], row[1:]):
            period = 1.0 / float(header.split()[0])
            rec = next(r for r in metrics["sample_rate"] if r["controller"] == row[0]
                       and r["sample_period"] == pytest.approx(period, rel=1e-9))
            if rec["event"] is None:
                assert same(cell, rec["rms_z1_settled"] * 1e3), (row[0], header)
                checked += 1
            else:
                assert cell.startswith("stopped")
    assert checked >= 3


def test_bode_table_equals_response_csv(pages, result_dirs):
    """bode writes no metrics.json: its numbers are response.csv's."""
    with open(result_dirs["bode"] / "response.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    table = _find(_tables(pages["bode"][0]), "f [Hz]", "coherence")
    assert len(table["rows"]) == len(rows) > 10
    keys = ["f_Hz", "magnitude_m_per_s_V", "phase_deg", "coherence",
            "model_magnitude_m_per_s_V", "model_phase_deg"]
    for row, rec in zip(table["rows"], rows):
        for cell, key in zip(row, keys):
            assert same(cell, float(rec[key])), (key, cell, rec[key])


def test_sweep_tables_equal_summary_json(pages, result_dirs):
    summary = json.loads((result_dirs["sweep"] / "summary.json").read_text())
    tables = _tables(pages["sweep"][0])

    def key_of(row):
        return row[0], float(row[1])

    viol = {(r["controller"], r["controller.kb"]): r for r in summary["violation"]}
    table = _find(tables, "controller", "95 % interval")
    assert len(table["rows"]) == len(viol) == 4
    _check_columns(table, lambda row: viol[key_of(row)], {
        "runs": ("runs", 1), "violations": ("violations", 1), "P": ("p", 1.0),
        "stopped early": ("stopped_early", 1)})
    for row in table["rows"]:
        lo, hi = (float(v) for v in _NUMBER.findall(row[table["head"].index("95 % interval")]))
        assert lo == pytest.approx(viol[key_of(row)]["wilson_low"], abs=1e-4)
        assert hi == pytest.approx(viol[key_of(row)]["wilson_high"], abs=1e-4)
    quant = {(r["controller"], r["controller.kb"]): r for r in summary["quantiles"]}
    table = _find(tables, "controller", "50 %")
    _check_columns(table, lambda row: quant[key_of(row)], {
        "completed": ("completed", 1), "5 %": ("q05", 1e3), "50 %": ("q50", 1e3),
        "95 %": ("q95", 1e3), "max": ("max", 1e3)})


def test_sweep_page_shows_the_reviewers_table_of_summary_json(pages, result_dirs):
    """The reviewer's table (chatter, limit cycles, cavitation, supply energy) on the
    sweep's page, cell by cell against summary.json's ``review`` rows."""
    summary = json.loads((result_dirs["sweep"] / "summary.json").read_text())
    review = {(r["controller"], r["controller.kb"]): r for r in summary["review"]}
    table = _find(_tables(pages["sweep"][0]), "controller", "limit cycles")
    assert len(table["rows"]) == len(review) == 4
    head = table["head"]
    for row in table["rows"]:
        rec = review[(row[0], float(row[1]))]
        cells = row[head.index("chatter RMS [mm/s]: 50 % / 95 % / max")].split(" / ")
        assert len(cells) == 3
        for cell, q in zip(cells, ("q50", "q95", "max")):
            value = rec[f"chatter_velocity_rms_{q}"]
            assert same(cell, None if value is None else value * 1e3), (row, q, rec)
        assert same(row[head.index("completed")], rec["completed"])
        assert same(row[head.index("limit cycles")], rec["limit_cycle_runs"])
        assert same(row[head.index("runs with cavitation")], rec["cavitation_runs"])


def _plot_box(page, index: int) -> dict:
    """The drag area of the page's ``index``-th plot, in page pixels."""
    return page.locator(".hk-plot").nth(index).locator(".nsewdrag").first.bounding_box()


@pytest.mark.parametrize("kind", KINDS)
def test_zoom_and_legend_change_the_view(pages, kind):
    """Dragging a box over the first plot narrows its x range (plotly's zoom, as a mouse
    does it); clicking the first legend entry of a plot with a legend hides that
    trace; a double-click restores the range."""
    page = pages[kind][0]
    page.locator(".hk-plot").first.scroll_into_view_if_needed()
    before = page.evaluate("() => document.querySelector('.hk-plot')._fullLayout.xaxis.range")
    box = _plot_box(page, 0)
    y = box["y"] + box["height"] * 0.5
    page.mouse.move(box["x"] + box["width"] * 0.3, y)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * 0.5, y, steps=5)
    page.mouse.move(box["x"] + box["width"] * 0.6, y + 2, steps=5)
    page.mouse.up()
    span = "() => { const r = document.querySelector('.hk-plot')._fullLayout.xaxis.range; " \
           "return r[1] - r[0]; }"
    # the page redraws on its own time: wait for the zoom, not a fixed delay
    page.wait_for_function(f"() => ({span})() < {0.5 * (before[1] - before[0])!r}",
                           timeout=5_000)
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    # a double-click restores the range; on a loaded machine the browser may see two
    # single clicks (plotly's double-click window is 300 ms), so a user clicks again
    restored = f"() => Math.abs(({span})() - {before[1] - before[0]!r}) < 1e-9"
    for _ in range(3):
        page.mouse.dblclick(box["x"] + box["width"] * 0.5, y)
        try:
            page.wait_for_function(restored, timeout=2_000)
            break
        except PlaywrightTimeout:  # not restored yet: click again
            continue
    reset = page.evaluate("() => document.querySelector('.hk-plot')._fullLayout.xaxis.range")
    assert reset == pytest.approx(before, rel=1e-6, abs=1e-9)

    index = page.evaluate("() => [...document.querySelectorAll('.hk-plot')]"
                          ".findIndex(d => d.querySelector('.legend .traces'))")
    assert index >= 0
    plot = page.locator(".hk-plot").nth(index)
    plot.scroll_into_view_if_needed()
    hidden = ("(i) => document.querySelectorAll('.hk-plot')[i]._fullData"
              ".filter(t => t.visible === 'legendonly').length")
    assert page.evaluate(hidden, index) == 0
    plot.locator(".legend .traces .legendtoggle").first.click()
    # plotly acts on a legend click after its double-click delay
    page.wait_for_function(f"(i) => ({hidden})(i) >= 1", arg=index, timeout=5_000)


def test_compare_small_multiples_share_their_axes(pages):
    """The comparison's error panels: zooming the whole-run column of one controller
    zooms that column for every controller and leaves the one-period column alone; all
    panels show one y range."""
    page = pages["compare"][0]
    view = page.evaluate("""async () => {
        const d = document.querySelector('.hk-plot[data-name="error-panels"]');
        const period = d._fullLayout.xaxis2.range.slice();
        await Plotly.relayout(d, {'xaxis3.range': [0.2, 0.4]});
        const L = d._fullLayout, rows = 3;
        const whole = [], last = [], ys = [];
        for (let r = 0; r < rows; r++) {
            const k = 2 * r + 1;
            whole.push(L[k === 1 ? 'xaxis' : 'xaxis' + k].range);
            last.push(L['xaxis' + (k + 1)].range);
            ys.push(L[k === 1 ? 'yaxis' : 'yaxis' + k].range, L['yaxis' + (k + 1)].range);
        }
        return {period, whole, last, ys};
    }""")
    for rng in view["whole"]:
        assert rng == pytest.approx([0.2, 0.4])
    for rng in view["last"]:
        assert rng == pytest.approx(view["period"])
    assert view["period"][1] - view["period"][0] < 1.2  # one period of the 1 Hz reference
    assert all(y == pytest.approx(view["ys"][0]) for y in view["ys"])
