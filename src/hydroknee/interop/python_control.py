"""The plant and the controller as python-control nonlinear I/O systems.

Both systems call the compiled kernels of the simulator: the plant its right-hand side
:func:`~hydroknee.sim.closed_loop.plant_rhs` with the valve command as an input, the
controller the simulator's own law, with the plant state as an input; no equation is
repeated. They let a python-control user interconnect the exoskeleton with their own
blocks, linearise the plant, or compare simulators. Requires the optional dependency
``control`` (``pip install hydroknee[bench]``).

The controller is the configured law, whatever ``controller.kind`` says, in the time
base of the configuration:

- **sampled-data control** (``controller.sample_period = T > 0``, the default): a
  discrete-time system of period ``T`` (``dt = T``) whose output and update are one
  sample of the law, :func:`hydroknee.realtime.step_kernel` (the reference at the
  sample's time, then :func:`~hydroknee.control.dispatch.law_sample`): every built-in law,
  the backstepping laws of section 3 (``sf``, ``of``, ..., ``sf-dbi``), the PID, the
  LADRC, the sliding mode and the open-loop controller. The sensor's noise and the
  valve's delay line are the simulator's, not the law's, and are not part of it.
- **continuous control** (``controller.sample_period = 0``): a continuous-time system,
  the rates of :func:`~hydroknee.control.law.law_rates`. Only the backstepping laws
  have a continuous form; the baselines and the open-loop controller are refused.

Signals (SI units): plant inputs ``u`` [V], ``fd``, ``fe`` [m/s^2] and ``tau_h`` [N m]
(the human's knee torque, added to a ``[human]`` table's; read with the leg as the load,
``plant.load = "leg"``, as the simulator reads it); plant states ``xp``
[m], ``vp`` [m/s], ``Pb``, ``Ps`` (the chambers' pressure states) [Pa], ``xs`` [V] and
``vs`` [V/s] (the spool, at rest without spool dynamics); plant outputs ``xp``, ``vp``
and the physical chamber pressures ``Pb``, ``Ps``
(:func:`~hydroknee.plant.cylinder.chamber_pressure`); controller inputs the plant
outputs; controller states ``Z_hat``, ``w1``, ``w2``, ``C0 ... C2`` (the baselines'),
``W0 ... W{N-1}``, and, for the sampled law, what it keeps between samples
(:data:`SAMPLER_STATES`); controller output ``u``. The reference is evaluated inside the
controller from time. The relief valve acts through the rate clamp only here (the
fixed-step kernel also projects the state at the end of each step).
:func:`closed_loop_system` interconnects the continuous plant with the continuous
controller; python-control does not interconnect systems of two time bases.
"""

from __future__ import annotations

import numpy as np

from ..optional import require
from ..params import Config
from .. import layout as L
from ..control.law import W0, law_rates
from ..control.registry import CONTROLLER_KINDS
from ..plant.cylinder import chamber_pressure
from ..realtime import step_kernel
from ..sim.closed_loop import human_torque, plant_rhs, reference_at
from ..sim.packing import initial_state, pack, sampler_state

#: The plant's states, in the order of :mod:`hydroknee.layout`.
PLANT_STATES = ("xp", "vp", "Pb", "Ps", "xs", "vs")
#: The plant's outputs (what the controller reads).
PLANT_OUTPUTS = ("xp", "vp", "Pb", "Ps")
#: The plant's inputs: the valve command [V], the disturbances fd, fe of (1) [m/s^2] and
#: the human's knee torque [N m], added to a [human] table's (the leg only).
PLANT_INPUTS = ("u", "fd", "fe", "tau_h")
#: What a sampled law keeps between samples (its states past the controller's, in the
#: sampler state ``S``): the last measured position, command, velocity used and
#: disturbance estimate, and the number of samples taken.
SAMPLER_STATES = {"x1_last": L.S_X1M, "u_last": L.S_UCMD, "x2_used": L.S_X2C,
                  "D_hat": L.S_DHAT, "samples": L.S_COUNT}


def _control():
    return require("control", "the python-control bridge (hydroknee.interop)")


def plant_system(config: Config, name: str = "plant"):
    """The hydraulic plant (1)-(4) as a ``control.NonlinearIOSystem``."""
    ct = _control()
    p = pack(config)
    X = np.zeros(L.N_PLANT)
    dX = np.zeros(L.N_PLANT)

    def update(t, x, u, params):
        X[:] = x
        dX[:] = np.nan  # an end stop leaves them so: the solver then stops loudly
        plant_rhs(X, u[0], u[1], u[2], p, dX, human_torque(t, p) + u[3])  # [human] + input
        return dX.copy()

    def output(t, x, u, params):
        clamp, lo, hi = p[L.P_CLAMP], p[L.P_MIN], p[L.P_MAX]
        return np.array([x[L.XP], x[L.VP], chamber_pressure(x[L.PB], clamp, lo, hi),
                         chamber_pressure(x[L.PS], clamp, lo, hi)])

    return ct.nlsys(update, output, inputs=list(PLANT_INPUTS), outputs=list(PLANT_OUTPUTS),
                    states=list(PLANT_STATES), name=name)


def _law_name(config: Config) -> str:
    """The configured law's name for messages, or a ValueError for a law this bridge does
    not know (``controller.kind`` outside :data:`hydroknee.control.registry.CONTROLLER_KINDS`)."""
    ct = config.controller
    if ct.kind not in CONTROLLER_KINDS or ct.kind == "python":
        raise ValueError(f"controller.kind = {ct.kind!r}: the python-control bridge has the "
                         f"built-in laws only, one of "
                         f"{', '.join(repr(k) for k in CONTROLLER_KINDS if k != 'python')}")
    return "open-loop" if ct.open_loop else ct.kind


