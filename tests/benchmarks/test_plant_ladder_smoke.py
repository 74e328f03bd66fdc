"""The ladder's benchmark runs end to end in its smoke mode (every rung, one round). It
asserts no timing."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "plant_ladder.py"


def test_plant_ladder_benchmark_smoke_mode_runs_every_rung():
    out = subprocess.run([sys.executable, str(SCRIPT), "--smoke"], capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    for rung in ("1. paper", "3. orifice", "6. friction", "7. sampled"):
        assert f"| {rung} |" in out.stdout, rung
    assert "target <= 1.5x" in out.stdout
    assert "| top rung with 1 % air" in out.stdout
    assert "1 % air on the top rung / the top rung, target <= 1.3x" in out.stdout
