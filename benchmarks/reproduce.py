"""Where the time of ``hydroknee reproduce`` goes, before and after the figure changes.

``python benchmarks/reproduce.py`` runs ``hydroknee reproduce --out DIR --force --quiet``
(the paper preset, the three presets compared: the default command) with the code of two
trees, in fresh processes, the trees interleaved over several rounds so that a change in
the machine's load hits both alike:

- *before*: a commit checked out into a temporary git worktree (:data:`BEFORE`, the
  commit before the figures were made cheap; ``--before REV`` another, ``--before-src
  DIR`` an existing checkout's ``src``);
- *after*: this tree's ``src``.

Each tree first runs the command once untimed (numba compiles into that tree's cache, the
files are read once: the timed runs are warm). A timed run reports its phases, measured in
the process by wrapping the functions that do the work:

- ``imports``: ``import hydroknee.cli`` and the modules ``reproduce`` uses;
- ``simulations``: :func:`hydroknee.sim.batch.simulate_many` (every run of the study, the
  presets' comparison and Fig. 10's rates);
- ``figures``: drawing and saving the figures (the figure modules' ``make``, or their
  ``figure`` and :func:`hydroknee.result.save_figure`), of which ``savefig``:
  ``matplotlib.figure.Figure.savefig``;
- ``csv``: :func:`hydroknee.sim.results.write_csv` (``runs/*.csv``);
- ``total``: the process's wall time, from its start (the interpreter's own start-up
  included) to its end.

It prints the medians over rounds of wall time and of CPU time (the process's, all
threads: on a loaded machine the less noisy of the two), and the ratio before / after.
``--write`` replaces this script's section of ``benchmarks/RESULTS.md``; ``--smoke`` runs
one short round (0.02 s, no comparison) with this tree on both sides, which only checks
that the phases are measured. No test asserts these numbers: the machine is shared; the
ratio is the comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
#: Heading of this script's section of RESULTS.md.
HEADING = "## reproduce: where the time goes"
#: The commit before the figures were made cheap (decimated series for drawing, fixed
#: layouts, PNG only unless --pdf).
BEFORE = "c667fd2"
#: The target for a warm ``hydroknee reproduce`` [s].
TARGET = 8.0
PHASES = ("imports", "simulations", "figures", "savefig", "csv", "total")

_TIMER = textwrap.dedent("""
    import json, os, sys, time
    wall0, cpu0 = time.perf_counter(), time.process_time()
    sys.path.insert(0, {src!r})
    import hydroknee.cli
    import hydroknee.runner
    import hydroknee.paper.reproduce as reproduce
    import matplotlib.figure
    acc = {{k: [0.0, 0.0] for k in ("simulations", "figures", "savefig", "csv")}}
    acc["imports"] = [time.perf_counter() - wall0, time.process_time() - cpu0]

    def timed(f, key):
        def wrapper(*a, **kw):
            w, c = time.perf_counter(), time.process_time()
            try:
                return f(*a, **kw)
            finally:
                acc[key][0] += time.perf_counter() - w
                acc[key][1] += time.process_time() - c
        return wrapper

    import hydroknee.sim.batch as batch
    import hydroknee.sim.results as results
    original = batch.simulate_many
    for module in list(sys.modules.values()):
        if getattr(module, "simulate_many", None) is original:
            module.simulate_many = timed(original, "simulations")
    results.write_csv = timed(results.write_csv, "csv")
    matplotlib.figure.Figure.savefig = timed(matplotlib.figure.Figure.savefig, "savefig")
    drawn = hasattr(reproduce, "reproduction_result")  # the one result writer saves
    if drawn:
        import hydroknee.result as result
        result.save_figure = timed(result.save_figure, "figures")
    for name in list(sys.modules):
        module = sys.modules[name]
        if name.startswith("hydroknee.experiments.fig") and hasattr(module, "make"):
            if drawn:
                module.figure = timed(module.figure, "figures")
            else:
                module.make = timed(module.make, "figures")
    try:
        hydroknee.cli.main(["reproduce", "--out", {out!r}, "--force", "--quiet", *{extra!r}],
                           standalone_mode=False)
    except SystemExit:
        pass
    print(json.dumps(acc))
