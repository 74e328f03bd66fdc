"""Seal friction on the rod beyond the viscous ``c`` of (1): Coulomb and Stribeck terms.

``F_f(v) = (Fc + Fs exp(-(v/vs)^2)) tanh(v/vf)`` [N], opposing the velocity ``v``:

- ``Fc`` (``plant.coulomb_friction``): the sliding friction at speeds well above ``vs``;
- ``Fs`` (``plant.stribeck_friction``): the excess of the static (breakaway) friction
  ``Fc + Fs`` over the sliding one, decaying over the Stribeck velocity ``vs``
  (``plant.stribeck_velocity``; the Gaussian form of Armstrong-Helouvry);
- ``tanh(v/vf)`` (``plant.friction_velocity``): the sign function regularised over
  ``vf`` so that the right-hand side stays smooth for RK4. Within ``|v| < vf`` the
  friction acts as a stiff viscous damper of slope ``(Fc + Fs)/vf``; a rod held by a
  force below breakaway creeps at about ``vf F / (Fc + Fs)`` instead of sticking. This
  is the usual price of a static map (the Simscape cylinder-friction block makes the
  same choice with a linear region); a LuGre bristle state would remove it.

The viscous ``c v`` of (1) stays in :func:`hydroknee.plant.cylinder.rod_acceleration`.
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel


#: ``(v / vs)^2`` from which the Stribeck term's ``exp(-(v/vs)^2)`` is exactly 0.0 in
#: double precision (it underflows below 2^-1075 from 1075 ln 2 = 745.13 on).
STRIBECK_ZERO = 746.0


@kernel
def friction_force(v, f_coulomb, f_stribeck, v_stribeck, v_friction):
    """Coulomb + Stribeck friction force [N] at rod velocity ``v`` [m/s] (it opposes
    ``v``; add it to the loads of (1))."""
    r = v / v_stribeck
    r2 = r * r
    # exp(-r2) is 0.0 beyond r2 = 1075 ln 2 = 745.13 (below half the smallest subnormal),
    # where the library's exp takes its slow underflow path: the same 0.0, given directly
    stribeck = np.exp(-r2) if r2 < STRIBECK_ZERO else 0.0
    return (f_coulomb + f_stribeck * stribeck) * np.tanh(v / v_friction)


__all__ = ["STRIBECK_ZERO", "friction_force"]
