"""What ``--html`` adds to a command's time.

Run ``python benchmarks/html_report.py`` (``--rounds N``, ``--quick`` for short runs that
only check that every path works; ``--write`` replaces the "HTML report" section of
``benchmarks/RESULTS.md``). Each command of a result directory (simulate, reproduce,
ladder, compare, bode, sweep report) runs as its own ``hydroknee`` process, as a user
types it, once without and once with ``--html``, the two interleaved, ``--rounds``
times; the table gives the median wall time of each and their ratio (target: at most
1.20, docs/html-report.md), and the size of the page. The machine's load average is
printed with the figures: the machines are shared, and only the ratio, measured in the
same run, is compared with the target; no test asserts it. The work ``--html`` adds is
also timed alone (the page build: a fresh process that has imported hydroknee
rebuilding the page), a measure that the load of a shared machine disturbs less.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
SECTION = "## HTML report: the cost of --html"

SWEEP = """\
preset = "retuned"
controllers = ["sf", "of"]
seeds = "0-3"
duration = {duration}

[grid]
"controller.kb" = [0.04, 0.05]

[random]
samples = 4
seed = 7
"plant.mass" = {{ dist = "uniform", relative = 0.2 }}
"""


def commands(quick: bool) -> dict[str, list[str]]:
    """The commands timed, ``{out}`` for the result directory; the sweep report reads
    the store ``{store}`` made once beforehand."""
    d = (lambda full, short: short if quick else full)
    return {
        "simulate": ["simulate", "--preset", "physical-2026a", "--duration", d("10", "0.2"),
                     "--out", "{out}"],
        "reproduce": ["reproduce", "--preset", "paper", "--set",
                      f"simulation.duration={d('10', '0.2')}", "--no-compare",
                      "--out", "{out}"],
        "ladder": ["ladder", "--duration", d("3", "0.1"), "--out", "{out}"],
        "compare": ["compare", "--duration", d("3", "0.2"), "--seeds", "0-1",
                    "--out", "{out}"],
        "bode": ["bode", "--duration", d("2", "0.5"), "--out", "{out}"],
        "sweep report": ["sweep", "report", "{store}", "--out", "{out}"],
    }


def hydroknee(args: list[str]) -> float:
    """Wall time [s] of one ``hydroknee`` process."""
    quiet = [] if args[0] == "sweep" else ["--quiet"]  # sweep report draws no bar
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "from hydroknee.cli import main; main()", *args,
                    *quiet], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def page_build(directory: Path) -> float:
    """Wall time [s] of the page's build alone, in a fresh process: writing the page of
    ``directory`` again after importing hydroknee (which the command has imported when
    it builds the page); the first build's lazy imports (markdown-it, the CSV and
    Parquet readers) and its read of plotly.js count."""
    code = ("import sys, time; from hydroknee.report_html import write_page; "
            "t0 = time.perf_counter(); write_page(sys.argv[1], force=True); "
            "print(time.perf_counter() - t0)")
    res = subprocess.run([sys.executable, "-c", code, str(directory)], check=True,
                         capture_output=True, text=True)
    return float(res.stdout.split()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="runs of each variant (median)")
    ap.add_argument("--quick", action="store_true", help="short runs: checks every path")
    ap.add_argument("--write", action="store_true", help="replace the section of "
                    "benchmarks/RESULTS.md")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        spec = tmp / "sweep.toml"
        spec.write_text(SWEEP.format(duration=0.05 if args.quick else 1.0))
        store = tmp / "s.zarr"
        subprocess.run([sys.executable, "-c", "from hydroknee.cli import main; main()",
                        "sweep", "run", str(spec), "--out", str(store), "--quiet"],
                       check=True, stdout=subprocess.DEVNULL)
        for name, cmd in commands(args.quick).items():
            times = {False: [], True: []}
            builds = []
            size = 0
            for r in range(args.rounds):
                for html in (False, True):
                    out = tmp / f"{name.replace(' ', '-')}-{r}-{int(html)}"
                    line = [a.format(out=out, store=store) for a in cmd]
                    times[html].append(hydroknee(line + (["--html"] if html else [])))
                    if html:
                        size = (out / "report.html").stat().st_size
                        builds.append(page_build(out))
            base, with_html = (statistics.median(times[h]) for h in (False, True))
            build = statistics.median(builds)
            rows.append((name, base, with_html, with_html / base, build, size))
            print(f"{name}: {base:.2f} s, with --html {with_html:.2f} s, "
                  f"ratio {with_html / base:.3f}, page build {build:.3f} s, "
                  f"page {size / 1e6:.2f} MB", flush=True)
    load_end = os.getloadavg()[0]
    worst = max(r[3] for r in rows)
    worst_build = max((b + r) / b for _, b, _, _, r, _ in rows)
    out = [SECTION, "",
           f"Written by `python benchmarks/html_report.py{' --quick' if args.quick else ''}"
           f" --rounds {args.rounds} --write`: each command as its own process, without "
           "and with `--html`, interleaved, median wall time; "
           f"{os.cpu_count()} cores, load average {load:.1f} at the start and "
           f"{load_end:.1f} at the end"
           + (" (the machine was loaded: other jobs shared its cores)"
              if max(load, load_end) > 0.5 * (os.cpu_count() or 1) else "") + ".", "",
           "The commands: " + "; ".join(
               f"`hydroknee {' '.join(c).replace('{out}', 'DIR').replace('{store}', 'S.zarr')}`"
               for c in commands(args.quick).values()) + " (the sweep: 2 controllers x 2 kb x "
           "4 draws x 4 seeds, made once).", "",
           "The page build is the work `--html` adds, timed alone: a fresh process that "
           "imports hydroknee, then rebuilds the page of the directory as `hydroknee "
           "report DIR --force` does (its lazy imports and the read of plotly.js "
           "counted), median over the rounds; it is the less noisy measure on a shared "
           "machine.", "",
           "| command | without --html [s] | with --html [s] | ratio | page build [s] | "
           "(without + build) / without | report.html [MB] |",
           "|---|---|---|---|---|---|---|"]
    out += [f"| {n} | {b:.2f} | {h:.2f} | {q:.3f} | {r:.3f} | {(b + r) / b:.3f} | "
            f"{s / 1e6:.2f} |" for n, b, h, q, r, s in rows]
    out += ["", f"Target <= 1.20: largest end-to-end ratio {worst:.3f} ("
            + ("met" if worst <= 1.2 else "not met") + f"), largest ratio from the page "
            f"build {worst_build:.3f} (" + ("met" if worst_build <= 1.2 else "not met")
            + ")."]
    text = "\n".join(out) + "\n"
    print(text)
    if args.write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
