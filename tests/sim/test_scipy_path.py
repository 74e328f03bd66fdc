"""The scipy cross-check: solve_ivp on the kernel's own right-hand side, against the
fixed-step compiled RK4."""

import re

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.disturbance import random_samples
from hydroknee.params import with_controller
from hydroknee.sim.results import CSV_COLUMNS
from hydroknee.sim.scipy_path import log_times, solve_ivp_closed_loop, solve_ivp_run


@pytest.fixture(scope="module")
def nominal_sf_pair(nominal):
    cfg = nominal(duration=0.3, dt=1e-5, log_every=100)
    return simulate(cfg, "sf"), solve_ivp_closed_loop(cfg, method="DOP853", rtol=1e-10)


# Measured |kernel - DOP853(rtol 1e-10)| over 0.3 s of the nominal state-feedback loop
# (no deadband, disturbance or leakage; continuous control; dt = 1e-5): x1 9e-15 m,
# x2 2.7e-11 m/s, Pb 5e-4 Pa, Ps 1.4e-3 Pa, u 2.7e-8 V, D_hat 9e-12 m/s^2, W_norm 7e-11.
# RK4's own error at this dt is ~1e-13 of the scale (order-4 study), so the difference is
# the adaptive solver's tolerance; the bounds below are about 100 times the measurement.
TOLERANCES = {"x1": 1e-12, "z1": 1e-12, "x2": 3e-9, "x2_hat": 3e-9, "Pb": 0.1, "Ps": 0.2,
              "u": 3e-6, "D_hat": 1e-9, "W_norm": 1e-8, "q": 1e-10}


def test_fixed_step_rk4_agrees_with_solve_ivp(nominal_sf_pair):
    kernel, ivp = nominal_sf_pair
    assert ivp.event is None and not kernel.stopped_early
    np.testing.assert_array_equal(ivp.series["t"], kernel.series["t"])
    for name, tol in TOLERANCES.items():
        err = np.abs(ivp.series[name] - kernel.series[name]).max()
        assert err < tol, (name, err)
    # the comparison is not vacuous: the loop moved the rod by centimetres, the
    # pressures by MPa, and the command swung over tens of volts
    assert np.ptp(kernel.series["x1"]) > 0.02
    assert np.ptp(kernel.series["Pb"]) > 2e5
    assert np.abs(kernel.series["u"]).max() > 10.0
    np.testing.assert_allclose(ivp.final_state, kernel.final_state, rtol=1e-8, atol=1e-9)


def test_methods_agree_and_series_layout(nominal, nominal_sf_pair):
    _, dop = nominal_sf_pair
    rk45 = solve_ivp_run(nominal(duration=0.3, dt=1e-5, log_every=100), method="RK45",
                         rtol=1e-10)
    assert list(rk45) == list(CSV_COLUMNS)
    assert np.abs(rk45["x1"] - dop.series["x1"]).max() < 1e-12
    # DOP853 (Hairer's 8(5,3) pair) evaluates twelve stages per step
    assert dop.nfev >= 12 * dop.n_steps > 0


def test_output_feedback_kernel_converges_at_first_order(nominal):
    """Under output feedback the direction-aware switch follows the sign of the velocity
    estimate, not of the rod velocity, so the right-hand side jumps when the two differ
    and fixed-step RK4 drops to first order: measured max |x1 - x1_ivp| over 0.3 s of
    1.39e-5, 7.4e-6, 3.8e-6 m at dt = 4e-5, 2e-5, 1e-5 (ratios 1.87, 1.93)."""
    cfg = nominal(duration=0.3, dt=1e-5, log_every=100, controller={"backstepping": {"output_feedback": True}})
    ref = solve_ivp_closed_loop(cfg, rtol=1e-10)
    errs = []
    for dt in (4e-5, 2e-5, 1e-5):
        c = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
            update={"dt": dt, "log_every": int(round(1e-3 / dt))})})
        r = simulate(c, "of")
        np.testing.assert_allclose(r.series["t"], ref.series["t"], atol=1e-12)
        errs.append(np.abs(r.series["x1"] - ref.series["x1"]).max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 1.6) & (ratios < 2.5)), errs
    assert errs[-1] < 1e-5


