"""Run the searches behind the ``calibrated``, ``retuned`` and ``physical-2026a`` presets
(docs/search.md): ``python tools/search.py calibrate|retune|both|physical-2026a``, writing
``data/search/calibration.jsonl``, ``retune.jsonl`` or ``retune_physical.jsonl``."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee.paper import search
from hydroknee.paper.search import (CALIBRATION_DURATION, SEARCH_DURATION, calibrate,
                                          retune, retune_physical, save_record)


def main(argv: Sequence[str] | None = None) -> None:
    """Run one or both searches: ``python tools/search.py WHICH``."""
    parser = argparse.ArgumentParser(prog="python tools/search.py",
                                     description=search.__doc__.split("\n\n")[0])
    parser.add_argument("which", choices=("calibrate", "retune", "both", "physical-2026a"))
    parser.add_argument("--budget", type=int, default=None,
                        help="grid points (calibrate) or objective evaluations (retune)")
    parser.add_argument("--duration", type=float, default=None,
                        help="search horizon [s] (default 5 s calibrate, 3 s retune)")
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--out", default="data/search")
    parser.add_argument("--log", default=None)
    args = parser.parse_args(argv)
    if args.which in ("calibrate", "both"):
        res = calibrate(budget=args.budget, duration=args.duration or CALIBRATION_DURATION,
                        processes=args.processes, log=args.log)
        save_record(res, Path(args.out) / "calibration.jsonl")
    if args.which in ("retune", "both"):
        kwargs = {} if args.budget is None else {"budget": args.budget}
        res = retune(duration=args.duration or SEARCH_DURATION, processes=args.processes,
                     log=args.log, **kwargs)
        save_record(res, Path(args.out) / "retune.jsonl")
    if args.which == "physical-2026a":
        kwargs = {} if args.budget is None else {"budget": args.budget}
        res = retune_physical(duration=args.duration or SEARCH_DURATION,
                              processes=args.processes, log=args.log, **kwargs)
        save_record(res, Path(args.out) / "retune_physical.jsonl")


if __name__ == "__main__":  # the worker processes are spawned: keep the guard
    main()
