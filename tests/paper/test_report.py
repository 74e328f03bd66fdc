"""The report's number format and the generated blocks of documentation pages."""

import copy
import json

import pytest

from hydroknee.paper.report import claims_summary_table, doc_tables, metrics_table
from hydroknee.fmt import sig
from tools import reproduction_docs
from tools.pages import doc_blocks, update_blocks


@pytest.mark.parametrize("x, digits, text", [
    (47.748, 3, "47.7"), (47.752, 3, "47.8"), (21.0, 3, "21.0"), (0.0721, 3, "0.0721"),
    (1796.28, 3, "1796"), (-826.15, 3, "-826"), (9.996, 3, "10.0"), (0.09996, 3, "0.100"),
    (99.96, 3, "100"), (0.54946, 4, "0.5495"), (0.0, 3, "0"), (-0.2112, 3, "-0.211"),
])
def test_sig_prints_fixed_notation_with_an_exact_last_digit(x, digits, text):
    assert sig(x, digits) == text


def _metrics(rms, mx, event=None, first=None):
    return {"rms_z1": rms, "max_abs_z1": mx, "rms_z1_settled": None if event else rms,
            "max_abs_z1_settled": None if event else mx, "first_violation_time": first,
            "rms_u": 1.0, "max_abs_u": 2.0, "min_pressure": 1e5, "settle_time": 1.0,
            "kb": 0.05, "stopped_early": event is not None,
            "event": None if event is None else {"type": event, "time": 0.5}}


@pytest.fixture
def summary():
    from hydroknee.paper.claims import evaluate

    ctrl = {"sf": _metrics(0.002, 0.038), "of": _metrics(0.003, 0.040),
            "sf-nodob": _metrics(0.005, 0.045), "of-nodob": _metrics(0.007, 0.047),
            "sf-noblf": _metrics(0.002, 0.060, first=0.1),
            "of-noblf": _metrics(0.003, 0.065, first=0.1)}
    claims = evaluate(ctrl, {n: 0.004 for n in ctrl})
    bad = copy.deepcopy(ctrl)
    bad["of"] = _metrics(0.02, 0.049, event="out_of_reach")
    bad_claims = evaluate(bad, {n: 0.06 for n in ctrl})
    return {"preset": "paper", "controllers": ctrl, "claims": claims,
            "comparison": {"retuned": {"controllers": ctrl, "claims": claims},
                           "paper": {"controllers": bad, "claims": bad_claims}}}


def test_claim_cells_say_held_or_not_with_their_numbers(summary):
    table = claims_summary_table(summary["comparison"], ["paper", "retuned"])
    rows = table.splitlines()
    assert rows[0] == "| claim | `paper` | `retuned` |"
    c1, c2, c3, c4 = rows[2:]
    assert "not held: of stops (out_of_reach) at 0.5000 s" in c1
    assert "**held**: 2.00–7.00 mm RMS after 1 s, max abs z1 38.0–47.0 mm < kb" in c1
    assert "not held: of stops, no settled errors to compare" in c2
    assert "**held**: sf 2.00 mm < of 3.00 mm" in c2
    assert "**held**: RMS with / without observer 0.400 (sf), 0.429 (of); needs <= 0.7" in c3
    assert "but do not settle (last-second max abs z1 60.0 mm)" in c4
    assert "**held**: both exceed kb from 0.1000 s and settle (last-second max abs z1 4.00 mm)" \
        in c4


def test_doc_tables_follow_the_presets_order(summary):
    tables = doc_tables(summary)
    assert set(tables) == {"claims", "claims:paper", "claims:retuned", "metrics:paper",
                           "metrics:retuned"}
    assert tables["claims"].startswith("| claim | `paper` | `retuned` |")
    assert tables["metrics:paper"] == metrics_table(summary["comparison"]["paper"]["controllers"])
    alone = dict(summary, comparison={})
    assert set(doc_tables(alone)) == {"claims", "claims:paper", "metrics:paper"}


def test_update_blocks_replaces_only_the_generated_bodies(summary):
    tables = doc_tables(summary)
    text = ("intro\n<!-- hydroknee:claims -->\n<!-- /hydroknee:claims -->\nmiddle\n"
            "<!-- hydroknee:metrics:paper -->\nstale\nlines\n<!-- /hydroknee:metrics:paper -->\n"
            "end\n")
    new = update_blocks(text, tables)
    assert doc_blocks(new) == [("claims", tables["claims"]),
                               ("metrics:paper", tables["metrics:paper"])]
    assert new.startswith("intro\n") and "\nmiddle\n" in new and new.endswith("\nend\n")
    assert update_blocks(new, tables) == new
    with pytest.raises(KeyError, match="nope"):
        update_blocks("<!-- hydroknee:nope -->\n<!-- /hydroknee:nope -->", tables)


def test_command_rewrites_pages_and_check_reports_stale_ones(summary, tmp_path, capsys):
    metrics = tmp_path / "metrics.json"
    metrics.write_text(json.dumps(summary, sort_keys=True))
    page = tmp_path / "page.md"
    page.write_text("<!-- hydroknee:claims -->\nold\n<!-- /hydroknee:claims -->\n")
    assert reproduction_docs.main([str(metrics), str(page), "--check"]) == 1
    assert "old" in page.read_text()
    assert reproduction_docs.main([str(metrics), str(page)]) == 0
    assert doc_blocks(page.read_text()) == [("claims", doc_tables(summary)["claims"])]
    assert reproduction_docs.main([str(metrics), str(page), "--check"]) == 0
    assert "up to date" in capsys.readouterr().out
