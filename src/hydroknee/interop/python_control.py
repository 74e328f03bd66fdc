"""The plant and the controller as python-control nonlinear I/O systems.

Both systems call the compiled kernels of the simulator: the plant its right-hand side
:func:`~hydroknee.sim.closed_loop.plant_rhs` with the valve command as an input, the
controller the continuous-time law :func:`~hydroknee.control.law.law_rates` with the
plant state as an input; no equation is repeated. They let
a python-control user interconnect the exoskeleton with their own blocks, linearise
the plant, or compare simulators. Requires the optional dependency ``control``
(``pip install hydroknee[bench]``).

Signals (SI units): plant inputs ``u`` [V], ``fd``, ``fe`` [m/s^2]; plant states ``xp``
[m], ``vp`` [m/s], ``Pb``, ``Ps`` (the chambers' pressure states) [Pa], ``xs`` [V] and
``vs`` [V/s] (the spool, at rest without spool dynamics); plant outputs ``xp``, ``vp``
and the physical chamber pressures ``Pb``, ``Ps``
(:func:`~hydroknee.plant.cylinder.chamber_pressure`); controller inputs the plant
outputs; controller states ``Z_hat``, ``w1``, ``w2``, ``C0 ... C2`` (the baselines', zero under the
law of section 3: continuous control is that law's), ``W0 ... W{N-1}``; controller
output ``u``. The reference is evaluated inside the controller from time. The relief
valve acts through the rate clamp only here (the fixed-step kernel also projects the
state at the end of each step).
"""

from __future__ import annotations

import numpy as np

from ..params import Config
from ..sim import layout as L
from ..control.law import law_rates
from ..plant.cylinder import chamber_pressure
from ..sim.closed_loop import plant_rhs, reference_at
from ..sim.packing import initial_state, pack

#: The plant's states, in the order of :mod:`hydroknee.sim.layout`.
PLANT_STATES = ("xp", "vp", "Pb", "Ps", "xs", "vs")
#: The plant's outputs (what the controller reads).
PLANT_OUTPUTS = ("xp", "vp", "Pb", "Ps")


def _control():
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("the python-control bridge needs the 'control' package: "
                          "pip install 'hydroknee[bench]'") from exc
    return control


def plant_system(config: Config, name: str = "plant"):
    """The hydraulic plant (1)-(4) as a ``control.NonlinearIOSystem``."""
    ct = _control()
    p = pack(config)
    X = np.zeros(L.N_PLANT)
    dX = np.zeros(L.N_PLANT)

    def update(t, x, u, params):
        X[:] = x
        dX[:] = np.nan  # an end stop leaves them so: the solver then stops loudly
        plant_rhs(X, u[0], u[1], u[2], p, dX)
        return dX.copy()

    def output(t, x, u, params):
        clamp, lo, hi = p[L.P_CLAMP], p[L.P_MIN], p[L.P_MAX]
        return np.array([x[L.XP], x[L.VP], chamber_pressure(x[L.PB], clamp, lo, hi),
                         chamber_pressure(x[L.PS], clamp, lo, hi)])

    return ct.nlsys(update, output, inputs=["u", "fd", "fe"], outputs=list(PLANT_OUTPUTS),
                    states=list(PLANT_STATES), name=name)


def controller_system(config: Config, name: str = "controller"):
    """The controller of section 3 (as configured) as a ``control.NonlinearIOSystem``."""
    ct = _control()
    p = pack(config)
    n_x = initial_state(config).size
    n_w = n_x - L.W0
    X = np.zeros(n_x)
    dX = np.zeros(n_x)
    c = L.N_PLANT  # the controller's states follow the plant's

    def _eval(t, xc, y):
        X[L.XP], X[L.VP], X[L.PB], X[L.PS] = y  # physical pressures: no clamp applies
        X[c:] = xc
        dX[c:] = np.nan  # a barrier violation or an end stop leaves them so
        x1d, dx1d, _ = reference_at(t, p)
        st, u, _, _, _ = law_rates(X, x1d, dx1d, p, dX)
        return u if st == L.OK else np.nan

    def update(t, xc, y, params):
        _eval(t, xc, y)
        return dX[c:].copy()

    def output(t, xc, y, params):
        return np.array([_eval(t, xc, y)])

    states = ["Z_hat", "w1", "w2", "C0", "C1", "C2"] + [f"W{i}" for i in range(n_w)]
    return ct.nlsys(update, output, inputs=list(PLANT_OUTPUTS), outputs=["u"], states=states,
                    name=name)


def closed_loop_system(config: Config):
    """Plant and controller interconnected; inputs ``fd``, ``fe``; outputs the plant
    states and ``u``.

    Returns
    -------
    tuple
        ``(system, x0)``: the ``control.InterconnectedSystem`` and its initial state
        (plant then controller states, as :func:`hydroknee.sim.packing.initial_state`).
    """
    ct = _control()
    plant = plant_system(config)
    ctrl = controller_system(config)
    sys = ct.interconnect(
        [plant, ctrl],
        connections=[["plant.u", "controller.u"]]
        + [[f"controller.{s}", f"plant.{s}"] for s in PLANT_OUTPUTS],
        inplist=["plant.fd", "plant.fe"], inputs=["fd", "fe"],
        outlist=[f"plant.{s}" for s in PLANT_OUTPUTS] + ["controller.u"],
        outputs=list(PLANT_OUTPUTS) + ["u"])
    return sys, initial_state(config)
