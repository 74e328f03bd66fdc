"""The baseline controllers' kernels against oracles that are not their code: the
deadband inverse against the deadband (4), the valve inverse against the flows (3), the
PID's closed-loop poles on a double integrator against the characteristic polynomial of
its gains, the ESO's estimation error against its closed-form solution, the
anti-windup against a hand bound, and the sliding mode's reaching and boundary layer
against the hand bounds of its surface's recursion and the continuous solution."""

from __future__ import annotations


import numpy as np
import pytest

from hydroknee import presets
from hydroknee.control.ladrc import eso_sample, eso_sample_matrices
from hydroknee.control.pid import (PID_XI, derivative_filter_coefficient, integrator_sample,
                                   pid_law_sample, pid_sample)
from hydroknee.control.smc import SMC_XI, smc_law_sample, smc_sample
from hydroknee.control.valve_inverse import (command_velocity, deadband_inverse,
                                             velocity_command)
from hydroknee.params import with_controller
from hydroknee.plant.valve import deadband, valve_flows
from hydroknee.scenario import apply_overrides
from hydroknee import layout as L
from hydroknee.sim.packing import initial_state, pack, sampler_state


# ---- the deadband inverse --------------------------------------------------------------

@pytest.mark.parametrize("b_up, b_lo", [(1.5, 1.5), (1.5, 0.7), (0.0, 2.0)])
def test_deadband_inverse_cancels_the_deadband_outside_its_band(b_up, b_lo):
    """E(DBI(u)) = u for |u| >= delta, to the rounding of one addition and one
    subtraction (2 ulp of |u| + b); and the inverse is continuous at the band's edges."""
    band = 0.05
    u = np.concatenate([np.linspace(band, 20.0, 2001), -np.linspace(band, 20.0, 2001)])
    for x in u:
        y = deadband(deadband_inverse(x, b_up, b_lo, band), b_up, b_lo)
        assert abs(y - x) <= 2 * np.spacing(abs(x) + max(b_up, b_lo)), x
    for edge in (band, -band):
        inside = deadband_inverse(edge * (1 - 1e-12), b_up, b_lo, band)
        assert inside == pytest.approx(deadband_inverse(edge, b_up, b_lo, band), abs=1e-9)
    assert deadband_inverse(0.0, b_up, b_lo, band) == 0.0


def test_without_the_inverse_the_deadband_swallows_small_commands():
    """The comparison is not vacuous: (4) alone maps 1 V to 0 V; with the inverse, 1 V."""
    assert deadband(1.0, 1.5, 1.5) == 0.0
    assert deadband(deadband_inverse(1.0, 1.5, 1.5, 0.05), 1.5, 1.5) == pytest.approx(1.0)


# ---- the valve inverse ------------------------------------------------------------------

@pytest.mark.parametrize("v", [0.13, -0.13, 1e-4, -2e-3])
def test_velocity_command_gives_the_flows_of_a_rod_at_that_velocity(v):
    """At the command of velocity_command(v), the flows (3) are those of the chambers'
    volume change at v: Qb = Ab v and Qs = As v (steady pressures)."""
    kv, Ab, As = 3e-5, 7e-4, 3e-4
    u = velocity_command(v, kv, Ab, As)
    Qb, Qs = valve_flows(u, v, kv, Ab / As)
    assert Qb == pytest.approx(Ab * v, rel=1e-12)
    assert Qs == pytest.approx(As * v, rel=1e-12)
    assert command_velocity(u, kv, Ab, As) == pytest.approx(v, rel=1e-12)


# ---- the PID on a double integrator -----------------------------------------------------

def _pid_double_integrator_map(kp, ki, kd, tf, T):
    """One sample of the PID (reference 0, error e = -x) driving x'' = u, held over T:
    the linear map of (x, v, I, D, e_prev), built column by column from the kernels."""
    a = derivative_filter_coefficient(tf, T)

    def step(s):
        x, v, I, D, e_prev = s
        e = -x
        u, D_new = pid_sample(e, I, D, e_prev, True, kp, ki, kd, a, T)
        return np.array([x + T * v + 0.5 * T * T * u, v + T * u,
                         integrator_sample(I, e, T, False), D_new, e])

    return np.column_stack([step(col) for col in np.eye(5)])


