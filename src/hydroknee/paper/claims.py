"""The paper's four claims about its study (docs/reproduction.md), decided from real runs.

Each claim is reduced to an explicit, numeric test on the runs' metrics. The
thresholds are the project's reading of the paper's words, stated here once:

- **C1** "all four constrained controllers track the desired rod displacement
  successfully without violating the constraint": each of ``sf``, ``of``,
  ``sf-nodob``, ``of-nodob`` runs to the end with no event, ``max |z1| < kb``, and
  tracks: its RMS error after the first second is below ``TRACKING_FRACTION * kb``.
- **C2** "state feedback has the smallest tracking error, output feedback a larger
  one": all four constrained runs complete, the settled RMS error of ``sf`` is the
  smallest of the four and that of ``of`` is larger than that of ``sf``.
- **C3** "without the disturbance observer the tracking performance deteriorates
  substantially": the observer cuts the settled RMS error by at least
  ``DOB_REDUCTION`` for both feedback types, ``rms(sf) <= (1 - DOB_REDUCTION)
  rms(sf-nodob)`` and likewise for ``of``.
- **C4** "without the BLF the constraint is violated before settling": each of
  ``sf-noblf``, ``of-noblf`` reaches ``|z1| >= kb`` and then settles, i.e. its
  ``|z1|`` over the last second of the run stays below ``kb``.

A run that stopped early counts against every claim that needs it to complete.
"""

from __future__ import annotations

import numpy as np

from ..tracking import TRACKING_FRACTION  # noqa: F401  (C1's criterion, re-exported)
#: Relative error reduction by the disturbance observer that C3 calls substantial.
DOB_REDUCTION = 0.3
#: Length of the final window in which C4 checks that the error has settled [s].
FINAL_WINDOW = 1.0

CONSTRAINED = ("sf", "of", "sf-nodob", "of-nodob")
UNCONSTRAINED = ("sf-noblf", "of-noblf")


def final_window_max(series: dict, window: float = FINAL_WINDOW) -> float | None:
    """``max |z1|`` over the last ``window`` seconds of a logged series [m]."""
    t = np.asarray(series["t"])
    if t.size == 0:
        return None
    sel = t >= t[-1] - window
    return float(np.max(np.abs(np.asarray(series["z1"])[sel])))


def _ok(metrics: dict) -> bool:
    return not metrics["stopped_early"]


def _rms(metrics: dict) -> float:
    value = metrics["rms_z1_settled"]
    return float("inf") if value is None or metrics["stopped_early"] else float(value)


