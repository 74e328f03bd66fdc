"""The leg as the load (plant.load = "leg", hydroknee.plant.leg) against oracles that
are not the code: a pendulum's energy and period, the sealed cylinder's static balance
and its ringing frequency, the paper's load as the limit J -> 0, and solve_ivp."""

import math

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee import layout as L
from hydroknee.plant.leg import arm_at
from hydroknee.plant.linkage import angle_from_rod, geometry, linkage_arm, rod_position
from hydroknee.scenario import load
from hydroknee.sim.packing import pack
from hydroknee.sim.rhs import leg_rod_acceleration
from hydroknee.sim.scipy_path import solve_ivp_closed_loop

SEATED = math.pi / 2


def _sealed(**sets):
    """The leg on a sealed cylinder: the open-loop controller at 0 V (the paper valve's
    deadband: no flow), no leakage, no disturbances (fd and fe off), no friction, no
    passive terms, no human."""
    base = {"plant.load": "leg", "plant.mass": 1.0, "plant.internal_leakage": 0.0,
            "plant.external_leakage": 0.0, "disturbance.scale": 0.0,
            "controller.open_loop": True, "input.kind": "constant", "input.offset": 0.0,
            "controller.sample_period": 1e-4, "simulation.dt": 1e-4,
            "simulation.log_every": 1}
    return load(preset="paper", overrides={**base, **sets})


def test_pendulum_conserves_energy_and_swings_at_its_period():
    """With the cylinder's force zero at the kernel level (F = 0), no rod mass and no
    damping (and no passive terms, no human), (G4) is the pendulum J q'' = -m g d sin
    phi: its energy J q'^2/2 + m g d (1 - cos phi) is conserved and its small swing has
    the period 2 pi sqrt(J / (m g d)) (1.198 s for the default leg)."""
    cfg = load(preset="paper", overrides={"plant.load": "leg"})
    p = pack(cfg)
    p[L.M] = 0.0  # no rod mass
    g, leg = geometry(cfg.kinematics), cfg.leg
    mgd = leg.mass * leg.gravity * leg.com_distance

    def acc(x, v):
        return leg_rod_acceleration(x, v, 0.0, 0.0, p)

    def energy(x, v):
        _, _, r, _ = linkage_arm(x, g.d5, g.d6, g.d7)
        phi = leg.thigh_pitch + float(angle_from_rod(x, g.d5, g.d6, g.d7, g.q_offset)) - math.pi
        return 0.5 * leg.inertia * (v / r) ** 2 + mgd * (1.0 - math.cos(phi))

    for amp in (0.02, 0.5):
        x, v = float(rod_position(SEATED + amp, g)), 0.0
        h, n = 1e-4, 30000
        e0 = energy(x, v)
        qs, es = [], []
        for _ in range(n):  # classic RK4 on (x1, x2)
            k1x, k1v = v, acc(x, v)
            k2x, k2v = v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v)
            k3x, k3v = v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v)
            k4x, k4v = v + h * k3v, acc(x + h * k3x, v + h * k3v)
            x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            qs.append(float(angle_from_rod(x, g.d5, g.d6, g.d7, g.q_offset)) - SEATED)
            es.append(energy(x, v))
        assert max(abs(e - e0) for e in es) < 1e-8 * e0
        if amp == 0.02:
            q = np.array(qs)
            up = np.nonzero((q[:-1] < 0) & (q[1:] >= 0))[0]
            t = (up + (-q[up] / (q[up + 1] - q[up]))) * h  # interpolated crossings
            period = float(np.mean(np.diff(t)))
            expected = 2 * math.pi * math.sqrt(leg.inertia / mgd)
            assert period == pytest.approx(expected, rel=2e-4)  # the swing's own 1e-4


def test_sealed_cylinder_rests_where_the_pressures_hold_gravity():
    """Valve closed, chambers sealed (no leakage), damping on the rod: the leg comes to
    rest where Pb Ab - Ps As = -tau_g(q)/r(q), i.e. the rod force holds gravity's torque
    through the arm (thigh pitched 0.4 rad past seated, so gravity pulls)."""
    sc = _sealed(**{"leg.thigh_pitch": SEATED + 0.4, "plant.bulk_modulus": 1e7,
                    "plant.damping": 2000.0, "simulation.duration": 3.0,
                    "initial.rod_position": float(rod_position(SEATED, geometry(
                        load(preset="paper").kinematics)))})
    run = simulate(sc, "open-loop")
    assert not run.stopped_early
    x, Pb, Ps = run.series["x1"][-1], run.series["Pb"][-1], run.series["Ps"][-1]
    g, leg, pl = geometry(sc.kinematics), sc.leg, sc.plant
    q = float(angle_from_rod(x, g.d5, g.d6, g.d7, g.q_offset))
    tau_g = -leg.mass * leg.gravity * leg.com_distance * math.sin(leg.thigh_pitch + q - math.pi)
    held = Pb * pl.area_b - Ps * pl.area_s
    assert abs(tau_g) > 4.0  # not vacuous: gravity pulls with 4 N m and more
    assert held == pytest.approx(-tau_g / float(arm_at(q, g)), rel=1e-4)
    assert abs(run.series["x2"][-1]) < 1e-7


