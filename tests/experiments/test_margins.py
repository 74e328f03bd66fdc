"""hydroknee margins: the linear machinery against closed forms, the plant's
finite-difference Jacobian against the analytic one of (1)-(4), and the linear loop's
prediction against the nonlinear simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("control")

from hydroknee import layout as L, presets, simulate
from hydroknee.experiments import margins as M
from hydroknee.experiments.margins_linear import (LinearLoop, fd_jacobian, integrator_bounds,
                                                  loop_margins, zoh)
from hydroknee.scenario import apply_overrides


@pytest.mark.parametrize("d", [0, 1, 2, 3])
@pytest.mark.parametrize("kp", [50.0, 300.0])
def test_sampled_integrator_under_a_p_law_has_its_closed_form_margins(d, kp):
    """dx/dt = k u, u = -kp x sampled at T with d samples of delay: e[n+1] = e[n] - kT
    e[n-d] with g = k kp T. Gain margin 2 sin(pi/(2(2d+1)))/g (2/g without delay), phase
    margin pi/2 - (d + 1/2) wc and delay margin pi/(2 wc) - d - 1/2 samples, wc = 2
    arcsin(g/2); the plant goes through the finite differences and the hold."""
    k, T = 2.0, 1e-3
    g = k * kp * T
    A = fd_jacobian(lambda x: np.array([0.0 * x[0]]), [0.3], [1e-6])
    B = fd_jacobian(lambda u: np.array([k * u[0]]), [0.0], [1e-6])
    Ad, Bd = zoh(A, B, T)
    loop = LinearLoop(Ad, Bd, np.eye(1), np.zeros((0, 0)), np.zeros((0, 1)),
                      np.zeros((1, 0)), np.array([[-kp]]), d, T)
    m = loop_margins(loop)
    cf = integrator_bounds(g, d)
    assert m.gain_margin == pytest.approx(2 * math.sin(math.pi / (2 * (2 * d + 1))) / g,
                                          rel=1e-6)
    assert m.gain_margin == pytest.approx(cf["gain_margin"], rel=1e-6)
    assert m.phase_crossover == pytest.approx(cf["phase_crossover_wT"] / (2 * math.pi * T),
                                              rel=1e-5)
    if g >= 2 * math.sin(math.pi / (2 * (2 * d + 1))):
        assert not m.stable  # the crossing below 1: the factor that would stabilise it
        return
    assert m.phase_margin == pytest.approx(cf["phase_margin_deg"], rel=1e-6)
    assert m.delay_margin_samples == pytest.approx(cf["delay_margin_samples"], rel=1e-5)
    assert m.stable
    # the closed loop's eigenvalues cross the unit circle where the gain margin says
    for factor, stable in ((0.98, True), (1.02, False)):
        scaled = LinearLoop(Ad, Bd * factor * m.gain_margin, np.eye(1), loop.Ac, loop.Bc,
                            loop.Cc, loop.Dc, d, T)
        assert (np.max(np.abs(np.linalg.eigvals(scaled.closed_loop_matrix()))) < 1) == stable


def test_the_plants_finite_difference_jacobian_is_the_analytic_one_of_1_to_4():
    """The paper's plant (1)-(4) at x1 = 10 mm, extending at 10 mm/s, Pb = 3 MPa, Ps = 7
    MPa, u = 3 V (the overlap removed by the linearisation: xn = u), against the partial
    derivatives of (1)-(2) with the flows of (3) by hand."""
    cfg = M.packable(presets.get("paper"))
    p = M.linearisation_params(cfg)
    pl = cfg.plant
    x, v, Pb, Ps, u = 0.01, 0.01, 3e6, 7e6, 3.0
    X0 = np.zeros(L.N_PLANT)
    X0[[L.XP, L.VP, L.PB, L.PS]] = x, v, Pb, Ps
    A, B, C, names = M.plant_matrices(p, X0, u)
    assert names == ("x1", "x2", "Pb", "Ps")
    m, c, Ab, As, beta, kv = pl.mass, pl.damping, pl.area_b, pl.area_s, pl.bulk_modulus, \
        pl.valve_gain
    tau = Ab / As
    Cli, Cle, Pt = pl.internal_leakage, pl.external_leakage, pl.tank_pressure
    Vb, Vs = pl.volume_b + Ab * x, pl.volume_s - As * x
    Qb, Qs = kv * u, kv * u / tau
    qb = Qb - Ab * v - Cli * (Pb - Ps) - Cle * (Pb - Pt)
    qs = As * v - Qs + Cli * (Pb - Ps) - Cle * (Ps - Pt)
    A_hand = np.array([
        [0, 1, 0, 0],
        [0, -c / m, Ab / m, -As / m],
        [-beta * Ab * qb / Vb ** 2, -beta * Ab / Vb, -beta * (Cli + Cle) / Vb, beta * Cli / Vb],
        [beta * As * qs / Vs ** 2, beta * As / Vs, beta * Cli / Vs, -beta * (Cli + Cle) / Vs]])
    B_hand = np.array([[0], [0], [beta * kv / Vb], [-beta * kv / (tau * Vs)]])
    scale = np.abs(A_hand).max(axis=1, keepdims=True)
    np.testing.assert_allclose(A / scale, A_hand / scale, atol=1e-6)
    np.testing.assert_allclose(B, B_hand, rtol=1e-6)


def _loop_config(factor: float = 1.0):
    """The paper's plant with a symmetric cylinder (the flows' branches coincide), no
    leakage, no overlap, a PID (kd = 0) at 1 kHz with one sample of delay, a constant
    reference and no disturbance; ``factor`` scales the plant's valve gain, not the
    law's model of it."""
    base = presets.get("paper")
    kv = base.plant.valve_gain
    return apply_overrides(base.with_controller("pid"), {
        "plant.area_s": base.plant.area_b, "plant.internal_leakage": 0.0,
        "plant.external_leakage": 0.0, "plant.deadband_upper": 0.0,
        "plant.deadband_lower": 0.0, "plant.valve_gain": kv * factor,
        "controller.valve_gain": kv, "controller.deadband_inverse": False,
        "controller.sample_period": 1e-3, "controller.delay_samples": 1,
        "controller.pid.kp": 400.0, "controller.pid.ki": 2000.0, "controller.pid.kd": 0.0,
        "reference.amplitude": 0.0, "disturbance.scale": 0.0, "simulation.dt": 1e-5,
        "simulation.log_every": 100, "simulation.duration": 0.25})


