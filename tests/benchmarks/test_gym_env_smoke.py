"""benchmarks/gym_env.py runs in its smoke mode and prints its table."""

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "gym_env.py"


def test_gym_benchmark_smoke_mode_prints_the_table():
    pytest.importorskip("gymnasium", reason="the [gym] extra (gymnasium) is not installed")
    out = subprocess.run([sys.executable, str(SCRIPT), "--smoke"], capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    for text in ("steps/s", "gymnasium.make", "the compiled plant alone", "Target >= 20,000"):
        assert text in out.stdout, text
