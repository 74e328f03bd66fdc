"""The fair tuning of the comparison (docs/comparison.md), run from the repository: every
controller's search on a plant, resumed where a record stops, and the tuned presets
written from the records.

``python tools/fair_search.py --plant physical-2026a --out data/search/fair-physical-2026a.jsonl``
runs the searches a record lacks (one controller after another, the record rewritten
after each); ``python tools/fair_search.py --presets data/search/fair-retuned.jsonl
data/search/fair-physical-2026a.jsonl`` writes the records' compact copies
(``src/hydroknee/data/fair/<plant>.json``), from which the tuned presets are read.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee import presets
from hydroknee.experiments.tuning.fair import (FAIR_BUDGET, FAIR_CONTROLLERS, FAIR_PLANTS,
                                               OPTIMISER, OPTIMISERS, fair_tune)
from hydroknee.provenance import environment
from hydroknee.search_records import read_record, write_record


def compact_record(record: dict) -> dict:
    """The compact copy of a fair-search record that the package reads its tuned presets
    from (``hydroknee/data/fair/<plant>.json``): per controller with a feasible point, its
    best gains, their training cost, the evaluation that found them and the budget."""
    return {"plant": record["plant"], "record": f"data/search/fair-{record['plant']}.jsonl",
            "objective": record["objective"], "optimiser": record["optimiser"],
            "controllers": {name: {"gains": s["best"]["gains"], "cost": s["best"]["cost"],
                                   "evaluation": s["best"]["evaluation"],
                                   "budget": s["budget"]}
                            for name, s in record["searches"].items()
                            if s["best"] is not None}}


def write_presets(records: Sequence[dict], folder: str | os.PathLike | None = None) -> None:
    """Write the compact copy of each record (:func:`compact_record`) into the package's
    data, ``hydroknee/data/fair/<plant>.json`` (or ``folder``)."""
    folder = Path(folder) if folder is not None else \
        Path(presets.__file__).parent / "data" / "fair"
    for record in records:
        (folder / f"{record['plant']}.json").write_text(
            json.dumps(compact_record(record), indent=1) + "\n")


def main(argv: Sequence[str] | None = None) -> None:
    """``python tools/fair_search.py --plant P [--out FILE.jsonl]``, or ``--presets
    FILE.jsonl ...`` to write the records' best points into the presets."""
    ap = argparse.ArgumentParser(prog="python tools/fair_search.py",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--plant", choices=FAIR_PLANTS)
    ap.add_argument("--controllers", default=",".join(FAIR_CONTROLLERS))
    ap.add_argument("--budget", type=int, default=FAIR_BUDGET)
    ap.add_argument("--optimiser", choices=OPTIMISERS, default=OPTIMISER)
    ap.add_argument("--processes", type=int, default=1,
                    help="worker processes (differential evolution only)")
    ap.add_argument("--out", help="the record (default data/search/fair-PLANT.jsonl)")
    ap.add_argument("--log", default=None)
    ap.add_argument("--presets", nargs="+", metavar="RECORD",
                    help="write these records' compact copies into hydroknee/data/fair/")
    args = ap.parse_args(argv)
    if args.presets:
        write_presets([_read(ap, f) for f in args.presets])
        return
    if args.plant is None:
        ap.error("--plant is required (or --presets)")
    out = Path(args.out or f"data/search/fair-{args.plant}.jsonl")
    record = {"plant": args.plant, "objective": "mean settled RMS of z1 over the training "
              "seeds", "optimiser": args.optimiser, "environment": environment(),
              "searches": {}}
    if out.exists():
        record = _read(ap, out)
    for name in args.controllers.split(","):
        if name in record["searches"]:
            continue
        record["searches"][name] = fair_tune(args.plant, name, budget=args.budget,
                                             optimiser=args.optimiser,
                                             processes=args.processes, log=args.log)
        write_record(record, out)


def _read(ap: argparse.ArgumentParser, path: str | os.PathLike) -> dict:
    """The record at ``path``; a file that is not one ends the command (exit 2) with the
    reader's message, naming the file and line."""
    try:
        return read_record(path)
    except (OSError, ValueError) as e:
        ap.error(str(e))


if __name__ == "__main__":  # the worker processes are spawned: keep the guard
    main()
