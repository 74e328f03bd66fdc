"""The leg's and the human's records: the scenario sections ``[leg]`` and ``[human]``
(``plant.load = "leg"``; :mod:`hydroknee.plant.leg`, docs/exoskeleton.md)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from .bounds import (MAX_ELASTIC_RATE, MAX_GRAVITY, MAX_INERTIA, MAX_LENGTH, MAX_MASS,
                     MAX_ROTARY_DAMPING, MAX_TORQUE)
from .fields import Record


class LegParams(Record):
    """The shank, the foot and the exoskeleton's shank link about the knee, read with
    ``plant.load = "leg"`` (eqs G1-G5 of :mod:`hydroknee.plant.leg`). The passive terms
    are zero by default: a bare ``[leg]`` is the rigid pendulum."""

    mass: float = Field(
        4.575, ge=0, le=MAX_MASS, description="m: mass of the shank, the foot and the "
        "exoskeleton's shank link together; the default is a 75 kg, 1.75 m wearer's "
        "shank and foot without a link (hydroknee leg) [kg]")
    com_distance: float = Field(
        0.2444, ge=0, le=MAX_LENGTH, description="d: distance of their centre of mass from "
        "the knee [m]")
    inertia: float = Field(
        0.399, ge=0, le=MAX_INERTIA, description="J: their moment of inertia about the knee "
        "[kg m^2]")
    thigh_pitch: float = Field(
        math.pi / 2, ge=-math.pi, le=math.pi, description="theta_t: the thigh's pitch "
        "forward from the downward vertical; 0 standing, pi/2 seated with the thigh "
        "horizontal (the shank's angle from the vertical is theta_t + q - pi) [rad]")
    gravity: float = Field(9.81, ge=0, le=MAX_GRAVITY, description="g [m/s^2]")
    passive_damping: float = Field(
        0.0, ge=0, le=MAX_ROTARY_DAMPING, description="b: the relaxed limb's joint "
        "damping, -b q' on the knee [N m s/rad]")
    elastic_flexion_moment: float = Field(
        0.0, ge=0, le=MAX_TORQUE, description="A_f: the passive elastic moment's flexion "
        "term A_f exp(-B_f (q - Q_f)), which extends the knee as it flexes [N m]")
    elastic_flexion_rate: float = Field(
        0.0, ge=0, le=MAX_ELASTIC_RATE, description="B_f: its rate [1/rad]")
    elastic_flexion_angle: float = Field(
        math.pi / 2, ge=0, le=2 * math.pi, description="Q_f: the angle at which it is "
        "A_f [rad]")
    elastic_extension_moment: float = Field(
        0.0, ge=0, le=MAX_TORQUE, description="A_e: the extension term -A_e exp(-B_e "
        "(Q_e - q)), which flexes the knee as it extends [N m]")
    elastic_extension_rate: float = Field(
        0.0, ge=0, le=MAX_ELASTIC_RATE, description="B_e: its rate [1/rad]")
    elastic_extension_angle: float = Field(
        math.pi, ge=0, le=2 * math.pi, description="Q_e: the angle at which it is A_e "
        "[rad]")


class HumanParams(Record):
    """The wearer's active knee torque tau_h(t) with ``plant.load = "leg"``: none, or a
    table of the torque over time, read and splined as the reference's table
    (:mod:`hydroknee.reference_table`); > 0 extends the knee."""

    kind: Literal["none", "table"] = Field(
        "none", description="none: a passive wearer; table: the torque of a CSV table "
        "(file, time_column, torque_column, periodic, smoothing)")
    file: str = Field(
        "", description="CSV table of the torque (kind = \"table\"); a relative path is "
        "read from the scenario file's directory (from the working directory for --set) "
        "[path]")
    time_column: str = Field("time", description="column of the table holding the time [s]")
    torque_column: str = Field(
        "knee_torque", description="column of the table holding the knee torque [N m]")
    periodic: bool = Field(
        True, description="repeat the table's cycle (its last row closes the cycle); false: "
        "the run may not outlast the table")
    smoothing: float = Field(
        0.0, ge=0, description="largest RMS departure of the spline from the table's "
        "torques; 0: the interpolating spline [N m]")


__all__ = ["LegParams", "HumanParams"]
