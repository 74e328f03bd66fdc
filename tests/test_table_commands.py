"""A table reference through every path: compiled and uncompiled kernels, the solve_ivp
cross-check, and the commands (simulate, batch, reproduce, ladder, sweep)."""

import hashlib
import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from click.testing import CliRunner

from hydroknee import simulate
from hydroknee.cli import main
from hydroknee.scenario import apply_overrides
from hydroknee.sim.scipy_path import solve_ivp_closed_loop

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GAIT_DIR = os.path.join(ROOT, "scenarios", "gait")
GAIT_CSV = os.path.join(GAIT_DIR, "synthetic_gait.csv")
RETUNED = os.path.join(GAIT_DIR, "gait-retuned.toml")
TABLE = {"reference.kind": "table", "reference.file": GAIT_CSV,
         "reference.angle_column": "knee_flexion", "reference.offset": 60.0,
         "reference.smoothing": 0.003, "initial.rod_position": -0.06786}


def _run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


_SCRIPT = textwrap.dedent("""
    import sys, numpy as np
    from hydroknee.scenario import load
    from hydroknee.sim.closed_loop import exogenous, rod_reference_table
    from hydroknee.sim.packing import pack
    p = pack(load({path!r}))
    t = np.linspace(0.0, 3.3, 3001)
    out = np.array([[*rod_reference_table(x, p), *exogenous(x, p)] for x in t])
    np.save(sys.argv[1], out)
""")


def test_table_kernel_compiled_equals_uncompiled(tmp_path):
    """The spline's Horner evaluation and the chain rule, by numba and by the
    interpreter (NUMBA_DISABLE_JIT=1) in fresh processes: bit for bit equal."""
    script = tmp_path / "ref.py"
    script.write_text(_SCRIPT.format(path=RETUNED))
    results = []
    for jit_off in (False, True):
        env = dict(os.environ)
        env.pop("NUMBA_DISABLE_JIT", None)
        if jit_off:
            env["NUMBA_DISABLE_JIT"] = "1"
        out = tmp_path / f"{int(jit_off)}.npy"
        subprocess.run([sys.executable, str(script), str(out)], env=env, check=True,
                       timeout=300)
        results.append(np.load(out))
    assert np.array_equal(results[0], results[1])
    assert np.ptp(results[0][:, 0]) > 0.05  # the rod reference moves by centimetres


def test_fixed_step_rk4_agrees_with_solve_ivp_on_a_table(nominal):
    """The compiled RK4 against DOP853 on the same right-hand side, on the gait table.
    The sine's bounds (tests/sim/test_scipy_path.py) are 100 times the measured
    difference there; the spline's third derivative jumps at its knots, where an adaptive
    solver's error grows, so the position bounds here are 10 times looser. The first
    step is given: scipy's own first guess from the rates at x1(0) = -68 mm is so large
    that its trial stage lands beyond the end stop of chamber b."""
    cfg = apply_overrides(nominal(duration=0.3), TABLE)
    kernel = simulate(cfg, "sf")
    ivp = solve_ivp_closed_loop(cfg, method="DOP853", rtol=1e-10, first_step=1e-7)
    assert ivp.event is None and not kernel.stopped_early
    for name, tol in {"x1": 1e-11, "z1": 1e-11, "x2": 3e-8, "x1d": 1e-15}.items():
        err = np.abs(ivp.series[name] - kernel.series[name]).max()
        assert err < tol, (name, err)
    assert np.ptp(kernel.series["x1"]) > 0.01  # stance: the rod travels about 13 mm


