"""Sampled-data control: the exact one-sample updates of the controller's states, the
convergence orders of the scheme, the delay line, the sensor model, and the sampled
loop's stability bound."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hydroknee import simulate
from hydroknee.control.disturbance_observer import dob_sample, dob_sample_constant
from hydroknee.observers.high_gain import hgo_sample, hgo_sample_matrices
from hydroknee.scenario import apply_overrides
from hydroknee.sensors import measure, noise_samples, quantise
from hydroknee import layout as L
from hydroknee.validation import sampled_stability_bound


def test_dob_update_is_the_exact_solution_of_27_for_frozen_inputs():
    """(27)-(28) with x3, x2, z2 frozen: dZ/dt = -kd (x3 - c/m x2 + Z + kd z2); oracle:
    solve_ivp on that ODE over one period, for periods far beyond kd T = 2 (where forward
    Euler would diverge): the update stays exact and bounded."""
    x3, x2, z2, c_m, kd = 3.0, -0.2, 0.01, 100.0, 147.4
    for T in (1e-5, 1e-3, 0.05):
        e = dob_sample_constant(kd, T)
        got = dob_sample(0.7, x3, x2, z2, c_m, kd, e)
        ode = solve_ivp(lambda t, z: -kd * (x3 - c_m * x2 + z + kd * z2), (0, T), [0.7],
                        rtol=1e-12, atol=1e-14, method="DOP853")
        assert got == pytest.approx(ode.y[0, -1], rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("eps, beta1, T", [(2e-3, 2.0, 1e-3), (2.547e-4, 2.0, 1e-3),
                                            (2e-3, 1.0, 5e-4), (1e-3, 4.0, 1e-5)])
def test_hgo_update_is_the_exact_solution_of_51_for_a_held_position(eps, beta1, T):
    """(51) with x1 held: oracle solve_ivp; the discretised observer's eigenvalues are
    inside the unit circle even at T/eps = 4 (eps = 0.25 ms at 1 kHz)."""
    F, G = hgo_sample_matrices(eps, beta1, T)
    w0, x1 = np.array([0.01, -2e-5]), -0.0375
    got = hgo_sample(w0[0], w0[1], x1, F[0, 0], F[0, 1], F[1, 0], F[1, 1], G[0], G[1])
    ode = solve_ivp(lambda t, w: [w[1] / eps, (-beta1 * w[1] - w[0] + x1) / eps], (0, T), w0,
                    rtol=1e-12, atol=1e-16, method="DOP853")
    np.testing.assert_allclose(got, ode.y[:, -1], rtol=1e-9, atol=1e-15)
    assert np.max(np.abs(np.linalg.eigvals(F))) < 1.0
    # held long enough, the observer settles at w1 = x1, w2 = 0 (the velocity of a
    # constant position is zero): the static gain of the discretisation
    w = np.zeros(2)
    for _ in range(int(200 * eps / T) + 200):
        w = F @ w + G * x1
    np.testing.assert_allclose(w, [x1, 0.0], atol=1e-12)


def test_stability_bound_is_where_the_recurrence_first_has_a_root_on_the_unit_circle():
    """z[n+1] = z[n] - a z[n-d]: characteristic polynomial l^(d+1) - l^d + a. Oracle:
    numpy's roots, scanned in a; the analytic bound must separate stable from unstable."""
    for d in range(4):
        bound = sampled_stability_bound(d)

        def radius(a):
            coeffs = np.zeros(d + 2)
            coeffs[0], coeffs[1], coeffs[-1] = 1.0, -1.0, a
            if d == 0:
                coeffs = np.array([1.0, -1.0 + a])
            return np.max(np.abs(np.roots(coeffs)))

        assert radius(0.999 * bound) < 1.0 < radius(1.001 * bound)
    assert sampled_stability_bound(0) == pytest.approx(2.0)
    assert sampled_stability_bound(1) == pytest.approx(1.0)


def _errors(nominal, periods, dts, ref_dt, duration=0.04):
    """Max |x1 - x1_ref| over the run for each (period, dt); the reference at ref_dt."""
    def run(T, dt):
        cfg = nominal(duration=duration, dt=dt, log_every=1, controller={"sample_period": T})
        return simulate(cfg, "sf").series["x1"]
    out = []
    for T, dt in zip(periods, dts):
        x = run(T, dt)
        ref = run(T if T else 0.0, ref_dt) if T else run(0.0, ref_dt)
        stride = round(dt / ref_dt)
        out.append(np.max(np.abs(x[:-1] - ref[:-1:stride][:len(x) - 1])))
    return np.array(out)


