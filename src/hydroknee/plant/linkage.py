"""Knee linkage kinematics, eqs (11)-(12).

``q = q1 + q3 + q2(x1)`` with ``q2 = arccos((d5^2 + d6^2 - (d7 + x1)^2) / (2 d5 d6))``:
the knee, the thigh mount and the shank mount form a triangle with sides ``d5``
(knee to thigh mount), ``d6`` (knee to shank mount) and the actuator length
``L = d7 + x1``. The paper's ``d5 = 12 cm`` ("the length of the piston rod")
contradicts (12); the reconstruction derives ``d5 = hypot(d1, d2)``,
``d6 = hypot(d3, d4)``, ``q1 = atan(d1/d2)``, ``q3 = atan(d4/d3)``. ``d7``, the actuator length at
``x1 = 0``, is a length of the mechanism (``kinematics.d7``), so that a different
reference never moves it; :func:`d7_for_extension` derives a ``d7`` that puts the rod
at a chosen displacement at a chosen knee angle (the default is ``L(117 deg) - 8 mm``,
see ``docs/reconstruction.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import kernel
from ..params import LinkageParams


@dataclass(frozen=True)
class Geometry:
    """Resolved linkage constants of eqs (11)-(12).

    Attributes
    ----------
    d5, d6 : float
        Knee-to-thigh-mount and knee-to-shank-mount distances [m].
    d7 : float
        Actuator length at ``x1 = 0`` [m].
    q1, q3 : float
        Constant angles of eq (11) [rad].
    """

    d5: float
    d6: float
    d7: float
    q1: float
    q3: float

    @property
    def q_offset(self) -> float:
        """``q1 + q3`` [rad]."""
        return self.q1 + self.q3

    @property
    def length_range(self) -> tuple[float, float]:
        """Actuator lengths the triangle can take, ``(|d5 - d6|, d5 + d6)`` [m]."""
        return abs(self.d5 - self.d6), self.d5 + self.d6

    @property
    def angle_range(self) -> tuple[float, float]:
        """Knee angles the linkage can reach, ``(q1 + q3, q1 + q3 + pi)`` [rad]."""
        return self.q_offset, self.q_offset + np.pi

    @property
    def rod_range(self) -> tuple[float, float]:
        """Rod displacements ``x1`` within the linkage's reach [m]."""
        lo, hi = self.length_range
        return lo - self.d7, hi - self.d7


@kernel
def actuator_length(q, d5, d6, q_offset):
    """Actuator length ``L(q) = d7 + x1`` from the knee angle, inverse of (12) [m]."""
    q2 = q - q_offset  # (11)
    return np.sqrt(d5 * d5 + d6 * d6 - 2.0 * d5 * d6 * np.cos(q2))  # (12)


@kernel
def rod_from_angle(q, d5, d6, d7, q_offset):
    """Rod displacement ``x1`` and its first two derivatives with respect to ``q``.

    Parameters
    ----------
    q : float or ndarray
        Knee angle [rad], within ``(q1 + q3, q1 + q3 + pi)``.
    d5, d6, d7 : float
        Linkage lengths [m].
    q_offset : float
        ``q1 + q3`` [rad].

    Returns
    -------
    tuple
        ``(x1 [m], dx1/dq [m/rad], d2x1/dq2 [m/rad^2])``, the analytic Jacobian and
        Hessian of the map of eqs (11)-(12).
    """
    q2 = q - q_offset  # (11)
    L = actuator_length(q, d5, d6, q_offset)  # (12)
    dL = d5 * d6 * np.sin(q2) / L
    d2L = (d5 * d6 * np.cos(q2) - dL * dL) / L
    return L - d7, dL, d2L


@kernel
def angle_from_rod(x1, d5, d6, d7, q_offset):
    """Knee angle ``q`` from the rod displacement ``x1``, eqs (11)-(12) [rad].

    The caller guarantees the reach, ``|d5 - d6| <= d7 + x1 <= d5 + d6``; use
    :func:`knee_angle` for a checked version. The arccos argument is clipped to
    [-1, 1] so that round-off at the ends of the reach cannot produce NaN.
    """
    L = d7 + x1
    arg = (d5 * d5 + d6 * d6 - L * L) / (2.0 * d5 * d6)
    return q_offset + np.arccos(np.minimum(np.maximum(arg, -1.0), 1.0))  # (11), (12)


@kernel
def arm_terms(L, k, inv_2k, sq):
    """The linkage's moment arm at the actuator length ``L = d7 + x1`` [m], eqs (11)-(12),
    from the packed constants ``k = d5 d6`` [m^2], ``inv_2k = 1 / (2 d5 d6)`` [1/m^2] and
    ``sq = d5^2 + d6^2`` [m^2] (``p[LINK_K]``, ``p[LINK_INV_2K]``, ``p[LINK_SQ]``).

    ``cos q2 = (d5^2 + d6^2 - L^2) / (2 d5 d6)``, ``sin q2 >= 0`` (``q2`` in
    ``[0, pi]``), ``r = dx1/dq = dL/dq = d5 d6 sin q2 / L`` and
    ``r' = d2x1/dq2 = (d5 d6 cos q2 - r^2) / L``, as in :func:`rod_from_angle`: one
    division (``1 / L``), one square root, no arccos. ``r^2 = (d5 d6 / L)^2 sin^2 q2``
    and ``r'`` are taken from ``sin^2 q2 = 1 - cos^2 q2``, so that they do not wait for
    the root. The caller guarantees the reach (``|d5 - d6| < L < d5 + d6``).

    Returns
    -------
    tuple of float
        ``(cos q2 [-], sin q2 [-], r [m/rad], r^2 [m^2/rad^2], r' [m/rad^2])``.
    """
    inv_L = 1.0 / L
    c = (sq - L * L) * inv_2k  # (12)
    s2 = max(1.0 - c * c, 0.0)
    s = np.sqrt(s2)
    k_L = k * inv_L
    r2 = k_L * k_L * s2
    return c, s, k_L * s, r2, (k * c - r2) * inv_L


