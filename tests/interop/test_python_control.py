"""The plant and the controller as python-control I/O systems: interconnected, they
integrate the same closed loop as the compiled kernel, in a case where the valve opens
(so that plant and controller act on each other through the valve)."""

from pathlib import Path

import numpy as np
import pytest

ct = pytest.importorskip("control")

from conftest import nominal_config  # noqa: E402

from hydroknee import simulate  # noqa: E402
from hydroknee.disturbance import disturbances  # noqa: E402
from hydroknee.interop.python_control import (closed_loop_system,  # noqa: E402
                                              controller_system, plant_system)
from hydroknee.presets import get  # noqa: E402
from hydroknee.scenario import apply_overrides  # noqa: E402

#: Continuous control and the random term at its mean: the loop python-control integrates.
COMPARED = {"simulation.duration": 0.05, "disturbance.random": False, "controller.sample_period": 0.0}


@pytest.fixture(scope="module")
def config():
    """The ``retuned`` preset: kv = 3e-6, the published deadband (1.5 V), leakage and
    disturbances."""
    return apply_overrides(get("retuned"), COMPARED)


def _interconnected_response(config):
    system, x0 = closed_loop_system(config)
    T = np.arange(round(config.simulation.duration / 1e-5) + 1) * 1e-5
    d = config.disturbance
    fd, fe = disturbances(T, 0.5, d.scale, d.frequency, d.fd_sin, d.fd_cos, d.fd_random,
                          d.fd_const, d.fe_sin, d.fe_cos, d.fe_const)
    return ct.input_output_response(system, T, [fd, fe, 0.0 * T], x0, t_eval=T[::100],
                                    solve_ivp_kwargs=dict(rtol=1e-9, atol=1e-12))


@pytest.mark.parametrize("case", ["retuned", "nominal"])
def test_interconnection_matches_the_compiled_kernel(config, case):
    """Two integrators of the same loop: python-control's solve_ivp (rtol 1e-9) and the
    kernel's fixed-step RK4 (dt = 1e-5 s). The kernel's own error is estimated from a
    run at half the step: across the deadband and the flow branches the right-hand side
    jumps and RK4 converges at first order, so err(dt) ~ 2 |x(dt) - x(dt/2)|
    (Richardson, order 1); the adaptive solver adds its tolerance. The comparison is
    made where the command leaves the deadband for most of the window, i.e. where the
    valve opens and plant and controller interact (the paper preset never opens it)."""
    cfg = config if case == "retuned" else apply_overrides(nominal_config(), COMPARED)
    resp = _interconnected_response(cfg)
    kernel = simulate(cfg, "sf")
    half = simulate(apply_overrides(cfg, {"simulation.dt": 5e-6, "simulation.log_every": 200}), "sf")
    np.testing.assert_allclose(half.series["t"], kernel.series["t"], atol=1e-15)
    u = kernel.series["u"]
    b = cfg.plant.deadband_upper
    assert np.mean(np.abs(u) > max(b, cfg.plant.deadband_lower)) > 0.5, np.abs(u).max()
    assert np.ptp(kernel.series["x1"]) > 1e-3  # the rod moves by millimetres
    for name, out, floor in (("x1", 0, 1e-10), ("u", 4, 1e-6)):
        kernel_error = 2 * np.max(np.abs(kernel.series[name] - half.series[name]))
        diff = np.max(np.abs(resp.outputs[out][:-1] - kernel.series[name][:-1]))
        assert diff <= kernel_error + floor, (name, diff, kernel_error)


