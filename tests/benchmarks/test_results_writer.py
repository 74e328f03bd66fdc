"""benchmarks/_results.py, the one writer of RESULTS.md: a section is replaced where it
stands, the others are kept as they were, and a new one goes at the end."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    "_results", Path(__file__).resolve().parents[2] / "benchmarks" / "_results.py")
results = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(results)


def test_a_section_is_replaced_in_place_and_a_new_one_appended(tmp_path):
    path = tmp_path / "RESULTS.md"
    path.write_text("# Benchmark results\n\n## A\n\nold a\n\n## B\n\nold b\n")
    results.write_section("## A", "## A\n\nnew a\n", path)
    assert path.read_text() == "# Benchmark results\n\n## A\n\nnew a\n\n## B\n\nold b\n"
    results.write_section("## B", "## B\n\nnew b", path)
    results.write_section("## C", "## C\n\nc\n", path)
    assert path.read_text() == ("# Benchmark results\n\n## A\n\nnew a\n\n## B\n\nnew b\n"
                                "\n## C\n\nc\n")
    with pytest.raises(ValueError, match="heading"):
        results.write_section("## D", "no heading", path)
