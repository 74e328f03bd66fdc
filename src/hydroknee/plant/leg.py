"""The leg as the load (``plant.load = "leg"``): the shank, the foot and the exoskeleton's
shank link about the knee, driven through the linkage (11)-(12).

Conventions (docs/exoskeleton.md): the knee angle ``q`` [rad] is ``pi``
for a straight leg and grows with extension; the thigh is pitched ``theta_t`` forward
from the downward vertical (``[leg] thigh_pitch``: 0 standing, ``pi/2`` seated); torques
``> 0`` act in ``+q``; a rod force ``F > 0`` extends the rod; ``r(q) = dx1/dq > 0``
within the reach; the human's torque ``> 0`` extends.

- (G1) the shank's angle from the downward vertical, ``phi = theta_t + q - pi``
- (G2) gravity's torque, ``tau_g = -m g d sin(phi)``
- (G3) the passive elastic moment,
  ``tau_el = A_f exp(-B_f (q - Q_f)) - A_e exp(-B_e (Q_e - q))``
- (G4) the knee, ``J q'' = (F - m_rod x1'') r + tau_g + tau_el - b q' + tau_h``
- (G5) the same in the rod's coordinate, with ``x1' = r q'`` and
  ``x1'' = r q'' + r' q'^2``: ``m_eq x1'' = F + (tau_g + tau_el - b q' + tau_h) / r
  + J r' q'^2 / r^2``, ``m_eq = J / r^2 + m_rod``
- (G5') (G5) times ``r^4``, the form the kernel solves: ``r^2 (J + m_rod r^2) x1'' =
  (r^2 F - b x2) r^2 + J r' x2^2 + r^3 (tau_g + tau_el + tau_h)``

``J``, ``m``, ``d`` are the leg's ``inertia``, ``mass`` and ``com_distance``, ``m_rod``
is ``plant.mass`` and ``F`` the cylinder's net force on the rod
(:func:`hydroknee.plant.cylinder.cylinder_force`). ``J = 0`` with a leg of no mass is
the paper's (1).
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel

#: The smallest moment arm ``r = dx1/dq`` [m/rad] the reference and the start may
#: reach: there the leg's inertia of 0.4 kg m^2 weighs 4 t at the rod and (G5)'s terms
#: in ``1/r`` are 100 times their size at ``r = 0.1 m/rad``; at the reach's ends
#: ``r -> 0``.
MIN_ARM = 0.01
#: The knee's safe range of motion [rad]: from 140 deg of flexion (``q = 40 deg``) to
#: the straight leg (``q = 180 deg``), no hyperextension (docs/exoskeleton.md).
SAFE_ANGLES = (np.radians(40.0), np.pi)
#: The knee's safe speed [rad/s]: the largest of level walking, about 6 rad/s
#: (docs/exoskeleton.md); a device that drives the knee faster than the
#: wearer's own gait does is out of its envelope.
SAFE_SPEED = 6.0


@kernel
def shank_angle_sin(cq2, sq2, sin_a, cos_a):
    """``sin(phi)`` of (G1), ``phi = alpha + q2`` with ``alpha = theta_t + q1 + q3 - pi``,
    from ``cos q2``, ``sin q2`` and ``alpha``'s sine and cosine [-]."""
    return sin_a * cq2 + cos_a * sq2  # (G1)


@kernel
def gravity_torque(sin_phi, m, g, d):
    """Gravity's torque on the leg in ``+q`` [N m], eq (G2): ``m`` [kg], ``g`` [m/s^2],
    ``d`` [m], ``sin_phi`` [-] of (G1)."""
    return -m * g * d * sin_phi  # (G2)


@kernel
def elastic_torque(q, Af, Bf, Qf, Ae, Be, Qe):
    """The passive elastic moment [N m], eq (G3): ``Af``, ``Ae`` [N m], ``Bf``, ``Be``
    [1/rad], ``Qf``, ``Qe``, ``q`` [rad]. The flexion term extends the knee as it
    flexes below ``Qf``; the extension term flexes it as it extends beyond ``Qe``."""
    return Af * np.exp(-Bf * (q - Qf)) - Ae * np.exp(-Be * (Qe - q))  # (G3)


@kernel
def leg_acceleration(F, tau, x2, r, r2, dr, J, m_rod, b):
    """The rod's acceleration with the leg as the load [m/s^2], eq (G5).

    (G5) times ``r^4``, with ``q' = x2 / r``: ``r^2 (J + m_rod r^2) x1'' = (r^2 F -
    b x2) r^2 + J r' x2^2 + r^3 tau`` (G5'). The factor on the left does not involve
    ``tau`` and ``r`` alone, only ``r^2``: its inverse is computed while ``r`` and
    ``tau`` are (:func:`hydroknee.plant.linkage.arm_terms`). Without inertia (``J =
    0``) it is ``m_rod x1'' = F + (tau - b q') / r``, the form of (1) (the same numbers
    with ``tau = b = 0``).

    Parameters
    ----------
    F : float
        The cylinder's net force on the rod [N].
    tau : float
        The knee's torques besides the rod's and the damping, ``tau_g + tau_el +
        tau_h`` [N m].
    x2 : float
        Rod velocity [m/s].
    r, r2, dr : float
        The moment arm ``dx1/dq`` [m/rad], its square [m^2/rad^2] and its derivative
        ``d2x1/dq2`` [m/rad^2].
    J, m_rod : float
        The leg's inertia about the knee [kg m^2] and the rod's moving mass [kg].
    b : float
        The knee's passive damping [N m s/rad].
    """
    if J == 0.0:  # m_eq = m_rod
        return (F + (tau - b * x2 / r) / r) / m_rod  # (G5)
    inv = 1.0 / (r2 * (J + m_rod * r2))
    return ((r2 * F - b * x2) * r2 + J * dr * x2 * x2 + (r2 * r) * tau) * inv  # (G5')


def arm_at(q, geom) -> np.ndarray:
    """The moment arm ``r(q) = dx1/dq`` [m/rad] at knee angle(s) ``q`` [rad] for the
    linkage ``geom`` (:class:`hydroknee.plant.linkage.Geometry`); NaN outside the reach."""
    from .linkage import rod_from_angle

    with np.errstate(invalid="ignore"):
        _, r, _ = rod_from_angle(np.asarray(q, dtype=float), geom.d5, geom.d6, geom.d7,
                                 geom.q_offset)
    return np.asarray(r)


def model_mass(config) -> float:
    """The equivalent mass at the rod at the reference's mean knee angle [kg]:
    ``J / r(q_mean)^2 + m_rod`` (``controller.mass = "leg"``, docs/exoskeleton.md).

    ``q_mean`` is ``reference.mean_angle`` for the sinusoid and the mean of a table's
    angle over its cycle; ``J`` is ``leg.inertia`` and ``m_rod`` ``plant.mass``.
    """
    from ..reference_table import cycle, knee_reference_series
    from .linkage import geometry

    ref = config.reference
    if ref.kind == "table":
        t = np.linspace(0.0, cycle(ref, config.simulation.duration), 2001)
        q_mean = float(np.mean(knee_reference_series(ref, t)[0]))
    else:
        q_mean = ref.mean_angle
    r = float(arm_at(q_mean, geometry(config.kinematics)))
    return config.leg.inertia / (r * r) + config.plant.mass


__all__ = ["MIN_ARM", "SAFE_ANGLES", "SAFE_SPEED", "shank_angle_sin", "gravity_torque",
           "elastic_torque", "leg_acceleration", "arm_at", "model_mass"]
