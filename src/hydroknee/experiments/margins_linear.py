"""The linear machinery of ``hydroknee margins``: finite-difference Jacobians, the
zero-order-hold discretisation, the sampled and delayed loop broken at the valve command,
and its margins (docs/margins.md).

Nothing here knows the exoskeleton: the plant is any ``dx/dt = f(x, u)`` and the law any
one-sample map ``(xc[n+1], u[n]) = g(xc[n], y[n])``, so that the closed forms of the
tests (a sampled integrator under a proportional law) go through the same functions as
the hydraulic plant. :mod:`hydroknee.experiments.margins` builds the maps from the
simulator's kernels.

The loop, with the plant sampled at the law's period ``T`` and the command applied ``d``
samples after the law computed it::

    x[n+1] = Ad x[n] + Bd v[n],  y[n] = C x[n]            (plant, zero-order hold)
    xc[n+1] = Ac xc[n] + Bc y[n], u[n] = Cc xc[n] + Dc y[n] (the law's one-sample map)
    v[n] = u[n - d]                                        (the delay line)

broken at the valve command ``v``: the return ratio is ``L(z) = -z^-d K(z) P(z)``
(``P = C (zI - Ad)^-1 Bd``, ``K`` the law from ``y`` to ``u``), so that the closed loop
is ``1 / (1 + L)`` in python-control's convention and the sensitivity ``S = 1/(1 + L)``.
Requires the optional dependency ``control``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..optional import require


def control_module():
    """python-control, or an ImportError saying how to install it."""
    return require("control", "hydroknee margins")


def fd_jacobian(f: Callable[[np.ndarray], np.ndarray], x0, steps) -> np.ndarray:
    """Central finite differences of ``f`` at ``x0``: ``J[:, j] = (f(x0 + h_j e_j) -
    f(x0 - h_j e_j)) / (2 h_j)``. At a kink (a flow branch, a valve inverse's switch)
    this is the mean of the two one-sided slopes, which is the describing function of
    a small sine about it."""
    x0 = np.asarray(x0, dtype=float)
    steps = np.broadcast_to(np.asarray(steps, dtype=float), x0.shape)
    cols = []
    for j in range(x0.size):
        xp, xm = x0.copy(), x0.copy()
        xp[j] += steps[j]
        xm[j] -= steps[j]
        cols.append((np.asarray(f(xp), dtype=float) - np.asarray(f(xm), dtype=float))
                    / (2.0 * steps[j]))
    return np.column_stack(cols) if cols else np.zeros((np.asarray(f(x0)).size, 0))


def zoh(A, B, T: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold discretisation over ``T`` [s]: ``Ad = exp(A T)``, ``Bd =
    int_0^T exp(A s) ds B``, from the matrix exponential of ``[[A, B], [0, 0]] T``."""
    from scipy.linalg import expm

    A, B = np.atleast_2d(A).astype(float), np.asarray(B, dtype=float).reshape(len(A), -1)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * T, B * T
    E = expm(M)
    return E[:n, :n], E[:n, n:]


@dataclass(frozen=True)
class LinearLoop:
    """The sampled loop's parts (the module docstring's notation).

    Attributes
    ----------
    Ad, Bd, C : ndarray
        The plant over one period (input the valve command [V], outputs the measured
        channels).
    Ac, Bc, Cc, Dc : ndarray
        The law's one-sample map linearised (inputs the measured channels, output the
        command [V]).
    delay : int
        Samples between the law's command and the valve, ``controller.delay_samples``.
    T : float
        The sample period [s].
    """

    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    delay: int
    T: float

    def closed_loop_matrix(self) -> np.ndarray:
        """The closed loop's state matrix, states ``[x, xc, v[n-1] ... v[n-d]]``."""
        n, nc, d = self.Ad.shape[0], self.Ac.shape[0], self.delay
        N = n + nc + d
        A = np.zeros((N, N))
        A[:n, :n] = self.Ad
        A[n:n + nc, :n] = self.Bc @ self.C
        A[n:n + nc, n:n + nc] = self.Ac
        u_row = np.zeros((1, N))  # u[n] = Cc xc + Dc C x
        u_row[0, :n] = (self.Dc @ self.C)[0]
        u_row[0, n:n + nc] = self.Cc[0]
        if d == 0:
            A[:n] += self.Bd @ u_row
        else:
            A[:n, n + nc + d - 1] = self.Bd[:, 0]  # v[n] = u[n - d], the register's last
            A[n + nc] = u_row[0]  # the register's first holds u[n]
            for i in range(1, d):
                A[n + nc + i, n + nc + i - 1] = 1.0
        return A

    def return_ratio(self):
        """``L(z) = -z^-d K(z) P(z)`` as a discrete ``control.StateSpace`` (input and
        output the valve command)."""
        ct = control_module()
        P = ct.ss(self.Ad, self.Bd, self.C, np.zeros((self.C.shape[0], 1)), self.T)
        if self.Ac.shape[0]:
            K = ct.ss(self.Ac, self.Bc, self.Cc, self.Dc, self.T)
        else:
            K = ct.ss([], [], [], self.Dc, self.T)
        Lp = ct.series(P, K)
        if self.delay:
            d = self.delay
            Ad = np.eye(d, k=-1)
            Bd = np.zeros((d, 1))
            Bd[0, 0] = 1.0
            Cd = np.zeros((1, d))
            Cd[0, -1] = 1.0
            Lp = ct.series(Lp, ct.ss(Ad, Bd, Cd, [[0.0]], self.T))
        return -Lp

    def frequency_response(self, omega) -> np.ndarray:
        """``L(exp(j omega T))`` at ``omega`` [rad/s], computed from the parts."""
        z = np.exp(1j * np.asarray(omega, dtype=float) * self.T)
        n, nc = self.Ad.shape[0], self.Ac.shape[0]
        out = np.empty(z.shape, dtype=complex)
        for i, zi in enumerate(z.ravel()):
            P = self.C @ np.linalg.solve(zi * np.eye(n) - self.Ad, self.Bd)
            K = self.Dc.astype(complex)
            if nc:
                K = K + self.Cc @ np.linalg.solve(zi * np.eye(nc) - self.Ac, self.Bc)
            out.ravel()[i] = -(K @ P)[0, 0] * zi ** (-self.delay)
        return out


@dataclass(frozen=True)
class Margins:
    """The margins of one sampled loop.

    Attributes
    ----------
    gain_margin : float
        The factor [-] by which the loop gain can rise before the loop is unstable (inf:
        no phase crossover up to the Nyquist frequency); for an unstable loop the factor
        below 1 of the nearest crossing; ``gain_margin_db`` in dB.
    phase_crossover : float
        Its frequency [Hz] (NaN without one).
    phase_margin : float
        [deg] at the gain crossover (inf without one).
    gain_crossover : float
        [Hz].
    delay_margin : float
        The extra delay [s] the loop takes before it is unstable, the smallest
        ``PM_i / omega_i`` over the gain crossovers (inf without one, NaN for an
        unstable loop); ``delay_margin_samples`` in sample periods.
    sensitivity_peak : float
        ``max |S|`` [-] on the frequency grid up to the Nyquist frequency, at
        ``sensitivity_frequency`` [Hz].
    stable : bool
        Every closed-loop eigenvalue inside the unit circle (or on it, within
        :data:`MARGINAL`).
    spectral_radius : float
        The largest closed-loop eigenvalue's modulus [-].
    pole_frequency, pole_damping : float
        The least-damped oscillatory closed-loop eigenvalue (:func:`dominant_pole`): its
        damped frequency [Hz] and damping ratio [-] (negative: a growing oscillation).
    """

    gain_margin: float
    gain_margin_db: float
    phase_crossover: float
    phase_margin: float
    gain_crossover: float
    delay_margin: float
    delay_margin_samples: float
    sensitivity_peak: float
    sensitivity_frequency: float
    stable: bool
    spectral_radius: float
    pole_frequency: float
    pole_damping: float

    def as_dict(self) -> dict:
        return {k: (bool(v) if isinstance(v, (bool, np.bool_)) else float(v))
                for k, v in self.__dict__.items()}


#: The largest eigenvalue modulus counted as stable: a neutral mode on the unit circle
#: (the chambers' common pressure without leakage, which no flow of (3) sees) is
#: marginal, not growing.
MARGINAL = 1.0 + 1e-9

#: Points of the dense frequency grid for the sensitivity peak (log-spaced from 1e-4 of
#: the Nyquist frequency up to it, plus the Nyquist frequency itself).
GRID_POINTS = 4000


def dominant_pole(eigs, T: float) -> tuple[float, float, float]:
    """``(spectral radius, frequency [Hz], damping ratio)``: the largest eigenvalue modulus,
    and the least-damped oscillatory eigenvalue (``Im lambda > 0``; the largest real one
    when there is none) mapped by ``s = ln(lambda) / T``: its damped frequency ``|Im s| /
    2 pi`` and damping ratio ``-Re s / |s|``."""
    eigs = np.asarray(eigs, dtype=complex)
    rho = float(np.max(np.abs(eigs))) if eigs.size else 0.0
    osc = eigs[(eigs.imag > 1e-12) & (np.abs(eigs) > 0)]
    if osc.size:
        s = np.log(osc) / T
        zeta = -s.real / np.abs(s)
        k = int(np.argmin(zeta))
        return rho, float(abs(s[k].imag) / (2 * math.pi)), float(zeta[k])
    real = eigs[np.abs(eigs) > 0]
    if not real.size:
        return rho, math.nan, 1.0
    lam = real[np.argmax(np.abs(real))]
    s = np.log(complex(lam)) / T
    return rho, float(abs(s.imag) / (2 * math.pi)), float(-s.real / abs(s))


def loop_margins(loop: LinearLoop) -> Margins:
    """The gain, phase and delay margins (``control.stability_margins`` on
    :meth:`LinearLoop.return_ratio`), the sensitivity peak on a dense grid up to the
    Nyquist frequency, and the closed loop's stability from its eigenvalues.

    python-control looks for crossings inside the grid; a phase crossover at the Nyquist
    frequency itself (a sampled integrator under a proportional law, whose ``L`` is real
    and negative there) is added from ``L(-1)``.
    """
    ct = control_module()
    T = loop.T
    w_nyq = math.pi / T
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, w_pc, w_gc, _ = ct.stability_margins(loop.return_ratio(), returnall=True)
    gm, pm, w_pc, w_gc = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (gm, pm, w_pc, w_gc))
    L_nyq = complex(loop.frequency_response([w_nyq])[0])
    if abs(L_nyq.imag) <= 1e-9 * max(abs(L_nyq), 1e-300) and L_nyq.real < 0:
        gm = np.append(gm, -1.0 / L_nyq.real)
        w_pc = np.append(w_pc, w_nyq)
    eigs = np.linalg.eigvals(loop.closed_loop_matrix())
    rho, f_pole, zeta = dominant_pole(eigs, T)
    # the margin is the nearest crossing: above 1 for a stable loop, below for an
    # unstable one (the factor that would bring its poles back to the unit circle)
    side = gm > 1.0 if rho <= MARGINAL else gm < 1.0
    rising = gm[side] if np.any(side) else gm
    w_rising = w_pc[side] if np.any(side) else w_pc
    if rising.size:
        i = int(np.argmin(np.abs(np.log(rising))))
        g, f_pc = float(rising[i]), float(w_rising[i] / (2 * math.pi))
    else:
        g, f_pc = math.inf, math.nan
    if pm.size:
        j = int(np.argmin(np.abs(pm)))
        p_m, f_gc = float(pm[j]), float(w_gc[j] / (2 * math.pi))
        pm_pos = np.mod(np.radians(pm), 2 * math.pi)
        dm = float(np.min(pm_pos / w_gc))
    else:
        p_m, f_gc, dm = math.inf, math.nan, math.inf
    omega = np.append(np.geomspace(1e-4 * w_nyq, w_nyq, GRID_POINTS), w_nyq)
    S = np.abs(1.0 / (1.0 + loop.frequency_response(omega)))
    k = int(np.argmax(S))
    if rho > MARGINAL:
        dm = math.nan  # no delay margin: the loop is unstable without extra delay
    return Margins(gain_margin=g, gain_margin_db=20 * math.log10(g) if g > 0 else -math.inf,
                   phase_crossover=f_pc, phase_margin=p_m, gain_crossover=f_gc,
                   delay_margin=dm, delay_margin_samples=dm / T, sensitivity_peak=float(S[k]),
                   sensitivity_frequency=float(omega[k] / (2 * math.pi)),
                   stable=bool(rho <= MARGINAL), spectral_radius=rho, pole_frequency=f_pole,
                   pole_damping=zeta)


