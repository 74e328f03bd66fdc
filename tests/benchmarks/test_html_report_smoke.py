"""The HTML report's benchmark runs end to end in its quick mode (every command, one
round, with and without --html). It asserts no timing."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "html_report.py"


def test_html_report_benchmark_quick_mode_times_every_command():
    out = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--rounds", "1"],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    for name in ("simulate", "reproduce", "ladder", "compare", "bode", "sweep report"):
        assert f"| {name} |" in out.stdout, name
    assert "Target <= 1.20" in out.stdout
