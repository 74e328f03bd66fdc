"""The ``[kinematics]`` lengths d1-d4 and d7 of an exoskeleton from its mounting.

Coordinates. The knee joint is the origin of two frames in the sagittal plane. The
thigh frame's x axis runs along the thigh from the knee towards the hip; the shank
frame's x axis along the shank from the knee towards the ankle. The knee angle ``q`` of
(11) is the angle from the thigh's x axis to the shank's, and each frame's y axis
points to the side of its segment on which the cylinder lies (thigh: towards positive
angles; shank: back towards the thigh). Then the cylinder's pins are

- on the thigh at ``(d2, d1)``: ``d2`` along the thigh, ``d1`` off it;
- on the shank at ``(d3, d4)``: ``d3`` along the shank, ``d4`` off it;

and in the thigh frame the shank pin is at ``R(q) (d3, -d4)``, so the pin-to-pin length
``|(d2, d1) - R(q) (d3, -d4)|`` is the actuator length ``L(q)`` of (12) with
``q2 = q - atan(d1/d2) - atan(d4/d3)`` (:func:`hydroknee.plant.linkage.actuator_length`).

The cylinder. Pin to pin it is ``retracted_length`` long with the rod fully in
(chamber b empty, ``x1 = -Vb/Ab``) and ``retracted_length + stroke`` with the rod fully
out (chamber s empty, ``x1 = Vs/As``); ``x1 = 0`` is the position at which the chambers
hold ``plant.volume_b`` and ``plant.volume_s``. Hence

    d7 = retracted_length + Vb/Ab,    stroke = Vb/Ab + Vs/As,

the second a check of the stroke against the chamber volumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import LinkageParams, PlantParams

#: Largest relative mismatch between the stroke and ``Vb/Ab + Vs/As``.
STROKE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Mounting:
    """An exoskeleton's mounting: the cylinder's pins and its length range.

    Attributes
    ----------
    thigh : tuple of float
        ``(along, off)``: the thigh pin in the thigh frame [m].
    shank : tuple of float
        ``(along, off)``: the shank pin in the shank frame [m].
    retracted_length : float
        Pin-to-pin length with the rod fully retracted [m].
    stroke : float
        The rod's travel from fully retracted to fully extended [m].
    """

    thigh: tuple[float, float]
    shank: tuple[float, float]
    retracted_length: float
    stroke: float


class MountingError(ValueError):
    """A mounting that gives no linkage: :attr:`problems` lists ``(what, value,
    allowed, reason)``."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("; ".join(f"{w} = {v!r}: {r}; allowed: {a}"
                                   for w, v, a, r in self.problems))


def stroke_of_chambers(plant: PlantParams) -> float:
    """``Vb/Ab + Vs/As``: the rod's travel between the two empty chambers [m]."""
    return plant.volume_b / plant.area_b + plant.volume_s / plant.area_s


def linkage_from_mounting(mounting: Mounting, plant: PlantParams) -> LinkageParams:
    """The ``[kinematics]`` lengths of a mounting (see the module docstring).

    Parameters
    ----------
    mounting : Mounting
    plant : PlantParams
        The cylinder's areas and chamber volumes at ``x1 = 0``.

    Returns
    -------
    LinkageParams

    Raises
    ------
    MountingError
        For a pin not strictly on the cylinder's side of its segment (an along or off
        coordinate that is not positive), a length or stroke that is not positive, or a
        stroke that differs from ``Vb/Ab + Vs/As`` by more than
        :data:`STROKE_TOLERANCE` (relative); the message gives the chamber volume that
        would match.
    """
    problems = []
    for name, (along, off) in (("--thigh", mounting.thigh), ("--shank", mounting.shank)):
        if not (along > 0 and off > 0 and math.isfinite(along) and math.isfinite(off)):
            problems.append((name, (along, off), "ALONG,OFF both > 0 m",
                             "the pin must lie along the segment from the knee and off it "
                             "on the cylinder's side (the frames of docs/your-exoskeleton.md)"))
    for name, value in (("--retracted", mounting.retracted_length),
                        ("--stroke", mounting.stroke)):
        if not (value > 0 and math.isfinite(value)):
            problems.append((name, value, "> 0 m", "a cylinder length must be positive"))
    if not problems:
        chambers = stroke_of_chambers(plant)
        if abs(mounting.stroke - chambers) > STROKE_TOLERANCE * chambers:
            vs = plant.area_s * (mounting.stroke - plant.volume_b / plant.area_b)
            match = (f"plant.volume_s = {vs:.6g} m^3 would match it" if vs > 0 else
                     "no chamber s volume matches it with this plant.volume_b")
            problems.append((
                "--stroke", mounting.stroke,
                f"Vb/Ab + Vs/As = {chambers:.6g} m (plant.volume_b/area_b + "
                "plant.volume_s/area_s)",
                f"the stroke must equal the travel between the two empty chambers; {match}"))
    if problems:
        raise MountingError(problems)
    d7 = mounting.retracted_length + plant.volume_b / plant.area_b
    return LinkageParams(d1=mounting.thigh[1], d2=mounting.thigh[0], d3=mounting.shank[0],
                         d4=mounting.shank[1], d7=d7)


def mounting_from_linkage(linkage: LinkageParams, plant: PlantParams) -> Mounting:
    """The inverse of :func:`linkage_from_mounting`: the mounting of given lengths."""
    return Mounting(thigh=(linkage.d2, linkage.d1), shank=(linkage.d3, linkage.d4),
                    retracted_length=linkage.d7 - plant.volume_b / plant.area_b,
                    stroke=stroke_of_chambers(plant))


def kinematics_toml(linkage: LinkageParams) -> str:
    """The ``[kinematics]`` section to paste into a scenario file."""
    notes = {"d1": "thigh pin, off the thigh [m]", "d2": "thigh pin, along the thigh [m]",
             "d3": "shank pin, along the shank [m]", "d4": "shank pin, off the shank [m]",
             "d7": "actuator length at x1 = 0: retracted length + Vb/Ab [m]"}
    lines = ["[kinematics]"]
    for name, note in notes.items():
        lines.append(f"{name} = {getattr(linkage, name)!r}  # {note}")
    return "\n".join(lines) + "\n"


__all__ = ["Mounting", "MountingError", "STROKE_TOLERANCE", "stroke_of_chambers",
           "linkage_from_mounting", "mounting_from_linkage", "kinematics_toml"]