def integrator_bounds(g: float, d: int) -> dict:
    """The closed forms of ``e[n+1] = e[n] - g e[n-d]`` (``g = k kp T``, a sampled
    integrator ``dx/dt = k u`` under ``u = -kp x`` with ``d`` samples of delay), for
    ``0 < g < 2``: ``L = g z^-d / (z - 1)``; its gain margin ``2 sin(pi / (2 (2d + 1))) /
    g`` (the phase crossover at ``omega T = pi / (2d + 1)``), its gain crossover at
    ``omega T = 2 arcsin(g / 2)``, its phase margin ``pi/2 - (d + 1/2) omega T`` [rad] and
    its delay margin ``pi / (2 omega T) - d - 1/2`` samples."""
    wc = 2 * math.asin(g / 2)
    pm = math.pi / 2 - (d + 0.5) * wc
    return {"gain_margin": 2 * math.sin(math.pi / (2 * (2 * d + 1))) / g,
            "phase_crossover_wT": math.pi / (2 * d + 1), "gain_crossover_wT": wc,
            "phase_margin_deg": math.degrees(pm), "delay_margin_samples": pm / wc}


__all__ = ["control_module", "fd_jacobian", "zoh", "LinearLoop", "Margins", "GRID_POINTS",
           "dominant_pole", "loop_margins", "integrator_bounds"]
