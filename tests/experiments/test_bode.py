"""The frequency-response estimate: on a known linear system, on a plant whose linear
transfer function is derived by hand, and the centring of the chirp."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from hydroknee.experiments.bode import (centring_offset, chirp_config, estimate_response,
                                        run_bode)
from hydroknee.params import Config
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides


def test_estimate_recovers_a_known_second_order_system():
    """A linear chirp 2-200 Hz through G(s) = w^2 / (s^2 + 2 zeta w s + w^2), w = 2 pi 60,
    zeta = 0.2 (scipy.signal.lsim): the estimate matches G(j 2 pi f) within 2 % and 2
    degrees wherever the coherence exceeds 0.99: three quarters of the bands (it drops
    near the resonance, where the sweep passes faster than the ringing decays)."""
    fs, T = 5000.0, 4.0
    t = np.arange(0.0, T, 1 / fs)
    f0, f1 = 2.0, 200.0
    u = np.sin(2 * np.pi * (f0 * t + 0.5 * (f1 - f0) * t * t / T))
    w, z = 2 * np.pi * 60.0, 0.2
    sys = signal.lti([w * w], [1.0, 2 * z * w, w * w])
    _, y, _ = signal.lsim(sys, u, t)
    f, H, coh = estimate_response(t, u, y, 5.0, 150.0)
    G = w * w / ((2j * np.pi * f) ** 2 + 2 * z * w * 2j * np.pi * f + w * w)
    good = coh > 0.99
    assert good.mean() > 0.75
    np.testing.assert_allclose(np.abs(H[good]), np.abs(G[good]), rtol=0.02)
    np.testing.assert_allclose(np.angle(H[good]), np.angle(G[good]), atol=math.radians(2))


def test_estimate_on_a_symmetric_cylinder_matches_its_transfer_function():
    """With equal areas A (tau = 1) both branches of (3) coincide, Qb = Qs = kv u, and
    with no deadband, leakage or disturbance the plant is linear but for the volumes'
    slow change with the rod. Eliminating Pb - Ps from (1)-(2),
        m v' = A (Pb - Ps) - c v,  (Pb - Ps)' = beta (1/Vb + 1/Vs) (kv u - A v),
    gives G(s) = V/U = A kappa kv / (m s^2 + c s + kappa A^2), kappa = beta (1/Vb + 1/Vs),
    with the chamber volumes at the start. The estimate agrees within 4 % and 4 degrees
    where the coherence exceeds 0.99."""
    base = apply_overrides(Config(), {
        "plant.area_s": 7e-4, "plant.volume_s": 92e-6, "plant.deadband_upper": 0.0,
        "plant.deadband_lower": 0.0, "plant.internal_leakage": 0.0,
        "plant.external_leakage": 0.0, "plant.valve_gain": 3e-6,
        "initial.pressure_b": 5e6, "initial.pressure_s": 5e6})
    res = run_bode(base, f0=5.0, f1=150.0, amplitude=2.0, offset=0.0, duration=2.0)
    cfg = res.config
    pl = cfg.plant
    x0 = cfg.initial.rod_position
    A = pl.area_b
    kappa = pl.bulk_modulus * (1 / (pl.volume_b + A * x0) + 1 / (pl.volume_s - A * x0))
    s = 2j * np.pi * res.f
    G = A * kappa * pl.valve_gain / (pl.mass * s * s + pl.damping * s + kappa * A * A)
    good = res.coherence > 0.99
    assert good.mean() > 0.8
    np.testing.assert_allclose(np.abs(res.H[good]), np.abs(G[good]), rtol=0.04)
    np.testing.assert_allclose(np.angle(res.H[good]), np.angle(G[good]),
                               atol=math.radians(4))
    # the controller's model is that same plant here (kv exact, one branch)
    np.testing.assert_allclose(np.abs(res.model), np.abs(G), rtol=1e-9)



def test_the_model_of_a_leg_load_moves_the_legs_equivalent_mass():
    """With the leg as the load (the physical preset) the rod moves the shank and foot:
    their inertia J about the knee through the linkage's arm r = dx1/dq, J / r^2 [kg],
    plus the rod's own plant.mass. The model is then the paper-load model of a rod that
    carries that mass as a point mass: r is taken here by central differences of the
    linkage's rod position (eqs 11-12) at the reference's mean angle, where the chirp
    starts (the model is linearised at the initial rod position)."""
    from hydroknee.experiments.bode import model_response
    from hydroknee.plant.linkage import geometry, rod_position

    cfg = chirp_config(get("physical"), f0=5.0, f1=300.0)
    assert cfg.plant.load == "leg"
    q, h = cfg.reference.mean_angle, 1e-6
    geom = geometry(cfg.kinematics)
    r = abs(float(rod_position(q + h, geom) - rod_position(q - h, geom))) / (2 * h)
    m_eq = cfg.leg.inertia / r ** 2 + cfg.plant.mass
    assert m_eq > 100 * cfg.plant.mass  # the leg, not the rod, is what the valve moves
    point = apply_overrides(cfg, {"plant.load": "paper", "plant.mass": m_eq})
    f = np.geomspace(1.0, 300.0, 50)
    np.testing.assert_allclose(model_response(cfg, f), model_response(point, f), rtol=1e-6)


def test_centring_offset_balances_the_mean_flow():
    """For the paper's valve with equal deadbands the mean speed over a sine cycle is
    kv (mean of E(u)+ / Ab + mean of E(u)- / As): retracting is tau times faster per
    volt, so the offset is positive. A symmetric cylinder needs none."""
    cfg = get("paper")
    u0 = centring_offset(cfg, 4.0)
    assert u0 > 0
    theta = np.linspace(0, 2 * np.pi, 100001)[:-1]
    u = u0 + 4.0 * np.sin(theta)
    pl = cfg.plant
    mean = np.mean(np.maximum(u - 1.5, 0) / pl.area_b + np.minimum(u + 1.5, 0) / pl.area_s)
    assert abs(mean) < 1e-6 * np.mean(np.abs(u) / pl.area_s)
    sym = apply_overrides(cfg, {"plant.area_s": cfg.plant.area_b})
    assert centring_offset(sym, 4.0) == pytest.approx(0.0, abs=1e-9)


def test_chirp_config_is_an_open_loop_experiment():
    cfg = chirp_config(get("physical-2026a"), f0=5.0, f1=300.0)
    assert cfg.controller.open_loop and cfg.controller.sample_period == cfg.simulation.dt
    assert cfg.disturbance.scale == 0.0
    assert cfg.input.kind == "chirp" and cfg.input.frequency_end == 300.0
    assert 1.0 / (cfg.simulation.log_every * cfg.simulation.dt) >= 20 * 300.0


def test_the_chirp_step_is_chosen_at_the_chirps_own_start():
    """A scenario that starts near an end of the stroke (the physical-2026a gait, x1(0) =
    -67.9 mm, where chamber b is small) has its automatic step chosen for that start; the
    chirp starts mid-stroke, so its step is chosen there: validation, an independent
    check of the step against the plant's stiffest time scale at x1(0), accepts the
    experiment (before, it refused the step chosen for the scenario's own start), and the
    documented recipe on the physical-2026a preset keeps its step."""
    from hydroknee.scenario import load
    from hydroknee.scenario.records import Scenario
    from hydroknee.validation import check

    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    gait = load(root / "scenarios" / "gait" / "gait-physical-2026a.toml")
    cfg = chirp_config(gait)
    errors = [p for p in check(cfg) if p.severity == "error"]
    assert errors == [], [str(p) for p in errors]
    assert cfg.initial.rod_position != gait.initial.rod_position
    assert chirp_config(get("physical-2026a")).simulation.dt == 1.5625e-05
