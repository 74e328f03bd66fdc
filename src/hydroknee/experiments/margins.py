"""The sampled, delayed loop's linear margins at operating points along the reference
(``hydroknee margins``, docs/margins.md).

At each of ``points`` instants ``t_k`` of one period of the reference:

1. **The operating point.** The rod at the reference's position ``x_k = x1d(t_k)`` (the
   points evenly over the reference's range, :func:`reference_times`), at
   rest, the chamber pressures holding the static load and the valve command ``u0`` that
   keeps them (the flows that feed the leakage): the root of the plant's rates
   (:func:`operating_point`, from the textbook split ``(Psup - Pb) / (Ps - Pt) = (Ab /
   As)^2`` for the orifice valve, the configured pressures for the paper's), the spool
   at ``u0``.
2. **The plant**, linearised by central differences of the simulator's right-hand side
   (:func:`hydroknee.sim.rhs.plant_rhs`) about it, with the disturbance, the
   interaction force and the human's torque at zero, and discretised over the sample
   period exactly (zero-order hold, :func:`~hydroknee.experiments.margins_linear.zoh`).
   Its outputs are what the law reads, ``x1, x2, Pb, Ps``; the sensor's position path
   is the sample of the true position (noise and quantisation left out).
3. **The law's one-sample map**, the compiled :func:`hydroknee.realtime.step_kernel`,
   linearised by central differences about the same point with the reference held at
   ``x_k`` (a constant reference at the knee angle of ``x_k``); its states are the
   controller's (RBF weights aside: adaptation is frozen at ``W_hat(0)``) and what it
   keeps between samples (the last measured position and command), first settled by the
   map itself with the plant held at the point. States the map leaves unchanged are
   dropped.
4. **The valve's overlap** (``plant.deadband_*``) and the law's deadband inverse
   (``controller.deadband_inverse``) are linearised by their slopes outside the band
   (the overlap removed, the inverse off): the loop's gain for commands that open the
   valve. The seal friction (Coulomb and Stribeck) is left out unless
   ``friction=True``: its smoothed slope at rest, ``(Fc + Fs) / v_f``, holds only below
   ``plant.friction_velocity``.
5. **The loop**, broken at the valve command with ``controller.delay_samples``
   (:class:`~hydroknee.experiments.margins_linear.LinearLoop`), and its margins
   (:func:`~hydroknee.experiments.margins_linear.loop_margins`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .. import layout as L
from ..control.law import W0, W1, W2, ZHAT
from ..params import Config
from .margins_linear import LinearLoop, Margins, fd_jacobian, loop_margins, zoh

#: Default number of operating points over one reference period.
MARGIN_POINTS = 4
#: Samples of the law's own map that settle its states at a point (at most).
SETTLE_SAMPLES = 20000
#: The law's states considered (past the plant's in ``X``: the disturbance observer,
#: the high-gain observer, the baselines' states) and the sampler's entries.
LAW_STATES = (("Z_hat", ZHAT), ("w1", W1), ("w2", W2), ("C0", W2 + 1), ("C1", W2 + 2),
              ("C2", W2 + 3))
SAMPLER_ENTRIES = (("x1_last", L.S_X1M), ("u_last", L.S_UCMD), ("x2_used", L.S_X2C),
                   ("D_hat", L.S_DHAT))
#: The plant's states and the central-difference steps about them (x1 [m], x2 [m/s], Pb,
#: Ps [Pa], spool [V], spool rate [V/s]); the law's inputs likewise.
PLANT_STEPS = {L.XP: 1e-8, L.VP: 1e-6, L.PB: 10.0, L.PS: 10.0, L.XSP: 1e-5, L.VSP: 1e-3}
INPUT_STEPS = (1e-8, 1e-6, 10.0, 10.0)
U_STEP = 1e-5


@dataclass(frozen=True)
class OperatingPoint:
    """One operating point: the time ``t`` [s] of the reference it is taken at, the rod
    position ``x1`` [m], the knee angle ``q`` [rad], the pressures ``Pb``, ``Ps`` [Pa],
    the holding command ``u0`` [V], the plant's residual rates there (``residual``: [m/s^2,
    Pa/s, Pa/s]) and the law's command at the point ``u_law`` [V]."""

    t: float
    x1: float
    q: float
    Pb: float
    Ps: float
    u0: float
    residual: tuple
    u_law: float


@dataclass(frozen=True)
class PointMargins:
    """An operating point's linear loop and its margins; ``omega`` [rad/s] and ``L``
    (the return ratio there, complex) for the figures."""

    point: OperatingPoint
    loop: LinearLoop = field(repr=False)
    margins: Margins
    plant_states: tuple
    law_states: tuple
    omega: np.ndarray = field(repr=False)
    L: np.ndarray = field(repr=False)


