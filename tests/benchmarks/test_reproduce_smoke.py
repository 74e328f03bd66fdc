"""The reproduce benchmark runs end to end in its smoke mode and reports every phase. It
asserts no timing."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "reproduce.py"


def test_reproduce_benchmark_smoke_mode_reports_every_phase():
    out = subprocess.run([sys.executable, str(SCRIPT), "--smoke"], capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    for phase in ("imports", "simulations", "figures", "savefig", "csv", "total"):
        assert f"| {phase} |" in out.stdout, phase
    assert "Target: a warm `hydroknee reproduce` in <= 8 s" in out.stdout
