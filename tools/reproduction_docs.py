"""Rewrite the generated tables of documentation pages from the ``metrics.json`` of one
``hydroknee reproduce`` run (and of ``hydroknee ladder`` runs)::

    hydroknee reproduce --out results
    hydroknee ladder --preset physical-2026a --out ladder-physical-2026a
    hydroknee ladder --preset retuned --out ladder-retuned
    hydroknee ladder --preset physical --out ladder-physical
    python tools/reproduction_docs.py results/metrics.json README.md docs/*.md \\
        --ladder ladder-physical-2026a/metrics.json --ladder ladder-retuned/metrics.json \\
        --ladder ladder-physical/metrics.json

``--check`` writes nothing and exits 1 if a page differs from the runs. The tables are
a reproduction's (:func:`hydroknee.paper.report.doc_tables`) or a ladder run's
(:func:`hydroknee.experiments.ladder_report.doc_tables`), chosen by the summary's
content (:func:`tables_of`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (python tools/reproduction_docs.py)

from hydroknee.experiments import ladder_report
from hydroknee.paper import report
from tools.pages import rewrite_pages


def tables_of(summary: dict) -> dict[str, str]:
    """The generated tables of one ``metrics.json``: a ladder run's (it has ``rungs``)
    or a reproduction's."""
    if "rungs" in summary:
        return ladder_report.doc_tables(summary)
    return report.doc_tables(summary)


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite (or with ``--check`` compare) the generated blocks of documentation pages."""
    ap = argparse.ArgumentParser(
        prog="python tools/reproduction_docs.py",
        description="Rewrite the generated tables of documentation pages from the "
                    "metrics.json of one `hydroknee reproduce` run (and of `hydroknee "
                    "ladder` runs, --ladder).")
    ap.add_argument("metrics", type=Path, help="metrics.json of a reproduce run")
    ap.add_argument("pages", type=Path, nargs="+", help="Markdown pages with generated blocks")
    ap.add_argument("--ladder", type=Path, action="append", default=[],
                    help="metrics.json of a `hydroknee ladder` run (repeatable)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a page differs from the run")
    args = ap.parse_args(argv)
    tables = {}
    for path in (args.metrics, *args.ladder):
        tables.update(tables_of(json.loads(path.read_text())))
    lines, differ = rewrite_pages(args.pages, tables, check=args.check)
    print("\n".join(lines))
    return 1 if args.check and differ else 0


if __name__ == "__main__":
    sys.exit(main())