@pytest.mark.parametrize("T", [1e-5, 2e-5])
def test_pid_closed_loop_poles_on_a_double_integrator_follow_its_gains(T):
    """Designed poles -5, -10, -20: (s+5)(s+10)(s+20) = s^3 + 35 s^2 + 350 s + 1000, so
    kd = 35, kp = 350, ki = 1000. With the rate filtered by 1/(tf s + 1), x'' = kp e +
    ki int e + kd s e/(tf s + 1), e = -x, gives the characteristic polynomial

        tf s^4 + s^3 + (kp tf + kd) s^2 + (kp + ki tf) s + ki = 0.

    The sampled loop's eigenvalues lambda give s = log(lambda)/T: the four continuous
    roots to first order in T (error halves with T), and as tf -> 0 the designed poles."""
    kp, ki, kd, tf = 350.0, 1000.0, 35.0, 1e-3
    lam = np.linalg.eigvals(_pid_double_integrator_map(kp, ki, kd, tf, T))
    lam = lam[np.argsort(-np.abs(lam))][:4]  # the fifth (the stored error) is ~0
    s = np.sort_complex(np.log(lam.astype(complex)) / T)
    roots = np.sort_complex(np.roots([tf, 1.0, kp * tf + kd, kp + ki * tf, ki]).astype(complex))
    err = np.abs(s - roots) / np.abs(roots)
    assert np.all(err < 300 * T), (s, roots)
    # a ten times faster filter (and a sample well below it): the designed poles
    lam = np.linalg.eigvals(_pid_double_integrator_map(kp, ki, kd, 1e-4, 1e-6)).astype(complex)
    s = np.log(lam[np.abs(lam) > 0.5]) / 1e-6
    slow = np.sort(s.real)[-3:]
    assert slow == pytest.approx([-20.0, -10.0, -5.0], rel=0.03)
    assert np.all(np.abs(s.imag) < 1.0)  # real poles, as designed


def test_pid_pole_error_is_first_order_in_the_sample_period():
    kp, ki, kd, tf = 350.0, 1000.0, 35.0, 1e-3
    roots = np.roots([tf, 1.0, kp * tf + kd, kp + ki * tf, ki]).astype(complex)
    fast = roots[np.argmin(roots.real)]
    errs = []
    for T in (4e-5, 2e-5, 1e-5):
        lam = np.linalg.eigvals(_pid_double_integrator_map(kp, ki, kd, tf, T)).astype(complex)
        s = np.log(lam[np.argmin(np.abs(lam - np.exp(fast * T)))]) / T
        errs.append(abs(s - fast))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(1.7 < r < 2.3 for r in ratios), ratios


# ---- the ESO ----------------------------------------------------------------------------

def _eso_error(omega_o, T, f0, t_end):
    """The sampled ESO on dx/dt = v + f with v = 0 and a constant f = f0, from x(0) = 0
    and z = 0 (errors e1(0) = 0, e2(0) = f0): the errors at the samples."""
    F, G = eso_sample_matrices(omega_o, T)
    n = int(round(t_end / T))
    z1 = z2 = 0.0
    t = np.arange(n + 1) * T
    e1 = np.empty(n + 1)
    e2 = np.empty(n + 1)
    for k in range(n + 1):
        x = f0 * t[k]  # the plant's exact solution
        e1[k], e2[k] = x - z1, f0 - z2
        z1, z2 = eso_sample(z1, z2, 0.0, x, F[0, 0], F[0, 1], F[1, 0], F[1, 1],
                            G[0, 0], G[1, 0], G[0, 1], G[1, 1])
    return t, e1, e2