def test_the_linear_loop_predicts_the_simulated_response_to_a_small_offset():
    """A 20 um initial offset of the rod from the constant reference: the nonlinear
    closed loop (hydroknee.simulate) follows the linear loop's prediction from the same
    initial state to 2 % of the offset at every sample over 0.25 s; and with the plant's
    valve gain raised by 0.8 and 1.25 times the gain margin, the simulated loop decays
    and grows, as the margin says."""
    cfg = _loop_config()
    pm = M.point_margins(cfg, 0.0)
    assert pm.margins.stable and 1.3 < pm.margins.gain_margin < 6
    delta = 2e-5
    pt = pm.point
    run = simulate(apply_overrides(cfg, {"initial.rod_position": pt.x1 + delta,
                                         "initial.pressure_b": pt.Pb,
                                         "initial.pressure_s": pt.Ps}))
    assert not run.stopped_early
    x_sim = np.asarray(run.series["x1"]) - pt.x1
    Acl = pm.loop.closed_loop_matrix()
    z = np.zeros(Acl.shape[0])
    z[0] = delta  # the plant's x1; the law's states and the delay line start at the point
    x_lin = []
    for _ in range(x_sim.size):
        x_lin.append(z[0])
        z = Acl @ z
    n = min(len(x_lin), x_sim.size)
    assert np.max(np.abs(x_sim[:n] - np.array(x_lin[:n]))) < 0.02 * delta
    assert np.max(np.abs(x_sim[:n])) > 0.5 * delta  # the comparison saw the response

    def growth(factor):
        c = _loop_config(factor * pm.margins.gain_margin)
        r = simulate(apply_overrides(c, {"initial.rod_position": pt.x1 + delta,
                                         "initial.pressure_b": pt.Pb,
                                         "initial.pressure_s": pt.Ps,
                                         "simulation.duration": 0.15}))
        x = np.abs(np.asarray(r.series["x1"]) - pt.x1)
        return r.stopped_early, x[-20:].max() / delta

    stopped, ratio = growth(0.8)
    assert not stopped and ratio < 0.5
    stopped, ratio = growth(1.25)
    assert stopped or ratio > 2.0


def test_the_operating_points_of_the_leg_plant_are_found_without_overflow():
    """On the physical preset's small chambers with air, chamber b's pressure rates at
    the command's two limits reach magnitudes whose product overflows a float; the
    operating point compares their signs instead, so the default ``hydroknee margins``
    run warns of nothing. Each point found lies between the tank's and the supply's
    pressures, where a rod at rest can be held."""
    import warnings

    cfg = presets.get("physical-pid")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        points = [M.point_margins(cfg, t).point for t in M.reference_times(cfg, 4)]
    for pt in points:
        for P in (pt.Pb, pt.Ps):
            assert cfg.plant.tank_pressure < P < cfg.plant.supply_pressure, pt
