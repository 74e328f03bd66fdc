"""Benchmark figures the pages quote are the ones benchmarks/RESULTS.md records (the
benchmarks write that file; a re-run that moves a figure must move the page too)."""

from __future__ import annotations

import re
from pathlib import Path

from benchmarks._results import read_section, table_row

REPO = Path(__file__).resolve().parents[2]
_section, _row = read_section, table_row


def test_a_python_laws_cost_per_sample_is_the_recorded_one():
    added = float(_row(_section("Python controller: the cost per sample"),
                       "Python `step` returning 0 V")[2])
    text = f"{added:.1f} µs"
    assert f"trivial law adds {text} per sample" in (REPO / "README.md").read_text()
    assert f"benchmarks/RESULTS.md: {text}" in (REPO / "docs" / "your-controller.md").read_text()


def test_a_compiled_laws_cost_per_sample_is_the_recorded_one():
    section = _section("Python controller: the cost per sample")
    added = _row(section, "numba-compiled `step_array` returning 0 V")[2]
    python = float(_row(section, "Python `step` returning 0 V")[2])
    readme = re.sub(r"\s+", " ", (REPO / "README.md").read_text())
    page = re.sub(r"\s+", " ", (REPO / "docs" / "your-controller.md").read_text())
    assert f"adding {added} µs per sample" in readme
    assert f"| a numba-compiled law (`step_array`) adds < 1 us per sample at 1 kHz | " \
        f"{added} us | yes |" in readme
    assert (f"a compiled law returning 0 V adds {added} µs per sample at 1 kHz on the "
            f"`physical-2026a` preset, against {python:.1f} µs for the Python `step`") in page


def test_threads_and_processes_for_users_laws_are_the_recorded_ones():
    section = _section("Users' laws in a batch: threads against processes")
    threads = _row(section, "threads")[2]
    processes = _row(section, "processes")[2]
    page = re.sub(r"\s+", " ", (REPO / "docs" / "your-controller.md").read_text())
    assert f"threads ran them {threads} times as fast" in page
    assert f"worker processes {processes} times as fast" in page


def _ratio(cell: str) -> str:
    """``"1.25x"`` -> ``"1.25"``."""
    assert cell.endswith("x"), cell
    return cell[:-1]


def test_the_fluids_costs_per_step_are_the_recorded_ones():
    section = _section("Fluid with entrained air: cost per step")
    air = _ratio(_row(section, "1 % air")[2])
    isothermal = _ratio(_row(section, "1 % air, n = 1")[2])
    physical, added = _row(section, "physical-2026a")[1], (int(_row(section, "1 % air")[1])
                                                      - int(_row(section, "physical-2026a")[1]))
    every, khz = re.search(r"1 % air on the top rung / the top rung, target <= 1\.3x: "
                           r"law every step: ([\d.]+)x \((?:NOT )?met\); law at 1 kHz: ([\d.]+)x",
                           _section("Fidelity ladder: cost per step")).groups()
    page = re.sub(r"\s+", " ", (REPO / "docs" / "fluid.md").read_text())
    assert f"a step costs {air} times the constant modulus's" in page
    assert f"with n = 1, {isothermal} times" in page
    assert f"top rung {khz} times at 1 kHz control and {every} times with" in page
    assert f"the {added} ns that air adds to a {physical} ns step" in page


def test_the_ladders_cost_of_rung_6_is_the_recorded_one():
    row = _row(_section("Fidelity ladder: cost per step"), "6. friction")
    every, khz = _ratio(row[2]), _ratio(row[4])
    readme = re.sub(r"\s+", " ", (REPO / "README.md").read_text())
    assert f"costs {every}x the paper's rung per step ({khz}x at 1 kHz control" in readme
    page = re.sub(r"\s+", " ", (REPO / "docs" / "fidelity.md").read_text())
    assert (f"costs {every} times the paper's rung per step with the law evaluated every "
            f"step, and {khz} times at 1 kHz control") in page
