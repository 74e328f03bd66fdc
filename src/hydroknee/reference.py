"""Desired knee angle of section 4 and the desired rod motion it implies."""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from .plant.linkage import rod_from_angle


@kernel
def knee_reference_phase(s, c, w, q_mean, q_amp):
    """Desired knee angle and its derivatives from the phase ``s = sin(w t)``,
    ``c = cos(w t)`` (``w = 2 pi f`` [rad/s]); see :func:`knee_reference`."""
    return q_mean + q_amp * s, q_amp * w * c, -q_amp * w * w * s


@kernel
def knee_reference(t, q_mean, q_amp, freq):
    """Desired knee angle and its derivatives, ``qd = q_mean + q_amp sin(2 pi f t)``.

    Returns
    -------
    tuple of float
        ``(qd [rad], dqd/dt [rad/s], d2qd/dt2 [rad/s^2])``.
    """
    w = 2.0 * np.pi * freq
    return knee_reference_phase(np.sin(w * t), np.cos(w * t), w, q_mean, q_amp)


@kernel
def rod_reference_phase(s, c, w, q_mean, q_amp, d5, d6, d7, q_offset):
    """Desired rod motion from the reference's phase (see :func:`rod_reference`)."""
    qd, dqd, ddqd = knee_reference_phase(s, c, w, q_mean, q_amp)
    x1d, J, H = rod_from_angle(qd, d5, d6, d7, q_offset)
    return x1d, J * dqd, H * dqd * dqd + J * ddqd


@kernel
def rod_reference(t, q_mean, q_amp, freq, d5, d6, d7, q_offset):
    """Desired rod motion ``(x1d [m], dx1d/dt [m/s], d2x1d/dt2 [m/s^2])`` at time ``t``.

    Chain rule through the analytic Jacobian and Hessian of the linkage map.
    """
    w = 2.0 * np.pi * freq
    return rod_reference_phase(np.sin(w * t), np.cos(w * t), w, q_mean, q_amp,
                               d5, d6, d7, q_offset)
