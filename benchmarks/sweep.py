"""Sweeps at scale: throughput of the schedulers, kernel loading on fresh workers, and
memory against the sweep's size.

Run ``python benchmarks/sweep.py`` (``--write`` puts the figures into the ``## Sweeps``
section of ``benchmarks/RESULTS.md``; ``--smoke`` runs every part on tiny sweeps, to
check that the script works). Everything is measured in this one run, each sweep in a
fresh process (``python -c``) whose wall time and peak RSS are read here:

1. ``local``: 10,000 runs of 1 s (``retuned``, ``sf``, the sampled default
   ``controller.sample_period = dt``), target <= 5 min on this 2-core machine;
2. ``local`` against ``processes`` (a LocalCluster of 2 worker processes) on the same
   2,000 runs of 1 s: the runs per second of each, whole command (cluster start
   included) and tasks only; target: processes within 15 % of local;
3. kernel loading: the first task of each fresh worker against the median task, and a
   process importing hydroknee and running one run with the numba cache warm and cold;
4. memory: sweeps of 1e4 and 1e5 runs (0.01 s each, so that the count dominates), peak
   RSS of the process, target <= 1 GB for 1e5 runs, and the store's size on disk.

No figure is asserted by a test (the machine is shared and noisy); the ratios are
measured in the same run. The load average of the machine is printed with them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
HEADING = "## Sweeps"
PY = sys.executable


def spec_text(runs: int, duration: float, chunk: int = 128) -> str:
    return textwrap.dedent(f"""\
        preset = "retuned"
        controllers = ["sf"]
        seeds = "0-{runs - 1}"
        duration = {duration!r}
        chunk = {chunk}
        """)


CHILD = textwrap.dedent("""\
    import json, resource, sys, time
    t0 = time.perf_counter()
    from hydroknee import sweep
    spec, out, scheduler, workers = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
    plan, _ = sweep.load(spec)
    t1 = time.perf_counter()
    res = sweep.run(plan, out, scheduler=scheduler, workers=int(workers) or None)
    t2 = time.perf_counter()
    print(json.dumps({"runs": plan.n_runs, "chunks": plan.n_chunks, "load": t1 - t0,
                      "run": t2 - t1, "tasks": res.tasks,
                      "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    """)


def sweep_in_child(folder: Path, name: str, runs: int, duration: float, scheduler="local",
                   workers=0, chunk=128) -> dict:
    spec = folder / f"{name}.toml"
    spec.write_text(spec_text(runs, duration, chunk))
    out = folder / f"{name}.zarr"
    t0 = time.perf_counter()
    res = subprocess.run([PY, "-c", CHILD, str(spec), str(out), scheduler, str(workers)],
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(res.stderr)
    data = json.loads(res.stdout.strip().splitlines()[-1])
    data["wall"] = wall
    data["store_bytes"] = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    return data


def first_run_seconds(cache_dir: str | None) -> float:
    """Wall time of a fresh process that imports hydroknee and runs one short run."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    code = ("from hydroknee.sim.batch import simulate_many; from hydroknee.presets import get;"
            "from hydroknee.scenario import apply_overrides;"
            "c = apply_overrides(get('retuned'), {'simulation.duration': 0.001});"
            "simulate_many([c], ['custom'], keep_series=False)")
    t0 = time.perf_counter()
    subprocess.run([PY, "-c", code], check=True, env=env)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    ap.add_argument("--smoke", action="store_true", help="tiny sweeps (checks the script)")
    args = ap.parse_args()
    if args.smoke:
        n_big, n_cmp, dur, n_mem = 40, 40, 0.01, (200, 400)
    else:
        n_big, n_cmp, dur, n_mem = 10_000, 2_000, 1.0, (10_000, 100_000)
    lines = []

    def say(text: str = "") -> None:
        print(text, flush=True)
        lines.append(text)

    load = os.getloadavg()
    say(f"Machine: {os.cpu_count()} cores; load average at the start "
        f"{load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (1 / 5 / 15 min; other work shares "
        "the cores).")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep_in_child(folder, "warm", 4, 0.001)  # the numba cache of this source tree
        say("")
        say(f"### Local scheduler: {n_big} runs of {dur:g} s (`retuned`, sf, sampled default)")
        say("")
        big = sweep_in_child(folder, "big", n_big, dur)
        say(f"- whole command {big['wall']:.1f} s ({big['run']:.1f} s running, "
            f"{big['load']:.2f} s import and check); {big['runs'] / big['run']:.1f} runs/s; "
            f"{big['chunks']} chunks; peak RSS {big['rss_mb']:.0f} MB "
            f"(target <= 300 s: {'met' if big['wall'] <= 300 else 'not met'})")
        say("")
        say(f"### Local against processes: the same {n_cmp} runs of {dur:g} s")
        say("")
        local = sweep_in_child(folder, "cmp-local", n_cmp, dur)
        procs = sweep_in_child(folder, "cmp-processes", n_cmp, dur, "processes", 2)
        say("| scheduler | whole command [s] | running [s] | runs/s (running) | "
            "runs/s (whole) |")
        say("|---|---|---|---|---|")
        for name, d in (("local (2 threads)", local), ("processes (2 workers x 1 thread)",
                                                        procs)):
            say(f"| {name} | {d['wall']:.1f} | {d['run']:.1f} | {d['runs'] / d['run']:.1f} | "
                f"{d['runs'] / d['wall']:.1f} |")
        ratio = local["run"] / procs["run"]
        ratio_whole = local["wall"] / procs["wall"]
        say("")
        say(f"processes / local throughput: {ratio:.3f} running, {ratio_whole:.3f} whole "
            f"command, cluster start included (target >= 0.85: "
            f"{'met' if ratio >= 0.85 else 'not met'})")
        say("")
        say("### Kernels on fresh workers")
        say("")
        tasks = procs["tasks"]
        by_pid: dict = {}
        for chunk, seconds, pid in tasks:
            by_pid.setdefault(pid, []).append(seconds)
        later = sorted(s for v in by_pid.values() for s in v[1:])
        median = later[len(later) // 2] if later else float("nan")
        firsts = ", ".join(f"{v[0]:.2f}" for v in by_pid.values())
        say(f"- first task of each of the {len(by_pid)} workers: {firsts} s; median of the "
            f"other {len(later)} tasks: {median:.2f} s (a task is {n_cmp // len(tasks)} runs)")
        warm = first_run_seconds(None)
        with tempfile.TemporaryDirectory() as cold_dir:
            cold = first_run_seconds(cold_dir)
        say(f"- a fresh process importing hydroknee and running one run: {warm:.2f} s with "
            f"the numba cache, {cold:.2f} s compiling (empty NUMBA_CACHE_DIR): workers load "
            "the compiled kernels from the cache once, not once per task")
        say("")
        say("### Memory against the sweep's size (runs of 0.01 s)")
        say("")
        say("| runs | chunks | whole command [s] | peak RSS [MB] | store on disk [MB] |")
        say("|---|---|---|---|---|")
        for n in n_mem:
            d = sweep_in_child(folder, f"mem-{n}", n, 0.01)
            say(f"| {n} | {d['chunks']} | {d['wall']:.1f} | {d['rss_mb']:.0f} | "
                f"{d['store_bytes'] / 1e6:.2f} |")
        say("")
        say("Target: peak RSS <= 1 GB for 1e5 runs (the store holds metrics, not time series; "
            "a chunk's arrays are the only per-run memory)")
    if args.write and not args.smoke:
        section = (f"{HEADING}\n\nWritten by `python benchmarks/sweep.py --write`.\n\n"
                   + "\n".join(lines) + "\n")
        path = write_section(HEADING, section)
        print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
