"""The fair tuning of the comparison (docs/comparison.md), run from the repository: every
controller's search on a plant, resumed where a record stops, and the tuned presets
written from the records.

``python tools/fair_search.py --plant physical --out docs/search/fair-physical.json``
runs the searches a record lacks (one controller after another, the record rewritten
after each); ``python tools/fair_search.py --presets docs/search/fair-retuned.json
docs/search/fair-physical.json`` rewrites the ``FAIR_GAINS`` block of
``src/hydroknee/presets.py`` from the records' best points.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee import presets
from hydroknee.experiments.search.fair import (FAIR_BUDGET, FAIR_CONTROLLERS, FAIR_PLANTS,
                                               OPTIMISER, OPTIMISERS, fair_tune)
from hydroknee.provenance import environment


def preset_block(records: Sequence[dict]) -> str:
    """The body of :data:`hydroknee.presets.FAIR_GAINS` (Python source) from the
    records: each controller's best gains, for every search that found a feasible
    point."""
    lines = []
    for record in records:
        lines.append(f"    {record['plant']!r}: {{".replace("'", '"'))
        for name, search in record["searches"].items():
            if search["best"] is None:
                continue
            lines.append(f'        "{name}": {{')
            lines += [f'            "{k}": {v!r},' for k, v in search["best"]["gains"].items()]
            lines.append("        },")
        lines.append("    },")
    return "\n".join(lines) + "\n"


def write_presets(records: Sequence[dict], path: str | os.PathLike | None = None) -> None:
    """Rewrite the ``FAIR_GAINS`` block of ``hydroknee/presets.py`` from the records."""
    path = Path(path or presets.__file__)
    text = path.read_text()
    begin = "    # BEGIN FAIR_GAINS (written from the search records)\n"
    end = "    # END FAIR_GAINS\n"
    head, _, rest = text.partition(begin)
    _, _, tail = rest.partition(end)
    if not tail:
        raise ValueError(f"{path}: no FAIR_GAINS block")
    path.write_text(head + begin + preset_block(records) + end + tail)


def main(argv: Sequence[str] | None = None) -> None:
    """``python tools/fair_search.py --plant P --out FILE.json``, or ``--presets
    FILE.json ...`` to write the records' best points into the presets."""
    ap = argparse.ArgumentParser(prog="python tools/fair_search.py",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--plant", choices=FAIR_PLANTS)
    ap.add_argument("--controllers", default=",".join(FAIR_CONTROLLERS))
    ap.add_argument("--budget", type=int, default=FAIR_BUDGET)
    ap.add_argument("--optimiser", choices=OPTIMISERS, default=OPTIMISER)
    ap.add_argument("--processes", type=int, default=1,
                    help="worker processes (differential evolution only)")
    ap.add_argument("--out")
    ap.add_argument("--log", default=None)
    ap.add_argument("--presets", nargs="+", metavar="RECORD",
                    help="write these records' best gains into hydroknee/presets.py")
    args = ap.parse_args(argv)
    if args.presets:
        write_presets([json.loads(Path(f).read_text()) for f in args.presets])
        return
    if args.plant is None or args.out is None:
        ap.error("--plant and --out are required (or --presets)")
    out = Path(args.out)
    record = {"plant": args.plant, "objective": "mean settled RMS of z1 over the training "
              "seeds", "optimiser": args.optimiser, "environment": environment(),
              "searches": {}}
    if out.exists():
        record = json.loads(out.read_text())
    for name in args.controllers.split(","):
        if name in record["searches"]:
            continue
        record["searches"][name] = fair_tune(args.plant, name, budget=args.budget,
                                             optimiser=args.optimiser,
                                             processes=args.processes, log=args.log)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(json.dumps(record, indent=1, default=_json_default) + "\n")
        tmp.replace(out)


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    raise TypeError(type(obj))


if __name__ == "__main__":  # the worker processes are spawned: keep the guard
    main()
