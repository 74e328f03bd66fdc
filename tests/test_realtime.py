"""hydroknee.realtime.Controller: the simulator's own law, one call per sample."""

from __future__ import annotations

import numpy as np
import pytest

from hydroknee import presets, simulate
from hydroknee.disturbance import random_samples, steps_per_draw
from hydroknee.realtime import Controller, ControllerError, step_kernel
from hydroknee.scenario import apply_overrides
from hydroknee import layout as L
from hydroknee.control.law import W0, W1, W2, ZHAT

#: The controller block's slots of the baselines' states (their declarations).
BASELINES = slice(L.X_LAW0 + 3, L.X_LAW0 + 6)
from hydroknee.sim.closed_loop import plant_steps
from hydroknee.sim.packing import initial_state, n_steps, pack, sample_steps


def _drive(config, name):
    """The simulator's plant, driven by Controller.step at every sample."""
    cfg = apply_overrides(config, {})
    p = pack(cfg)
    X = initial_state(cfg)
    steps = n_steps(cfg)
    N = sample_steps(cfg)
    per_draw = steps_per_draw(cfg.disturbance, cfg.simulation.dt)
    rand = random_samples(cfg.disturbance, steps, per_draw, cfg.simulation.seed)
    ctrl = Controller(cfg, name)
    ctrl.reset(0.0)
    for k in range(steps // N):
        t = (k * N) * cfg.simulation.dt  # the kernel's own sample times
        u = ctrl.step(t, X[:4])
        assert plant_steps(X, u, p, rand, k * N, N, steps, per_draw) == L.OK
    return X, ctrl


@pytest.mark.parametrize("name, period", [("sf", 1e-5), ("of", 1e-5), ("sf-nodob", 1e-4),
                                          ("of", 1e-4), ("sf-dbi", 1e-4)])
def test_controller_step_on_the_plant_reproduces_simulate_bit_for_bit(name, period):
    cfg = apply_overrides(presets.get("retuned"), {"simulation.duration": 0.05,
                                                   "controller.sample_period": period})
    X, ctrl = _drive(cfg, name)
    # output feedback at 10 kHz is refused by validation ((d + 1) T / eps = 0.39) and
    # runs for 50 ms: the comparison is of the two paths, whatever the loop does later
    ref = simulate(cfg, name, validate=False)
    assert not ref.stopped_early
    np.testing.assert_array_equal(X[:4], ref.final_state[:4])
    np.testing.assert_array_equal(ctrl.W_hat, ref.final_state[W0:])
    assert ctrl.Z_hat == ref.final_state[ZHAT]
    assert ctrl.observer == (ref.final_state[W1], ref.final_state[W2])
    assert ctrl.samples == round(0.05 / period)
    # the valve did open: the comparison is not one inside the deadband
    assert np.max(np.abs(ref.series["u"])) > presets.get("retuned").plant.deadband_upper


@pytest.mark.parametrize("name", ["pid", "ladrc", "smc"])
def test_baseline_step_on_the_plant_reproduces_simulate_bit_for_bit(name):
    """The baselines keep their states in slots 3 to 5 of the controller's block (the PID's integral, filtered rate
    and last error; the LADRC's observer; the sliding mode's integral): the real-time
    object reproduces the simulator's final state, baseline states included."""
    cfg = apply_overrides(presets.get("retuned"), {"simulation.duration": 0.05,
                                                   "controller.sample_period": 1e-4,
                                                   "controller.deadband_inverse": True})
    X, ctrl = _drive(cfg, name)
    ref = simulate(cfg, name)
    assert not ref.stopped_early
    np.testing.assert_array_equal(X[:4], ref.final_state[:4])
    X_ctrl = ctrl.arrays()[0]
    np.testing.assert_array_equal(X_ctrl[BASELINES], ref.final_state[BASELINES])
    assert np.any(ref.final_state[BASELINES] != 0.0)
    assert ctrl.samples == round(0.05 / 1e-4)


def test_inspection_and_reset():
    cfg = presets.get("retuned")
    ctrl = Controller(cfg, "of")
    assert ctrl.sample_period == cfg.controller.sample_period
    u1 = ctrl.step(0.0, {"x1": 0.0, "Pb": 3e6, "Ps": 7e6})  # output feedback: no x2
    state = (ctrl.Z_hat, ctrl.W_hat, ctrl.observer)
    assert ctrl.samples == 1 and np.isfinite(u1)
    ctrl.reset()
    assert ctrl.samples == 0 and ctrl.observer == (0.0, 0.0)
    assert ctrl.step(0.0, [0.0, np.nan, 3e6, 7e6]) == u1  # same state, same command
    assert ctrl.Z_hat == state[0] and np.array_equal(ctrl.W_hat, state[1])


def test_bad_use_is_a_clear_error():
    cfg = presets.get("retuned")
    with pytest.raises(ValueError, match="continuous control"):
        Controller(apply_overrides(cfg, {"controller.sample_period": 0.0}), "sf")
    ctrl = Controller(cfg, "sf")
    with pytest.raises(KeyError, match="x2"):
        ctrl.step(0.0, {"x1": 0.0, "Pb": 3e6, "Ps": 7e6})
    with pytest.raises(KeyError, match="Pb"):
        ctrl.step(0.0, {"x1": 0.0, "x2": 0.0, "Ps": 7e6})
    with pytest.raises(TypeError):
        ctrl.step(0.0, [0.0, 0.0])
    # x1d(0) = -37.5 mm (eq. (11) at 90 deg): x1 = +20 mm is 57.5 mm > kb = 50 mm away
    before = ctrl.W_hat
    with pytest.raises(ControllerError, match="barrier_violation") as err:
        ctrl.step(0.0, {"x1": 0.02, "x2": 0.0, "Pb": 3e6, "Ps": 7e6})
    # z1 = 0.02 - x1d(0) = 0.02 + 0.03750626 m (x1d(0) = L(90 deg) - d7 worked by hand in
    # tests/plant/test_linkage.py)
    assert err.value.z1 == pytest.approx(0.05750626, abs=1e-8)
    assert ctrl.samples == 0 and np.array_equal(ctrl.W_hat, before)


def test_step_kernel_is_callable_from_numba_code():
    import numba

    ctrl = Controller(presets.get("retuned"), "sf")
    X, S, p = ctrl.arrays()

    @numba.njit
    def loop(X, S, p, n):
        u = 0.0
        for k in range(n):
            st, u, z1 = step_kernel(k * 1e-5, 0.0, 0.0, 3e6, 7e6, X, S, p)
        return u

    u = loop(X, S, p, 3)
    other = Controller(presets.get("retuned"), "sf")
    for k in range(3):
        v = other.step(k * 1e-5, [0.0, 0.0, 3e6, 7e6])
    assert u == v and ctrl.samples == 3


def test_controller_on_a_table_reference_reproduces_simulate_bit_for_bit():
    """The real-time controller reads the table's spline from the same parameter vector."""
    import os

    gait = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "scenarios", "gait", "synthetic_gait.csv")
    cfg = apply_overrides(presets.get("retuned"), {
        "simulation.duration": 0.05, "controller.sample_period": 1e-4, "reference.kind": "table",
        "reference.file": gait, "reference.angle_column": "knee_flexion",
        "reference.offset": 60.0, "initial.rod_position": -0.06786})
    X, ctrl = _drive(cfg, "sf")
    ref = simulate(cfg, "sf")
    assert not ref.stopped_early
    np.testing.assert_array_equal(X[:4], ref.final_state[:4])
    np.testing.assert_array_equal(ctrl.W_hat, ref.final_state[W0:])


