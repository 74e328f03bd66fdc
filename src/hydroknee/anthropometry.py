"""The leg's section from a wearer's body mass and height (``hydroknee leg``).

Winter's anthropometric table (D. A. Winter, *Biomechanics and Motor Control of Human
Movement*, 4th ed., Wiley 2009, Table 4.1) gives, as fractions of the
body mass ``M`` and the height ``H``: the shank's mass ``0.0465 M`` and length
``0.246 H``, its centre of mass ``0.433`` of the length from the knee and its radius of
gyration ``0.302`` of the length about that centre; the foot's mass ``0.0145 M`` and
length ``0.152 H``, its radius of gyration ``0.475`` of its length about its centre of
mass. The foot's centre of mass is taken at the ankle, a shank's length from the knee
(it lies a few centimetres forward of and below it). An exoskeleton's shank link of
mass ``m_x`` is a uniform bar from the knee over ``exo_length`` (default the shank's
length): its centre at half that length, its inertia about the knee ``m_x l^2 / 3``.
"""

from __future__ import annotations

from dataclasses import dataclass

SHANK_MASS, FOOT_MASS = 0.0465, 0.0145
SHANK_LENGTH, FOOT_LENGTH = 0.246, 0.152
SHANK_COM, SHANK_GYRATION, FOOT_GYRATION = 0.433, 0.302, 0.475


@dataclass(frozen=True)
class Leg:
    """The leg about the knee: ``mass`` [kg], ``com_distance`` [m], ``inertia``
    [kg m^2] (the ``[leg]`` keys of the same names), and the shank's length [m]."""

    mass: float
    com_distance: float
    inertia: float
    shank_length: float


def leg_from_body(body_mass: float, height: float, exo_mass: float = 0.0,
                  exo_length: float | None = None) -> Leg:
    """The shank, the foot and the exoskeleton's shank link about the knee.

    Parameters
    ----------
    body_mass : float
        The wearer's mass ``M`` [kg].
    height : float
        The wearer's height ``H`` [m].
    exo_mass : float
        The exoskeleton's shank link [kg].
    exo_length : float, optional
        The link's length from the knee [m]; default the shank's.

    Returns
    -------
    Leg
        For 75 kg and 1.75 m without a link: 4.58 kg, 0.245 m, 0.399 kg m^2.
    """
    ls = SHANK_LENGTH * height
    lf = FOOT_LENGTH * height
    ms, mf = SHANK_MASS * body_mass, FOOT_MASS * body_mass
    lx = ls if exo_length is None else exo_length
    cs = SHANK_COM * ls
    mass = ms + mf + exo_mass
    moment = ms * cs + mf * ls + exo_mass * lx / 2.0
    inertia = (ms * ((SHANK_GYRATION * ls) ** 2 + cs * cs)
               + mf * ((FOOT_GYRATION * lf) ** 2 + ls * ls)
               + exo_mass * lx * lx / 3.0)
    return Leg(mass=mass, com_distance=moment / mass if mass > 0 else 0.0,
               inertia=inertia, shank_length=ls)


__all__ = ["Leg", "leg_from_body"]
