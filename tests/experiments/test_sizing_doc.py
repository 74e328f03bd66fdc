"""The `physical` preset's sizing (docs/exoskeleton.md, "Sizing the actuator"): the preset holds
the sizing function's values, the page's blocks are what the function and the runs give,
the derivation's numbers against hand calculations and a second method, and validation's
sizing warnings."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hydroknee.analysis.sizing import (SizingTask, highest_resonance, loads, resonance,
                                       size_actuator, stall_force)
from hydroknee.params import Config
from hydroknee.plant.linkage import geometry, rod_position
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides, load
from hydroknee.scenario.keys import key_value
from hydroknee.validation import check
from tools import sizing_docs
from tools.pages import doc_blocks

PAGE = Path(__file__).resolve().parents[2] / "docs" / "exoskeleton.md"


def test_the_preset_holds_the_sizing_functions_values_to_four_digits():
    exo = get("physical")
    for key, value in size_actuator().items():
        held = key_value(exo, key)
        if isinstance(value, str):
            assert held == value, key
        else:
            assert held == pytest.approx(float(f"{value:.4g}"), rel=1e-12, abs=1e-300), key


def test_the_pages_sizing_block_is_the_generated_one():
    blocks = dict(doc_blocks(PAGE.read_text()))
    assert blocks["physical-sizing"] == sizing_docs.sizing_table()


def test_the_pages_runs_are_the_presets_runs():
    """The PID and the state feedback on the preset, 3 s, seed 0: the page's table."""
    blocks = dict(doc_blocks(PAGE.read_text()))
    metrics = sizing_docs.run_metrics()
    assert blocks["physical-runs"] == sizing_docs.runs_table(metrics)
    for m in metrics.values():  # what the prose says
        assert not m["limit_cycle"] and not m["stopped_early"]
        assert m["cavitation_episodes"] == {"b": 0, "s": 0}
        assert m["rms_z1_settled"] < 1e-3


def test_the_derivations_numbers_by_hand():
    """Peak speed 0.6 pi/4 x 2 pi = 2.961 rad/s; gravity's largest torque over the swing
    m g d sin 27 deg = 4.575 x 9.81 x 0.2444 x 0.45399 = 4.980 N m; the annulus
    As = F_ret / (2/3 x 6.9 MPa); the bore As / 0.75 (a rod of half the bore, which is
    larger than F_ext / 4.6 MPa here); the stall force 7 MPa x Ab; the spool 3 x the
    highest resonance rounded up to 10 Hz; the rated flow 1.1 x the largest flow x
    sqrt(3.5 / 1.15)."""
    n = sizing_docs.sizing_numbers()
    assert n["speed"] == pytest.approx(0.6 * math.pi / 4 * 2 * math.pi, rel=1e-12)
    assert n["gravity_max"] == pytest.approx(4.575 * 9.81 * 0.2444 * math.sin(math.radians(27)),
                                             rel=2e-4)
    k = size_actuator()
    ld = loads(apply_overrides(Config(), k))
    dp = 6.9e6
    assert k["plant.area_s"] == pytest.approx(ld.retracting / (2 / 3 * dp), rel=1e-9)
    assert k["plant.area_b"] == pytest.approx(k["plant.area_s"] / 0.75, rel=1e-12)
    assert ld.extending / (2 / 3 * dp) < k["plant.area_b"]
    exo = get("physical")
    assert stall_force(exo.plant) == pytest.approx(7e6 * 3.549e-5, rel=1e-12)
    assert 1.3 <= n["stall_ret_ratio"] and n["stall_ratio"] < 3.0
    f_hi = highest_resonance(apply_overrides(Config(), {**k, "plant.command_limit": 10.0}))[0]
    assert k["plant.spool_bandwidth"] == 10 * math.ceil(3 * f_hi / 10)
    flow = max(k["plant.area_b"] * ld.dx1.max(), -k["plant.area_s"] * ld.dx1.min())
    assert k["plant.rated_flow"] == pytest.approx(1.1 * flow * math.sqrt(3.5 / 1.15), rel=1e-9)
    assert k["plant.null_leakage"] == pytest.approx(0.03 * k["plant.rated_flow"], rel=1e-12)


def test_the_paper_loads_against_finite_differences_of_the_linkage():
    """The paper's load without disturbance and friction: F = m x1d'' + c x1d', with
    x1d(t) from the linkage's rod position of qd(t) differentiated by central differences
    (a second method: the sizing uses the analytic Jacobian and Hessian)."""
    cfg = apply_overrides(Config(), {"disturbance.scale": 0.0})
    ld = loads(cfg)
    g = geometry(cfg.kinematics)
    ref = cfg.reference
    h = 1e-5
    t = ld.t[1:-1]

    def x(tt):
        return rod_position(ref.mean_angle + ref.amplitude * np.sin(2 * np.pi * tt), g)

    v = (x(t + h) - x(t - h)) / (2 * h)
    a = (x(t + h) - 2 * x(t) + x(t - h)) / (h * h)
    np.testing.assert_allclose(ld.swing[0][1:-1], 10.0 * a + 1000.0 * v, rtol=1e-5,
                               atol=1e-4)


