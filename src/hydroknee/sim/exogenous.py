"""What the closed loop reads of time alone: the reference's rod motion (section 4's
sinusoid or a table) through the linkage, and the disturbances' periodic parts.
:func:`reference_at` is the one evaluation of the reference that every law reads."""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from .. import layout as L
from ..disturbance import periodic_disturbances_phase
from ..plant.linkage import rod_from_angle
from ..reference import rod_reference_phase
from ..reference_table import table_knee_reference


@kernel
def rod_reference_table(t, p):
    """Desired rod motion ``(x1d [m], dx1d/dt [m/s], d2x1d/dt2 [m/s^2])`` of a table
    reference (``p[REF_KIND] = REF_TABLE``): the spline at ``p[REF_BASE:]``
    (:func:`hydroknee.reference_table.table_knee_reference`) through the linkage map,
    by the chain rule with its analytic Jacobian and Hessian."""
    qd, dqd, ddqd = table_knee_reference(t, p, L.REF_BASE, int(p[L.REF_N]), p[L.REF_T0],
                                         p[L.REF_PERIOD])
    x1d, J, H = rod_from_angle(qd, p[L.D5], p[L.D6], p[L.D7], p[L.Q_OFF])
    return x1d, J * dqd, H * dqd * dqd + J * ddqd


@kernel
def disturbances_at(t, p):
    """The disturbances' periodic parts at time ``t``: ``(fd without its random term, fe)``
    [m/s^2] (the plant's only time input between samples)."""
    w = 2.0 * np.pi * p[L.DIST_FREQ]
    return periodic_disturbances_phase(np.sin(w * t), np.cos(w * t), p[L.DIST_SCALE],
                                       p[L.FD_SIN], p[L.FD_COS], p[L.FD_CONST], p[L.FE_SIN],
                                       p[L.FE_COS], p[L.FE_CONST])


@kernel
def human_torque(t, p):
    """The human's knee torque at time ``t`` [N m]: 0 without a table
    (``p[HUMAN_KIND] = HUMAN_NONE``), else its spline at ``p[HUMAN_BASE:]``
    (:mod:`hydroknee.human_table`)."""
    if p[L.HUMAN_KIND] != L.HUMAN_TABLE:
        return 0.0
    th, _, _ = table_knee_reference(t, p, int(p[L.HUMAN_BASE]), int(p[L.HUMAN_N]),
                                    p[L.HUMAN_T0], p[L.HUMAN_PERIOD])
    return th


@kernel
def exogenous(t, p):
    """Signals that depend on time only: ``(x1d, dx1d, fd without its random term, fe)``.

    The reference (section 4's sinusoid, or a table) through the linkage map, and the
    disturbances' periodic parts; the kernel evaluates them once per distinct stage
    time. When the sinusoid and the disturbances have the same frequency (as in the
    paper) they share one evaluation of the phase.
    """
    if p[L.REF_KIND] == L.REF_TABLE:
        x1d, dx1d, _ = rod_reference_table(t, p)
        fd0, fe = disturbances_at(t, p)
        return x1d, dx1d, fd0, fe
    w = 2.0 * np.pi * p[L.Q_FREQ]
    s = np.sin(w * t)
    c = np.cos(w * t)
    x1d, dx1d, _ = rod_reference_phase(s, c, w, p[L.Q_MEAN], p[L.Q_AMP],
                                       p[L.D5], p[L.D6], p[L.D7], p[L.Q_OFF])
    if p[L.DIST_FREQ] != p[L.Q_FREQ]:
        w = 2.0 * np.pi * p[L.DIST_FREQ]
        s = np.sin(w * t)
        c = np.cos(w * t)
    fd0, fe = periodic_disturbances_phase(s, c, p[L.DIST_SCALE], p[L.FD_SIN], p[L.FD_COS],
                                          p[L.FD_CONST], p[L.FE_SIN], p[L.FE_COS],
                                          p[L.FE_CONST])
    return x1d, dx1d, fd0, fe


@kernel
def reference_at(t, p):
    """Desired rod motion ``(x1d [m], dx1d/dt [m/s], d2x1d/dt2 [m/s^2])`` at time ``t``.

    The one evaluation of the reference that every law reads: section 4's sinusoid
    (``p[REF_KIND] = REF_SINE``) through the linkage map by the chain rule
    (:func:`hydroknee.reference.rod_reference_phase`), or a table's spline
    (:func:`rod_reference_table`). :func:`exogenous` evaluates the same functions for
    the plant's time inputs, sharing the sinusoid's phase with the disturbances.
    """
    if p[L.REF_KIND] == L.REF_TABLE:
        return rod_reference_table(t, p)
    w = 2.0 * np.pi * p[L.Q_FREQ]
    return rod_reference_phase(np.sin(w * t), np.cos(w * t), w, p[L.Q_MEAN], p[L.Q_AMP],
                               p[L.D5], p[L.D6], p[L.D7], p[L.Q_OFF])


__all__ = ["rod_reference_table", "disturbances_at", "human_torque", "exogenous", "reference_at"]
