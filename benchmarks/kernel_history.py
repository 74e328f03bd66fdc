"""The kernel's speed at each optimisation commit, measured side by side in one run.

``python benchmarks/kernel_history.py`` checks each commit of :data:`COMMITS` out into a
temporary git worktree and times the same closed loop (:data:`LOOP`, state feedback, 1 s at
dt = 1e-5 s) with that commit's code, in a subprocess with its own numba cache, the
commits interleaved over several rounds so that a change in the machine's load hits
them all alike. It prints ns/step (the best of each round's repeats, then the median
over rounds) and the ratio to the first commit. Run it from a clone with history.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)

ROOT = Path(__file__).resolve().parents[1]
HISTORY_HEADING = "## Kernel optimisation history"

#: (commit, what changed), oldest first.
COMMITS = [
    ("efe5f73", "first compiled kernel: reference, disturbance and 11 RBF exponentials at "
                "every RK4 stage"),
    ("4f5b801", "time-only inputs once per distinct stage time; fused RBF with two "
                "exponentials"),
    ("88fb791", "right-hand side split into controller_rhs and plant_rhs (slower)"),
    ("9a26ec2", "reference and disturbance share one phase evaluation"),
    ("f2fe76f", "no exponential when every RBF activation underflows"),
    ("c6a2678", "controller and plant in one right-hand side again"),
    ("161e252", "sampled-data default (the law once per step), the fidelity ladder's "
                "plant codes"),
    ("7895996", "kernels that index arrays compiled without numba's reference counting"),
]

#: The loop timed at every commit: the paper preset with the SPEC's measured working
#: gains (it runs the whole second; the paper loop itself stops at 0.55 s). Spelled out
#: so that later changes of the presets do not change what is timed.
LOOP = {"plant.valve_gain": 3e-6, "controller.backstepping.direction_aware_gain": True,
        "controller.backstepping.k3": 3000.0, "controller.backstepping.kd": 50.0}

_TIMER = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {src!r})
    from hydroknee import simulate
    from hydroknee.presets import get
    try:  # the one override applier; commits before it had it in presets
        from hydroknee.scenario import apply_overrides
    except ImportError:
        from hydroknee.presets import apply_overrides
    cfg = apply_overrides(get("paper"), {{"simulation.duration": 1.0, **{overrides!r}}})
    result = simulate(cfg, "sf")  # compile (or load) outside the timing
    best = float("inf")
    for _ in range({repeats}):
        t0 = time.perf_counter()
        simulate(cfg, "sf")
        best = min(best, time.perf_counter() - t0)
    print(best / result.metrics["steps"] * 1e9)
""")


def _worktree(commit: str, base: Path) -> Path:
    path = base / commit
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), commit],
                   check=True, capture_output=True)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--write", action="store_true",
                    help="replace the history section of benchmarks/RESULTS.md")
    args = ap.parse_args(argv)
    base = Path(tempfile.mkdtemp(prefix="hk-history-"))
    trees = {}
    try:
        for commit, _ in COMMITS:
            trees[commit] = _worktree(commit, base)
        times = {commit: [] for commit, _ in COMMITS}
        for _ in range(args.rounds):
            for commit, _ in COMMITS:
                code = _TIMER.format(src=str(trees[commit] / "src"), overrides=LOOP,
                                     repeats=args.repeats)
                env = dict(os.environ, NUMBA_CACHE_DIR=str(base / f"cache-{commit}"))
                out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                     capture_output=True, text=True, cwd=base)
                times[commit].append(float(out.stdout.strip().splitlines()[-1]))
    finally:
        for path in trees.values():
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(path)],
                           capture_output=True)
    first = statistics.median(times[COMMITS[0][0]])
    lines = [f"| commit | change | ns/step (median of {args.rounds} rounds) | vs first |",
             "|---|---|---|---|"]
    for commit, what in COMMITS:
        med = statistics.median(times[commit])
        lines.append(f"| `{commit}` | {what} | {med:.0f} | {first / med:.2f}x faster |")
    table = "\n".join(lines)
    print(table)
    if args.write:
        section = (f"{HISTORY_HEADING}\n\nWritten by `python benchmarks/kernel_history.py "
                 f"--write`: the loop `{LOOP}` (state feedback, 1 s at dt = 1e-5 s) at each "
                   f"commit, in one run, commits interleaved.\n\n{table}\n")
        write_section(HISTORY_HEADING, section)


if __name__ == "__main__":
    main()
