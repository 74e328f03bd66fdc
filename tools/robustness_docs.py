"""Rewrite the generated blocks of docs/robustness.md from the three studies' sweep reports:
``python tools/robustness_docs.py docs/robustness.md``.

The blocks (``<!-- hydroknee:robustness:NAME -->``) come from
``docs/figures/robustness/<study>/summary.json``, written by ``hydroknee sweep report``:

- ``study1``: per controller the runs, P(|z1| >= kb) with its 95 % Wilson interval, the
  runs an event stopped, and quantiles of the settled RMS error of the completed runs;
- ``sensitivity``: Spearman's rank correlation of each random key with the settled RMS
  error, per controller, in the report's rank order;
- ``kb``: per kb and controller, violations/runs and the Wilson interval;
- ``physical``: study 3, the fair-tuned controllers on the physical plant, one sweep report per
  controller (``docs/figures/robustness/physical/<controller>/``): per controller its tuned
  preset, the runs, P(|z1| >= kb) with its Wilson interval, the runs an event stopped
  and which events, and quantiles of the settled RMS error of the completed runs;
- ``physical-review``: what a reviewer reads of those runs (the reports' ``review``): the
  chatter and the limit cycles, cavitation, the supply energy;
- ``physical-sensitivity``: Spearman's rank correlation of each drawn key with the settled
  RMS error, per controller, the keys ranked by the mean |rho| over the controllers.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee.fmt import sig
from hydroknee.preset_data import FAIR_GAINS
from tools.pages import REPO_ROOT as ROOT, pages_main

#: The plant of study 3: its tuned presets are ``<STUDY3_PLANT>-<controller>``, its reports
#: ``docs/figures/robustness/<STUDY3_PLANT>/<controller>/``.
STUDY3_PLANT = "physical"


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


def _um(x) -> str:
    return "-" if x is None else sig(x * 1e6)


def _num(x) -> str:
    return "-" if x is None else sig(x)


def study3_summaries(root: str | Path = ROOT) -> dict[str, dict]:
    """Study 3's reports' ``summary.json`` by controller, in the fair tuning's order."""
    return {c: _summary(Path(root), f"{STUDY3_PLANT}/{c}") for c in FAIR_GAINS[STUDY3_PLANT]}


def _only(rows: list[dict], controller: str) -> dict:
    (row,) = [r for r in rows if r["controller"] == controller]
    return row


def study3_table(summaries: dict[str, dict]) -> str:
    """Study 3: violations, events and settled-error quantiles per controller (µm)."""
    lines = ["| controller | tuned preset | runs | P(\\|z1\\| >= kb) | 95 % Wilson interval | "
             "stopped by an event | settled RMS error of the completed runs [µm]: "
             "5 % / 50 % / 95 % / max |", "|---|---|---|---|---|---|---|"]
    for c, s in summaries.items():
        v, q = _only(s["violation"], c), _only(s["quantiles"], c)
        ev = _only(s["events"], c)
        stops = ", ".join(f"{name} {round(share * ev['runs'])}" for name, share in ev.items()
                          if name not in ("controller", "runs", "none") and share)
        qs = " / ".join(_um(q[k]) for k in ("q05", "q50", "q95", "max"))
        lines.append(f"| {c} | {STUDY3_PLANT}-{c} | {v['runs']} | {sig(v['p'])} | "
                     f"[{sig(v['wilson_low'])}, {sig(v['wilson_high'])}] | "
                     f"{v['stopped_early']}{f' ({stops})' if stops else ''} | "
                     f"{qs} ({q['completed']} runs) |")
    return "\n".join(lines)


def study3_review_table(summaries: dict[str, dict]) -> str:
    """Study 3: chatter, limit cycles, cavitation and supply energy per controller."""
    lines = ["| controller | completed runs | chatter RMS [mm/s]: 50 % / 95 % / max | largest "
             "chatter / reference velocity RMS | in a limit cycle | runs with cavitation "
             "(most episodes b / s) | supply energy [J]: 5 % / 50 % / 95 % |",
             "|---|---|---|---|---|---|---|"]
    for c, s in summaries.items():
        r = _only(s["review"], c)
        chatter = " / ".join(_num(None if r[f"chatter_velocity_rms_{k}"] is None
                                  else r[f"chatter_velocity_rms_{k}"] * 1e3)
                             for k in ("q50", "q95", "max"))
        supply = " / ".join(_num(r[f"supply_energy_{k}"]) for k in ("q05", "q50", "q95"))
        lines.append(f"| {c} | {r['completed']} | {chatter} | {_num(r['chatter_ratio_max'])} | "
                     f"{r['limit_cycle_runs']} | {r['cavitation_runs']} "
                     f"({r['cavitation_episodes_b_max']} / {r['cavitation_episodes_s_max']}) | "
                     f"{supply} |")
    return "\n".join(lines)


def study3_sensitivity_table(summaries: dict[str, dict]) -> str:
    """Study 3: Spearman's rho of each drawn key with the settled RMS error, per
    controller (one report each), the keys ranked by the mean |rho| over them."""
    names = list(summaries)
    rho: dict[str, dict[str, float | None]] = {}
    for c, s in summaries.items():
        for row in s["sensitivity"]:
            rho.setdefault(row["key"], {})[c] = row["controllers"][c]["rho"]

    def mean_abs(key):
        vals = [abs(v) for v in rho[key].values() if v is not None]
        return sum(vals) / len(vals) if vals else -1.0

    lines = ["| rank | key | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for i, key in enumerate(sorted(rho, key=lambda k: -mean_abs(k))):
        cells = ["-" if rho[key].get(c) is None else f"{rho[key][c]:+.2f}" for c in names]
        lines.append(f"| {i + 1} | `{key}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def doc_tables(root: str | Path = ROOT) -> dict[str, str]:
    """Every robustness block's table, from the reports under ``root``."""
    root = Path(root)
    study1, kb = _summary(root, "retuned"), _summary(root, "kb")
    study3 = study3_summaries(root)
    return {"robustness:study1": study_table(study1),
            "robustness:sensitivity": sensitivity_table(study1),
            "robustness:kb": kb_table(kb),
            f"robustness:{STUDY3_PLANT}": study3_table(study3),
            f"robustness:{STUDY3_PLANT}-review": study3_review_table(study3),
            f"robustness:{STUDY3_PLANT}-sensitivity": study3_sensitivity_table(study3)}


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite the robustness blocks of the pages named on the command line."""
    return pages_main("python tools/robustness_docs.py", main.__doc__, doc_tables, argv)


if __name__ == "__main__":
    sys.exit(main())
