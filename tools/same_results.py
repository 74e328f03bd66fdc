"""Whether two source trees give the same runs, bit for bit.

``python tools/same_results.py BASE_SRC NEW_SRC`` runs a set of presets and controllers
(the paper's, the physical-2026a plant's with friction, cavitation and air, continuous
control, a table reference, the baselines) once with each tree on ``PYTHONPATH``, each
in its own process, and compares every logged series, the final state and every metric
with ``numpy.array_equal``. Exit 0 when all are equal, 1 otherwise. A check for a change
that must not move results (``git worktree add --detach /tmp/base <commit>`` gives the
base tree).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

#: (preset, controller, {key: value}, duration [s])
CASES = [
    ("paper", "sf", {}, 0.5),
    ("paper", "of", {}, 0.5),
    ("paper", "sf", {"controller.sample_period": 0.0}, 0.2),
    ("retuned", "sf-dbi", {}, 0.5),
    ("calibrated", "of-nodob", {}, 0.5),
    ("physical-2026a", "sf", {}, 0.5),
    ("physical-2026a", "of", {}, 0.5),
    ("physical-2026a", "pid", {}, 0.5),
    ("physical-2026a", "ladrc", {}, 0.5),
    ("physical-2026a", "smc", {"controller.delay_samples": 1}, 0.5),
    ("physical-2026a", "sf", {"plant.air_fraction": 0.01, "plant.min_pressure": 2e3}, 0.5),
    ("paper", "sf", {"reference.kind": "table", "reference.angle_column": "knee_flexion",
                     "reference.file": "scenarios/gait/synthetic_gait.csv",
                     "reference.offset": 60.0, "initial.rod_position": "reference"}, 0.5),
]

_RUN = r"""
import json, sys, numpy as np, hydroknee
from hydroknee.scenario import load
cases = json.loads(sys.argv[1]); out = {}
for i, (preset, ctrl, sets, duration) in enumerate(cases):
    sets = dict(sets, **{"simulation.duration": duration})
    sc = load(preset=preset, overrides=sets)
    r = hydroknee.simulate(sc.with_controller(ctrl))
    arrays = {f"{i}:{k}": np.asarray(v) for k, v in r.series.items()}
    arrays[f"{i}:final"] = np.asarray(r.final_state)
    m = {k: v for k, v in r.metrics.items() if k not in ("wall_time", "elapsed")}
    arrays[f"{i}:metrics"] = np.frombuffer(json.dumps(m, sort_keys=True, default=str).encode(), np.uint8)
    out.update(arrays)
np.savez(sys.argv[2], **out)
"""


def run(src: str, out: Path) -> None:
    env = dict(os.environ, PYTHONPATH=src)
    subprocess.run([sys.executable, "-c", _RUN, json.dumps(CASES), str(out)], env=env,
                   check=True)


def main(base: str, new: str) -> int:
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        a, b = Path(tmp) / "base.npz", Path(tmp) / "new.npz"
        run(base, a)
        run(new, b)
        A, B = np.load(a), np.load(b)
        bad = sorted(set(A.files) ^ set(B.files))
        bad += [k for k in A.files if k in B.files and not np.array_equal(A[k], B[k])]
    print(f"{len(A.files)} arrays compared")
    for i, case in enumerate(CASES):
        diff = [k for k in bad if k.split(":")[0] == str(i)]
        print(("DIFFERENT " + ", ".join(diff)) if diff else "same     ", case)
    return 1 if bad else 0


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("base", help="the base tree's src directory (PYTHONPATH)")
    parser.add_argument("new", help="the changed tree's src directory")
    args = parser.parse_args()
    sys.exit(main(args.base, args.new))
