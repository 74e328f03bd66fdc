"""Rewrite the comparison's generated blocks of the documentation from its recorded
results: ``python tools/comparison_docs.py PAGE...``.

The blocks (``<!-- hydroknee:comparison:NAME -->``) and their sources:

- ``fair-training``, ``fair-<plant>``: the fair searches, ``data/search/fair-<plant>.jsonl``
  (:func:`~hydroknee.experiments.tuning.fair.training_table`, ``search_table``);
- ``nominal-<plant>``, ``blf-<plant>``: ``hydroknee compare`` runs,
  ``docs/figures/comparison/<plant>/metrics.json`` and ``blf-<plant>/metrics.json``
  (:func:`~hydroknee.experiments.compare.rows_table`);
- ``heldout-<plant>``, ``comparison-summary``: the held-out Monte Carlo,
  ``docs/comparison/heldout-<plant>.json``
  (:func:`~hydroknee.experiments.compare_heldout.heldout_table`, ``summary_table``).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee.experiments.compare import rows_table
from hydroknee.experiments.compare_heldout import heldout_table, summary_table
from hydroknee.experiments.tuning.fair import FAIR_PLANTS, search_table, training_table
from hydroknee.search_records import read_record
from tools.pages import REPO_ROOT as ROOT, pages_main



def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def doc_tables(root: str | Path = ROOT) -> dict[str, str]:
    """Every comparison block's table, from the records under ``root``."""
    root = Path(root)
    fair = [read_record(root / "data" / "search" / f"fair-{p}.jsonl") for p in FAIR_PLANTS]
    heldout = [_json(root / "docs" / "comparison" / f"heldout-{p}.json") for p in FAIR_PLANTS]
    figures = root / "docs" / "figures" / "comparison"
    tables = {"comparison:fair-training": training_table(fair),
              "comparison:comparison-summary": summary_table(heldout)}
    for plant, record, summary in zip(FAIR_PLANTS, fair, heldout):
        tables[f"comparison:fair-{plant}"] = search_table(record)
        tables[f"comparison:heldout-{plant}"] = heldout_table(summary)
        for kind in ("", "blf-"):
            metrics = _json(figures / f"{kind}{plant}" / "metrics.json")
            tables[f"comparison:{'blf' if kind else 'nominal'}-{plant}"] = \
                rows_table(metrics["table"])
    return {k: v.removesuffix("\n") for k, v in tables.items()}


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite the comparison blocks of the pages named on the command line."""
    return pages_main("python tools/comparison_docs.py", main.__doc__, doc_tables, argv)


if __name__ == "__main__":
    sys.exit(main())
