"""docs/comparison.md and the README carry the comparison's tables as generated from the
recorded results (docs/comparison/*.json, docs/figures/comparison/*/metrics.json)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hydroknee.experiments.compare import rows_table
from hydroknee.experiments.compare_heldout import heldout_table, summary_table

ROOT = Path(__file__).resolve().parents[2]
from hydroknee.presets import FAIR_PLANTS as PLANTS  # noqa: E402


def _heldout(plant):
    return json.loads((ROOT / "docs" / "comparison" / f"heldout-{plant}.json").read_text())


@pytest.mark.parametrize("plant", PLANTS)
def test_comparison_page_shows_the_recorded_tables(plant):
    page = (ROOT / "docs" / "comparison.md").read_text()
    assert heldout_table(_heldout(plant)) in page
    nominal = json.loads((ROOT / "docs" / "figures" / "comparison" / plant /
                          "metrics.json").read_text())
    assert rows_table(nominal["table"]) in page
    blf = json.loads((ROOT / "docs" / "figures" / "comparison" / f"blf-{plant}" /
                      "metrics.json").read_text())
    assert rows_table(blf["table"]) in page
    for fig in ("tracking.png", "sample_rate.png"):
        assert (ROOT / "docs" / "figures" / "comparison" / plant / fig).exists()
        assert f"figures/comparison/{plant}/{fig}" in page


def test_readme_shows_the_comparison():
    readme = (ROOT / "README.md").read_text()
    assert summary_table([_heldout(p) for p in PLANTS]) in readme


@pytest.mark.parametrize("page", ["docs/comparison.md", "docs/search.md", "README.md"])
def test_every_comparison_block_is_the_one_its_record_generates(page):
    """Rewriting a page's comparison blocks from the records changes nothing, and the
    page has at least one such block."""
    from tools.comparison_docs import doc_tables
    from tools.pages import doc_blocks, update_blocks

    text = (ROOT / page).read_text()
    tables = doc_tables(ROOT)
    assert any(name in tables for name, _ in doc_blocks(text))
    assert update_blocks(text, tables, partial=True) == text


def test_robustness_page_shows_the_reports_tables():
    """docs/robustness.md's tables are those the two sweep reports generate."""
    from tools.pages import doc_blocks, update_blocks
    from tools.robustness_docs import doc_tables

    text = (ROOT / "docs" / "robustness.md").read_text()
    tables = doc_tables(ROOT)
    assert {name for name, _ in doc_blocks(text)} >= set(tables)
    assert update_blocks(text, tables, partial=True) == text