@pytest.mark.parametrize("omega_o", [50.0, 400.0])
def test_eso_error_converges_at_the_rate_of_its_bandwidth(omega_o):
    """The error of de1/dt = -2w e1 + e2, de2/dt = -w^2 e1 (a double pole at -w) from
    (0, f0) is e1 = f0 t exp(-w t), e2 = f0 (1 + w t) exp(-w t): the sampled ESO follows
    it to first order in w T."""
    f0 = 2.0
    errs = []
    for wT in (0.02, 0.01):
        T = wT / omega_o
        t, e1, e2 = _eso_error(omega_o, T, f0, 8.0 / omega_o)
        ref1 = f0 * t * np.exp(-omega_o * t)
        ref2 = f0 * (1.0 + omega_o * t) * np.exp(-omega_o * t)
        assert np.max(np.abs(e2 - ref2)) < 2.0 * wT * f0
        assert np.max(np.abs(e1 - ref1)) * omega_o < 2.0 * wT * f0
        errs.append(np.max(np.abs(e2 - ref2)))
    assert 1.7 < errs[0] / errs[1] < 2.3
    # at t = 8/w the error is down to (1 + 8) exp(-8) = 0.3 % of f0, not 1/w slower
    assert abs(e2[-1]) < 0.005 * f0


def test_eso_matrices_are_the_matrix_exponential():
    """The closed form exp(AT) = exp(-wT)(I + (A + wI)T) against scipy's expm."""
    from scipy.linalg import expm
    w, T = 300.0, 1e-3
    A = np.array([[-2 * w, 1.0], [-w * w, 0.0]])
    F, G = eso_sample_matrices(w, T)
    np.testing.assert_allclose(F, expm(A * T), rtol=1e-12, atol=1e-14)
    B = np.array([[1.0, 2 * w], [0.0, w * w]])
    M = expm(np.block([[A, B], [np.zeros((2, 4))]]) * T)  # Van Loan: G = int exp(As) ds B
    np.testing.assert_allclose(G, M[:2, 2:], rtol=1e-10, atol=1e-14)


# ---- anti-windup ------------------------------------------------------------------------

def _pid_on_saturated_integrator(anti_windup):
    """The PID law (pid_law_sample) on the paper valve's steady model dx/dt =
    command_velocity(clip(u, 0.5 V)) (kv = 3e-5: at most 0.0214 m/s), a 50 mm step of
    the reference for 2 s, then a hold of the reference there: the rod saturates for
    about 2.3 s."""
    cfg = apply_overrides(with_controller(presets.get("paper"), "pid"), {
        "plant.command_limit": 0.5, "controller.sample_period": 1e-3, "simulation.dt": 1e-3,
        "controller.pid.kp": 20.0, "controller.pid.ki": 100.0, "controller.pid.kd": 0.0,
        "controller.pid.anti_windup": anti_windup})
    p = pack(cfg)
    X = initial_state(cfg)
    S = sampler_state(cfg)
    T, lim, kv, Ab, As = 1e-3, 0.5, p[L.KV_CTRL], p[L.AB], p[L.AS]
    x, x_ref = 0.0, 0.05
    rows = []
    for k in range(int(6.0 / T)):
        st, u, z1 = pid_law_sample(k * T, x_ref, 0.0, 0.0, x, X, S, p)
        assert st == L.OK
        rows.append((k * T, x_ref - x, X[PID_XI], abs(u) >= lim))
        x += T * command_velocity(max(-lim, min(lim, u)), kv, Ab, As)
    return np.array(rows), command_velocity(lim, kv, Ab, As)


def test_anti_windup_bounds_the_integrator_and_the_error_recovers():
    """Hand bound: the integrator grows only while the command is below the limit, where
    kp e + ki I < v_max (the velocity demand below the saturated one) with e > 0, so
    I <= v_max / ki plus one step T e_max. Without anti-windup I grows to about the area
    of the error, and the rod overshoots."""
    rows, v_max = _pid_on_saturated_integrator(True)
    t, e, I, sat = rows.T
    ki, T, e_max = 100.0, 1e-3, 0.05
    assert sat[:100].all() and sat.any()
    assert I.max() <= v_max / ki + T * e_max
    t_free = t[np.flatnonzero(sat)[-1]]  # saturation ends
    assert 2.0 < t_free < 2.6  # 50 mm at 21.4 mm/s
    # PI on an integrator, s^2 + kp s + ki = (s + 10)^2: settled to 1e-4 m 1.5 s later
    assert np.all(np.abs(e[t > t_free + 1.5]) < 1e-4)
    overshoot = -e.min()
    rows_off, _ = _pid_on_saturated_integrator(False)
    assert rows_off[:, 2].max() > 20 * I.max()  # the wound-up integrator
    assert -rows_off[:, 1].min() > 10 * max(overshoot, 1e-6)