def controller_states(config: Config) -> list[str]:
    """Names of the controller system's states (:func:`controller_system`)."""
    n_w = initial_state(config).size - W0
    states = ["Z_hat", "w1", "w2", "C0", "C1", "C2"] + [f"W{i}" for i in range(n_w)]
    if config.controller.sample_period > 0.0:
        states += list(SAMPLER_STATES)
    return states


def controller_initial_state(config: Config) -> np.ndarray:
    """The controller system's initial state: the simulator's
    (:func:`hydroknee.sim.packing.initial_state` past the plant's entries, and for the
    sampled law an empty sampler, :func:`hydroknee.sim.packing.sampler_state`)."""
    x0 = initial_state(config)[L.N_PLANT:]
    if config.controller.sample_period > 0.0:
        x0 = np.concatenate([x0, sampler_state(config)[list(SAMPLER_STATES.values())]])
    return x0


def controller_system(config: Config, name: str = "controller"):
    """The configured controller as a ``control.NonlinearIOSystem``.

    Parameters
    ----------
    config : Config
        The configuration; its ``controller.kind`` (and ``controller.open_loop``)
        chooses the law, its ``controller.sample_period`` the time base.
    name : str
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
        Discrete-time with ``dt = controller.sample_period`` (one sample of the law per
        step) for sampled-data control, continuous-time under continuous control.
        Inputs :data:`PLANT_OUTPUTS`, output ``u`` [V], states
        :func:`controller_states` from :func:`controller_initial_state`. The output is
        NaN (and the update NaN) where the law has no command: ``|z1| >= kb`` under the
        barrier law, or a command that is not finite.

    Raises
    ------
    ValueError
        A law that is not built in (``controller.kind``), or a baseline or the
        open-loop controller under continuous control (``controller.sample_period =
        0``), which they do not have.
    """
    ct = _control()
    law = _law_name(config)
    T = config.controller.sample_period
    if T == 0.0 and law != "backstepping":
        raise ValueError(f"controller.sample_period = 0: the {law} controller is a "
                         "sampled-data law only; set controller.sample_period > 0 for its "
                         "discrete-time system (continuous control is implemented for "
                         "the backstepping law of section 3)")
    if T > 0.0:
        return _sampled_controller_system(ct, config, name)
    p = pack(config)
    n_x = initial_state(config).size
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

    return ct.nlsys(update, output, inputs=list(PLANT_OUTPUTS), outputs=["u"],
                    states=controller_states(config), name=name)


def _sampled_controller_system(ct, config: Config, name: str):
    """The discrete-time system of a sampled law: its state is the controller's states
    and the sampler's entries the law reads and writes; one step is
    :func:`hydroknee.realtime.step_kernel` (the simulator's sample without the sensor
    model and the delay line)."""
    p = pack(config)
    n_x = initial_state(config).size
    c = L.N_PLANT
    n_c = n_x - c
    slots = list(SAMPLER_STATES.values())
    X = np.zeros(n_x)
    S = sampler_state(config)

    def _sample(t, xs, y):
        X[c:] = xs[:n_c]
        S[slots] = xs[n_c:]
        st, u, _ = step_kernel(float(t), float(y[0]), float(y[1]), float(y[2]),
                               float(y[3]), X, S, p)
        return u if st == L.OK else np.nan

    def update(t, xs, y, params):
        if np.isnan(_sample(t, xs, y)):
            return np.full(xs.shape, np.nan)
        return np.concatenate([X[c:], S[slots]])

    def output(t, xs, y, params):
        return np.array([_sample(t, xs, y)])

    return ct.nlsys(update, output, inputs=list(PLANT_OUTPUTS), outputs=["u"],
                    states=controller_states(config), dt=float(config.controller.sample_period),
                    name=name)


def closed_loop_system(config: Config):
    """Plant and controller interconnected under continuous control; inputs ``fd``,
    ``fe`` and ``tau_h``; outputs the plant states and ``u``.

    Returns
    -------
    tuple
        ``(system, x0)``: the ``control.InterconnectedSystem`` and its initial state
        (plant then controller states, as :func:`hydroknee.sim.packing.initial_state`).

    Raises
    ------
    ValueError
        For ``controller.sample_period > 0``: the sampled law is a discrete-time system
        (:func:`controller_system`) and python-control does not interconnect it with the
        continuous plant; and as :func:`controller_system` for a law it refuses.
    """
    ct = _control()
    if config.controller.sample_period > 0.0:
        raise ValueError(
            f"controller.sample_period = {config.controller.sample_period!r} s: "
            "closed_loop_system interconnects the continuous plant with the continuous "
            "law (controller.sample_period = 0); the sampled law is a discrete-time "
            "system (controller_system), which python-control does not interconnect "
            "with a continuous one")
    ctrl = controller_system(config)  # refuses a law without a continuous form
    plant = plant_system(config)
    sys = ct.interconnect(
        [plant, ctrl],
        connections=[["plant.u", "controller.u"]]
        + [[f"controller.{s}", f"plant.{s}"] for s in PLANT_OUTPUTS],
        inplist=[f"plant.{s}" for s in PLANT_INPUTS[1:]], inputs=list(PLANT_INPUTS[1:]),
        outlist=[f"plant.{s}" for s in PLANT_OUTPUTS] + ["controller.u"],
        outputs=list(PLANT_OUTPUTS) + ["u"])
    return sys, initial_state(config)
