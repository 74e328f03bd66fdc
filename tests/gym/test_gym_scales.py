"""The observation's scales are derived from runs on the default plant (docs/gym.md,
"How the scales were chosen"): the seven fair-tuned controllers of the ``physical``
preset, each as a policy for the preset's 10 s (seed 0). The test re-runs them and
re-derives every scale by the documented rule, checks that no channel of any run reaches
the bound (so no run is clipped), and that the page's table is these runs' table."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not "
                                "installed")

import hydroknee.gym  # noqa: E402,F401
from hydroknee import presets  # noqa: E402
from hydroknee.gym import ENV_ID, policies  # noqa: E402
from hydroknee.gym import spaces as SP  # noqa: E402
from hydroknee.gym.episode import DEFAULT_PRESET  # noqa: E402
from hydroknee.plant.servo_valve import relief_pressure  # noqa: E402

PAGE = Path(__file__).resolve().parents[2] / "docs" / "gym.md"
#: Channels that share a scale (one physical quantity), as the rule groups them.
GROUPS = (("x1", "x1d"), ("x2", "dx1d"), ("Pb", "Ps"), ("ddx1d",), ("e1",))
#: How the page prints each channel's values: (factor, unit, decimals).
SHOWN = {"x1": (1e3, "mm", 2), "x1d": (1e3, "mm", 2), "x2": (1.0, "m/s", 3),
         "dx1d": (1.0, "m/s", 3), "Pb": (1e-6, "MPa", 3), "Ps": (1e-6, "MPa", 3),
         "ddx1d": (1.0, "m/s²", 3), "e1": (1e3, "mm", 2)}


def _run(preset: str, name: str, seed: int = 0) -> np.ndarray:
    """Every observation of one whole episode of the law ``name`` as the policy, in
    scaled units (one row per sample, t = 0 first)."""
    env = gymnasium.make(ENV_ID, preset=preset)
    obs, _ = env.reset(seed=seed)
    policy = policies.LawPolicy(env.unwrapped.config, name)
    rows = [obs]
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        rows.append(obs)
        if terminated or truncated:
            break
    assert truncated and not terminated, (preset, info["event"])
    assert len(rows) == env.unwrapped.horizon + 1 == 10_001
    return np.array(rows)


@pytest.fixture(scope="module")
def runs() -> dict[str, np.ndarray]:
    """The fair-tuned controllers' runs on the default plant, scaled observations."""
    assert DEFAULT_PRESET == "physical"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the default plant validates without a warning
        return {name: _run(f"physical-{name}", name) for name in presets.FAIR_GAINS["physical"]}


def _extremes(runs) -> dict[str, tuple[float, float]]:
    """Each channel's smallest and largest value over the runs, in SI units."""
    rows = np.vstack(list(runs.values())) * SP.SCALE_ARRAY
    return {c: (float(rows[:, i].min()), float(rows[:, i].max()))
            for i, c in enumerate(SP.CHANNELS)}


def _rule(largest: float) -> float:
    """The documented rule: the power of two nearest (in ratio) to a group's largest
    magnitude."""
    return 2.0 ** round(math.log2(largest))


def table(runs) -> str:
    """The page's table of the runs."""
    ext = _extremes(runs)
    lines = ["| channels | smallest | largest | largest magnitude | log2 | scale | "
             "largest in units |", "|---|---|---|---|---|---|---|"]
    for group in GROUPS:
        factor, unit, dec = SHOWN[group[0]]
        lo = min(ext[c][0] for c in group)
        hi = max(ext[c][1] for c in group)
        big = max(abs(lo), abs(hi))
        scale = _rule(big)
        lines.append(f"| {', '.join(f'`{c}`' for c in group)} | {lo * factor:+.{dec}f} {unit} "
                     f"| {hi * factor:+.{dec}f} {unit} | {big * factor:.{dec}f} {unit} | "
                     f"{math.log2(big):.2f} | 2^{int(math.log2(scale))} | "
                     f"{big / scale:.2f} |")
    return "\n".join(lines)


def test_every_scale_is_the_rules_power_of_two_of_the_default_plants_runs(runs):
    ext = _extremes(runs)
    for group in GROUPS:
        big = max(max(abs(ext[c][0]), abs(ext[c][1])) for c in group)
        for c in group:
            assert SP.SCALES[c] == _rule(big), c


def test_no_run_of_a_fair_tuned_controller_reaches_the_bound(runs):
    for name, obs in runs.items():
        assert np.all(np.isfinite(obs)), name
        assert np.max(np.abs(obs)) < SP.OBS_BOUND / 4, name  # below 2 units: 6 from the bound
    # and so, scaled back, every channel is the measurement itself (nothing was clipped)
    assert np.all(np.abs(np.vstack(list(runs.values()))) < SP.OBS_BOUND)


def test_the_pages_table_is_the_runs_table(runs):
    page = PAGE.read_text()
    assert table(runs) in page, table(runs)


def test_the_bounds_the_page_states():
    """The bound +-8 in SI units, the barrier in units of e1, and the old plant's relief
    pressure in units of the pressure scale, by hand."""
    page = re.sub(r"\s+", " ", PAGE.read_text())
    assert SP.OBS_BOUND == 8.0
    reach = {"x1": "0.5 m", "x2": "4 m/s", "Pb": "67 MPa", "ddx1d": "16 m/s²", "e1": "62.5 mm"}
    assert 8 * SP.SCALES["x1"] == 0.5 and 8 * SP.SCALES["x2"] == 4.0
    assert round(8 * SP.SCALES["Pb"] / 1e6) == 67 and 8 * SP.SCALES["ddx1d"] == 16.0
    assert 8 * SP.SCALES["e1"] == 0.0625
    for c, text in reach.items():
        unit = SP.UNITS[c].replace("^2", "²")
        assert f"| {unit} | 2^{int(math.log2(SP.SCALES[c]))} | {text} |" in page, c
    kb = presets.get("physical").controller.kb
    assert f"`kb = {kb * 1e3:.0f} mm` is {kb / SP.SCALES['e1']:.1f} units of `e1`" in page
    old = relief_pressure(presets.get("physical-2026a").plant)
    new = relief_pressure(presets.get("physical").plant)
    assert f"relief valve's {new / 1e6:.1f} MPa" in page
    assert f"its relief valve's {old / 1e6:.1f} MPa reads {old / SP.SCALES['Pb']:.2f}" in page


if __name__ == "__main__":  # print the page's table from fresh runs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        print(table({name: _run(f"physical-{name}", name)
                     for name in presets.FAIR_GAINS["physical"]}))