@pytest.mark.parametrize("name", ["sf", "of", "sf-dbi", "pid", "ladrc", "smc"])
def test_the_command_depends_on_the_controllers_model_not_on_the_plant(name):
    """The law reads the controller's model of the plant (controller.mass,
    bulk_modulus, deadband_upper, deadband_lower, valve_gain), not the plant's keys:
    a controller whose model says m = 12 kg on a 10 kg plant commands exactly what the
    default controller ("plant": read the plant) commands on a 12 kg plant, sample for
    sample, and exactly what it commands on any other plant (the plant keys alone
    change nothing); the same for the bulk modulus and the deadband widths. The
    measurements are a fixed sequence, not a closed loop, so only the law is compared."""
    base = apply_overrides(presets.get("retuned"), {"controller.sample_period": 1e-4,
                                                    "controller.deadband_inverse": True})
    drawn = {"mass": 12.0, "bulk_modulus": 1.05e9, "deadband_upper": 1.3,
             "deadband_lower": 1.7, "valve_gain": 3.3e-5}
    plant_drawn = apply_overrides(base, {f"plant.{k}": v for k, v in drawn.items()})
    model_drawn = apply_overrides(base, {f"controller.{k}": v for k, v in drawn.items()})
    other_plant = apply_overrides(model_drawn, {"plant.mass": 8.0, "plant.bulk_modulus": 7e8,
                                                "plant.deadband_upper": 1.0,
                                                "plant.deadband_lower": 2.0,
                                                "plant.valve_gain": 2.5e-5})
    rng = np.random.default_rng(3)
    ts = np.arange(200) * 1e-4
    meas = [(0.002 * np.sin(40 * t) - 0.0375, 0.08 * np.cos(40 * t),
             3e6 + 2e5 * rng.standard_normal(), 7e6 + 2e5 * rng.standard_normal())
            for t in ts]

    def commands(cfg):
        ctrl = Controller(cfg, name)
        return np.array([ctrl.step(t, m) for t, m in zip(ts, meas)])

    u_plant, u_model, u_other, u_base = map(commands, (plant_drawn, model_drawn,
                                                       other_plant, base))
    np.testing.assert_array_equal(u_model, u_plant)
    np.testing.assert_array_equal(u_other, u_model)
    assert np.max(np.abs(u_model - u_base)) > 1e-3  # the model's values do matter