def packable(config: Config) -> Config:
    """``config`` with an automatic plant step (``simulation.dt = "auto"``) set to the
    sample period: the linearisation integrates nothing, and packing needs a step."""
    if config.simulation.dt != "auto":
        return config
    from ..scenario import apply_overrides

    return apply_overrides(config, {"simulation.dt": config.controller.sample_period})


def linearisation_params(config: Config, friction: bool = False) -> np.ndarray:
    """The packed parameters the linearisation uses (module docstring, 4): the overlap
    removed, the deadband inverse off, no disturbance, the friction unless ``friction``."""
    from ..sim.packing import pack

    p = pack(config).copy()
    p[L.B_UP] = p[L.B_LO] = 0.0
    p[L.DBI] = 0.0
    p[L.DIST_SCALE] = 0.0
    if not friction:
        p[L.FRICTION] = 0.0
    return p


def knee_angle(x1: float, p: np.ndarray) -> float:
    """The knee angle [rad] of the rod position ``x1`` [m] through the linkage (11)."""
    from ..plant.linkage import linkage_arm

    cq2 = linkage_arm(x1, p[L.D5], p[L.D6], p[L.D7])[0]
    return float(p[L.Q_OFF] + math.acos(min(max(cq2, -1.0), 1.0)))


def reference_times(config: Config, points: int) -> np.ndarray:
    """Instants [s] of the reference at ``points`` rod positions evenly from its lowest to
    its highest over one period (the sine's ``1/frequency``; a table's period or, not
    periodic, its span): each the first instant of a fine grid (2000 per period) nearest
    the position. One point is the period's middle position."""
    from ..sim.exogenous import reference_at
    from ..sim.packing import pack

    p = pack(packable(config))
    if config.reference.kind == "sine":
        t0, period = 0.0, 1.0 / config.reference.frequency
    else:
        t0, period = float(p[L.REF_T0]), float(p[L.REF_PERIOD])
        if not period > 0:
            period = float(config.simulation.duration)
    t = t0 + period * np.arange(2000) / 2000
    x = np.array([reference_at(float(tk), p)[0] for tk in t])
    if points == 1:
        targets = [0.5 * (x.min() + x.max())]
    else:
        targets = np.linspace(x.min(), x.max(), points)
    return np.array([t[int(np.argmin(np.abs(x - xt)))] for xt in targets])


def _plant_rates(p: np.ndarray, X: np.ndarray, u: float) -> np.ndarray:
    from ..sim.rhs import plant_rhs

    dX = np.full(X.size, np.nan)
    plant_rhs(X, u, 0.0, 0.0, p, dX, 0.0)
    return dX[:L.N_PLANT]


def operating_point_state(config: Config, p: np.ndarray, x1: float) -> tuple:
    """``(X, u0, residual)``: the plant state at rest at ``x1`` [m] whose rates vanish
    (module docstring, 1), its holding command [V] and the rates left ([m/s^2, Pa/s,
    Pa/s]).

    Nested roots of the kernel's rates: for a pressure ``Ps``, ``Pb`` balances the force
    (the rod's acceleration is linear in ``Pb``), ``u0`` zeroes chamber b's rate (a
    bracketed root in the command); ``Ps`` is the root of chamber s's rate (the most interior root, away from the tank's and the
    supply's pressures, when there are several). Without leakage every ``Ps`` is a root and the split is kept.
    """
    from scipy.optimize import brentq

    pl = config.plant
    Ab, As = pl.area_b, pl.area_s
    if pl.valve_model == "orifice":
        rho2 = (Ab / As) ** 2
        Ps0 = Ab * (pl.supply_pressure + rho2 * pl.tank_pressure) / (As + rho2 * Ab)
        grid = np.linspace(pl.tank_pressure, pl.supply_pressure, 402)[1:-1]
    else:
        Ps0 = config.initial.pressure_s
        grid = np.linspace(0.05, 4.0, 400) * Ps0
    X = np.zeros(W0 + 1)
    X[L.XP] = x1
    u_lim = pl.command_limit if pl.command_limit > 0 else 10.0

    def rates(Pb, Ps, u):
        X[L.PB], X[L.PS] = Pb, Ps
        X[L.XSP] = u if p[L.SP_W] > 0 else 0.0
        return _plant_rates(p, X, u)

    def balance(Ps):
        Pb1 = Ps * As / Ab
        a1, a2 = rates(Pb1, Ps, 0.0)[L.VP], rates(Pb1 + 1e5, Ps, 0.0)[L.VP]
        Pb = Pb1 - a1 * 1e5 / (a2 - a1) if a2 != a1 else Pb1
        f = (lambda u: rates(Pb, Ps, u)[L.PB])
        lo, hi = f(-u_lim), f(u_lim)  # their signs compared: a product may overflow
        if f(0.0) == 0.0 or (lo > 0.0 and hi > 0.0) or (lo < 0.0 and hi < 0.0):
            u = 0.0
        else:
            u = brentq(f, -u_lim, u_lim, xtol=1e-15, rtol=1e-15)
        return Pb, u, rates(Pb, Ps, u)[L.PS]

    phi = np.array([balance(P)[2] for P in grid])
    Ps = Ps0
    if np.any(phi != 0.0):
        roots = [brentq(lambda P: balance(P)[2], a, b, xtol=1e-6)
                 for a, b, fa, fb in zip(grid[:-1], grid[1:], phi[:-1], phi[1:])
                 if fa * fb < 0]
        if roots:  # the most interior: away from the tank's and the supply's pressures
            def room(P):
                Pb_ = balance(P)[0]
                return min(P, Pb_) - pl.tank_pressure if pl.valve_model != "orifice" else min(
                    P - pl.tank_pressure, Pb_ - pl.tank_pressure, pl.supply_pressure - P,
                    pl.supply_pressure - Pb_)
            Ps = max(roots, key=room)
    Pb, u0, _ = balance(Ps)
    d = rates(Pb, Ps, u0)
    return X[:L.N_PLANT].copy(), float(u0), (float(d[L.VP]), float(d[L.PB]), float(d[L.PS]))