def test_the_leg_resonance_by_hand_at_one_position():
    """At x1 = 0 with the physical preset: Vb, Vs the volumes themselves, m_eq = J/r^2 + m_rod
    with r from the linkage at the angle of x1 = 0, beta_e the modulus at 7 MPa."""
    exo = get("physical")
    from hydroknee.analysis.sizing import resonance_modulus
    from hydroknee.plant.linkage import knee_angle, rod_from_angle

    g = geometry(exo.kinematics)
    q0 = float(knee_angle(0.0, g))
    r = float(rod_from_angle(q0, g.d5, g.d6, g.d7, g.q_offset)[1])
    pl = exo.plant
    k = resonance_modulus(pl) * (pl.area_b ** 2 / pl.volume_b + pl.area_s ** 2 / pl.volume_s)
    expected = math.sqrt(k / (exo.leg.inertia / r ** 2 + pl.mass)) / (2 * math.pi)
    assert float(resonance(exo, 0.0)) == pytest.approx(expected, rel=1e-9)


def _warnings(sc, keys):
    return [p for p in check(sc, ["pid"]) if p.key in keys]


def test_the_exo_preset_passes_the_sizing_rules_and_physical_does_not():
    keys = ("plant.spool_bandwidth", "plant.area_b", "plant.area_s")
    assert _warnings(load(preset="physical"), keys) == []
    found = _warnings(load(preset="physical-2026a"), keys)
    assert [p.key for p in found] == ["plant.spool_bandwidth", "plant.area_b"]
    assert all(p.severity == "warning" for p in found)
    assert "236.7 Hz" in found[0].allowed  # the 168-237 Hz


def test_a_slow_spool_and_an_oversized_cylinder_warn_on_the_exo_preset():
    f_hi = highest_resonance(get("physical"))[0]
    slow = load(preset="physical", overrides={"plant.spool_bandwidth": 2.9 * f_hi})
    (p,) = _warnings(slow, ("plant.spool_bandwidth",))
    assert p.severity == "warning" and "J/r^2 + m_rod" in p.reason
    assert _warnings(load(preset="physical", overrides={"plant.spool_bandwidth": 3.01 * f_hi}),
                     ("plant.spool_bandwidth",)) == []
    largest = loads(get("physical")).largest
    big = load(preset="physical", overrides={"plant.area_b": 3.1 * largest / 7e6})
    (p,) = _warnings(big, ("plant.area_b",))
    assert p.severity == "warning" and "times the largest force" in p.reason
    ok = load(preset="physical", overrides={"plant.area_b": 2.9 * largest / 7e6})
    assert _warnings(ok, ("plant.area_b",)) == []


@pytest.mark.parametrize("sets, key", [
    ({"plant.null_leakage": 1e-7}, "plant.null_leakage"),  # the paper's valve
    ({"plant.spool_slew_rate": 1e3}, "plant.spool_slew_rate"),  # no spool dynamics
])
def test_the_sized_valves_keys_need_their_valve(sets, key):
    (p,) = [p for p in check(load(overrides=sets)) if p.key == key]
    assert p.severity == "error"
    overlap = load(preset="physical", overrides={"plant.deadband_upper": 0.5})
    (p,) = [p for p in check(overlap) if p.key == "plant.null_leakage"]
    assert p.severity == "error" and "overlap" in p.allowed


def test_the_task_is_the_documented_one():
    task = SizingTask()
    assert (task.supply_pressure, task.load_fraction, task.stall_margin, task.flow_margin,
            task.spool_factor, task.air_fraction) == (7e6, 2 / 3, 1.3, 1.1, 3.0, 0.01)
    assert get("physical").controller.delay_samples == 1


def test_the_prose_numbers():
    """The numbers the page's and the README's prose quote, recomputed."""
    text = PAGE.read_text()
    readme = (PAGE.parents[1] / "README.md").read_text()
    n = sizing_docs.sizing_numbers()
    assert f"({n['r_min']:.0f} mm/rad)" in text
    assert round(n["stall_ratio"]) == 2  # "about twice"
    m = sizing_docs.run_metrics()
    assert (f"track the swing at {m['pid']['rms_z1_settled'] * 1e3:.2f} and "
            f"{m['sf']['rms_z1_settled'] * 1e3:.2f} mm RMS") in readme
    for r in m.values():  # "about a tenth"
        assert 0.08 < r["mechanical_work_positive"] / r["supply_energy"] < 0.15
    phys = load(preset="physical-2026a")
    ratio = stall_force(phys.plant) / loads(phys).largest
    assert f"a stall force {ratio:.0f} times its load" in text


def test_the_step_rules_mass_with_the_leg_bounds_the_equivalent_mass():
    """rate_mass = J/min(d5, d6)^2 + m_rod is at most J/r^2 + m_rod anywhere in the reach
    (r sampled over the linkage's whole angle range), and within 0.1 % of its smallest
    value there; the friction's rate divides by it."""
    from hydroknee.analysis.rates import rate_mass, time_scales
    from hydroknee.plant.leg import arm_at

    exo = get("physical")
    g = geometry(exo.kinematics)
    lo, hi = g.angle_range
    r = arm_at(np.linspace(lo, hi, 20001)[1:-1], g)
    m_eq = exo.leg.inertia / r ** 2 + exo.plant.mass
    assert rate_mass(exo) <= m_eq.min() * (1 + 1e-12)
    assert rate_mass(exo) == pytest.approx(m_eq.min(), rel=1e-3)
    pl = exo.plant
    rates = {what: rate for rate, what, *_ in time_scales(exo, ["pid"])}
    friction = [v for k, v in rates.items() if k.startswith("the friction's slope")]
    assert friction == [pytest.approx((pl.coulomb_friction + pl.stribeck_friction)
                                      / (rate_mass(exo) * pl.friction_velocity), rel=1e-12)]
    assert rate_mass(get("physical-2026a")) == get("physical-2026a").plant.mass
