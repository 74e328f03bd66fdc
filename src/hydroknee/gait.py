"""The shipped example of a recorded reference: a synthetic, gait-like knee trajectory.

It is not a measurement. It is four harmonics of the gait cycle whose coefficients
were chosen to give the features of level walking: a loading-response flexion of about
17 deg near 20 % of the cycle (stance), extension to about 4 deg near 42 %, and the
swing flexion of about 60 deg near 73 %. With the phase ``phi = t / T`` and the cycle
``T = 1.1 s``, the knee flexion is

    theta(phi) = 22.2 - 1.7 cos(2 pi phi) - 19.9 sin(2 pi phi)
                 - 14.7 cos(4 pi phi) + 6.0 sin(4 pi phi)
                 - 0.3 cos(6 pi phi) + 2.5 sin(6 pi phi)
                 - 0.3 cos(8 pi phi)   [deg].

``scenarios/gait/synthetic_gait.csv`` tabulates it as a motion-capture export would:
at 100 Hz over one cycle (the last row, at ``t = T``, closes it), rounded to 0.01 deg.
:func:`write_table` writes that file; nothing is downloaded.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .outputs import atomic_file

#: Length of the gait cycle [s].
CYCLE = 1.1
#: Sample rate of the shipped table [Hz].
RATE = 100.0
#: ``(mean, [(a_k, b_k) for k = 1..4])`` of the formula [deg].
COEFFICIENTS = (22.2, ((-1.7, -19.9), (-14.7, 6.0), (-0.3, 2.5), (-0.3, 0.0)))
#: Decimals of the shipped table's angles.
DECIMALS = 2


def knee_flexion(t, cycle: float = CYCLE):
    """The synthetic knee flexion at times ``t`` [s] (the formula above) [deg]."""
    phi = np.asarray(t, dtype=float) / cycle
    mean, harmonics = COEFFICIENTS
    out = np.full_like(phi, mean)
    for k, (a, b) in enumerate(harmonics, start=1):
        out = out + a * np.cos(2 * math.pi * k * phi) + b * np.sin(2 * math.pi * k * phi)
    return out


def table_rows() -> tuple[np.ndarray, np.ndarray]:
    """``(time [s], knee flexion [deg])`` of the shipped table: one cycle at
    :data:`RATE`, both ends included, angles rounded to :data:`DECIMALS` decimals."""
    n = int(round(CYCLE * RATE))
    t = np.arange(n + 1) / RATE
    return t, np.round(knee_flexion(t), DECIMALS)


def write_table(path: str | os.PathLike) -> None:
    """Write the shipped table (``scenarios/gait/synthetic_gait.csv``) to ``path``."""
    t, q = table_rows()
    lines = ["# Synthetic gait-like knee flexion, NOT a measurement (hydroknee.gait):",
             "# theta = 22.2 - 1.7 cos(2 pi phi) - 19.9 sin(2 pi phi) - 14.7 cos(4 pi phi)",
             "#         + 6.0 sin(4 pi phi) - 0.3 cos(6 pi phi) + 2.5 sin(6 pi phi)",
             "#         - 0.3 cos(8 pi phi) [deg], phi = t / 1.1 s; 100 Hz, 0.01 deg.",
             "time,knee_flexion"]
    lines += [f"{ti:.2f},{qi:.{DECIMALS}f}" for ti, qi in zip(t, q)]
    with atomic_file(path) as f:  # complete or not at all (hydroknee.outputs)
        f.write("\n".join(lines) + "\n")


def smoothing_effect(scenario, smoothings=(0.0, 0.002, 0.003, 0.005, 0.01, 0.05),
                     samples: int = 20001) -> list[dict]:
    """How ``reference.smoothing`` moves the peak acceleration of the shipped table.

    The oracle is the formula itself: its derivatives are exact sums of harmonics. For
    each smoothing of the table (``scenario``'s reference with ``reference.smoothing``
    replaced) over one cycle: the peak |qd''| [deg/s^2], the largest error of qd'' and
    of qd against the formula's (plus ``reference.offset``) [deg/s^2, deg], and the
    peak |qd'| [deg/s].
    """
    from .reference_table import knee_reference_series

    ref = scenario.reference
    t = np.linspace(0.0, CYCLE, samples)
    mean, harmonics = COEFFICIENTS
    d1 = np.zeros_like(t)
    d2 = np.zeros_like(t)
    for k, (a, b) in enumerate(harmonics, start=1):
        w = 2 * math.pi * k / CYCLE
        d1 += w * (-a * np.sin(w * t) + b * np.cos(w * t))
        d2 += -w * w * (a * np.cos(w * t) + b * np.sin(w * t))
    rows = [{"smoothing": None, "peak_acceleration": float(np.max(np.abs(d2))),
             "acceleration_error": 0.0, "angle_error": 0.0,
             "peak_speed": float(np.max(np.abs(d1)))}]
    for s in smoothings:
        q, dq, ddq = knee_reference_series(ref.model_copy(update={"smoothing": s}), t)
        rows.append({"smoothing": s,
                     "peak_acceleration": float(np.max(np.abs(np.degrees(ddq)))),
                     "acceleration_error": float(np.max(np.abs(np.degrees(ddq) - d2))),
                     "angle_error": float(np.max(np.abs(np.degrees(q) - knee_flexion(t)
                                                        - ref.offset))),
                     "peak_speed": float(np.max(np.abs(np.degrees(dq))))})
    return rows


def smoothing_table(rows: list[dict]) -> str:
    """:func:`smoothing_effect` as the Markdown table of docs/your-exoskeleton.md."""
    lines = ["| reference.smoothing [deg] | peak qd'' [deg/s^2] | max error of qd'' "
             "[deg/s^2] | max error of qd [deg] | peak qd' [deg/s] |",
             "|---|---|---|---|---|"]
    for r in rows:
        name = "the formula" if r["smoothing"] is None else f"{r['smoothing']:g}"
        lines.append(f"| {name} | {r['peak_acceleration']:.0f} | "
                     f"{r['acceleration_error']:.0f} | {r['angle_error']:.4f} | "
                     f"{r['peak_speed']:.1f} |")
    return "\n".join(lines) + "\n"


__all__ = ["CYCLE", "RATE", "COEFFICIENTS", "DECIMALS", "knee_flexion", "table_rows",
           "write_table", "smoothing_effect", "smoothing_table"]
