"""The `physical` preset's gains by a small grid (docs/exoskeleton.md, "The controllers on it"):
``python tools/physical_gains.py`` runs the PID's and the state feedback's grids on the preset,
each point validated (a point with a validation error is skipped), 2 s, seed 0, and
prints the best points by the settled RMS error. Not the fair search: a grid that picks
gains validation accepts under the preset's one sample of delay."""

from __future__ import annotations

import itertools
import sys
import warnings

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

#: The grids: controller -> list of gain sets.
GRIDS = {
    "pid": [{"controller.pid.kp": kp, "controller.pid.ki": f * kp * kp,
             "controller.pid.acceleration_feedforward": ka}
            for kp, f, ka in itertools.product([5, 10, 20, 40, 80, 160, 250], [0, 0.25, 1.0],
                                               [0, 3e-3, 1e-2, 3e-2])],
    "sf": [{"controller.backstepping.k1": k1, "controller.backstepping.k2": k2, "controller.backstepping.k3": k3}
           for k1, k2, k3 in itertools.product([20, 60, 150], [60, 150, 250], [100, 250])],
}


def evaluate(controller: str, gains: dict, horizon: float = 2.0) -> float | None:
    """The settled RMS error [m] of ``gains`` on the preset, None if validation refuses."""
    import hydroknee
    from hydroknee.scenario import load
    from hydroknee.validation import check

    sc = load(preset="physical", overrides={"simulation.duration": horizon, "simulation.seed": 0,
                                       **gains}).with_controller(controller)
    if any(p.severity == "error" for p in check(sc, [controller])):
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = hydroknee.simulate(sc, validate=False).metrics
    return None if m["stopped_early"] else m["rms_z1_settled"]


def main() -> int:
    for controller, grid in GRIDS.items():
        scored = [(cost, gains) for gains in grid
                  if (cost := evaluate(controller, gains)) is not None]
        scored.sort(key=lambda item: item[0])
        for cost, gains in scored[:3]:
            print(f"{controller}: {cost * 1e3:.4g} mm  {gains}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