def test_plant_sub_stepping_converges_at_fourth_order(nominal):
    """A fixed control period T = 2e-4 s (k3 T = 0.6 < 2) and the plant sub-stepped under
    the held command: RK4 on the plant alone, so the error in dt at fixed T is fourth
    order. Reference: the same T with dt = T/64. The cylinder is symmetric (As = Ab,
    Vs = Vb, so tau = 1): the two flow branches of (3) then coincide and the plant's
    right-hand side is smooth across zero velocity under a held command (with tau != 1
    it jumps there, and any fixed-step method drops to first order at the crossing)."""
    T = 2e-4
    dts = [T / 2, T / 4, T / 8]

    def x1_at_samples(dt):
        cfg = nominal(duration=0.02, dt=dt, log_every=round(T / dt),
                      controller={"sample_period": T},
                      plant={"area_s": 7e-4, "volume_s": 92e-6})
        return simulate(cfg, "sf").series["x1"]

    ref = x1_at_samples(T / 64)
    errors = [np.max(np.abs(x1_at_samples(dt) - ref)) for dt in dts]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.6) & (orders < 4.4)), (errors, orders)


def test_sampled_default_converges_at_first_order_to_continuous_control(nominal):
    """sample_period = dt: a zero-order hold of the law. Against continuous control at
    dt = 1e-6, the error halves with dt (first order), because the held command's error
    is O(dt) however accurate the plant's integration."""
    ref = simulate(nominal(duration=0.04, dt=1e-6, log_every=1,
                           controller={"sample_period": 0.0}), "sf").series["x1"]
    errors = []
    for dt in (4e-5, 2e-5, 1e-5):
        cfg = nominal(duration=0.04, dt=dt, log_every=1, controller={"sample_period": dt})
        x = simulate(cfg, "sf").series["x1"]
        stride = round(dt / 1e-6)
        errors.append(np.max(np.abs(x - ref[::stride][:len(x)])))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 0.8) & (orders < 1.25)), (errors, orders)


def test_delay_line_shifts_the_command_by_whole_samples(retuned):
    """u_valve(k) = u(k - d), and 0 V before the first command arrives."""
    T = 1e-4
    base = retuned(duration=0.01, dt=1e-5, log_every=10)
    runs = {d: simulate(apply_overrides(base, {"controller.sample_period": T,
                                               "controller.delay_samples": d}), "sf")
            for d in (0, 2)}
    s0 = runs[0].series
    assert np.array_equal(s0["u"], s0["u_valve"])
    s2 = runs[2].series
    assert np.all(s2["u_valve"][:2] == 0.0)  # rows are one sample apart (log_every = N)
    np.testing.assert_array_equal(s2["u_valve"][2:-1], s2["u"][:-3])


def test_quantise_and_measure():
    assert quantise(0.0123456, 1e-3) == pytest.approx(0.012)
    assert quantise(-0.0125, 1e-3) == pytest.approx(-0.012)  # halves upwards
    assert quantise(0.0123456, 0.0) == 0.0123456
    from hydroknee.presets import get
    from hydroknee.sim.packing import pack

    cfg = apply_overrides(get("retuned"), {"sensor.position_resolution": 1e-4,
                                            "sensor.position_noise": 1e-5,
                                            "sensor.pressure_noise": 1e3})
    p = pack(cfg)
    X = np.array([0.01234, 0.1, 3e6, 7e6])
    noise = np.array([[2.0, -2.0, 0.5]])
    x1m, x2m, Pbm, Psm = measure(X, noise, 0, p)
    assert x1m == pytest.approx(0.0124)  # 0.01234 + 2e-5 = 0.01236 -> 0.0124
    assert (x2m, Pbm, Psm) == (0.1, 3e6 - 2e3, 7e6 + 500.0)


def test_noise_is_seeded_standard_normal_and_zero_noise_changes_nothing(retuned):
    from hydroknee.params import SensorParams

    sensor = SensorParams(position_noise=1e-6)
    a = noise_samples(sensor, 100_000, 3)
    assert np.array_equal(a, noise_samples(sensor, 100_000, 3))
    assert not np.array_equal(a, noise_samples(sensor, 100_000, 4))
    # standard normal: mean within 5 standard errors (1/sqrt(n)), variance within 5 se
    n = a.shape[0]
    assert np.all(np.abs(a.mean(axis=0)) < 5 / np.sqrt(n))
    assert np.all(np.abs(a.var(axis=0) - 1.0) < 5 * np.sqrt(2.0 / n))
    assert abs(np.corrcoef(a.T)[0, 1]) < 5 / np.sqrt(n)
    assert noise_samples(SensorParams(), 10, 3).shape == (1, 3)  # no noise, no samples
    base = retuned(duration=0.01)
    plain = simulate(base, "sf", seed=2)
    noisy = simulate(apply_overrides(base, {"sensor.position_noise": 2e-5}), "sf", seed=2)
    assert noisy.metrics != plain.metrics
    again = simulate(apply_overrides(base, {"sensor.position_noise": 2e-5}), "sf", seed=2)
    assert again.metrics == noisy.metrics


