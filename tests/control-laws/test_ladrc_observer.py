"""The LADRC's extended state observer in its two sampled forms
(``controller.ladrc.observer``), against oracles that are not its code: the current
form's error after a step against the closed form of its error recursion, the current
form against an independent implementation (pyadrc's discrete LADRC), the law's command
against that implementation's estimate, and both forms on the signals of a closed-loop
run of the physical-2026a plant, with their limits as the observer's bandwidth grows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroknee import presets, simulate
from hydroknee.control.ladrc import (eso_correct, eso_current_gains, eso_sample,
                                     eso_sample_constants, ladrc_law_sample)
from hydroknee.control import ladrc
from hydroknee.control.valve_inverse import command_velocity, velocity_command
from hydroknee.params import with_controller
from hydroknee.plant.valve import deadband
from hydroknee.scenario import ScenarioError, apply_overrides
from hydroknee.sensors import measure
from hydroknee import layout as L
from hydroknee.sim.packing import initial_state, pack, sampler_state


def _run_eso(form, omega_o, T, y, v):
    """The ESO of ``form`` on the samples ``y`` [m] and the velocities ``v`` [m/s] held
    over each period: the estimate ``(z1, z2)`` the command at each sample uses (after
    the correction by ``y_k`` in the current form, before it in the prediction form).
    Starts as the law does, ``z = (y_0, 0)``."""
    F, G, Lc = eso_sample_constants(omega_o, T, form)
    z1, z2 = y[0], 0.0
    out = np.empty((len(y), 2))
    for k in range(len(y)):
        z1, z2 = eso_correct(z1, z2, y[k], Lc[0], Lc[1])
        out[k] = z1, z2
        z1, z2 = eso_sample(z1, z2, v[k], y[k], F[0, 0], F[0, 1], F[1, 0], F[1, 1],
                            G[0, 0], G[1, 0], G[0, 1], G[1, 1])
    return out


# ---- the current form after a step --------------------------------------------------

@pytest.mark.parametrize("omega_o, T", [(200.0, 1e-3), (50.0, 1e-4), (3000.0, 1e-3)])
def test_current_form_error_after_a_disturbance_step_is_its_closed_form(omega_o, T):
    """A step of the disturbance at t = 0: dx/dt = v + f0 with v = 0 from x(0) = 0, so
    y_k = f0 k T, and the ESO starts at z = (y_0, 0) = (0, 0): the error e = x - zhat
    starts at (0, f0).

    Hand derivation: the model is exact for a constant f (x_{k+1} = Phi x_k + Gamma v),
    so the corrected error obeys e_{k+1} = M e_k with M = (I - L C) Phi. With l1 = 1 -
    beta^2 and l2 T = (1 - beta)^2, M = [[beta^2, beta^2 T], [-(1 - beta)^2 / T, 2 beta -
    beta^2]]; N = M - beta I has N^2 = beta^2 (beta - 1)^2 - beta^2 (1 - beta)^2 = 0, so
    M^k = beta^k I + k beta^(k-1) N and

        e1_k = k beta^(k+1) T f0,      e2_k = f0 beta^k (1 + k (1 - beta)).

    As T -> 0 (beta^k -> exp(-w t), k (1 - beta) -> w t) these are the continuous ESO's
    e1 = f0 t exp(-w t), e2 = f0 (1 + w t) exp(-w t)."""
    f0 = 0.02
    n = int(round(10.0 / (omega_o * T))) + 5
    k = np.arange(n)
    y = f0 * k * T
    z = _run_eso("current", omega_o, T, y, np.zeros(n))
    beta = math.exp(-omega_o * T)
    e1 = k * beta ** (k + 1) * T * f0
    e2 = f0 * beta ** k * (1.0 + k * (1.0 - beta))
    np.testing.assert_allclose(y - z[:, 0], e1, rtol=1e-9, atol=1e-15 * f0 * n * T)
    np.testing.assert_allclose(f0 - z[:, 1], e2, rtol=1e-9, atol=1e-13 * f0)
    assert abs(f0 - z[-1, 1]) < 1e-3 * f0  # converged: not a comparison of zeros


def test_current_form_is_exact_for_the_velocity_it_is_told():
    """Limit case: with f = 0, the rod moving exactly by the held velocities v_k (x_{k+1}
    = x_k + T v_k), the model is the plant and the error stays zero from z = (y_0, 0)."""
    T = 1e-3
    rng = np.random.default_rng(3)
    v = rng.uniform(-0.05, 0.05, 400)
    y = -0.02 + np.concatenate([[0.0], np.cumsum(T * v[:-1])])
    z = _run_eso("current", 300.0, T, y, v)
    np.testing.assert_allclose(z[:, 0], y, rtol=0, atol=1e-17 + 1e-15 * np.max(np.abs(y)))
    assert np.max(np.abs(z[:, 1])) < 1e-9


# ---- the signals of a closed-loop run of the physical-2026a plant ---------------------------

@pytest.fixture(scope="module")
def physical_signals():
    """The physical-2026a-ladrc preset in closed loop (1 kHz, a 1 um encoder, the orifice
    valve), 2 s, logged at every sample: the rod position x_k [m], the measurement y_k
    the sensor model makes of it (the run's own :func:`hydroknee.sensors.measure`), and
    the velocity v_k [m/s] the valve's nominal model gives the command the valve
    received (the deadband inverse undone by the model's deadband, (4), then the inverse
    of (3))."""
    base = presets.get("physical-2026a-ladrc")
    T = base.controller.sample_period
    dt = 1e-5
    cfg = apply_overrides(base, {"simulation.dt": dt, "simulation.log_every": int(round(T / dt)),
                                 "simulation.duration": 2.0})
    r = simulate(cfg)
    assert r.metrics["event"] is None
    p = pack(r.config)
    x = r.series["x1"][:-1]  # the last row is the final state, not a sample
    t = r.series["t"][:-1]
    np.testing.assert_allclose(np.diff(t), T, rtol=1e-9)
    X = initial_state(r.config)
    y = np.empty_like(x)
    for k in range(len(x)):
        X[L.XP] = x[k]
        y[k] = measure(X, np.zeros((1, 3)), 0, p)[0]  # no position noise on this preset
    assert r.config.sensor.position_noise == 0.0
    xn = [deadband(u, p[L.B_UP_CTRL], p[L.B_LO_CTRL]) for u in r.series["u_valve"][:-1]]
    v = np.array([command_velocity(u, p[L.KV_CTRL], p[L.AB], p[L.AS]) for u in xn])
    return dict(t=t, x=x, y=y, v=v, T=T, omega_o=base.controller.ladrc.observer_bandwidth,
                resolution=r.config.sensor.position_resolution)


def test_current_form_is_pyadrc_on_the_same_signals(physical_signals):
    """An independent implementation: pyadrc's first-order discrete LADRC (``StateSpace``,
    after Herbst 2013/2019, the current observer of Miklosovic, Radke & Gao 2006) has the
    model dy/dt = f + b0 u, hydroknee's reduced one with b0 = 1 and u = v [m/s]. Its
    update xhat <- (Ad - L C Ad) xhat + (Bd - L C Bd) u[k-1] + L y[k] (L from observer
    poles at exp(-k_eso w_cl T), so k_eso w_cl = omega_o) gives the estimate after y_k,
    which the current form's command uses."""
    pyadrc = pytest.importorskip("pyadrc")
    s = physical_signals
    T, w = s["T"], s["omega_o"]
    w_cl = 10.0  # pyadrc's controller bandwidth: its observer is k_eso w_cl
    ref = pyadrc.StateSpace(order=1, delta=T, b0=1.0, w_cl=w_cl, k_eso=w / w_cl,
                            eso_init=(s["y"][0], 0.0))
    np.testing.assert_allclose(ref.L.ravel(), eso_current_gains(w, T), rtol=1e-12)
    want = np.empty((len(s["y"]), 2))
    v_prev = 0.0
    for k, (yk, vk) in enumerate(zip(s["y"], s["v"])):
        ref(yk, v_prev, 0.0)
        want[k] = np.ravel(ref.eso_states)
        v_prev = vk
    got = _run_eso("current", w, T, s["y"], s["v"])
    np.testing.assert_allclose(got[:, 0], want[:, 0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(got[:, 1], want[:, 1], rtol=0,
                               atol=1e-12 * np.max(np.abs(want[:, 1])))
    assert np.ptp(want[:, 1]) > 1e-3  # the disturbance estimate moves: not vacuous


def test_the_law_commands_on_the_corrected_estimate():
    """One sample of ladrc_law_sample against pyadrc's estimate: the ESO's stored
    prediction zbar = Ad zhat + Bd v (pyadrc's model matrices) is corrected by the
    measurement and the command is velocity_command(v) with v = dx1d + ka d2x1d +
    omega_c (x1d - zhat1) - zhat2 (deadband inverse off, below the command limit); the
    stored state after the sample is pyadrc's next prediction."""
    pyadrc = pytest.importorskip("pyadrc")
    cfg = apply_overrides(with_controller(presets.get("physical-2026a"), "ladrc"), {
        "controller.deadband_inverse": False, "controller.ladrc.acceleration_feedforward": 1e-3,
        "simulation.dt": 1e-5})
    p = pack(cfg)
    T = cfg.controller.sample_period
    lad = cfg.controller.ladrc
    ref = pyadrc.StateSpace(order=1, delta=T, b0=1.0, w_cl=10.0,
                            k_eso=lad.observer_bandwidth / 10.0, eso_init=(-0.031, 0.004))
    zbar = ref.Ad @ np.array([[-0.031], [0.004]]) + ref.Bd * 0.02  # after v = 0.02 m/s
    X = initial_state(cfg)
    S = sampler_state(cfg)
    S[L.S_COUNT] = 5.0  # not the first sample
    X[ladrc.ESO_Z1], X[ladrc.ESO_Z2] = zbar.ravel()
    x1d, dx1d, ddx1d, y = -0.0305, 0.01, 0.3, -0.01995
    ref(y, 0.02, 0.0)
    zhat = np.ravel(ref.eso_states)
    st, u, z1 = ladrc_law_sample(0.1, x1d, dx1d, ddx1d, y, X, S, p)
    v = (dx1d + lad.acceleration_feedforward * ddx1d
         + lad.controller_bandwidth * (x1d - zhat[0]) - zhat[1])
    assert st == L.OK and z1 == y - x1d
    assert abs(u) < cfg.plant.command_limit
    assert u == pytest.approx(velocity_command(v, p[L.KV_CTRL], p[L.AB], p[L.AS]), rel=1e-12)
    after = ref.Ad @ zhat.reshape(2, 1) + ref.Bd * v
    np.testing.assert_allclose([X[ladrc.ESO_Z1], X[ladrc.ESO_Z2]], after.ravel(), rtol=1e-12)
    assert S[L.S_X2C] == pytest.approx(v + zhat[1], rel=1e-12)


def _rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


def test_current_form_estimates_the_rod_far_better_on_the_same_signals(physical_signals):
    """Both forms on the same recorded signals, the error of the position estimate the
    command uses against the rod, after the first second.

    Limits as omega_o T grows (beta = exp(-omega_o T) -> 0): the current form's l1 = 1 -
    beta^2 -> 1, so its estimate becomes the measurement and its error the encoder's
    quantisation, RMS resolution / sqrt(12) (uniform rounding); the prediction form's
    matrices tend to F = 0, G = [[0, 1], [-1, 0]] (from -A^-1 B), so its estimate becomes
    the previous measurement y_{k-1}: its error is the rod's motion over a sample. At
    omega_o T = 8 both limits hold within 2 %, and their ratio is the gap between the
    forms: more than a hundred on these signals.

    At finite bandwidths the current form's error is the smaller one, and the more so
    as omega_o T grows (measured on these signals: by 1.6 at the preset's omega_o = 108.2
    rad/s, omega_o T = 0.11; by 3.1 at 200 rad/s, 5.6 at 340.8 rad/s (19 um against
    106 um RMS) and 46 at 1000 rad/s), the prediction form staying near 0.1 mm, its
    one-sample lag: docs/comparison.md states "above 1.5, 5 and 40", checked here.

    The quantisation limit is a sample mean: for a rounding error e uniform over one
    resolution step q, E e^2 = q^2/12 and Var e^2 = q^4/80 - q^4/144, so the RMS over n
    samples has a relative standard error of 0.447 / sqrt(n) (1.4 % for the n = 1000
    samples after the first second); the test allows three of them."""
    s = physical_signals
    after = s["t"] >= 1.0
    x, y, T = s["x"], s["y"], s["T"]

    def errors(omega_o):
        return {form: _rms(_run_eso(form, omega_o, T, y, s["v"])[after, 0] - x[after])
                for form in ("current", "prediction")}

    limit = errors(8.0 / T)
    n = int(after.sum())
    rel = 3 * math.sqrt(1 / 80 - 1 / 144) * 12 / 2 / math.sqrt(n)  # 3 x 0.447 / sqrt(n)
    assert limit["current"] == pytest.approx(s["resolution"] / math.sqrt(12), rel=rel)
    y_prev = np.concatenate([[y[0]], y[:-1]])
    assert limit["prediction"] == pytest.approx(_rms(y_prev[after] - x[after]), rel=0.02)
    assert limit["prediction"] > 100 * limit["current"]
    ratios = []
    for omega_o in (s["omega_o"], 200.0, 340.8, 1000.0):
        e = errors(omega_o)
        assert e["current"] < e["prediction"], (omega_o, e)
        assert 5e-5 < e["prediction"] < 2e-4, (omega_o, e)  # about 0.1 mm: one sample late
        ratios.append(e["prediction"] / e["current"])
    assert ratios == sorted(ratios)  # the gap grows with the bandwidth
    assert ratios[0] > 1.5 and ratios[2] > 5.0 and ratios[3] > 40.0, ratios


# ---- the option ------------------------------------------------------------------------

def test_the_current_form_is_the_default_and_the_prediction_form_an_option():
    base = with_controller(presets.get("retuned"), "ladrc")
    assert base.controller.ladrc.observer == "current"
    T = base.controller.sample_period
    w = base.controller.ladrc.observer_bandwidth
    p = pack(base)
    assert [p[ladrc.ESO_L1], p[ladrc.ESO_L2]] == list(eso_current_gains(w, T))
    q = pack(apply_overrides(base, {"controller.ladrc.observer": "prediction"}))
    assert q[ladrc.ESO_L1] == 0.0 and q[ladrc.ESO_L2] == 0.0
    assert q[ladrc.ESO_GY1] != 0.0  # the prediction form reads y after the command


def test_a_bad_observer_form_is_refused_by_name():
    base = with_controller(presets.get("retuned"), "ladrc")
    with pytest.raises(ScenarioError) as exc:
        apply_overrides(base, {"controller.ladrc.observer": "predicted"})
    text = str(exc.value)
    assert "controller.ladrc.observer" in text and "'current'" in text \
        and "'prediction'" in text
    with pytest.raises(ValueError, match="controller.ladrc.observer"):
        eso_sample_constants(200.0, 1e-3, "kalman")