def test_constant_random_sample_matches_held_sample(nominal):
    """With one random draw held over the whole run (a random period of 10^9 steps) the
    kernel's disturbance is the scipy path's constant sample, the generator's first."""
    cfg = nominal(duration=0.2, dt=1e-5, log_every=100,
                  disturbance={"scale": 1.0, "random_period": 1e4})
    kernel = simulate(cfg, "sf", seed=5)
    sample = float(np.random.default_rng(5).random())
    assert random_samples(cfg.disturbance, 20_000, 10 ** 9, seed=5).tolist() == [sample]
    ivp = solve_ivp_closed_loop(cfg, rand=sample)
    assert ivp.rand == sample
    assert np.abs(ivp.series["f_total"] - kernel.series["f_total"]).max() < 1e-12
    assert np.abs(ivp.series["x1"] - kernel.series["x1"]).max() < 1e-12
    # and the mean is used when the configuration does not draw the term
    mean_cfg = cfg.model_copy(update={"disturbance": cfg.disturbance.model_copy(
        update={"random": False})})
    assert solve_ivp_closed_loop(mean_cfg, t_eval=[0.0, 1e-3]).rand == 0.5


def test_event_matches_the_kernel(retuned, make):
    """End stop s, two methods bracketing the same crossing of x1 = Vs/As. The kernel
    (continuous control) reports the start of the step in which the rod reaches the
    limit, so the crossing lies in (t_kernel, t_kernel + dt]; the scipy path reports its
    last accepted step before the limit, so with steps of at most h the crossing lies in
    (t_ivp, t_ivp + h]. The two intervals must overlap."""
    cfg = with_controller(make(retuned(duration=0.05), controller={"sample_period": 0.0},
                               disturbance={"random": False},
                               initial={"rod_position": 0.023, "rod_velocity": 0.5}),
                          "sf-noblf")
    kernel = simulate(cfg)
    h = 1e-6
    ivp = solve_ivp_closed_loop(cfg, max_step=h)
    assert kernel.metrics["event"]["type"] == ivp.event["type"] == "end_stop_s"
    t_k, t_s, dt = kernel.metrics["event"]["time"], ivp.event["time"], cfg.simulation.dt
    assert t_k < t_s + h and t_s < t_k + dt, (t_k, t_s)
    assert ivp.series["t"][-1] == ivp.event["time"]
    assert ivp.stopped_early
    assert ivp.final_state[0] < 7e-6 / 3e-4
    # the rod at the scipy path's last step is within one of its steps' travel of the
    # limit: Vs/As - x < |v| h (|v| <= 0.5 m/s, the initial speed, braked since)
    assert 7e-6 / 3e-4 - ivp.final_state[0] < 0.5 * h


def _failure_time(cfg, rtol):
    with pytest.raises(RuntimeError, match=r"at t = ") as exc:
        solve_ivp_closed_loop(cfg, rtol=rtol)
    return float(re.search(r"at t = ([0-9.eE+-]+) s", str(exc.value)).group(1))


def test_solver_failure_at_the_barrier_singularity(retuned, make):
    """At the barrier the continuous-time loop is singular (the BLF term and the command
    grow without bound as |z1| -> kb): the adaptive step collapses there, at a time that
    does not move as the tolerance is tightened (a property of the loop, not of the
    solver). The kernel's barrier violation is reported at the start of the step that
    reaches kb, so the singular time lies in (t_kernel, t_kernel + dt], for every dt."""
    cfg = with_controller(make(retuned(duration=0.01), controller={"sample_period": 0.0},
                               disturbance={"random": False},
                               initial={"rod_position": 0.012, "rod_velocity": 2.0}), "sf")
    t_star = _failure_time(cfg, 1e-8)
    assert _failure_time(cfg, 1e-10) == pytest.approx(t_star, abs=1e-9)
    for dt in (2e-5, 1e-5, 5e-6):
        r = simulate(make(cfg, simulation={"dt": dt}))
        assert r.metrics["event"]["type"] == "barrier_violation"
        t_k = r.metrics["event"]["time"]
        assert t_k < t_star <= t_k + dt, (dt, t_k, t_star)


def test_default_output_times_are_the_kernel_log_times(nominal):
    cfg = nominal(duration=0.0105, dt=1e-4, log_every=10)
    np.testing.assert_allclose(log_times(cfg), simulate(cfg, "sf").series["t"], atol=1e-15)


def test_argument_checks(retuned, nominal):
    with pytest.raises(ValueError, match="rand"):
        solve_ivp_closed_loop(retuned(duration=0.01))  # random disturbance, no sample
    with pytest.raises(ValueError, match="rand"):
        solve_ivp_closed_loop(retuned(duration=0.01), rand=1.0)
    for method in ("Radau", "BDF", "LSODA", "nope"):
        with pytest.raises(ValueError, match="not offered"):
            solve_ivp_closed_loop(nominal(duration=0.01), method=method)
    for t_eval in ([], [0.01, 0.005], [-1.0, 0.0]):
        with pytest.raises(ValueError, match="t_eval"):
            solve_ivp_closed_loop(nominal(duration=0.01), t_eval=t_eval)