def plant_matrices(p: np.ndarray, X0: np.ndarray, u0: float) -> tuple:
    """``(A, B, C, states)``: the plant's Jacobian at ``(X0, u0)`` by central differences
    of :func:`~hydroknee.sim.rhs.plant_rhs` (the spool's states only with spool dynamics,
    ``p[SP_W] > 0``), and the output matrix of ``x1, x2, Pb, Ps``."""
    idx = [L.XP, L.VP, L.PB, L.PS] + ([L.XSP, L.VSP] if p[L.SP_W] > 0 else [])
    names = ("x1", "x2", "Pb", "Ps", "xs", "vs")[:len(idx)]
    X = np.zeros(W0 + 1)
    X[:L.N_PLANT] = X0

    def f(z):
        X[idx] = z[:-1]
        return _plant_rates(p, X, z[-1])[idx]

    J = fd_jacobian(f, np.append(X0[idx], u0), [PLANT_STEPS[i] for i in idx] + [U_STEP])
    C = np.zeros((4, len(idx)))
    C[range(4), range(4)] = 1.0
    return J[:, :-1], J[:, -1:], C, names


def _law_arrays(config: Config):
    from ..sim.packing import initial_state, sampler_state

    return initial_state(config).copy(), sampler_state(config).copy()


def law_matrices(config: Config, p_law: np.ndarray, y0: np.ndarray, t: float,
                 settle: int = SETTLE_SAMPLES) -> tuple:
    """``(Ac, Bc, Cc, Dc, states, u_law)``: the law's one-sample map
    (:func:`hydroknee.realtime.step_kernel`) linearised about its settled state at the
    measurement ``y0 = (x1, x2, Pb, Ps)`` (module docstring, 3); the states it leaves
    unchanged dropped, the RBF weights frozen.

    Raises
    ------
    RuntimeError
        The law has no command at the point (a barrier violation or a non-finite one).
    """
    from ..realtime import step_kernel

    X, S = _law_arrays(config)
    slots_x = [i for _, i in LAW_STATES]
    slots_s = [i for _, i in SAMPLER_ENTRIES]
    names = [n for n, _ in LAW_STATES] + [n for n, _ in SAMPLER_ENTRIES]
    W = X[W0:].copy()
    S[L.S_X1M] = y0[0]

    def step(xc, y, X=X, S=S):
        X[slots_x] = xc[:len(slots_x)]
        X[W0:] = W  # adaptation frozen
        S[slots_s] = xc[len(slots_x):]
        st, u, _ = step_kernel(t, y[0], y[1], y[2], y[3], X, S, p_law)
        if st != L.OK:
            raise RuntimeError(f"the law has no command at the operating point "
                               f"({L.EVENTS[int(st)]})")
        return np.concatenate([X[slots_x], S[slots_s]]), u

    xc = np.concatenate([X[slots_x], S[slots_s]])
    for _ in range(settle):  # the law's own states settle at the held measurement
        nxt, _ = step(xc, y0)
        done = np.all(np.abs(nxt - xc) <= 1e-13 * (1.0 + np.abs(xc)))
        xc = nxt
        if done:
            break
    count = S[L.S_COUNT]

    def g(z):
        S[L.S_COUNT] = count
        nxt, u = step(z[:xc.size], z[xc.size:])
        return np.append(nxt, u)

    h = np.concatenate([1e-7 * np.maximum(1.0, np.abs(xc)), INPUT_STEPS])
    J = fd_jacobian(g, np.concatenate([xc, y0]), h)
    S[L.S_COUNT] = count
    _, u_law = step(xc, y0)
    n = xc.size
    Ac, Bc, Cc, Dc = J[:n, :n], J[:n, n:], J[n:, :n], J[n:, n:]
    keep = [j for j in range(n)
            if not (np.allclose(Ac[j], np.eye(n)[j], rtol=0, atol=1e-12)
                    and np.allclose(Bc[j], 0.0, rtol=0, atol=1e-12))
            and not (np.allclose(Ac[:, j], 0.0, atol=1e-12) and abs(Cc[0, j]) <= 1e-12)]
    return (Ac[np.ix_(keep, keep)], Bc[keep], Cc[:, keep], Dc,
            tuple(names[j] for j in keep), float(u_law))


