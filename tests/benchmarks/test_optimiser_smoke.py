"""benchmarks/optimiser.py runs both optimisers on the fair tuning's objective and prints
its table (a tiny budget, one seed)."""

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "optimiser.py"


def test_optimiser_benchmark_runs_both_optimisers():
    pytest.importorskip("optuna")
    out = subprocess.run([sys.executable, str(SCRIPT), "--budget", "24", "--seeds", "0"],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    rows = [line for line in out.stdout.splitlines() if line.startswith("| retuned")
            or line.startswith("| physical-2026a")]
    assert len(rows) == 6  # three cases x two optimisers
    assert sum("differential evolution" in r for r in rows) == 3
    assert sum("Optuna TPE" in r for r in rows) == 3