def test_plant_rates_follow_the_valve_command(config):
    """At rest with the valve open by u = 5 V: xn = 5 - 1.5 = 3.5 V, Qb = kv xn =
    3e-6 * 3.5 = 1.05e-5 m^3/s into chamber b and Qs = Qb / tau = 4.5e-6 m^3/s out of s
    (eq 3, extending branch at v = 0), so by (2) the command adds
    dPb = beta/Vb Qb = 0.9e9/92e-6 * 1.05e-5 = 1.0271739e8 Pa/s and
    dPs = -beta/Vs Qs = -0.9e9/7e-6 * 4.5e-6 = -5.7857143e8 Pa/s; inside the deadband
    (u = 1 V) nothing changes."""
    plant = plant_system(config)
    x = np.array([0.0, 0.0, 3e6, 7e6, 0.0, 0.0])  # xp, vp, Pb, Ps, spool at rest
    closed = plant.dynamics(0.0, x, [0.0, 0.0, 0.0, 0.0])
    opened = plant.dynamics(0.0, x, [5.0, 0.0, 0.0, 0.0])
    assert opened[2] - closed[2] == pytest.approx(1.0271739e8, rel=1e-7)
    assert opened[3] - closed[3] == pytest.approx(-5.7857143e8, rel=1e-7)
    assert opened[:2] == pytest.approx(closed[:2])
    assert plant.dynamics(0.0, x, [1.0, 0.0, 0.0, 0.0]) == pytest.approx(closed)  # deadband


def test_the_human_torque_input_adds_to_the_table_and_is_the_legs():
    """The input tau_h is the human's knee torque: on the leg plant a constant 2 N m input
    gives the rates a [human] table of a constant 2 N m gives with tau_h = 0, both move
    the rod's acceleration, and on the paper's load the input changes nothing (the
    simulator reads the human's torque with the leg only)."""
    import tempfile

    leg = apply_overrides(get("physical"), {"simulation.dt": 1e-5})  # a plant step of its own
    x = np.array([-0.02, 0.01, 2.7e6, 3.5e6, 0.0, 0.0])
    plain = plant_system(leg).dynamics(0.3, x, [1.0, 0.0, 0.0, 0.0])
    pushed = plant_system(leg).dynamics(0.3, x, [1.0, 0.0, 0.0, 2.0])
    with tempfile.TemporaryDirectory() as d:
        table = Path(d) / "human.csv"
        table.write_text("time,knee_torque\n0.0,2.0\n1.0,2.0\n2.0,2.0\n3.0,2.0\n")
        tabled = plant_system(apply_overrides(leg, {"human.kind": "table",
                                                    "human.file": str(table)}))
        from_table = tabled.dynamics(0.3, x, [1.0, 0.0, 0.0, 0.0])
        both = tabled.dynamics(0.3, x, [1.0, 0.0, 0.0, -2.0])
    assert pushed[1] != plain[1]                       # the torque moves the leg
    assert pushed == pytest.approx(from_table, rel=1e-12, abs=1e-12)
    assert both == pytest.approx(plain, rel=1e-12, abs=1e-12)  # the input adds to the table
    paper = plant_system(apply_overrides(leg, {"plant.load": "paper"}))
    assert paper.dynamics(0.3, x, [1.0, 0.0, 0.0, 2.0]) == pytest.approx(
        paper.dynamics(0.3, x, [1.0, 0.0, 0.0, 0.0]), rel=0, abs=0)


def test_controller_output_is_the_control_law(config):
    ctrl = controller_system(config)
    xc = np.zeros(ctrl.nstates)
    u = ctrl.output(0.0, xc, [0.0, 0.0, 3e6, 7e6])
    kernel = simulate(apply_overrides(config, {"simulation.log_every": 1}), "sf")
    assert u[0] == pytest.approx(kernel.series["u"][0], rel=1e-12)
    assert abs(u[0]) > config.plant.deadband_upper  # the first command opens the valve


# ---- every built-in law, in the configuration's time base -----------------------------

#: Every built-in law on the retuned plant, sampled at 10 kHz: the baselines with the
#: fair tuning's gains, the backstepping laws of the study, and the open-loop controller
#: driven by a sine.
SAMPLED = {"sampled": {"simulation.duration": 0.02, "controller.sample_period": 1e-4}}
LAWS = [("retuned-pid", None), ("retuned-ladrc", None), ("retuned-smc", None),
        ("retuned-sf-dbi", None)] + [("retuned", c) for c in (
            "sf", "of", "sf-nodob", "of-nodob", "sf-noblf", "of-noblf", "open-loop")]


