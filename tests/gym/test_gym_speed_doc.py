"""The environment's speed that docs/gym.md and the README quote is the one
benchmarks/gym_env.py last wrote into benchmarks/RESULTS.md ("Gymnasium environment"),
on the environment's default preset: a re-run that moves a figure must move the pages."""

from __future__ import annotations

import re
from pathlib import Path

from benchmarks._results import read_section, table_row

REPO = Path(__file__).resolve().parents[2]


def _section() -> str:
    return read_section("Gymnasium environment")


_row = table_row


def _flat(path: Path) -> str:
    return re.sub(r"\s+", " ", path.read_text())


def test_the_recorded_run_is_on_the_environments_default_preset():
    from hydroknee.gym.episode import DEFAULT_PRESET

    section = _section()
    assert f"on the `{DEFAULT_PRESET}` preset (load `leg`, 1 % air, 1 sample of delay" in section
    load = re.search(r"load average ([\d.]+) at the start", section).group(1)
    assert f"while other jobs shared it (load average {load})" in _flat(REPO / "docs" / "gym.md")


def test_the_pages_speed_is_the_recorded_one():
    section = _section()
    wrapped, wrapped_us = _row(section, "`gymnasium.make(...)` (with its wrappers)")[1:3]
    plant_row = next(line for line in section.splitlines()
                     if line.startswith("| the compiled plant alone"))
    n = re.search(r"`plant_steps`, (\d+) steps", plant_row).group(1)
    plant_us = plant_row.strip("|").split("|")[2].strip()
    own = re.search(r"is ([\d.]+) us of the", section).group(1)
    steps = wrapped.replace(",", " ")
    page = _flat(REPO / "docs" / "gym.md")
    assert f"**{steps} environment steps/s** ({wrapped_us} µs per step" in page
    assert f"(`plant_steps` over the same {n} steps): {plant_us} µs of those {wrapped_us}" in page
    assert f"is {own} µs per step" in page
    assert f"{n} plant steps per sample" in page
    readme = _flat(REPO / "README.md")
    assert f"at 1 kHz steps {steps} times per second" in readme
    assert (f"| one Gymnasium environment at 1 kHz control >= 20 000 steps/s | {steps} "
            f"steps/s | {'yes' if int(wrapped.replace(',', '')) >= 20_000 else 'no'} |"
            in readme)