# ---- the sliding mode with a boundary layer -------------------------------------------

# lambda [1/s], K [m/s], phi [m], d [m/s]: |d| < K; the layer's time constant phi/K = 50 ms
SMC_LAM, SMC_K, SMC_PHI, SMC_D = 20.0, 0.02, 1e-3, -0.012


def _smc_on_first_order_plant(T, t_end, s0=0.01, substeps=1):
    """smc_sample driving x' = v + d (reference 0, so e = -x) with a constant d, the
    velocity demand held over each period T: the plant is integrated exactly. From
    x(0) = -s0, I(0) = 0 (so s(0) = s0). Returns the sample times, s at the samples
    (the controller's s = e + lambda I) and, on ``substeps`` points inside each period,
    s(t) = e(t) + lambda (I_k + (t - t_k) e_k): the surface with the controller's
    integral interpolated linearly between its samples."""
    n = int(round(t_end / T))
    x, I = -s0, 0.0
    t = np.arange(n + 1) * T
    s = np.empty(n + 1)
    between = []
    for k in range(n + 1):
        e = -x
        v, s[k], I_next = smc_sample(e, I, 0.0, 0.0, 0.0, SMC_LAM, SMC_K, SMC_PHI, T, False)
        for j in range(1, substeps):
            h = j * T / substeps
            between.append((-(x + h * (v + SMC_D))) + SMC_LAM * (I + h * e) - s[k])
        x += T * (v + SMC_D)
        I = I_next
    return t, s, np.array(between)


def test_smc_reaches_the_boundary_layer_and_settles_within_the_hand_bound():
    """With e' = -(v + d) and v = lambda e + K sat(s/phi), the samples obey exactly

        s[k+1] = s[k] - T K sat(s[k]/phi) - T d,

    (the lambda e terms cancel against the integral's T lambda e). Hand bounds:

    - outside the layer |s| falls by T (K sign(s) + d) sign(s) >= T (K - |d|) per
      sample: |s| <= phi after at most |s(0)| / (K - |d|) + T; and not before
      (|s(0)| - phi) / (K + |d|) (the bound is not vacuous);
    - inside it s[k+1] - s* = a (s[k] - s*) with a = 1 - T K/phi in (0, 1) and
      s* = -phi d / K: s stays in the layer and, n samples after entering,
      |s| <= phi |d|/K + a^n (phi + phi |d|/K) (no O(T) term at the samples);
    - between samples s(t) - s[k] = -(t - t_k)(K sat(s[k]/phi) + d): the O(T) slack
      of the continuous surface is T (K + |d|)."""
    T = 1e-4
    t, s, between = _smc_on_first_order_plant(T, 2.0, substeps=4)
    inside = np.abs(s) <= SMC_PHI
    k_r = int(np.argmax(inside))
    assert inside[k_r]
    assert t[k_r] <= abs(s[0]) / (SMC_K - abs(SMC_D)) + T
    assert t[k_r] >= (abs(s[0]) - SMC_PHI) / (SMC_K + abs(SMC_D)) - T
    assert np.all(inside[k_r:])  # the layer is invariant
    a = 1.0 - T * SMC_K / SMC_PHI
    band = SMC_PHI * abs(SMC_D) / SMC_K
    n = np.arange(len(s) - k_r)
    assert np.all(np.abs(s[k_r:]) <= band + a ** n * (SMC_PHI + band) + 1e-15)
    # settled (10 layer time constants after entry): within the band, and at its edge
    settled = s[k_r + int(10 * SMC_PHI / SMC_K / T):]
    assert np.max(np.abs(settled)) <= band * (1 + 1e-3) + 1e-15
    assert np.min(np.abs(settled)) >= 0.99 * band
    # between samples
    assert np.max(np.abs(between)) <= T * (SMC_K + abs(SMC_D)) * (1 + 1e-9)