def _sampled_config(preset, controller):
    from hydroknee.params import with_controller

    cfg = get(preset) if controller is None else with_controller(get(preset), controller)
    over = {**SAMPLED["sampled"], "simulation.log_every": 10}  # one row per sample
    if controller == "open-loop":
        over.update({"input.kind": "sine", "input.amplitude": 4.0, "input.frequency": 200.0})
    return apply_overrides(cfg, over)


@pytest.mark.parametrize("preset, controller", LAWS)
def test_sampled_controller_system_is_the_simulators_law(preset, controller):
    """The oracle is the simulator: its log at every sample gives the plant's outputs
    (rod position and velocity, the physical pressures: exact sensors, no delay) and the
    command the law computed from them. python-control's own simulation of the
    discrete-time controller system on those outputs gives the same commands, sample
    by sample, bit for bit (one law, no copy). The system is discrete with the sample
    period, and the law is the configured one: the comparison fails for a bridge that
    runs another law (e.g. the backstepping law when asked for the PID)."""
    from hydroknee.interop.python_control import controller_initial_state

    cfg = _sampled_config(preset, controller)
    ref = simulate(cfg, validate=False)  # the law as sampled, whatever validation says of it
    assert ref.metrics["event"] is None
    t = ref.series["t"][:-1]  # the last row is the final state, not a sample
    y = np.vstack([ref.series[s][:-1] for s in ("x1", "x2", "Pb", "Ps")])
    ctrl = controller_system(cfg)
    assert ctrl.dt == cfg.controller.sample_period and ctrl.isdtime(strict=True)
    resp = ct.input_output_response(ctrl, t, y, controller_initial_state(cfg))
    u = resp.outputs if resp.outputs.ndim == 1 else resp.outputs[0]
    np.testing.assert_array_equal(u, ref.series["u"][:-1])
    assert np.ptp(ref.series["u"]) > 1.0  # the law acts: not a comparison of constants


def test_sampled_laws_differ_so_the_comparison_can_fail():
    """Not vacuous: on the same measurement, the PID's and the backstepping law's first
    commands differ (the bridge used to return the backstepping law for every kind)."""
    from hydroknee.interop.python_control import controller_initial_state

    y = [-0.03, 0.0, 3e6, 7e6]
    u = {}
    for preset, controller in [("retuned-pid", None), ("retuned", "sf-dbi")]:
        cfg = _sampled_config(preset, controller)
        u[preset] = controller_system(cfg).output(0.0, controller_initial_state(cfg), y)[0]
    assert abs(u["retuned-pid"] - u["retuned"]) > 1e-3


@pytest.mark.parametrize("controller", ["pid", "ladrc", "smc", "open-loop"])
def test_continuous_control_of_a_sampled_only_law_is_refused(controller):
    from hydroknee.params import with_controller

    cfg = apply_overrides(with_controller(get("retuned"), controller),
                          {"controller.sample_period": 0.0})
    name = "open-loop" if controller == "open-loop" else controller
    with pytest.raises(ValueError, match=rf"controller.sample_period = 0: the {name} "):
        controller_system(cfg)
    with pytest.raises(ValueError, match="controller.sample_period = 0"):
        closed_loop_system(cfg)


def test_a_law_that_is_not_built_in_is_refused():
    cfg = get("retuned")
    other = cfg.model_copy(update={"controller": cfg.controller.model_copy(
        update={"kind": "mpc"})})  # unvalidated: a kind the records do not allow
    with pytest.raises(ValueError, match=r"controller.kind = 'mpc'.*'pid'"):
        controller_system(other)


def test_the_sampled_law_is_not_interconnected_with_the_continuous_plant():
    cfg = apply_overrides(get("retuned"), SAMPLED["sampled"])
    with pytest.raises(ValueError, match=r"controller.sample_period = 0.0001 s"):
        closed_loop_system(cfg)