def test_sealed_cylinder_rings_at_the_hydraulic_and_gravity_stiffness():
    """No damping: about the hanging rest (seated, phi = 0, where the initial pressures
    balance, Pb Ab = Ps As) a small kick rings at omega^2 = (beta_e Ab^2/Vb' + beta_e
    As^2/Vs' + k_g)/m_eq, k_g = m g d cos(phi)/r^2, m_eq = J/r^2 + m_rod. beta_e is
    lowered to 1e5 Pa so that the oil's stiffness and gravity's are of one size and
    either one missing would move the frequency by a third or more; the linearisation
    leaves 1e-3 (the kick's amplitude)."""
    kin = load(preset="paper").kinematics
    g = geometry(kin)
    x0 = float(rod_position(SEATED, g))
    sc = _sealed(**{"plant.bulk_modulus": 1e5, "plant.damping": 0.0,
                    "simulation.duration": 4.0, "initial.rod_position": x0,
                    "initial.rod_velocity": 1e-4})
    run = simulate(sc, "open-loop")
    pl, leg = sc.plant, sc.leg
    _, _, r, _ = linkage_arm(x0, g.d5, g.d6, g.d7)
    vb, vs = pl.volume_b + pl.area_b * x0, pl.volume_s - pl.area_s * x0
    k_h = pl.bulk_modulus * (pl.area_b ** 2 / vb + pl.area_s ** 2 / vs)
    k_g = leg.mass * leg.gravity * leg.com_distance / r ** 2
    assert 0.5 < k_h / k_g < 2.0
    omega = math.sqrt((k_h + k_g) / (leg.inertia / r ** 2 + pl.mass))
    t, y = run.series["t"], run.series["x1"] - x0
    up = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    tc = t[up] + (-y[up] / (y[up + 1] - y[up])) * (t[up + 1] - t[up])
    assert len(tc) >= 3
    assert 2 * math.pi / float(np.mean(np.diff(tc))) == pytest.approx(omega, rel=1e-3)


@pytest.mark.parametrize("inertia, tol", [(0.0, 0.0), (1e-7, 1e-8)])
def test_no_inertia_and_no_leg_mass_is_the_paper_load(inertia, tol):
    """J -> 0 and a leg without mass (so no gravity), the rod's mass the paper's 10 kg:
    (G5) is (1). J = 0 gives the same numbers; J = 1e-7 kg m^2 (1.3e-5 kg at the rod
    against 10 kg) moves the state-feedback run by less than 1e-8 m."""
    sets = {"simulation.duration": 0.3}
    paper = simulate(load(preset="paper", overrides=sets), "sf")
    leg = simulate(load(preset="paper", overrides={
        **sets, "plant.load": "leg", "leg.mass": 0.0, "leg.inertia": inertia}), "sf")
    assert np.max(np.abs(leg.series["x1"] - paper.series["x1"])) <= tol
    assert np.ptp(paper.series["x1"]) > 1e-4  # the rod moves: 0.29 mm, 3e4 times tol


def test_leg_kernel_agrees_with_solve_ivp():
    """The fixed-step kernel against DOP853 on the same right-hand side (continuous
    control, the leg with gravity, damping and elastic moments on), 0.2 s."""
    sc = load(preset="paper", overrides={
        "plant.load": "leg", "plant.mass": 1.0, "controller.sample_period": 0.0,
        "simulation.duration": 0.2, "disturbance.random": False,
        "leg.passive_damping": 0.5, "leg.elastic_flexion_moment": 1.0,
        "leg.elastic_flexion_rate": 5.0, "leg.elastic_extension_moment": 1.0,
        "leg.elastic_extension_rate": 5.0, "leg.elastic_extension_angle": 2.2})
    cfg = sc.with_controller("sf")
    kernel = simulate(cfg)
    ivp = solve_ivp_closed_loop(cfg, method="DOP853", rtol=1e-10)
    assert ivp.event is None
    assert np.max(np.abs(kernel.series["x1"] - ivp.series["x1"])) < 1e-7