""")


def _run(src: Path, out: Path, extra=()) -> dict:
    """One timed process: its phases ``{name: (wall, cpu)}`` [s]."""
    code = _TIMER.format(src=str(src), out=str(out), extra=list(extra))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    wall = time.perf_counter()
    before = os.times()
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, cwd=out.parent)
    after = os.times()
    if done.returncode != 0:
        raise RuntimeError(f"reproduce failed with {src}:\n{done.stderr[-3000:]}")
    phases = json.loads(done.stdout.strip().splitlines()[-1])
    cpu = (after.children_user - before.children_user) + (after.children_system
                                                          - before.children_system)
    phases["total"] = [time.perf_counter() - wall, cpu]
    return phases


def _worktree(rev: str, base: Path) -> Path:
    path = base / f"tree-{rev}"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), rev],
                   check=True, capture_output=True)
    return path


def _table(results: dict, kind: int) -> list[str]:
    label = "wall" if kind == 0 else "CPU"
    lines = [f"| phase | before [s], {label} | after [s], {label} | before / after |",
             "|---|---|---|---|"]
    for phase in PHASES:
        b = statistics.median(r[phase][kind] for r in results["before"])
        a = statistics.median(r[phase][kind] for r in results["after"])
        lines.append(f"| {phase} | {b:.2f} | {a:.2f} | {b / a:.2f}x |" if a > 0 else
                     f"| {phase} | {b:.2f} | {a:.2f} | - |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", default=BEFORE, help="the commit to compare with")
    ap.add_argument("--before-src", type=Path, default=None,
                    help="an existing checkout's src directory instead of --before")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--write", action="store_true", help="replace this script's section "
                    "of benchmarks/RESULTS.md")
    ap.add_argument("--smoke", action="store_true", help="one short round, this tree on "
                    "both sides")
    args = ap.parse_args(argv)
    extra = []
    if args.smoke:
        args.before_src, args.rounds, args.write = ROOT / "src", 1, False
        extra = ["--no-compare", "--set", "simulation.duration=0.02"]
    base = Path(tempfile.mkdtemp(prefix="hk-reproduce-"))
    tree = None
    try:
        if args.before_src is None:
            tree = _worktree(args.before, base)
            before_src = tree / "src"
        else:
            before_src = args.before_src.resolve()
            rev = subprocess.run(["git", "-C", str(before_src), "rev-parse", "--short",
                                  "HEAD"], capture_output=True, text=True)
            args.before = rev.stdout.strip() or str(before_src)
        trees = {"before": before_src, "after": ROOT / "src"}
        for name, src in trees.items():  # warm: numba's cache, the files read once
            if not args.smoke:
                _run(src, base / f"warm-{name}")
        results = {name: [] for name in trees}
        for i in range(args.rounds):
            for name, src in trees.items():
                results[name].append(_run(src, base / f"{name}-{i}", extra))
                print(f"round {i + 1} {name}: total {results[name][-1]['total'][0]:.2f} s",
                      file=sys.stderr)
    finally:
        if tree is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(tree)], capture_output=True)
        shutil.rmtree(base, ignore_errors=True)
    after_total = statistics.median(r["total"][0] for r in results["after"])
    load = os.getloadavg()
    lines = [*_table(results, 0), "", *_table(results, 1), "",
             f"Target: a warm `hydroknee reproduce` in <= {TARGET:g} s: "
             f"{after_total:.2f} s ({'met' if after_total <= TARGET else 'not met'})."]
    text = "\n".join(lines)
    print(text)
    if args.write:
        section = (f"{HEADING}\n\nWritten by `python benchmarks/reproduce.py --write`: "
                f"`hydroknee reproduce --out DIR --force --quiet`, warm, with the code of "
                f"`{args.before}` (before) and of this tree (after), {args.rounds} rounds "
                f"interleaved, medians; "
                f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                   f"load average {load[0]:.1f} at the end.\n\n{text}\n")
        path = write_section(HEADING, section)
        print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
