"""docs/identify.md's numbers, recomputed: the page's commands run here in order (the
experiment, the record of the hidden truth, the fit, the lower rung's fit) and the
tables the page quotes are rebuilt from their ``fit.json``.

Oracle: the page itself; a change that moves a number fails here until the page is
updated (``python tests/experiments/test_identify_doc.py`` prints the tables).
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "identify.md"
TRUTH = {"plant.air_fraction": 0.015, "plant.rated_flow": 2.116e-5,
         "plant.internal_leakage": 3e-13, "plant.coulomb_friction": 12.38}
FIT = "plant.air_fraction,plant.rated_flow,plant.internal_leakage,plant.coulomb_friction"
LOWER = ["--set", "plant.spool_bandwidth=0", "--set", "plant.spool_slew_rate=0",
         "--set", "plant.coulomb_friction=0", "--set", "plant.stribeck_friction=0"]
#: The record's length [s] and the precisions the seconds table asks for [-].
SECONDS, TARGETS = 2.0, (1e-2, 1e-4)


def _cli(*args):
    from hydroknee.cli import main

    res = CliRunner().invoke(main, list(args), catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return res


def _rig_record(*args):
    spec = importlib.util.spec_from_file_location("rig_record", ROOT / "examples" / "rig_record.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(list(args)) == 0


def pipeline(directory: Path) -> dict:
    """The page's commands, in its order, in ``directory``; the two fits' fit.json."""
    here = os.getcwd()
    os.chdir(directory)
    try:
        rig = str(ROOT / "scenarios" / "identify" / "rig.toml")
        _cli("experiment", "--preset", "physical", "--kind", "multisine", "--amplitude", "1",
             "--band", "1:40", "--duration", "2", "--out", "exp")
        _cli("simulate", "--scenario", rig, "--set", "input.file=exp/input.csv", "--out",
             "truth.csv")
        _rig_record("truth.csv", "rig.csv", "--seed", "1")
        _cli("experiment", "--preset", "physical", "--kind", "chirp", "--amplitude", "1",
             "--band", "1:30", "--duration", "2", "--out", "exp-val")
        _cli("simulate", "--scenario", rig, "--set", "input.file=exp-val/input.csv", "--out",
             "truth-val.csv")
        _rig_record("truth-val.csv", "val.csv", "--seed", "2")
        _cli("identify", "--data", "rig.csv", "--preset", "physical", "--fit", FIT,
             "--validate", "val.csv", "--out", "fit")
        _cli("identify", "--data", "rig.csv", "--preset", "physical", *LOWER, "--fit",
             FIT.rpartition(",")[0], "--validate", "val.csv", "--out", "fit-lower")
        return {name: json.loads(Path(name, "fit.json").read_text())
                for name in ("fit", "fit-lower")}
    finally:
        os.chdir(here)


def pairs(fit: dict) -> list[str]:
    """The page's words for each pair the fit names as not separately identifiable."""
    return [f"`{a}` and `{b}` (correlation {p['correlation']:+.3f})"
            for p in fit["strongly_correlated"] for a, b in [p["keys"]]]


def tables(fits: dict) -> list[str]:
    """The page's tables: the fit with its intervals and the truth, the seconds each
    parameter needs, and the two models side by side."""
    f = fits["fit"]
    rows = ["| parameter | fitted | 95 % interval | truth | in the interval |",
            "|---|---|---|---|---|"]
    need = ["| parameter | 95 % half-width, 2 s | seconds for +-1 % | seconds for +-0.01 % |",
            "|---|---|---|---|"]
    for p in f["parameters"]:
        lo, hi = p["interval_95"]
        t = TRUTH[p["key"]]
        rows.append(f"| `{p['key']}` | {p['value']:.6g} | {lo:.6g} to {hi:.6g} | {t:g} | "
                    f"{'yes' if lo <= t <= hi else 'no'} |")
        half = 0.5 * (hi - lo) / p["value"]
        need.append(f"| `{p['key']}` | {100 * half:.3g} % | " + " | ".join(
            f"{SECONDS * (half / target) ** 2:.3g}" for target in TARGETS) + " |")
    side = ["| model | residual scale | fit on the record (x1, Pb, Ps) [%] | "
            "fit on val.csv (x1, Pb, Ps) [%] |", "|---|---|---|---|"]
    for name, label in (("fit", "the physical plant (right structure)"),
                        ("fit-lower", "without spool dynamics and friction")):
        g = fits[name]
        own = ", ".join(f"{c['fit_percent']:.2f}" for c in g["channels"].values())
        val = ", ".join(f"{v:.2f}" for v in g["validation"]["fit_percent"].values())
        side.append(f"| {label} | {g['residual_scale']:.3g} | {own} | {val} |")
    return ["\n".join(rows), "\n".join(need), "\n".join(side)]


def test_the_hidden_rig_is_the_truth_the_page_reveals():
    from hydroknee.scenario import load

    rig = load(str(ROOT / "scenarios" / "identify" / "rig.toml"))
    assert {k: getattr(rig.plant, k.split(".")[1]) for k in TRUTH} == TRUTH


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The page's commands run once: their directory and the two fits."""
    where = tmp_path_factory.mktemp("identify")
    return where, pipeline(where)


def test_the_pages_numbers_are_those_its_commands_give(runs):
    text = PAGE.read_text()
    for table in tables(runs[1]):
        assert table in text, table
    words = " ".join(text.split())
    assert runs[1]["fit"]["strongly_correlated"]
    for pair in pairs(runs[1]["fit"]):
        assert pair in words, pair


def test_without_the_encoders_steps_every_interval_holds_the_truth(runs):
    """Section 5: the page's record misses the air fraction's truth; the same truth
    recorded with the same pressure noise but a 1 nm encoder, fitted with that
    resolution, holds it in every interval. The truth is the rig's (an oracle the fit
    does not see); the page's own fit misses it, so the check is not vacuous."""
    where, fits = runs
    missed = [p["key"] for p in fits["fit"]["parameters"]
              if not p["interval_95"][0] <= TRUTH[p["key"]] <= p["interval_95"][1]]
    assert missed == ["plant.air_fraction"]
    here = os.getcwd()
    os.chdir(where)
    try:
        _rig_record("truth.csv", "rig-fine.csv", "--seed", "1",
                    "--position-resolution", "1e-9")
        _cli("identify", "--data", "rig-fine.csv", "--preset", "physical", "--set",
             "sensor.position_resolution=1e-9", "--fit", FIT, "--out", "fit-fine")
        fine = json.loads(Path("fit-fine", "fit.json").read_text())
    finally:
        os.chdir(here)
    for p in fine["parameters"]:
        lo, hi = p["interval_95"]
        assert lo <= TRUTH[p["key"]] <= hi, p


if __name__ == "__main__":  # the tables; with a directory, its runs (the page's figures) kept
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        where = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        fits = pipeline(where)
        for table in tables(fits):
            print(table + "\n")
        print("not separately identifiable: " + "; ".join(pairs(fits["fit"])))
    sys.exit(0)
