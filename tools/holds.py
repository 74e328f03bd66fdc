"""The fair-tuned controllers of the physical plant holding the knee still: what the
comparison's sinusoid does not show (docs/comparison.md, "Holding still").

``python tools/holds.py --record docs/comparison/holds-physical.json`` runs each controller
of :data:`CONTROLLERS` with its tuned gains (the ``physical-<controller>`` presets) on a
constant reference at each knee angle of :data:`ANGLES_DEG` (``reference.amplitude = 0``)
with the disturbance off, :data:`DURATION` s from rest on the reference (the metrics
after :data:`SETTLE` s), seed 0, and
writes their metrics as a record; ``python tools/holds.py docs/comparison.md`` writes
the page's table from that record. ``tests/experiments/test_holds.py`` checks the
table against the record and re-runs entries of the record.

With the reference still, any sustained motion is the loop's own: the chatter metrics
(the rod velocity above ``simulation.chatter_frequency``, its RMS and peak frequency) and
the settled error measure it. (The ``limit_cycle`` flag compares the chatter with the
reference's velocity, which is zero here, so it is not the measure of a hold.)
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee.outputs import atomic_file
from tools.pages import REPO_ROOT, rewrite_pages

#: The record the table is written from.
RECORD = REPO_ROOT / "docs" / "comparison" / "holds-physical.json"
#: The controllers held, as the comparison names them: the fair-tuned ones (without the
#: duplicates: sf-dbi is sf's run on the zero-lapped valve, sf-noblf the same law without
#: the barrier), and sf and the PID with the physical preset's own gains (NAME@physical).
CONTROLLERS = ("sf", "of", "pid", "ladrc", "smc", "sf@physical", "pid@physical")
#: The knee angles held [deg]: the reference's ends (90 +- 27 deg) and two between them.
ANGLES_DEG = (63.0, 81.0, 99.0, 117.0)
#: Each hold's horizon [s], and the start of its settled window [s]: the metrics are
#: those of the last two seconds, long after the start from rest.
DURATION = 4.0
SETTLE = 2.0
#: The metrics recorded (and shown), with their units.
METRICS = {"rms_z1_settled": "m", "max_abs_z1_settled": "m",
           "chatter_velocity_rms": "m/s", "chatter_peak_frequency": "Hz", "max_abs_u": "V"}


def hold_overrides(angle_deg: float) -> dict[str, object]:
    """The keys a hold sets on the tuned preset: a constant reference at ``angle_deg``,
    no disturbance, the horizon."""
    return {"reference.amplitude": 0.0, "reference.mean_angle": math.radians(angle_deg),
            "disturbance.scale": 0.0, "simulation.duration": DURATION,
            "simulation.settle_time": SETTLE, "simulation.seed": 0}


def preset_of(controller: str) -> tuple[str, str]:
    """``(preset, controller)`` of an entry, as ``hydroknee compare`` reads it: ``NAME``
    with its tuned preset ``physical-NAME``, ``NAME@PRESET`` with ``PRESET``'s gains."""
    from hydroknee.experiments.compare import tuned_preset
    from hydroknee.experiments.entries import split_name

    return tuned_preset("physical", controller), split_name(controller)[0]


def run_hold(controller: str, angle_deg: float) -> dict[str, float | None]:
    """One hold's metrics (:data:`METRICS`), validated as ``hydroknee simulate`` does."""
    from hydroknee import presets, simulate
    from hydroknee.params import with_controller
    from hydroknee.scenario import apply_overrides

    preset, name = preset_of(controller)
    cfg = with_controller(apply_overrides(presets.get(preset), hold_overrides(angle_deg)),
                          name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the physical preset's validation warnings
        metrics = simulate(cfg).metrics
    if metrics["event"] is not None:
        raise RuntimeError(f"{controller} at {angle_deg} deg stopped: {metrics['event']}")
    return {k: metrics[k] for k in METRICS}


def record() -> dict:
    """Every hold of :data:`CONTROLLERS` x :data:`ANGLES_DEG`, as the record."""
    from hydroknee.provenance import environment

    return {"plant": "physical", "presets": {c: preset_of(c)[0] for c in CONTROLLERS},
            "angles_deg": list(ANGLES_DEG), "duration": DURATION, "settle_time": SETTLE,
            "seed": 0,
            "disturbance": "off", "environment": environment(), "units": METRICS,
            "holds": [{"controller": c, "angle_deg": a, **run_hold(c, a)}
                      for c in CONTROLLERS for a in ANGLES_DEG]}


def _um(value: float | None) -> str:
    from hydroknee.fmt import sig

    return "-" if value is None else sig(value * 1e6)


def table(rec: dict) -> str:
    """The page's table: per controller and angle the settled RMS and largest error [µm],
    the chatter RMS [mm/s] and its peak frequency [Hz]."""
    from hydroknee.fmt import sig

    lines = ["| controller | knee angle [deg] | settled RMS error [µm] | largest settled "
             "\\|z1\\| [µm] | chatter RMS [mm/s] | chatter peak [Hz] |",
             "|---|---|---|---|---|---|"]
    for h in rec["holds"]:
        chatter = h["chatter_velocity_rms"]
        peak = h["chatter_peak_frequency"]
        lines.append(f"| {h['controller']} | {sig(h['angle_deg'])} | "
                     f"{_um(h['rms_z1_settled'])} | {_um(h['max_abs_z1_settled'])} | "
                     f"{'-' if chatter is None else sig(chatter * 1e3)} | "
                     f"{'-' if peak is None else sig(peak)} |")
    return "\n".join(lines)


def doc_tables(path: Path = RECORD) -> dict[str, str]:
    """The page's block, from the record."""
    return {"comparison:holds-physical": table(json.loads(Path(path).read_text()))}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the physical plant's holds into a record, or write the page's table from it."""
    ap = argparse.ArgumentParser(prog="python tools/holds.py",
                                 description=main.__doc__.splitlines()[0])
    ap.add_argument("pages", type=Path, nargs="*", help="pages whose table to rewrite")
    ap.add_argument("--record", type=Path, help="run the holds and write this record")
    args = ap.parse_args(argv)
    if args.record is None and not args.pages:
        ap.error("give --record to run the holds, or pages to rewrite")
    if args.record is not None:
        rec = record()
        with atomic_file(args.record) as fh:  # complete or not at all (hydroknee.outputs)
            fh.write(json.dumps(rec, indent=1) + "\n")
        print(f"wrote {args.record}")
    if args.pages:
        lines, _ = rewrite_pages(args.pages, doc_tables(args.record or RECORD))
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