def _smc_surface_exact(t, s0):
    """The continuous ds/dt = -K sat(s/phi) - d from s0 > phi (d < K): a straight
    line down to phi at t_r = (s0 - phi)/(K + d), then s* + (phi - s*) exp(-K (t -
    t_r)/phi) with s* = -phi d/K."""
    t_r = (s0 - SMC_PHI) / (SMC_K + SMC_D)
    s_star = -SMC_PHI * SMC_D / SMC_K
    return np.where(t < t_r, s0 - (SMC_K + SMC_D) * t,
                    s_star + (SMC_PHI - s_star) * np.exp(-SMC_K * (t - t_r) / SMC_PHI))


def test_smc_sampled_loop_is_first_order_in_the_sample_period():
    """The samples are forward Euler of ds/dt = -K sat(s/phi) - d (the recursion of the
    previous test), so their error against the continuous solution is first order in
    T: it halves with T. s(0) is chosen so that every T meets the layer's edge exactly
    on a sample (t_r = 0.5 s, a multiple of each T): the reaching line is exact and the
    error is the exponential's inside the layer, ~ (T/2)(K/phi)^2 t exp(-K t/phi)
    (phi - s*) at most, bounded by 0.2 T (K/phi) (phi - s*)."""
    s0 = SMC_PHI + 0.5 * (SMC_K + SMC_D)
    s_star = -SMC_PHI * SMC_D / SMC_K
    errs = []
    for T in (4e-4, 2e-4, 1e-4):
        t, s, _ = _smc_on_first_order_plant(T, 1.0, s0=s0)
        err = np.max(np.abs(s - _smc_surface_exact(t, s0)))
        assert err <= 0.2 * T * SMC_K / SMC_PHI * (SMC_PHI - s_star)
        errs.append(err)
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(1.8 < r < 2.2 for r in ratios), ratios


def test_smc_law_sample_is_the_kernel_through_the_valve_inverse():
    """smc_law_sample: u = velocity_command(v) of smc_sample's demand (deadband inverse
    off), the integral advanced by T e, and the sampler entries written as the PID's;
    the acceleration fed forward is the one passed in."""
    cfg = apply_overrides(with_controller(presets.get("retuned"), "smc"), {
        "controller.sample_period": 1e-4, "controller.deadband_inverse": False,
        "controller.smc.acceleration_feedforward": 2e-3})
    p = pack(cfg)
    X = initial_state(cfg)
    S = sampler_state(cfg)
    X[SMC_XI] = 3e-5
    t, x1d, dx1d, ddx1d, x1m = 0.01, -0.03, 0.02, -0.4, -0.0302
    v, s, I_next = smc_sample(x1d - x1m, 3e-5, dx1d, ddx1d, 2e-3,
                              cfg.controller.smc.surface_bandwidth,
                              cfg.controller.smc.switching_gain,
                              cfg.controller.smc.boundary_layer, 1e-4, False)
    st, u, z1 = smc_law_sample(t, x1d, dx1d, ddx1d, x1m, X, S, p)
    assert st == L.OK and z1 == x1m - x1d
    assert u == velocity_command(v, p[L.KV_CTRL], p[L.AB], p[L.AS])
    assert X[SMC_XI] == I_next == 3e-5 + 1e-4 * (x1d - x1m)
    assert S[L.S_UCMD] == u and S[L.S_X2C] == v and S[L.S_X1M] == x1m
    assert S[L.S_DHAT] == 0.0 and S[L.S_COUNT] == 1.0
    # by hand: s = e + lambda I, v = dx1d + ka a_d + lambda e + K sat(s/phi)
    e = x1d - x1m
    lam, K, phi = 20.0, 0.02, 1e-3
    assert s == pytest.approx(e + lam * 3e-5, rel=1e-14)
    sat = max(-1.0, min(1.0, s / phi))
    assert v == pytest.approx(dx1d + 2e-3 * ddx1d + lam * e + K * sat, rel=1e-14)
