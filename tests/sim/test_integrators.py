"""Classical RK4: convergence order on problems with exact solutions, and the
observed order of the compiled closed loop itself."""

import numba
import numpy as np
from scipy.linalg import expm

from hydroknee import simulate
from hydroknee.sim.integrators import rk4_combine, rk4_integrate, rk4_stage

A = np.array([[-1.0, 5.0, 0.0],
              [-5.0, -1.0, 0.0],
              [0.5, 1.0, -2.0]])
X0 = np.array([1.0, -0.5, 2.0])


@numba.njit(cache=False)
def _linear_rhs(t, x, dx):
    dx[0] = -1.0 * x[0] + 5.0 * x[1]
    dx[1] = -5.0 * x[0] - 1.0 * x[1]
    dx[2] = 0.5 * x[0] + 1.0 * x[1] - 2.0 * x[2]


@numba.njit(cache=False)
def _time_varying_rhs(t, x, dx):
    # x' = cos(t) x, x(0) = 1: x = exp(sin t)
    dx[0] = np.cos(t) * x[0]


def observed_orders(errors):
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


def test_stage_and_combine():
    x = np.array([1.0, 2.0])
    out = np.empty(2)
    rk4_stage(out, x, 0.5, np.array([2.0, -2.0]), 2)
    np.testing.assert_array_equal(out, [2.0, 1.0])
    rk4_combine(x, 6.0, np.ones(2), np.ones(2), np.ones(2), np.ones(2), 2)
    np.testing.assert_array_equal(x, [7.0, 8.0])
    # only the first n entries are touched (the sampled loop integrates the plant alone)
    rk4_combine(x, 6.0, np.ones(2), np.ones(2), np.ones(2), np.ones(2), 1)
    np.testing.assert_array_equal(x, [13.0, 8.0])


def test_rk4_order_four_on_linear_system():
    T = 2.0
    exact = expm(A * T) @ X0
    errors = []
    for n in (25, 50, 100, 200):
        x = rk4_integrate(_linear_rhs, X0, 0.0, T / n, n)
        errors.append(np.max(np.abs(x - exact)))
    orders = observed_orders(errors)
    assert np.all((orders > 3.85) & (orders < 4.15)), orders
    assert errors[-1] < 1e-7


def test_rk4_order_four_on_time_varying_problem_and_t0():
    errors = []
    for n in (20, 40, 80, 160):
        # start at t0 = 1 to check the stage times t0 + s h (+ h/2, + h)
        x = rk4_integrate(_time_varying_rhs, np.array([np.exp(np.sin(1.0))]), 1.0, 3.0 / n, n)
        errors.append(abs(x[0] - np.exp(np.sin(4.0))))
    orders = observed_orders(errors)
    assert np.all((orders > 3.8) & (orders < 4.2)), orders


def test_rk4_does_not_modify_x0():
    x0 = X0.copy()
    rk4_integrate(_linear_rhs, x0, 0.0, 0.01, 10)
    np.testing.assert_array_equal(x0, X0)


# Scales of the closed-loop state components for a dimensionless error norm:
# xp [m], vp [m/s], Pb, Ps [Pa], Z_hat [m/s^2], w1 [m], w2, RBF weights.
# by layout position: xp, vp, Pb, Ps, spool position and velocity (at rest here),
# Z_hat, w1, w2, then the 11 weights
STATE_SCALE = np.array([1e-2, 1e-1, 1e6, 1e6, 1.0, 1e3, 1e1, 1e-2, 1e-5] + [1.0] * 3 + [1.0] * 11)
# (the three ones after w2: the baselines' states C0-C2, zero under this law)


def closed_loop_errors(config_of_dt, dt0, controller="sf"):
    X = [simulate(config_of_dt(dt0 / 2 ** k), controller).final_state for k in range(3)]
    e1 = np.max(np.abs(X[0] - X[1]) / STATE_SCALE)
    e2 = np.max(np.abs(X[1] - X[2]) / STATE_SCALE)
    return e1, e2


def test_closed_loop_observed_order_is_four(nominal):
    """State feedback on the nominal loop (smooth right-hand side) with the control
    evaluated at every stage: final states at dt, dt/2, dt/4 over 0.04 s.
    Measured: order 4.06 (differences 2.4e-8 and 1.4e-9 in the scaled norm)."""
    e1, e2 = closed_loop_errors(lambda dt: nominal(duration=0.04, dt=dt, log_every=10_000), 1e-4)
    order = np.log2(e1 / e2)
    assert 3.8 < order < 4.3, (e1, e2, order)
    assert e2 < 1e-8


def test_closed_loop_held_control_is_first_order(nominal):
    """Holding u over each step (the default) is a zero-order hold of the controller:
    the scheme converges to the continuous-control loop at first order only.
    Measured: order 0.91."""
    e1, e2 = closed_loop_errors(
        lambda dt: nominal(duration=0.04, dt=dt, log_every=10_000, controller={"sample_period": dt}),
        1e-4)
    order = np.log2(e1 / e2)
    assert 0.7 < order < 1.3, (e1, e2, order)