def test_difference_velocity_of_a_ramp_is_its_slope():
    """x1 = v t sampled at T: (x1[k] - x1[k-1]) / T = v exactly (up to rounding)."""
    from hydroknee.presets import get
    from hydroknee.realtime import Controller

    T, v = 1e-3, 0.02
    cfg = apply_overrides(get("retuned"), {"controller.sample_period": T,
                                            "controller.backstepping.k3": 900.0, "controller.backstepping.k2": 300.0,
                                            "controller.backstepping.kd": 100.0,
                                            "sensor.velocity": "difference"})
    ctrl = Controller(cfg, "sf")
    ctrl.step(0.0, {"x1": -0.0375, "Pb": 3e6, "Ps": 7e6})
    assert ctrl.x2_hat == 0.0  # no previous sample yet
    for k in range(1, 4):
        ctrl.step(k * T, {"x1": -0.0375 + v * k * T, "Pb": 3e6, "Ps": 7e6})
        assert ctrl.x2_hat == pytest.approx(v, rel=1e-9)


def test_observer_velocity_makes_state_feedback_the_output_feedback_law(retuned):
    base = retuned(duration=0.01)
    sf_obs = simulate(apply_overrides(base, {"sensor.velocity": "observer"}), "sf")
    of = simulate(base, "of")
    np.testing.assert_array_equal(sf_obs.series["x1"], of.series["x1"])


def test_an_unstable_sample_period_stops_with_an_event_not_nans(retuned):
    """Beyond the bound (k3 T = 3000 x 1e-3 = 3 > 2, no delay) the loop diverges; the
    run stops at an event and every logged value is finite."""
    cfg = apply_overrides(retuned(duration=0.5, dt=1e-5),
                          {"controller.sample_period": 1e-3})
    r = simulate(cfg, "sf", validate=False)  # validation refuses it: run it anyway
    assert r.stopped_early
    assert r.metrics["event"]["type"] in L.EVENTS.values()
    for name, values in r.series.items():
        assert np.all(np.isfinite(values)), name


def test_auto_step_meets_its_tolerance_against_a_much_finer_run(retuned):
    """dt = "auto" picks a whole fraction T/N of the sample period; the run at that step
    is within the tolerance of the same run at T/64 (an independent reference, not the
    step-doubling estimate), over the check's horizon and beyond."""
    T, tol = 1e-4, 2e-7
    cfg = apply_overrides(retuned(duration=0.02, log_every=1),
                          {"controller.sample_period": T, "simulation.dt": "auto",
                           "simulation.tolerance": tol, "disturbance.random": False})
    r = simulate(cfg, "sf")
    dt = r.metrics["dt"]
    N = round(T / dt)
    assert N >= 1 and abs(N * dt - T) < 1e-15 and r.metrics["dt_check"]["substeps"] == N
    assert r.metrics["dt_check"]["error_estimate"] <= tol
    fine = simulate(apply_overrides(cfg, {"simulation.dt": T / 64, "simulation.log_every": 64
                                          // N if 64 % N == 0 else 1}), "sf")
    x = r.series["x1"]
    ref = fine.series["x1"][:len(x)] if 64 % N == 0 else None
    assert ref is not None
    assert np.max(np.abs(x - ref)) <= tol


def test_auto_step_is_refused_under_continuous_control_and_recorded_in_provenance(tmp_path):
    import json

    from hydroknee.scenario import ScenarioError
    from hydroknee.scenario.loading import load_validated

    with pytest.raises(ScenarioError, match="whole fraction of the sample period"):
        load_validated(overrides={"simulation.dt": "auto", "controller.sample_period": 0.0})
    from hydroknee import runner

    sc, _ = load_validated(preset="retuned", overrides={
        "simulation.dt": "auto", "controller.sample_period": 4e-5,
        "simulation.duration": 0.01})
    runner.simulate(sc, "sf", out=tmp_path / "run")
    record = json.loads((tmp_path / "run" / "provenance.json").read_text())
    assert record["plant_step"]["dt"] == json.loads(
        (tmp_path / "run" / "metrics.json").read_text())["dt"]
    assert record["plant_step"]["check"]["tolerance"] == 1e-6