def frozen_reference_params(p: np.ndarray, q: float) -> np.ndarray:
    """``p`` with the reference held at the knee angle ``q`` [rad]: the sinusoid of
    amplitude zero about ``q``."""
    out = p.copy()
    out[L.REF_KIND] = L.REF_SINE
    out[L.Q_MEAN] = q
    out[L.Q_AMP] = 0.0
    return out


def point_margins(config: Config, t: float, *, friction: bool = False,
                  n_freq: int = 400) -> PointMargins:
    """The linear loop and its margins at the reference's instant ``t`` [s] (module
    docstring)."""
    from ..sim.exogenous import reference_at
    from ..sim.packing import pack

    T = config.controller.sample_period
    if not T > 0:
        raise ValueError("controller.sample_period = 0: the margins are of the sampled "
                         "loop; set controller.sample_period > 0")
    config = packable(config)
    x1 = float(reference_at(t, pack(config))[0])
    p = linearisation_params(config, friction)
    q = knee_angle(x1, p)
    X0, u0, res = operating_point_state(config, p, x1)
    A, B, C, pnames = plant_matrices(p, X0, u0)
    Ad, Bd = zoh(A, B, T)
    y0 = np.array([X0[L.XP], X0[L.VP], X0[L.PB], X0[L.PS]])
    Ac, Bc, Cc, Dc, lnames, u_law = law_matrices(config, frozen_reference_params(p, q), y0,
                                                 t)
    loop = LinearLoop(Ad=Ad, Bd=Bd, C=C, Ac=Ac, Bc=Bc, Cc=Cc, Dc=Dc,
                      delay=int(config.controller.delay_samples), T=T)
    m = loop_margins(loop)
    omega = np.geomspace(1e-3 * math.pi / T, math.pi / T, n_freq)
    point = OperatingPoint(t=float(t), x1=x1, q=q, Pb=float(X0[L.PB]), Ps=float(X0[L.PS]),
                           u0=u0, residual=res, u_law=u_law)
    return PointMargins(point=point, loop=loop, margins=m, plant_states=pnames,
                        law_states=lnames, omega=omega, L=loop.frequency_response(omega))


@dataclass(frozen=True)
class MarginsResult:
    """What :func:`run_margins` computed: per controller, its preset (where its gains
    come from), its configuration and its points' margins."""

    plant: str
    controllers: tuple
    presets: dict
    configs: dict = field(repr=False)
    points: dict = field(repr=False)
    friction: bool = False


def run_margins(plant: str, controllers: Sequence[str], *, points: int = MARGIN_POINTS,
                overrides: dict | None = None, friction: bool = False,
                progress: Callable[[int, int], None] | None = None) -> MarginsResult:
    """The margins of each controller (with its tuned gains on ``plant``'s preset,
    :func:`hydroknee.experiments.compare.controller_config`) at ``points`` operating
    points over one reference period (:func:`reference_times`), ``overrides`` applied on
    top. Writes nothing."""
    from .compare import controller_config

    presets, configs, out = {}, {}, {}
    total, done = len(controllers) * points, 0
    for name in controllers:
        preset, cfg = controller_config(plant, name, "tuned", overrides)
        presets[name], configs[name] = preset, cfg
        rows = []
        for t in reference_times(cfg, points):
            rows.append(point_margins(cfg, float(t), friction=friction))
            done += 1
            if progress is not None:
                progress(done, total)
        out[name] = rows
    return MarginsResult(plant=plant, controllers=tuple(controllers), presets=presets,
                         configs=configs, points=out, friction=friction)


__all__ = ["MARGIN_POINTS", "OperatingPoint", "PointMargins", "MarginsResult",
           "linearisation_params", "knee_angle", "reference_times", "operating_point_state",
           "plant_matrices", "law_matrices", "frozen_reference_params", "point_margins",
           "run_margins"]
