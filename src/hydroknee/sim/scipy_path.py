"""Cross-check path: the closed loop integrated by :mod:`scipy.integrate`.

The right-hand side is the compiled kernel
:func:`hydroknee.sim.closed_loop.closed_loop_rhs` itself, through its time-explicit
form :func:`hydroknee.sim.closed_loop.closed_loop_rhs_at`, called from Python at every
stage of an adaptive explicit Runge-Kutta method (``RK45`` or ``DOP853``); no
equation is repeated here. The valve command is evaluated from the state at every
right-hand-side call (continuous control, ``use_u_in=False``), so this path is the
reference for the fixed-step kernel run with continuous control
(``controller.sample_period = 0``).
The random disturbance term is held at one constant sample over the whole run.

Only explicit methods are offered. The right-hand side jumps at zero rod velocity
(the flow branches of (3), the input map (10) and the direction-aware gain switch do
not cancel in general: with a deadband, with the velocity estimate of output
feedback, or without the direction-aware gain), and the implicit methods of
:func:`scipy.integrate.solve_ivp` are known to converge to wrong trajectories on it:
their Newton iterations and finite-difference Jacobians straddle the jump. Measured
on 0.3 s of state feedback with ``kv = 3e-6``, the retuned gains, the published
deadband and the disturbance at its mean, ``Radau`` ended 1.1 mm (rtol 1e-8) and
0.4 mm (rtol 1e-10) away from ``DOP853`` at rtol 1e-12, i.e. it did not converge as
the tolerance was tightened, while ``DOP853``/``RK45`` agreed to 3e-11 m; ``BDF``
stopped with a step-size underflow on another deadband case. The explicit methods
pay for a jump only with small steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import integrate

from ..control.law import W0, W1, W2, ZHAT
from ..disturbance import random_disturbance
from ..params import Config
from .. import layout as L
from .accounting import log_row as _log_row
from .closed_loop import closed_loop_rhs_at, exogenous, state_status
from .packing import initial_state, n_steps, pack
from .results import series_from_log

#: The explicit methods of :mod:`scipy.integrate` this path accepts.
METHODS = {"RK45": integrate.RK45, "DOP853": integrate.DOP853, "RK23": integrate.RK23}


class _InvalidState(Exception):
    """Raised by the right-hand side at a state the kernel marks as an event."""

    def __init__(self, status: int, t: float):
        super().__init__(L.EVENTS[status], t)
        self.status = status
        self.t = t


@dataclass(frozen=True)
class IvpRun:
    """One closed-loop run integrated by :func:`solve_ivp_closed_loop`.

    Attributes
    ----------
    series : dict of str to ndarray
        The same named series as :attr:`hydroknee.sim.results.RunResult.series`
        (SI units), at the requested output times (up to the event, if any).
    states : ndarray, shape (n_times, n_state)
        The closed-loop state at each output time (layout of
        :mod:`hydroknee.layout`).
    final_state : ndarray
        State at the end of the horizon, or the last valid state before an event.
    event : dict or None
        ``None``, or ``{"type", "time", "state"}`` as in the kernel's metrics; the
        time is that of the last accepted step before the event [s].
    rand : float
        The constant random sample used [-].
    nfev : int
        Number of right-hand-side evaluations.
    n_steps : int
        Number of accepted steps.
    """

    series: dict[str, np.ndarray]
    states: np.ndarray = field(repr=False)
    final_state: np.ndarray = field(repr=False)
    event: dict | None
    rand: float
    nfev: int
    n_steps: int

    @property
    def stopped_early(self) -> bool:
        """Whether an event stopped the run before the last output time."""
        return self.event is not None


def log_times(config: Config) -> np.ndarray:
    """Times at which the fixed-step kernel logs a row [s].

    Every ``config.simulation.log_every``-th step and the final step of
    ``round(duration / dt)`` steps, i.e. the ``t`` series of
    :func:`hydroknee.simulate` on a run without event.
    """
    steps = n_steps(config)
    idx = np.arange(0, steps, config.simulation.log_every)
    idx = np.append(idx, steps)
    return idx * config.simulation.dt


def default_atol(config: Config, rtol: float) -> np.ndarray:
    """Absolute tolerances per state component, ``rtol`` times a typical magnitude.

    Magnitudes: rod position 1e-2 m, velocity 1e-1 m/s, pressures 1e6 Pa, spool
    position 1 V and velocity 1e3 V/s, observer state ``Z_hat`` 1e1 m/s^2, ``w1`` 1e-2 m,
    ``w2 = eps x2_hat`` ``eps`` x 1e-1 m, RBF weights 1 [-].
    """
    n_w = config.controller.backstepping.rbf_nodes
    scale = np.ones(W0 + n_w)
    scale[L.XP] = 1e-2
    scale[L.VP] = 1e-1
    scale[L.PB] = 1e6
    scale[L.PS] = 1e6
    scale[L.XSP] = 1.0
    scale[L.VSP] = 1e3
    scale[ZHAT] = 1e1
    scale[W1] = 1e-2
    scale[W2] = config.controller.backstepping.observer_epsilon * 1e-1
    return rtol * scale


def _constant_sample(config: Config, rand: float | None) -> float:
    ds = config.disturbance
    if rand is not None:
        rand = float(rand)
        if not 0.0 <= rand < 1.0:
            raise ValueError(f"rand must be in [0, 1), got {rand!r}")
        return rand
    if not ds.random or ds.scale == 0.0 or ds.fd_random == 0.0:
        return 0.5
    raise ValueError(
        "the configuration draws a random disturbance term; the solve_ivp path holds it "
        "constant: pass rand=<sample in [0, 1)> or set disturbance.random = False"
    )


def solve_ivp_closed_loop(config: Config, t_eval=None, *, method: str = "DOP853",
                          rtol: float = 1e-10, atol=None, rand: float | None = None,
                          max_step: float = np.inf, first_step: float | None = None) -> IvpRun:
    """Integrate the closed loop of ``config`` with an adaptive explicit Runge-Kutta
    method of :mod:`scipy.integrate`, on the kernel's own right-hand side.

    Parameters
    ----------
    config : Config
        The run. ``config.simulation.dt`` and ``config.controller.sample_period`` are not used
        (the step is adaptive and the control is evaluated at every stage);
        ``config.simulation.duration`` and ``log_every`` only give the default ``t_eval``.
    t_eval : array_like, optional
        Increasing output times [s], all ``>= 0``; the integration runs from 0 to
        ``t_eval[-1]``. Default: :func:`log_times` of ``config``.
    method : {"DOP853", "RK45", "RK23"}
        Explicit method (see the module docstring for why ``Radau``/``BDF`` are
        refused: they converge to wrong trajectories on this discontinuous
        right-hand side).
    rtol : float
        Relative tolerance [-].
    atol : float or array_like, optional
        Absolute tolerance per state component (state units); default
        :func:`default_atol`.
    rand : float, optional
        Constant sample of the random disturbance term, in [0, 1). Default: the mean
        0.5, allowed only when the configuration does not draw the term
        (``disturbance.random`` false, or a zero scale or coefficient).
    max_step : float
        Largest step [s].
    first_step : float, optional
        Initial step [s]; default chosen by scipy.

    Returns
    -------
    IvpRun
        Series, states, the event (if the trajectory left the valid set, at the last
        accepted step, as the fixed-step kernel reports it) and solver counters.

    Raises
    ------
    ValueError
        For an unknown or implicit method, bad output times, or a random disturbance
        without a constant sample.
    RuntimeError
        When the adaptive step collapses, with the time in the message; this happens
        where the continuous-time loop is singular, e.g. as ``|z1| -> kb`` under the
        barrier law (the BLF term and the command grow without bound), where the
        fixed-step kernel reports a barrier violation.
    """
    if method not in METHODS:
        raise ValueError(
            f"method {method!r} is not offered; use one of {', '.join(METHODS)} "
            "(implicit methods converge to wrong trajectories here)"
        )
    t_eval = log_times(config) if t_eval is None else np.asarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.size == 0 or t_eval[0] < 0.0 or np.any(np.diff(t_eval) <= 0):
        raise ValueError("t_eval must be a non-empty, strictly increasing array of times >= 0")
    r = _constant_sample(config, rand)
    p = pack(config)
    X0 = initial_state(config)
    n = X0.shape[0]
    n_w = n - W0
    atol = default_atol(config, rtol) if atol is None else atol
    dX = np.empty(n)

    def fun(t, y):
        X = np.ascontiguousarray(y, dtype=np.float64)
        out = closed_loop_rhs_at(t, X, r, p, dX)
        st = int(out[0])
        if st == L.OK and not np.isfinite(out[1]):
            st = L.NON_FINITE
        if st != L.OK:
            raise _InvalidState(st, t)
        return dX.copy()

    log = np.zeros((t_eval.size + 1, L.N_CHANNELS))
    states = np.zeros((t_eval.size + 1, n))
    row = 0

    def record(t, X):
        nonlocal row
        _, u, z1, x2c, D_hat = closed_loop_rhs_at(t, X, r, p, np.empty(n))
        x1d, dx1d, fd0, fe = exogenous(t, p)
        f_total = fd0 + random_disturbance(r, p[L.DIST_SCALE], p[L.FD_RAND]) + fe
        _log_row(log, row, t, X, u, u, z1, x2c, D_hat, f_total, x1d, dx1d, n_w, p)
        states[row] = X
        row += 1

    t_end = float(t_eval[-1])
    k = 0  # next output time to fill
    status = int(state_status(X0, p, n))
    t_valid, X_valid = 0.0, X0.copy()
    nfev = 0
    accepted = 0
    if status == L.OK:
        try:
            fun(0.0, X0)
        except _InvalidState as exc:
            status = exc.status
    if status == L.OK and t_eval[0] == 0.0:
        record(0.0, X0)
        k = 1
    if status == L.OK and t_end > 0.0:
        kwargs = {} if first_step is None else {"first_step": first_step}
        solver = METHODS[method](fun, 0.0, X0, t_end, rtol=rtol, atol=atol,
                                 max_step=max_step, **kwargs)
        while solver.status == "running":
            try:
                message = solver.step()
            except _InvalidState as exc:
                status = exc.status
                break
            if solver.status == "failed":
                raise RuntimeError(f"{method} failed at t = {float(solver.t)!r} s: {message}")
            accepted += 1
            st = int(state_status(np.ascontiguousarray(solver.y), p, n))
            if st != L.OK:
                status = st
                break
            dense = solver.dense_output()
            while k < t_eval.size and t_eval[k] <= solver.t:
                record(float(t_eval[k]), np.ascontiguousarray(dense(t_eval[k])))
                k += 1
            t_valid, X_valid = float(solver.t), solver.y.copy()
        nfev = solver.nfev
    event = None
    if status != L.OK:
        if row == 0 or log[row - 1, L.L_T] != t_valid:
            record(t_valid, X_valid)
        event = {
            "type": L.EVENTS[status],
            "time": t_valid,
            "state": {
                "rod_position": float(X_valid[L.XP]), "rod_velocity": float(X_valid[L.VP]),
                "pressure_b": float(X_valid[L.PB]), "pressure_s": float(X_valid[L.PS]),
            },
        }
    series = series_from_log(log[:row], config)
    return IvpRun(series=series, states=states[:row].copy(), final_state=X_valid.copy(),
                  event=event, rand=r, nfev=int(nfev), n_steps=accepted)


def solve_ivp_run(config: Config, t_eval=None, method: str = "DOP853", rtol: float = 1e-10,
                  atol=None, *, rand: float | None = None,
                  max_step: float = np.inf) -> dict[str, np.ndarray]:
    """Named series of the closed loop integrated by ``scipy`` (see
    :func:`solve_ivp_closed_loop` for the parameters and the method restriction).

    Returns
    -------
    dict of str to ndarray
        ``t`` [s], ``q``, ``qd`` [rad], ``x1``, ``x1d``, ``z1`` [m], ``u`` [V], ``x2``,
        ``x2_hat`` [m/s], ``Pb``, ``Ps`` [Pa], ``D_hat`` [m/s^2], ``W_norm`` [-],
        ``f_total`` [m/s^2], the keys of :data:`hydroknee.sim.results.CSV_COLUMNS`.
    """
    return solve_ivp_closed_loop(config, t_eval, method=method, rtol=rtol, atol=atol,
                                 rand=rand, max_step=max_step).series


@dataclass(frozen=True)
class SampledIvpRun:
    """A sampled-data run whose plant is integrated by :mod:`scipy.integrate` between
    samples (:func:`solve_ivp_sampled`).

    Attributes
    ----------
    t : ndarray
        Sample times, and the end of the run [s].
    plant : ndarray, shape (n_times, N_PLANT)
        Plant state (rod position, velocity, chamber pressures, spool) at those times.
    u_valve : ndarray
        Valve command held after each sample [V].
    event : str or None
        The event that stopped the run (``layout.EVENTS`` names), if any.
    nfev : int
        Right-hand-side evaluations over all pieces.
    """

    t: np.ndarray
    plant: np.ndarray = field(repr=False)
    u_valve: np.ndarray = field(repr=False)
    event: str | None
    nfev: int


def solve_ivp_sampled(config: Config, *, method: str = "DOP853", rtol: float = 1e-10,
                      atol=None) -> SampledIvpRun:
    """The sampled-data loop with the plant integrated by an adaptive solver.

    At every sample the kernel's own sampler runs (the sensor model, the law
    :func:`hydroknee.control.dispatch.law_sample` and the delay line:
    :func:`hydroknee.sim.closed_loop.sample_controller`); between samples the plant's
    right-hand side :func:`hydroknee.sim.closed_loop.plant_rhs` under the held command is
    integrated by ``method`` from ``scipy.integrate``, restarted wherever the held random
    disturbance draw changes (every ``disturbance.random_period``, a whole number of
    steps: :func:`hydroknee.disturbance.steps_per_draw`). The same system
    the fixed-step kernel integrates by RK4 sub-steps: the two converge to each other as
    ``simulation.dt`` shrinks and ``rtol`` tightens.

    Parameters
    ----------
    config : Config
        A sampled-data configuration (``controller.sample_period > 0``).
    method : {"DOP853", "RK45", "RK23", "LSODA"}
        The solver (LSODA is allowed here: each piece is smooth).
    rtol : float
        Relative tolerance [-].
    atol : array_like, optional
        Absolute tolerances of the plant states; default ``rtol`` times
        :func:`default_atol`'s magnitudes.

    Returns
    -------
    SampledIvpRun
    """
    from ..disturbance import random_samples, steps_per_draw
    from ..sensors import noise_samples
    from .closed_loop import disturbances_at, human_torque, plant_rhs, sample_controller
    from .packing import n_samples, sample_steps, sampler_state

    N = sample_steps(config)
    if N == 0:
        raise ValueError("solve_ivp_sampled needs controller.sample_period > 0; continuous "
                         "control is solve_ivp_closed_loop")
    if method not in (*METHODS, "LSODA"):
        raise ValueError(f"method {method!r} is not offered here")
    p = pack(config)
    X = initial_state(config)
    S = sampler_state(config)
    steps = n_steps(config)
    dt = config.simulation.dt
    ds = config.disturbance
    per_draw = steps_per_draw(ds, dt)
    rand = random_samples(ds, steps, per_draw, config.simulation.seed)
    noise = noise_samples(config.sensor, n_samples(config), config.simulation.seed)
    atol = default_atol(config, rtol)[:L.N_PLANT] if atol is None else atol
    dX = np.empty(L.N_PLANT)
    state = {"u": 0.0, "fr": 0.0}

    def fun(t, y):
        fd0, fe = disturbances_at(t, p)
        st = plant_rhs(np.ascontiguousarray(y), state["u"], fd0 + state["fr"], fe, p, dX,
                       human_torque(t, p))
        if st != L.OK:
            raise _InvalidState(int(st), t)
        return dX.copy()

    times, plants, valves = [0.0], [X[:L.N_PLANT].copy()], []
    event, nfev = None, 0
    for k in range(-(-steps // N)):
        first = k * N
        st = sample_controller(first * dt, X, S, p, noise)
        if st != L.OK:
            event = L.EVENTS[int(st)]
            break
        state["u"] = S[L.S_UVALVE]
        valves.append(state["u"])
        last = min(first + N, steps)
        step = first
        try:
            while step < last:  # pieces of constant random draw
                stop = min(last, (step // per_draw + 1) * per_draw)
                state["fr"] = random_disturbance(rand[min(step, steps - 1) // per_draw],
                                                 p[L.DIST_SCALE], p[L.FD_RAND])
                sol = integrate.solve_ivp(fun, (step * dt, stop * dt), X[:L.N_PLANT],
                                          method=method, rtol=rtol, atol=atol)
                nfev += sol.nfev
                if sol.status != 0:
                    raise RuntimeError(f"{method} failed at t = {sol.t[-1]!r} s: "
                                       f"{sol.message}")
                X[:L.N_PLANT] = sol.y[:, -1]
                step = stop
        except _InvalidState as exc:
            event = L.EVENTS[exc.status]
            break
        times.append(last * dt)
        plants.append(X[:L.N_PLANT].copy())
    return SampledIvpRun(t=np.array(times), plant=np.array(plants), u_valve=np.array(valves),
                         event=event, nfev=int(nfev))
