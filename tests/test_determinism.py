"""Same scenario and seed: identical bytes in the CSVs across processes (same machine)."""

from __future__ import annotations

import os
import subprocess
import sys

CLI = [sys.executable, "-c", "from hydroknee.cli import main; main()"]


def _run(args, cwd, hashseed):
    env = dict(os.environ, PYTHONHASHSEED=str(hashseed))
    proc = subprocess.run(CLI + args, cwd=cwd, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc


def test_simulate_is_byte_identical_across_processes(tmp_path):
    args = ["simulate", "--preset", "retuned", "--controller", "of", "--duration", "0.3",
            "--seed", "5", "--quiet", "--out"]
    a = _run(args + ["a"], tmp_path, 1)
    b = _run(args + ["b"], tmp_path, 2)
    for name in ("timeseries.csv", "metrics.json", "scenario.toml", "provenance.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert a.stdout == b.stdout
    c = _run(args[:-4] + ["--seed", "6", "--quiet", "--out", "c"], tmp_path, 1)
    assert (tmp_path / "c" / "timeseries.csv").read_bytes() != \
        (tmp_path / "a" / "timeseries.csv").read_bytes()
    assert c.returncode == 0


def test_reproduce_csvs_are_byte_identical_across_processes(tmp_path):
    args = ["reproduce", "--no-compare", "--quiet", "--set", "simulation.duration=0.1",
            "--out"]
    _run(args + ["a"], tmp_path, 3)
    _run(args + ["b"], tmp_path, 4)
    runs = sorted(p.name for p in (tmp_path / "a" / "runs").iterdir())
    assert len(runs) == 6
    for name in runs:
        assert (tmp_path / "a" / "runs" / name).read_bytes() == \
            (tmp_path / "b" / "runs" / name).read_bytes(), name
    for name in ("metrics.json", "scenario.toml", "provenance.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