def test_simulate_records_the_table_and_repeats_bit_for_bit(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        res = _run(["simulate", "--scenario", RETUNED, "--controller", "sf", "--duration",
                    "0.05", "--out", str(out)])
        assert res.exit_code == 0, res.output
        outs.append(out)
    a = (outs[0] / "timeseries.csv").read_bytes()
    assert a == (outs[1] / "timeseries.csv").read_bytes()
    prov = json.loads((outs[0] / "provenance.json").read_text())
    with open(GAIT_CSV, "rb") as f:
        assert prov["reference_table"]["sha256"] == hashlib.sha256(f.read()).hexdigest()
    # the written scenario runs again from its own directory
    again = _run(["simulate", "--scenario", str(outs[0] / "scenario.toml"), "--out",
                  str(tmp_path / "again")])
    assert again.exit_code == 0, again.output
    assert (tmp_path / "again" / "timeseries.csv").read_bytes() == a
    series = np.genfromtxt(outs[0] / "timeseries.csv", delimiter=",", names=True)
    assert np.degrees(series["qd"][0]) == pytest.approx(5.2 + 60.0, abs=0.01)


def test_batch_takes_a_table_scenario(tmp_path):
    res = _run(["batch", "--scenario", RETUNED, "--controller", "sf", "--seeds", "0,1",
                "--set", "simulation.duration=0.02", "--out", str(tmp_path / "b.csv")])
    assert res.exit_code == 0, res.output


def test_reproduce_notes_that_the_claims_are_the_papers(tmp_path):
    out = tmp_path / "rep"
    res = _run(["reproduce", "--scenario", RETUNED, "--set", "simulation.duration=0.03",
                "--no-compare", "--quiet", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "claims C1-C4 are the paper's" in res.stdout
    report = (out / "report.md").read_text()
    assert "not the paper's sinusoid" in report and "synthetic_gait.csv" in report


def test_ladder_takes_a_table_scenario(tmp_path):
    out = tmp_path / "lad"
    res = _run(["ladder", "--quiet", "--scenario", os.path.join(GAIT_DIR,
                "gait-physical-2026a.toml"), "--duration", "0.02", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "not the paper's sinusoid" in (out / "report.md").read_text()
    both = _run(["ladder", "--quiet", "--scenario", RETUNED, "--preset", "retuned",
                 "--out", str(tmp_path / "x")])
    assert both.exit_code == 2 and "exclusive" in both.stderr


def test_sweep_runs_a_table_and_its_hash_follows_the_table_bytes(tmp_path):
    from hydroknee.sweep.spec import parse

    shutil.copy(GAIT_CSV, tmp_path / "gait.csv")
    spec = tmp_path / "spec.toml"
    spec.write_text(textwrap.dedent("""
        preset = "retuned"
        controllers = ["sf"]
        seeds = "0"
        duration = 0.02
        [reference]
        kind = "table"
        file = "gait.csv"
        angle_column = "knee_flexion"
        offset = 60.0
        [initial]
        rod_position = -0.06786
        [random]
        samples = 2
        seed = 1
        "plant.mass" = { dist = "uniform", relative = 0.2 }
    """))
    res = _run(["sweep", "run", str(spec), "--out", str(tmp_path / "s.zarr")])
    assert res.exit_code == 0, res.output
    before = parse(spec)[0].sha256()
    text = (tmp_path / "gait.csv").read_text().replace("0.01,5.28", "0.01,5.29")
    (tmp_path / "gait.csv").write_text(text)
    assert parse(spec)[0].sha256() != before  # a resumed store cannot mix two tables


def test_observer_started_at_the_rod_lets_output_feedback_start_off_zero():
    """With the rod at x1d(0) = -68 mm and the high-gain observer at w1 = 0, the
    observer's initial error (68 mm) exceeds kb = 50 mm and its peaking stops output
    feedback within a millisecond; started at the first measurement (initial.observer =
    "rod") it has no initial error and the loop runs. The paper's default, "zero",
    leaves the sine study as it was (tests/sim/test_paper_rung_unchanged.py)."""
    from hydroknee.scenario import load
    from hydroknee import layout as L
    from hydroknee.control.law import W1
    from hydroknee.sim.packing import initial_state

    rod = load(RETUNED, overrides={"simulation.duration": 0.05})
    zero = load(RETUNED, overrides={"simulation.duration": 0.05, "initial.observer": "zero"})
    X = initial_state(rod)
    assert rod.initial.rod_position == "reference" and X[L.XP] < -0.06
    assert X[W1] == X[L.XP]
    assert initial_state(zero)[W1] == 0.0
    assert simulate(rod, "of").metrics.get("event") is None
    ev = simulate(zero, "of").metrics["event"]
    assert ev["type"] == "barrier_violation" and ev["time"] < 1e-3
