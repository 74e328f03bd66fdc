"""docs/margins.md's tables recomputed: the `physical-2026a` preset's tuned controllers with and
without one sample of delay, and the `physical` preset's with its own (to 2 %, or 0.05 in an
absolute value); the prose on the physical table quotes the table."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

pytest.importorskip("control")

from hydroknee.experiments.margins import run_margins
from hydroknee.experiments.margins_report import markdown_table

PAGE = Path(__file__).resolve().parents[2] / "docs" / "margins.md"


def _block(text: str, name: str) -> str:
    m = re.search(rf"<!-- hydroknee:{name} -->\n(.*?)<!-- /hydroknee:{name} -->", text, re.S)
    assert m, name
    return m.group(1).strip()


def _cells(table: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:]]


def _close(a: str, b: str) -> bool:
    if a == b:
        return True
    try:
        pa = [float(x) for x in a.split(",")]
        pb = [float(x) for x in b.split(",")]
    except ValueError:
        return False
    return len(pa) == len(pb) and all(math.isclose(x, y, rel_tol=0.02, abs_tol=0.05)
                                      for x, y in zip(pa, pb))


@pytest.mark.parametrize("delay", [0, 1])
def test_the_pages_tables_are_the_margins_recomputed(delay):
    text = PAGE.read_text()
    result = run_margins("physical-2026a", ["sf", "pid", "ladrc", "smc"], points=4,
                         overrides={"controller.delay_samples": delay})
    want, got = _cells(_block(text, f"margins-delay-{delay}")), _cells(markdown_table(result))
    assert len(want) == len(got)
    for w, g in zip(want, got):
        assert len(w) == len(g)
        bad = [(a, b) for a, b in zip(w, g) if not _close(a, b)]
        assert not bad, (w[0], bad)


def test_the_exo_table_is_the_margins_recomputed():
    text = PAGE.read_text()
    result = run_margins("physical", ["sf", "pid", "ladrc", "smc"], points=4)
    want, got = _cells(_block(text, "margins-physical")), _cells(markdown_table(result))
    assert len(want) == len(got)
    for w, g in zip(want, got):
        bad = [(a, b) for a, b in zip(w, g) if not _close(a, b)]
        assert not bad, (w[0], bad)


def test_the_exo_prose_quotes_its_table():
    """Stable only at the lowest angle; the unstable poles' frequency and damping ranges,
    read from the page's (recomputed) table."""
    text = " ".join(PAGE.read_text().split("## The `physical` preset's tuned controllers")[1].split())
    rows = _cells(_block(PAGE.read_text(), "margins-physical"))
    stable = {(r[0], r[1]) for r in rows if r[-1] == "yes"}
    assert stable == {(c, "63.0") for c in ("`sf`", "`pid`", "`ladrc`", "`smc`")}
    poles = [tuple(float(x) for x in r[9].split(",")) for r in rows if r[-1] != "yes"]
    freqs, zetas = [f for f, _ in poles], [z for _, z in poles]
    assert f"growing at {min(freqs):.0f}-{max(freqs):.0f} Hz" in text
    assert f"(damping {max(zetas):.2f} to {min(zetas):.2f})" in text
