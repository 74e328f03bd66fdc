"""Rewrite the generated blocks of docs/robustness.md from the two studies' sweep reports:
``python tools/robustness_docs.py docs/robustness.md``.

The blocks (``<!-- hydroknee:robustness:NAME -->``) come from
``docs/figures/robustness/<study>/summary.json``, written by ``hydroknee sweep report``:

- ``study1``: per controller the runs, P(|z1| >= kb) with its 95 % Wilson interval, the
  runs an event stopped, and quantiles of the settled RMS error of the completed runs;
- ``sensitivity``: Spearman's rank correlation of each random key with the settled RMS
  error, per controller, in the report's rank order;
- ``kb``: per kb and controller, violations/runs and the Wilson interval.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee.fmt import sig
from tools.pages import REPO_ROOT as ROOT, pages_main


def _summary(root: Path, study: str) -> dict:
    return json.loads((root / "docs" / "figures" / "robustness" / study /
                       "summary.json").read_text())


def _mm(x) -> str:
    return "-" if x is None else sig(x * 1e3)


def study_table(summary: dict) -> str:
    """Violations and settled-error quantiles per controller (Markdown, mm)."""
    quantiles = {q["controller"]: q for q in summary["quantiles"]}
    lines = ["| controller | runs | P(\\|z1\\| >= kb) | 95 % Wilson interval | stopped by an "
             "event | settled RMS error of the completed runs [mm]: 5 % / 50 % / 95 % / max |",
             "|---|---|---|---|---|---|"]
    for v in summary["violation"]:
        q = quantiles[v["controller"]]
        qs = " / ".join(_mm(q[k]) for k in ("q05", "q50", "q95", "max"))
        lines.append(f"| {v['controller']} | {v['runs']} | {sig(v['p'])} | "
                     f"[{sig(v['wilson_low'])}, {sig(v['wilson_high'])}] | "
                     f"{v['stopped_early']} | {qs} ({q['completed']} runs) |")
    return "\n".join(lines)


def sensitivity_table(summary: dict) -> str:
    """Spearman's rho of each random key with the settled RMS error, per controller."""
    names = [v["controller"] for v in summary["violation"]]
    lines = ["| rank | key | " + " | ".join(names) + " |",
             "|---|---|" + "---|" * len(names)]
    for s in sorted(summary["sensitivity"], key=lambda s: s["rank"]):
        cells = []
        for name in names:
            c = s["controllers"].get(name)
            cells.append("-" if c is None or c["rho"] is None else f"{c['rho']:+.2f}")
        lines.append(f"| {s['rank']} | `{s['key']}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def kb_table(summary: dict) -> str:
    """Violations/runs and the Wilson interval per kb (rows, mm) and controller."""
    names = list(dict.fromkeys(v["controller"] for v in summary["violation"]))
    kbs = sorted({v["controller.kb"] for v in summary["violation"]})
    cell = {(v["controller"], v["controller.kb"]): v for v in summary["violation"]}
    lines = ["| kb [mm] | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for kb in kbs:
        row = []
        for name in names:
            v = cell[(name, kb)]
            row.append(f"{v['violations']}/{v['runs']}, "
                       f"[{sig(v['wilson_low'])}, {sig(v['wilson_high'])}]")
        lines.append(f"| {sig(kb * 1e3)} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def doc_tables(root: str | Path = ROOT) -> dict[str, str]:
    """Every robustness block's table, from the reports under ``root``."""
    root = Path(root)
    study1, kb = _summary(root, "retuned"), _summary(root, "kb")
    return {"robustness:study1": study_table(study1),
            "robustness:sensitivity": sensitivity_table(study1),
            "robustness:kb": kb_table(kb)}


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite the robustness blocks of the pages named on the command line."""
    return pages_main("python tools/robustness_docs.py", main.__doc__, doc_tables, argv)


if __name__ == "__main__":
    sys.exit(main())
