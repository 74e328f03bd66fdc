"""An interrupted run (SIGINT, SIGTERM, SIGKILL; during the simulation or while writing)
never leaves a result under its final name, and never damages an existing result."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

CLI = [sys.executable, "-c", "from hydroknee.cli import main; main()"]

#: A run far longer than the time before the signal (3e7 steps: several seconds).
LONG_SIMULATE = ["simulate", "--preset", "retuned", "--duration", "300", "--set", "disturbance.random_period=0.01",
                 "--set", "simulation.log_every=10000"]


def _default_sigint():
    """In the child before exec: SIGINT back to its default. A shell starts background
    jobs with SIGINT ignored, the child inherits that, and Python then installs no
    KeyboardInterrupt handler; a user's terminal run has it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class _Run:
    """A CLI subprocess whose stderr is collected in the background."""

    def __init__(self, args, cwd):
        self.cwd = Path(cwd)
        self.proc = subprocess.Popen(CLI + args, cwd=cwd, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, preexec_fn=_default_sigint)
        self.err = bytearray()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        while chunk := os.read(self.proc.stderr.fileno(), 4096):
            self.err += chunk

    def wait_until(self, ready, timeout=120.0):
        """Wait until ``ready()``; the process must still be running then."""
        t0 = time.monotonic()
        while not ready():
            assert self.proc.poll() is None, "the run ended early: " + self.err.decode()
            assert time.monotonic() - t0 < timeout, "the run never got going"
            time.sleep(0.05)
        assert self.proc.poll() is None, "the run ended before it could be interrupted"

    def in_simulation(self):
        """The progress bar is shown: the simulation loop is running."""
        return b"step/s" in self.err

    def staging(self, final):
        return lambda: any(p.name.startswith(f".{final}.") for p in self.cwd.iterdir())

    def interrupt(self, signum):
        self.proc.send_signal(signum)
        try:
            rc = self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:  # pragma: no cover - a hung process fails
            self.proc.kill()
            raise
        self.reader.join(timeout=10)
        return rc, self.err.decode(errors="replace")


def _leftovers(directory: Path, final: str):
    """Entries other than ``final``; each must be a staging name, never the final one."""
    names = sorted(p.name for p in directory.iterdir())
    for name in names:
        assert name != final, f"{final} exists after an interrupted run"
        assert name.startswith(f".{final}.") and name.endswith(".partial"), name
    return names


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_simulation_removes_everything(tmp_path, signum, code):
    run = _Run(LONG_SIMULATE + ["--out", "run"], tmp_path)
    run.wait_until(run.in_simulation)
    rc, err = run.interrupt(signum)
    assert rc == code, err
    assert "interrupted" in err and "Traceback" not in err
    assert _leftovers(tmp_path, "run") == []


def test_sigkill_during_simulation_leaves_no_final_name(tmp_path):
    run = _Run(LONG_SIMULATE + ["--out", "run"], tmp_path)
    run.wait_until(run.in_simulation)
    rc, _ = run.interrupt(signal.SIGKILL)
    assert rc == -signal.SIGKILL
    _leftovers(tmp_path, "run")


def test_interrupted_forced_rerun_keeps_the_old_result(tmp_path):
    first = subprocess.run(CLI + ["simulate", "--duration", "0.05", "--quiet", "--out", "run"],
                           cwd=tmp_path, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    before = {p.name: p.read_bytes() for p in (tmp_path / "run").iterdir()}
    for signum in (signal.SIGINT, signal.SIGKILL):
        run = _Run(LONG_SIMULATE + ["--out", "run", "--force"], tmp_path)
        run.wait_until(run.in_simulation)
        run.interrupt(signum)
        after = {p.name: p.read_bytes() for p in (tmp_path / "run").iterdir()}
        assert after == before


def test_sigkill_while_writing_leaves_only_a_staging_name(tmp_path):
    """Killed half-way through writing the CSV: the truncated file exists only inside
    the staging directory, never under the result's name."""
    code = textwrap.dedent("""
        import os, signal
        import hydroknee.sim.results as results
        from hydroknee import runner, scenario

        def dying(path, series):
            with open(path, "w") as fh:
                fh.write("t,q,qd\\n0.0,1.5")  # a truncated CSV
                fh.flush()
            os.kill(os.getpid(), signal.SIGKILL)

        results.write_csv = dying
        runner.simulate(scenario.load(overrides={"simulation.duration": 0.01}), out="run")
    """)
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                          text=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    names = _leftovers(tmp_path, "run")
    assert len(names) == 1
    assert (tmp_path / names[0] / "timeseries.csv").read_text().endswith("1.5")


def _held_cli(module: str, function: str, word: str) -> list[str]:
    """The CLI with ``module.function`` replaced by a long, interruptible sleep that first
    writes ``word`` on stderr: a signal that arrives while the command is there."""
    return [sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        import {module} as held
        from hydroknee.cli import main

        def hold(*args, **kwargs):
            sys.stderr.write("{word}\\n")
            sys.stderr.flush()
            time.sleep(600)

        held.{function} = hold
        main()
    """)]


#: The study's simulations held: a signal that arrives while the study is simulated.
SLOW_STUDY = _held_cli("hydroknee.paper.study", "simulate_many", "simulating")
#: The study's first figure held, inside the staging directory: a signal that arrives
#: while the study is written, however fast the machine writes the rest.
SLOW_WRITE = _held_cli("hydroknee.result", "save_figure", "writing")


@pytest.mark.parametrize("phase", ["simulating", "writing"])
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGKILL, -9)])
def test_signal_during_reproduce_leaves_no_final_name(tmp_path, signum, code, phase,
                                                      monkeypatch):
    """The study is simulated first, with nothing on disk, then written into a staging
    directory (hydroknee.result.write_result); a signal in either phase leaves no
    directory under the final name."""
    args = ["reproduce", "--no-compare", "--quiet", "--out", "study",
            "--set", "simulation.duration=30", "--set", "disturbance.random_period=0.01",
            "--set", "simulation.log_every=1000"]
    if phase == "simulating":
        monkeypatch.setattr(sys.modules[__name__], "CLI", SLOW_STUDY)
        run = _Run(args, tmp_path)
        run.wait_until(lambda: b"simulating" in run.err)
        assert list(tmp_path.iterdir()) == []  # nothing is written while it simulates
    else:
        monkeypatch.setattr(sys.modules[__name__], "CLI", SLOW_WRITE)
        run = _Run(args, tmp_path)
        run.wait_until(lambda: b"writing" in run.err)
        assert run.staging("study")()  # the study is being written, in its staging dir
    rc, err = run.interrupt(signum)
    assert rc == code, err
    left = _leftovers(tmp_path, "study")
    if signum == signal.SIGINT:
        assert left == [] and "interrupted" in err
