"""The fluid's benchmark runs end to end in its smoke mode (every case, one round). It
asserts no timing."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "fluid.py"


def test_fluid_benchmark_smoke_mode_runs_every_case():
    out = subprocess.run([sys.executable, str(SCRIPT), "--smoke"], capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    for case in ("physical-2026a", "floor 1 kPa", "1 % air", "1 % air, n = 1"):
        assert f"| {case} |" in out.stdout, case
    assert "target <= 1.3x" in out.stdout
