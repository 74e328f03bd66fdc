"""What a user's law reads at a sample, shared by the Python-law loop
(:mod:`hydroknee.sim.python_loop`) and the compiled-law loop
(:mod:`hydroknee.sim.compiled_law`): the channels of ``y`` and the compiled function that
fills them."""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..control.python_law import sensed_velocity
from ..plant.linkage import angle_from_rod, rod_from_angle
from ..reference import knee_reference_phase
from ..reference_table import table_knee_reference
from ..sensors import measure
from ..user_law import Y_CHANNELS
from .. import layout as L
from .closed_loop import reference_at


#: The channels of ``y``, in the order of :func:`sample_inputs`'s array, with their SI
#: units. ``x2`` and ``q_dot`` are present only where the sensor provides the velocity
#: (``sensor.velocity`` = ``exact`` or ``difference``).
#: Their order is :data:`hydroknee.user_law.Y_CHANNELS`, the array a compiled law reads.
CHANNELS: dict[str, str] = dict(zip(Y_CHANNELS, (
    "m", "Pa", "Pa", "rad", "m/s", "rad/s", "m", "m/s", "m/s^2", "rad")))
_NAMES = tuple(CHANNELS)
_NO_VELOCITY = tuple(n for n in _NAMES if n not in ("x2", "q_dot"))
_NO_VELOCITY_INDEX = [i for i, n in enumerate(_NAMES) if n in _NO_VELOCITY]


@kernel
def knee_reference_at(t, p):
    """The desired knee angle ``q_ref`` at time ``t`` [rad] (the sinusoid of section 4
    or the table's spline)."""
    if p[L.REF_KIND] == L.REF_TABLE:
        return table_knee_reference(t, p, L.REF_BASE, int(p[L.REF_N]), p[L.REF_T0],
                                    p[L.REF_PERIOD])[0]
    w = 2.0 * np.pi * p[L.Q_FREQ]
    return knee_reference_phase(np.sin(w * t), np.cos(w * t), w, p[L.Q_MEAN],
                                p[L.Q_AMP])[0]


@kernel
def sample_inputs(t, X, S, p, noise, k, out):
    """What a user's law reads at sample ``k`` (time ``t`` [s]), into ``out`` in the order
    of :data:`CHANNELS`: the measured rod position, chamber pressures and knee angle
    (through the linkage, eqs (11)-(12)), the velocity the sensor provides and the knee's
    (``x2 / (dx1/dq)``; NaN without a velocity sensor) and the reference. ``X`` and
    ``S`` are read, not changed."""
    x1m, x2m, Pbm, Psm = measure(X, noise, k, p)
    x2 = sensed_velocity(x1m, x2m, S, p)
    x1d, dx1d, ddx1d = reference_at(t, p)
    q = angle_from_rod(x1m, p[L.D5], p[L.D6], p[L.D7], p[L.Q_OFF])
    J = rod_from_angle(q, p[L.D5], p[L.D6], p[L.D7], p[L.Q_OFF])[1]
    out[0] = x1m
    out[1] = Pbm
    out[2] = Psm
    out[3] = q
    out[4] = x2
    out[5] = x2 / J
    out[6] = x1d
    out[7] = dx1d
    out[8] = ddx1d
    out[9] = knee_reference_at(t, p)
