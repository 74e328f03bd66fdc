"""The comparison's held-out Monte Carlo (docs/comparison.md), one sweep per controller
(:func:`hydroknee.experiments.compare_heldout.run_heldout`), from the command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee.experiments.compare_heldout import UNCERTAIN_KEYS, run_heldout
from hydroknee.experiments.tuning.fair import FAIR_CONTROLLERS
from hydroknee.outputs import OutputExistsError, atomic_file
from hydroknee.sweep import SweepError


def main(argv: Sequence[str] | None = None) -> int:
    """``python tools/compare_heldout.py --plant P --out DIR --json FILE``;
    a store of another sweep in ``DIR`` or a bad controller name is an error (exit 2)."""
    ap = argparse.ArgumentParser(prog="python tools/compare_heldout.py",
                                 description="held-out Monte Carlo of the comparison")
    ap.add_argument("--plant", required=True, choices=tuple(UNCERTAIN_KEYS))
    ap.add_argument("--controllers", default=",".join(FAIR_CONTROLLERS))
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--seeds", default="10-11")
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--json", required=True)
    args = ap.parse_args(argv)
    try:
        result = run_heldout(args.plant, args.controllers.split(","), args.out,
                             samples=args.samples, seeds=args.seeds,
                             duration=args.duration, workers=args.workers,
                             progress=lambda n: print("done", n, flush=True))
    except (OutputExistsError, SweepError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    result.update(samples=args.samples, seeds=args.seeds, duration=args.duration)
    with atomic_file(args.json) as fh:  # complete or not at all (hydroknee.outputs)
        fh.write(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
