"""benchmarks/sampled.py runs every measurement in its smoke mode and prints each table."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "sampled.py"


def test_sampled_benchmark_smoke_mode_prints_every_measurement():
    out = subprocess.run([sys.executable, str(SCRIPT), "--smoke"], capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    for text in ("steps/s", "Profile: each piece of a step", "RK4 stage arithmetic",
                 "automatic plant step", "at that fixed step", "marginal",
                 "Work-precision", "solve_ivp DOP853", "Controller.step` latency"):
        assert text in out.stdout, text