@kernel
def linkage_arm(x1, d5, d6, d7):
    """The linkage's moment arm at the rod displacement ``x1`` [m], eqs (11)-(12):
    :func:`arm_terms` at ``L = d7 + x1`` with the constants of the lengths ``d5``,
    ``d6``, ``d7`` [m] (the kernels read them packed).

    Returns
    -------
    tuple of float
        ``(cos q2 [-], sin q2 [-], r [m/rad], r' [m/rad^2])``.
    """
    k = d5 * d6
    c, s, r, _, dr = arm_terms(d7 + x1, k, 0.5 / k, d5 * d5 + d6 * d6)
    return c, s, r, dr


def _triangle(linkage: LinkageParams) -> tuple[float, float, float, float]:
    """``(d5, d6, q1, q3)`` from the lengths d1-d4 (the reconstruction of (11)-(12))."""
    d5 = float(np.hypot(linkage.d1, linkage.d2))
    d6 = float(np.hypot(linkage.d3, linkage.d4))
    q1 = float(np.arctan(linkage.d1 / linkage.d2))
    q3 = float(np.arctan(linkage.d4 / linkage.d3))
    return d5, d6, q1, q3


def geometry(linkage: LinkageParams) -> Geometry:
    """Resolve the linkage constants of (11)-(12) from the lengths d1-d4 and d7.

    Parameters
    ----------
    linkage : LinkageParams
        Lengths d1-d4 and the actuator length at ``x1 = 0``, d7 [m].

    Returns
    -------
    Geometry
    """
    d5, d6, q1, q3 = _triangle(linkage)
    return Geometry(d5=d5, d6=d6, d7=float(linkage.d7), q1=q1, q3=q3)


def d7_for_extension(linkage: LinkageParams, knee_angle: float, extension: float) -> float:
    """The ``d7`` that puts the rod at ``extension`` when the knee is at ``knee_angle``.

    ``d7 = L(knee_angle) - extension`` with the actuator length ``L`` of (12) for the
    lengths d1-d4 of ``linkage`` (its own d7 is not read). The default
    ``kinematics.d7`` is ``d7_for_extension(LinkageParams(), radians(117), 0.008)``:
    the rod at +8 mm at the largest knee angle of the paper's reference, which keeps
    chamber s at least 4.6 cm^3 over the study.

    Parameters
    ----------
    linkage : LinkageParams
        Lengths d1-d4 [m].
    knee_angle : float
        Knee angle at which the rod displacement is prescribed [rad].
    extension : float
        Rod displacement ``x1`` there [m].

    Returns
    -------
    float
        ``d7`` [m] (not checked for sign: a non-positive value means no such mounting).
    """
    d5, d6, q1, q3 = _triangle(linkage)
    return float(actuator_length(knee_angle, d5, d6, q1 + q3)) - extension


class ReachError(ValueError):
    """A knee angle or rod displacement outside the linkage's reach."""


#: Relative slack at the ends of the reach: a value that misses an end by round-off
#: (a few ulp of the range) is taken as the end itself.
REACH_SLACK = 1e-12


def _outside(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    slack = REACH_SLACK * max(1.0, hi - lo)
    return (values < lo - slack) | (values > hi + slack) | ~np.isfinite(values)


def rod_position(knee_angle, geom: Geometry):
    """Rod displacement [m] for knee angle(s) [rad], checked against the reach.

    Raises
    ------
    ReachError
        If an angle is outside ``geom.angle_range`` (by more than round-off,
        :data:`REACH_SLACK`).
    """
    q = np.asarray(knee_angle, dtype=float)
    lo, hi = geom.angle_range
    out = _outside(q, lo, hi)
    if np.any(out):
        bad = q[out].flat[0]
        raise ReachError(
            f"knee angle {np.degrees(bad):.6g} deg is outside the linkage's reach "
            f"[{np.degrees(lo):.6g}, {np.degrees(hi):.6g}] deg"
        )
    x1, _, _ = rod_from_angle(q, geom.d5, geom.d6, geom.d7, geom.q_offset)
    return x1


def knee_angle(rod_position, geom: Geometry):
    """Knee angle(s) [rad] for rod displacement(s) [m], checked against the reach.

    Raises
    ------
    ReachError
        If a displacement is outside ``geom.rod_range`` (by more than round-off,
        :data:`REACH_SLACK`).
    """
    x1 = np.asarray(rod_position, dtype=float)
    lo, hi = geom.rod_range
    out = _outside(x1, lo, hi)
    if np.any(out):
        bad = x1[out].flat[0]
        raise ReachError(
            f"rod displacement {bad:.6g} m is outside the linkage's reach [{lo:.6g}, {hi:.6g}] m"
        )
    return angle_from_rod(x1, geom.d5, geom.d6, geom.d7, geom.q_offset)
