"""The identification benchmark runs end to end in its smoke mode (a 0.5 s record, two
parameters). It asserts no timing."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "identify.py"


def test_identify_benchmark_smoke_mode_runs():
    out = subprocess.run([sys.executable, str(SCRIPT), "--smoke"], capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    assert "| `plant.bulk_modulus` |" in out.stdout and "| `plant.rated_flow` |" in out.stdout
    assert "target < 60 s" in out.stdout
