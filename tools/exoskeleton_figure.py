"""The figure of docs/exoskeleton.md: the leg's conventions and the equivalent mass.

``python tools/exoskeleton_figure.py`` writes ``docs/figures/exoskeleton/leg.png``:
left, the thigh pitched ``theta_t`` from the downward vertical, the shank at the knee
angle ``q`` (``pi`` straight), its angle ``phi = theta_t + q - pi`` from the vertical,
gravity's torque and the rod; right, the moment arm ``r(q) = dx1/dq`` of the default
linkage and the leg's equivalent mass ``J/r^2 + m_rod`` over the linkage's reach, the
paper's 90 +- 27 deg marked.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hydroknee.params import Config  # noqa: E402
from hydroknee.plant.leg import MIN_ARM, arm_at  # noqa: E402
from hydroknee.plant.linkage import geometry  # noqa: E402

OUT = Path("docs/figures/exoskeleton/leg.png")


def main() -> None:
    cfg = Config(plant={"load": "leg", "mass": 1.0})
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.2))
    th, q = math.radians(70.0), math.radians(140.0)  # an example posture: phi = 30 deg
    phi = th + q - math.pi
    knee = np.array([0.0, 0.0])
    hip = knee - 0.45 * np.array([math.sin(th), -math.cos(th)])  # thigh up to the hip
    ankle = knee + 0.43 * np.array([math.sin(phi), -math.cos(phi)])
    ax.plot(*zip(hip, knee), "k-", lw=4, label="thigh")
    ax.plot(*zip(knee, ankle), "C0-", lw=4, label="shank + foot")
    ax.plot([0, 0], [0.05, -0.5], "k:", lw=1)
    ax.plot([hip[0], hip[0]], [hip[1], hip[1] - 0.3], "k:", lw=1)
    ax.annotate("θt", (hip[0] + 0.03, hip[1] - 0.2))
    ax.annotate("φ = θt + q − π", (0.05, -0.3))
    ax.annotate("q (π: straight)", (0.03, 0.06))
    ax.annotate("", xy=(ankle[0] + 0.1, ankle[1]), xytext=ankle,
                arrowprops=dict(arrowstyle="->", color="C3"))
    ax.annotate("+q: extension", (ankle[0] + 0.02, ankle[1] + 0.03), color="C3")
    com = knee + 0.24 * np.array([math.sin(phi), -math.cos(phi)])
    ax.plot(*com, "o", color="C1")
    ax.annotate("m at d\nτg = −m g d sin φ", (com[0] + 0.04, com[1]), color="C1")
    ax.plot(*knee, "ko")
    ax.set_aspect("equal")
    ax.set_xlim(-0.6, 0.6)
    ax.set_ylim(-0.6, 0.45)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title("conventions (the thigh's forward direction to the right)")
    ax.legend(loc="upper right", fontsize=8)
    g = geometry(cfg.kinematics)
    lo, hi = g.angle_range
    qs = np.linspace(lo + 1e-3, hi - 1e-3, 600)
    r = arm_at(qs, g)
    bx.plot(np.degrees(qs), 1e3 * r, "C0", label="r(q) = dx1/dq [mm/rad]")
    bx.axhline(1e3 * MIN_ARM, color="C0", ls=":", lw=1, label="validation's bound on r")
    bx.set_xlabel("knee angle q [deg]")
    bx.set_ylabel("r [mm/rad]")
    cx = bx.twinx()
    cx.semilogy(np.degrees(qs), cfg.leg.inertia / r ** 2 + cfg.plant.mass, "C1",
                label="J/r² + m_rod [kg]")
    cx.set_ylabel("equivalent mass at the rod [kg]")
    bx.axvspan(63, 117, color="0.9", label="paper's 90 ± 27 deg")
    bx.legend(loc="upper left", fontsize=8)
    cx.legend(loc="upper right", fontsize=8)
    bx.set_title("the default linkage and leg (0.399 kg m², 1 kg rod)")
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=110)


if __name__ == "__main__":
    main()