def evaluate(metrics: dict[str, dict], final_max: dict[str, float | None]) -> dict:
    """Decide C1-C4 from the metrics of the six study runs.

    Parameters
    ----------
    metrics : dict
        Controller name to its metrics (:func:`hydroknee.sim.results.metrics_from`),
        for all six study controllers.
    final_max : dict
        Controller name to ``max |z1|`` over the last second (:func:`final_window_max`).

    Returns
    -------
    dict
        Claim id (``C1`` ... ``C4``) to ``{"statement", "held", "numbers", "why"}``.
    """
    kb = metrics["sf"]["kb"]
    out = {}

    # C1 -------------------------------------------------------------------------
    nums, fails = {}, []
    for name in CONSTRAINED:
        m = metrics[name]
        nums[name] = {"completed": _ok(m), "max_abs_z1": m["max_abs_z1"],
                      "rms_z1_settled": m["rms_z1_settled"],
                      "event": m["event"]["type"] if m["event"] else None,
                      "event_time": m["event"]["time"] if m["event"] else None}
        if not _ok(m):
            fails.append(f"{name} stopped at t = {m['event']['time']:.4g} s "
                         f"({m['event']['type']})")
        elif m["max_abs_z1"] >= kb:
            fails.append(f"{name} reached max|z1| = {m['max_abs_z1']:.4g} m >= kb")
        elif m["rms_z1_settled"] is None:
            fails.append(f"{name} has no settled error: the run ends at t = "
                         f"{m['simulated_time']:.4g} s, not after simulation.settle_time = "
                         f"{m['settle_time']:g} s")
        elif _rms(m) >= TRACKING_FRACTION * kb:
            fails.append(f"{name} settled RMS {_rms(m) * 1e3:.3g} mm >= "
                         f"{TRACKING_FRACTION * kb * 1e3:.3g} mm (does not track)")
    out["C1"] = {
        "statement": "all four constrained controllers track with |z1| < kb",
        "held": not fails, "numbers": nums,
        "why": "; ".join(fails) if fails else "all four completed, tracked and kept |z1| < kb",
    }

    # C2 -------------------------------------------------------------------------
    rms = {name: _rms(metrics[name]) for name in CONSTRAINED}
    stopped = [name for name in CONSTRAINED if not _ok(metrics[name])]
    sf_smallest = all(rms["sf"] <= rms[n] for n in CONSTRAINED)
    of_larger = rms["of"] > rms["sf"]
    held = bool(not stopped and sf_smallest and of_larger)
    unsettled = [name for name in CONSTRAINED if metrics[name]["rms_z1_settled"] is None]
    if stopped:
        why = f"{', '.join(stopped)} stopped early: no settled errors to compare"
    elif unsettled:
        held = False
        why = (f"{', '.join(unsettled)}: no settled error (the run ends before "
               "simulation.settle_time): nothing to compare")
    else:
        why = ("sf smallest and of larger" if held else
               f"sf smallest: {sf_smallest}, of > sf: {of_larger}")
    out["C2"] = {
        "statement": "state feedback has the smallest error, output feedback a larger one",
        "held": held, "numbers": {"rms_z1_settled": rms}, "why": why,
    }

    # C3 -------------------------------------------------------------------------
    ratios = {}
    for with_dob, without in (("sf", "sf-nodob"), ("of", "of-nodob")):
        a, b = rms[with_dob], rms[without]
        ratios[with_dob] = (a / b) if np.isfinite(a) and np.isfinite(b) and b > 0 else None
    held = all(r is not None and r <= 1.0 - DOB_REDUCTION for r in ratios.values())
    out["C3"] = {
        "statement": "without the disturbance observer the error grows substantially",
        "held": held,
        "numbers": {"rms_ratio_dob_over_nodob": ratios, "threshold": 1.0 - DOB_REDUCTION},
        "why": ", ".join(f"rms({k})/rms({k}-nodob) = "
                         + ("n/a" if r is None else f"{r:.3g}") for k, r in ratios.items()),
    }

    # C4 -------------------------------------------------------------------------
    nums, fails = {}, []
    for name in UNCONSTRAINED:
        m = metrics[name]
        fv = m["first_violation_time"]
        fin = final_max.get(name)
        nums[name] = {"first_violation_time": fv, "max_abs_z1": m["max_abs_z1"],
                      "final_window_max_abs_z1": fin, "completed": _ok(m)}
        if not _ok(m):
            fails.append(f"{name} stopped at t = {m['event']['time']:.4g} s")
        elif fv is None:
            fails.append(f"{name} never reached kb (max|z1| = {m['max_abs_z1']:.4g} m)")
        elif fin is None:
            fails.append(f"{name}: no last second after the violation to settle in")
        elif fin >= kb:
            fails.append(f"{name} did not settle (last-second max|z1| = {fin:.4g} m)")
    out["C4"] = {
        "statement": "without the BLF the error exceeds kb before settling",
        "held": not fails, "numbers": nums,
        "why": "; ".join(fails) if fails else "both violated kb, then settled below it",
    }
    return out


def reference_note(reference: dict) -> str:
    """For a table reference: that the claims are the paper's, decided on this reference
    (empty for the paper's sinusoid)."""
    if reference.get("kind") != "table":
        return ""
    return (f"**Reference: the table `{reference['file']}`, not the paper's sinusoid.** The "
            "claims C1-C4 are the paper's, made for its reference qd = 90 deg + 27 deg "
            "sin(2 pi t); here they are decided on this reference, which the paper did not "
            "study.")
