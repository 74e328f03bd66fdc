"""Cross-field validation: the step rule, the stability warnings, strictness, and the
Python API's behaviour on invalid scenarios."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from hydroknee import outputs, presets, runner
from hydroknee.plant.cylinder import pressure_rates, rod_acceleration
from hydroknee.scenario import ScenarioError, from_preset, load
from hydroknee.scenario.loading import load_validated
from hydroknee.validation import DT_SAFETY, ScenarioWarning, check, time_scales, validate


def _keys(problems):
    return [p.key for p in problems]


_TUNED = tuple(presets.PRESETS[len(presets.PLANT_PRESETS):])


def _plant_and_controller(name):
    """``physical-2026a-sf-dbi`` to ``("physical-2026a", "sf-dbi")``."""
    return presets.TUNED_PRESETS[name]


def test_tuned_presets_come_after_the_five_base_presets():
    assert presets.PRESETS[:5] == ("paper", "calibrated", "retuned", "physical-2026a", "physical")
    assert _TUNED and all(_plant_and_controller(n)[1] in presets.FAIR_GAINS[
        _plant_and_controller(n)[0]] for n in _TUNED)
    # every fair-tuned controller on every plant of the fair tuning, and nothing else
    assert sorted(_TUNED) == sorted(f"{p}-{c}" for p in presets.FAIR_PLANTS
                                    for c in presets.FAIR_GAINS[p])
    assert {len(presets.FAIR_GAINS[p]) for p in presets.FAIR_PLANTS} == {7}


@pytest.mark.parametrize("name", _TUNED)
def test_tuned_presets_have_no_error_for_their_controller(name):
    """The fair tuning refused every point with a validation error; its presets keep the
    warnings of their plant (the physical-2026a one's 1 kHz sampled law near its bound)."""
    controller = _plant_and_controller(name)[1]
    sc = from_preset(name)
    assert sc.controller_name == controller
    assert [p for p in check(sc, [controller]) if p.severity == "error"] == []


@pytest.mark.parametrize("name", presets.PLANT_PRESETS)
def test_presets_are_clean_for_the_whole_study(name):
    """No problem, but for the physical-2026a preset's documented ones: its gains sit near the
    1 kHz sampled law's bound (docs/search.md: below the warning threshold no gains keep
    the rod tracking within 10 V), which validation warns about, and its actuator is not
    sized for its load (a 100 Hz spool below its 237 Hz resonance, a stall force 20 times
    the load; docs/exoskeleton.md)."""
    problems = check(from_preset(name), "study")
    if name == "physical-2026a":  # and the sizing rules' warnings (issue 18: not sized for a leg)
        sizing = [p for p in problems if p.key in ("plant.spool_bandwidth", "plant.area_b")]
        assert [p.key for p in sizing] == ["plant.spool_bandwidth", "plant.area_b"]
        assert all(p.severity == "warning" for p in problems)
        assert all(p.key == "controller.sample_period" and "close to" in p.reason
                   for p in problems if p not in sizing)
    else:
        assert problems == []


def hydraulic_mode(scenario):
    """Largest imaginary part of the eigenvalues of the plant's linearisation at rest.

    The plant (x, v, Pb, Ps) of (1)-(2) built from its kernels, valve closed, no
    leakage, no damping, no external force; its Jacobian at the initial state by
    central differences (the right-hand side is linear in v and in the pressures at
    v = 0, so the differences are exact up to round-off). The eigenvalues are 0, 0 and
    the hydraulic mode +-i omega_h."""
    pl = scenario.plant
    m, Ab, As, Vb, Vs, beta = (pl.mass, pl.area_b, pl.area_s, pl.volume_b, pl.volume_s,
                               pl.bulk_modulus)

    def rhs(y):
        x, v, Pb, Ps = y
        dPb, dPs = pressure_rates(x, v, Pb, Ps, 0.0, 0.0, 0.0, 0.0, 0.0, Ab, As, Vb, Vs, beta)
        return np.array([v, rod_acceleration(Pb, Ps, v, 0.0, 0.0, m, 0.0, Ab, As), dPb, dPs])

    y0 = np.array([scenario.initial.rod_position, 0.0, scenario.initial.pressure_b,
                   scenario.initial.pressure_s])
    steps = np.array([1e-6, 1e-4, 1e2, 1e2])
    J = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = steps[j]
        J[:, j] = (rhs(y0 + e) - rhs(y0 - e)) / (2 * steps[j])
    return float(np.max(np.linalg.eigvals(J).imag))


@pytest.mark.parametrize("x0", [0.0, -0.06, 0.02])
def test_hydraulic_natural_frequency_is_the_plants_oscillation_mode(x0):
    """Independent route to the fastest rate validation reports: the eigenvalues of
    the linearised plant, at the initial rod position (chamber volumes Vb + Ab x0,
    Vs - As x0)."""
    sc = load(overrides={"initial.rod_position": x0, "controller.backstepping.barrier": False})
    rate, what, _, _ = time_scales(sc, "study")[0]
    assert "hydraulic natural frequency" in what
    assert rate == pytest.approx(hydraulic_mode(sc), rel=1e-9)


def test_hydraulic_natural_frequency_by_hand():
    """Table 1: beta/m = 9e7; at x1(0) = 0, Ab^2/Vb + As^2/Vs = 49e-8/92e-6 + 9e-8/7e-6 =
    5.326087e-3 + 1.2857143e-2 = 1.8183230e-2, omega_h^2 = 1636490.7, omega_h =
    1279.254 rad/s. At x1(0) = 20 mm: Vb' = 92e-6 + 7e-4*0.02 = 106e-6, Vs' = 7e-6 -
    3e-4*0.02 = 1e-6, 49e-8/106e-6 + 9e-8/1e-6 = 4.6226415e-3 + 9e-2 = 9.4622642e-2,
    omega_h^2 = 8516037.7, omega_h = 2918.225 rad/s."""
    assert time_scales(from_preset("paper"), "study")[0][0] == pytest.approx(1279.254, rel=1e-6)
    near_end = load(overrides={"initial.rod_position": 0.02, "controller.backstepping.barrier": False})
    assert time_scales(near_end)[0][0] == pytest.approx(2918.225, rel=1e-6)


def test_step_limit_is_the_safety_factor_over_the_fastest_rate():
    sc = from_preset("paper")
    rate = time_scales(sc)[0][0]
    at = load(overrides={"simulation.dt": DT_SAFETY / rate * 0.999,
                         "simulation.duration": 1.0})
    over = load(overrides={"simulation.dt": DT_SAFETY / rate * 1.001,
                           "simulation.duration": 1.0})
    assert "simulation.dt" not in _keys(check(at))
    assert "simulation.dt" in _keys(check(over))


def test_observer_rate_counts_only_for_output_feedback_under_continuous_control():
    """Under continuous control RK4 integrates the observer (51): its rate bounds dt, for
    output feedback only. Sampled, (51) is advanced by its exact discretisation, stable
    at every period, so it does not bound dt; the sample period is refused instead,
    since the law fed by it diverges once T is a fair share of epsilon ((d + 1) T / eps
    = 1e-5 / 1e-6 = 10 >= 0.3)."""
    cont = {"controller.sample_period": 0.0}
    sc = load(overrides={"controller.backstepping.observer_epsilon": 1e-6, **cont})
    assert "simulation.dt" not in _keys(check(sc, ["sf"]))
    assert "simulation.dt" in _keys(check(sc, ["of"]))
    fast_beta = load(overrides={"controller.backstepping.observer_beta1": 1e4, **cont})
    assert "simulation.dt" in _keys(check(fast_beta, ["of"]))
    sampled = load(overrides={"controller.backstepping.observer_epsilon": 1e-6})
    assert check(sampled, ["sf"]) == []
    refused = check(sampled, ["of"])
    assert _keys(refused) == ["controller.sample_period"]
    assert refused[0].severity == "error" and "high-gain observer" in refused[0].reason


def test_kd_counts_only_with_the_disturbance_observer():
    """kd adds to the gain on z2 (D_hat = Z_hat + kd z2 enters (31)): with the observer
    it bounds the sample period (sampled) or the step (continuous), without it nothing.
    kd = 1e5 1/s at T = 1e-5 s: (k2 + kd) T = 1.0006 >= 1 refused at no delay? The bound
    without delay is kT < 2, so 1.0006 is a warning (within a factor 2), and kd = 3e5
    ((60 + 3e5) 1e-5 = 3.0006 >= 2) an error."""
    sc = load(overrides={"controller.backstepping.kd": 3e5})
    assert check(sc, ["sf-nodob"]) == []
    errors = [p for p in check(sc, ["sf"]) if p.severity == "error"]
    assert _keys(errors) == ["controller.sample_period"]
    # kT = (60 + 3e5) * 1e-5 = 3.0006 against the bound kT = 2; refused from 0.6 of the
    # bound, so allowed T < 0.6 * 2 / 300060 = 1.2 / 300060 = 3.9992e-6 s
    assert "unstable" in str(errors[0]) and "< 3.999e-06 s" in str(errors[0])
    warned = check(load(overrides={"controller.backstepping.kd": 1e5}), ["sf"])
    assert _keys(warned) == ["controller.sample_period"] and warned[0].severity == "warning"
    cont = load(overrides={"controller.backstepping.kd": 1e5, "controller.sample_period": 0.0})
    assert "simulation.dt" not in _keys(check(cont, ["sf-nodob"]))
    assert "simulation.dt" in _keys(check(cont, ["sf"]))


def test_stability_conditions_are_warnings_per_feedback_type():
    sc = load(overrides={"controller.backstepping.k2": 1.2, "controller.backstepping.k3": 1.2})
    assert check(sc, ["sf"]) == []
    warned = check(sc, ["of"])
    assert sorted(_keys(warned)) == ["controller.backstepping.k2", "controller.backstepping.k3"]
    assert all(p.severity == "warning" for p in warned)
    assert "3/2" not in str(warned[0]) and "> 1.5" in str(warned[0])
    no_dob = load(overrides={"controller.backstepping.kd": 0.5})
    assert check(no_dob, ["sf-nodob"]) == []
    assert _keys(check(no_dob, ["sf"])) == ["controller.backstepping.kd"]


def test_strict_makes_warnings_errors():
    scenario, found = load_validated(overrides={"controller.backstepping.k3": 0.5})
    assert _keys(found) == ["controller.backstepping.k3"]
    with pytest.raises(ScenarioError) as exc:
        load_validated(overrides={"controller.backstepping.k3": 0.5}, strict=True)
    assert _keys(exc.value.problems) == ["controller.backstepping.k3"]
    with pytest.raises(ScenarioError):
        load_validated(overrides={"controller.backstepping.k3": 0.5, "validation.strict": True})


def test_barrier_check_uses_the_initial_error():
    ok = load(overrides={"controller.kb": 0.038})
    assert check(ok) == []
    bad = load(overrides={"controller.kb": 0.0375})
    assert _keys(check(bad)) == ["controller.kb"]
    moved = load(overrides={"controller.kb": 0.01, "initial.rod_position": -0.035})
    assert check(moved) == []
    assert check(bad, ["sf-noblf", "of-noblf"]) == []


def test_reference_and_initial_position_limits_use_the_linkage_and_cylinder():
    from hydroknee.plant.cylinder import stroke_limits
    from hydroknee.plant.linkage import geometry

    sc = from_preset("paper")
    xmin, xmax = stroke_limits(sc.plant.area_b, sc.plant.area_s, sc.plant.volume_b,
                               sc.plant.volume_s)
    r_lo, _ = geometry(sc.kinematics).rod_range
    lo, hi = max(xmin, r_lo), xmax
    for x, ok in ((lo + 1e-9, True), (lo, False), (hi - 1e-9, True), (hi, False)):
        problems = check(load(overrides={"initial.rod_position": x,
                                         "controller.backstepping.barrier": False}))
        assert ("initial.rod_position" in _keys(problems)) is not ok, x


def test_several_cross_field_errors_together():
    with pytest.raises(ScenarioError) as exc:
        load_validated(overrides={"simulation.dt": 1e-3, "controller.kb": 0.02,
                           "initial.rod_position": 0.021, "plant.mass": -1})
    keys = _keys(exc.value.problems)
    assert "plant.mass" in keys
    assert "controller.kb" in keys
    # the step check read plant.mass, which is invalid: it is not reported on top
    assert "simulation.dt" not in keys


def test_runner_validates_before_running(tmp_path):
    bad = load(overrides={"controller.kb": 0.01})
    with pytest.raises(ScenarioError, match="controller.kb"):
        runner.simulate(bad, out=tmp_path / "x")
    assert not (tmp_path / "x").exists()
    with pytest.raises(ScenarioError, match="controller.kb"):
        runner.reproduce(bad, tmp_path / "y", compare=False)
    assert not (tmp_path / "y").exists()
    assert list(tmp_path.iterdir()) == []


def test_runner_issues_warnings():
    sc = load(overrides={"controller.backstepping.k2": 0.5, "simulation.duration": 0.01})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = runner.simulate(sc)
    assert any(issubclass(w.category, ScenarioWarning) and "controller.backstepping.k2" in str(w.message)
               for w in caught)
    assert result.metrics["steps"] == 1000  # it ran: 0.01 s / 1e-5 s
    with pytest.raises(ScenarioError):
        validate(sc, strict=True)


def test_runner_refuses_existing_output_before_running(tmp_path):
    sc = load(overrides={"simulation.duration": 0.01})
    (tmp_path / "run").mkdir()
    with pytest.raises(runner.OutputExistsError):
        runner.simulate(sc, out=tmp_path / "run")
    runner.simulate(sc, out=tmp_path / "run", force=True)
    assert (tmp_path / "run" / "timeseries.csv").is_file()


def test_staged_directory_leaves_nothing_on_error(tmp_path):
    final = tmp_path / "final"
    with pytest.raises(RuntimeError):
        with outputs.staged_directory(final) as stage:
            (stage / "half.csv").write_text("t,x\n0,")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_staged_directory_keeps_the_old_result_until_the_new_one_is_complete(tmp_path):
    final = tmp_path / "final"
    final.mkdir()
    (final / "old.csv").write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with outputs.staged_directory(final, force=True) as stage:
            (stage / "new.csv").write_text("new")
            raise KeyboardInterrupt
    assert (final / "old.csv").read_text() == "old"
    with outputs.staged_directory(final, force=True) as stage:
        (stage / "new.csv").write_text("new")
    assert sorted(p.name for p in final.iterdir()) == ["new.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["final"]


# ---- robustness: every field-valid scenario gets problems, never an exception -------------

from hypothesis import HealthCheck, given, settings  # noqa: E402

from test_scenario import scenarios  # noqa: E402


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_checks_never_raise_on_field_valid_scenarios(sc):
    import numpy as np

    with np.errstate(all="ignore"):
        for controllers in (None, "study"):
            for p in check(sc, controllers):
                assert p.key and p.allowed and p.reason
                assert p.severity in ("error", "warning")


def test_an_absurd_area_is_refused_with_its_range_and_the_bounds_do_not_overflow():
    """A case the property test above once drew: Ab = 1.3e154 m^2, whose (Ab/As)^2 in the
    orifice valve's steady pressures exceeds the largest float. The field's physical-2026a
    bound refuses it with its range (a bore of 1.13 m, 1 m^2, is the largest accepted);
    at the bounds, with the other area as small as a float can be, validation reports
    problems instead of raising."""
    import numpy as np

    with pytest.raises(ScenarioError) as exc:
        load(preset="physical-2026a", overrides={"plant.area_b": 1.3e154})
    (problem,) = exc.value.problems
    assert problem.key == "plant.area_b" and problem.allowed == "a number > 0 and <= 1 m^2"
    for extreme in ({"plant.area_b": 1.0, "plant.area_s": 5e-324},
                    {"plant.area_b": 5e-324, "plant.volume_s": 1.0,
                     "plant.bulk_modulus": 1e10, "plant.supply_pressure": 1e9}):
        sc = load(preset="physical-2026a", overrides=extreme)
        with np.errstate(all="ignore"):
            problems = check(sc, ["sf"])
        assert any(p.severity == "error" for p in problems)


def test_the_flow_check_of_a_table_does_not_pack_the_controller():
    """The reference's flow margin reads the reference and the linkage only: absurd
    controller or sampler values (a denormal RBF width, whose 1/c^2 divides by zero; an
    observer beta1 of 1e308, whose matrix exponential is not finite; a sample period of
    1e308 steps) once raised inside it, on a table reference; they are reported or
    irrelevant to it, never raised."""
    import os

    gait = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "scenarios", "gait", "gait-physical-2026a.toml")
    for extreme in ({"controller.backstepping.rbf_width": 5e-324}, {"controller.backstepping.observer_beta1": 1e308},
                    {"controller.backstepping.observer_epsilon": 5e-324},
                    {"controller.sample_period": 1e308}, {"simulation.dt": 5e-324}):
        check(load(gait, overrides=extreme), "study")


def test_a_denormal_sample_period_under_the_automatic_step_is_a_problem_not_an_error():
    """A case the property test drew: controller.sample_period = 5e-324 with
    simulation.dt = "auto" and noisy sensors. The candidate step T / MAX_SUBSTEPS
    underflows to 0; validation must report problems, not raise ZeroDivisionError."""
    import numpy as np

    sc = load(preset="physical-2026a", overrides={"controller.sample_period": 5e-324})
    with np.errstate(all="ignore"):
        problems = check(sc, ["sf"])
    assert any(p.severity == "error" for p in problems)


def test_sampled_law_limits_follow_the_gains_the_delay_and_the_observer():
    """The retuned preset: (k2 + kd, k3) = (4074, 6073) 1/s, eps = 2.547e-4 s. With one
    sample of delay the bound is kT = 1 (2 sin(pi/6)), refused from 0.6: T >= 0.6/6073
    = 9.88e-5 s; warned from 0.3: 4.94e-5 s. Output feedback: (1 + 1) T / eps >= 0.3 is
    refused, T >= 3.82e-5 s."""
    from hydroknee.validation import SAMPLED_ERROR_FRACTION

    def problems(T, d, controllers):
        sc = load(preset="retuned", overrides={"controller.sample_period": T,
                                                "controller.delay_samples": d})
        return [(p.severity, p.reason.split(":")[0]) for p in check(sc, controllers)]

    assert SAMPLED_ERROR_FRACTION == 0.6
    assert problems(1e-5, 1, ["sf"]) == []
    assert problems(5e-5, 1, ["sf"]) == [("warning", "close to the sampled law's stability limit")]
    assert problems(1e-4, 1, ["sf"])[0] == ("error", "the sampled law is unstable")
    assert problems(1e-4, 0, ["sf"]) == [("warning", "close to the sampled law's stability limit")]
    assert problems(3e-5, 1, ["of"])[-1][0] == "warning"  # 2 x 3e-5 / 2.547e-4 = 0.24
    assert problems(4e-5, 1, ["of"])[-1][0] == "error"  # 0.31


# ---- the fidelity ladder's keys -------------------------------------------------------

def test_orifice_valve_needs_supply_above_tank_a_rated_flow_and_a_full_opening():
    sc = load(overrides={"plant.valve_model": "orifice"})
    problems = {p.key: p for p in check(sc)}
    assert {"plant.supply_pressure", "plant.rated_flow", "plant.command_limit"} <= set(problems)
    assert "> plant.tank_pressure = 0.0 Pa" in problems["plant.supply_pressure"].allowed
    ok = load(preset="physical-2026a")
    assert not [p for p in check(ok, "study") if p.key.startswith("plant.")
                and p.severity == "error"]


def test_orifice_valve_that_cannot_move_its_load_is_refused():
    """Retracting steadily against the mean load F = 30 N needs Ps < Psup, i.e. (from
    Pb - Pt = tau^2 (Psup - Ps) and Pb Ab - Ps As = F) Psup > (Ab Pt - F)/As =
    (7e-4 x 1e5 - 30)/3e-4 = 133 kPa: a 120 kPa supply over a 100 kPa tank cannot."""
    sc = load(preset="physical-2026a", overrides={"plant.supply_pressure": 1.2e5,
                                            "initial.pressure_b": 1e5,
                                            "initial.pressure_s": 1e5})
    (p,) = [p for p in check(sc, "study") if p.key == "plant.supply_pressure"]
    assert p.severity == "error" and "both ways" in p.allowed
    fine = load(preset="physical-2026a", overrides={"plant.supply_pressure": 1.4e5,
                                              "initial.pressure_b": 1e5,
                                              "initial.pressure_s": 1e5})
    assert "plant.supply_pressure" not in _keys(check(fine, "study"))


def test_pressure_clamp_needs_a_relief_above_the_floor_and_the_initial_pressures_inside():
    assert "plant.max_pressure" in _keys(check(load(overrides={"plant.pressure_clamp": True})))
    sc = load(preset="physical-2026a", overrides={"initial.pressure_b": 2e7})
    assert "initial.pressure_b" in _keys(check(sc, "study"))
    sc = load(preset="physical-2026a", overrides={"plant.max_pressure": 1e7})
    assert "plant.max_pressure" in _keys(check(sc, "study"))


def test_ladder_rates_bound_the_step():
    """The orifice valve's laminar stiffness beta/Vs QN/sqrt(dpN delta) at x1(0) = 0 for
    the physical-2026a preset's plant: 0.9e9/7e-6 x 3.333e-4/sqrt(3.5e6 x 3e5) = 4.18e4 1/s,
    under the step rule's 0.5/dt = 5e4 at dt = 1e-5 s; a laminar region ten times
    narrower is refused there. (The preset itself starts at the reference, where chamber
    s is larger and the stiffness lower.)"""
    sc = load(preset="physical-2026a", overrides={"initial.rod_position": 0.0})
    rates = {main: rate for rate, _, main, _ in time_scales(sc, "study", plant_only=True)}
    assert rates["plant.laminar_pressure"] == pytest.approx(
        0.9e9 / 7e-6 * (20 / 60000) / math.sqrt(3.5e6 * 3e5), rel=1e-9)
    assert rates["plant.spool_bandwidth"] == pytest.approx(2 * math.pi * 100.0)
    assert rates["plant.friction_velocity"] == pytest.approx(60.0 / (10.0 * 1e-3))
    narrow = load(preset="physical-2026a", overrides={"plant.laminar_pressure": 3e4,
                                                "simulation.dt": 1e-5})
    assert "simulation.dt" in _keys(check(narrow, "study"))
    # the preset's automatic step is chosen within the rule instead
    from hydroknee.sim.step import first_candidate

    T = sc.controller.sample_period
    assert T / first_candidate(sc) <= 0.5 / max(rates.values())


def test_friction_regularisation_wider_than_the_stribeck_peak_is_a_warning():
    sc = load(overrides={"plant.stribeck_friction": 20.0, "plant.friction_velocity": 0.005})
    (p,) = [p for p in check(sc) if p.key == "plant.friction_velocity"]
    assert p.severity == "warning"


def test_open_loop_needs_no_gains_and_a_sampler():
    """The open-loop controller has no law: the stability conditions and the sampled
    law's bound do not apply to it (gains that would be refused pass), but it needs a
    sample period, and a chirp above half the sampling rate is a warning."""
    sc = load(overrides={"controller.open_loop": True, "controller.backstepping.k2": 0.5,
                         "controller.sample_period": 0.03})
    assert check(sc, ["open-loop"]) == []
    assert "controller.sample_period" in _keys(check(load(overrides={
        "controller.open_loop": True, "controller.sample_period": 0.0}), ["open-loop"]))
    alias = load(overrides={"controller.open_loop": True, "controller.sample_period": 1e-3,
                            "input.kind": "chirp", "input.frequency_end": 800.0})
    (p,) = check(alias, ["open-loop"])
    assert p.key == "input.frequency_end" and p.severity == "warning"


def test_memory_of_the_automatic_step_is_checked_at_the_step_the_chooser_tries_first():
    """The ladder's rungs 1-6 run the physical-2026a preset's plant at the default sample
    period T = 1e-5 s with simulation.dt = "auto" (10 s, the horizon docs/fidelity.md
    runs them on). The chooser's first candidate is T itself (every plant rate is below
    0.5 / 1e-5 = 5e4 1/s: the laminar stiffness, the fastest, is 4.18e4 1/s,
    docs/fidelity.md), so the memory check must be that of a fixed dt = 1e-5 s: 8 bytes x
    (1e3 random samples, one per disturbance.random_period = 1e-3 s, + 1 + 3 copies x
    (1e3 + 2) rows x (N_CHANNELS + 1)) over a run of D s: 8 x (1e3 D + 1 + 3 x (1e3 D + 2)
    x 15) = 8 x (46000 D + 91) bytes, 2 GiB at D = (2**28 - 91) / 46000 = 5835.55 s.
    A 10 s rung fits; the smallest candidate T/1024 would have made it 1.024e9 steps,
    whose log alone takes 3 x 1.024e7 rows x 15 x 8 bytes = 3.4 GiB."""
    from hydroknee.experiments.ladder import RUNGS, rung_configs
    from hydroknee.params import CONTROLLERS
    from hydroknee.scenario import Scenario
    from hydroknee import layout as L
    from hydroknee.sim.step import first_candidate
    from hydroknee.validation import MAX_RUN_BYTES, memory_problem

    top = presets.get("physical-2026a")
    top = top.model_copy(update={"simulation": top.simulation.model_copy(update={"duration": 10.0})})
    for rung, cfg in zip(RUNGS, rung_configs(top)):
        problems = check(cfg, list(CONTROLLERS))
        assert "simulation.duration" not in _keys(problems), (rung.name, problems)
    orifice = rung_configs(top)[2]
    assert orifice.simulation.dt == "auto" and orifice.controller.sample_period == 1e-5
    assert first_candidate(orifice) == 1
    assert orifice.disturbance.random_period == 1e-3
    assert orifice.simulation.log_every == 100 and L.N_CHANNELS + 1 == 15 and MAX_RUN_BYTES == 2 ** 31
    limit = (2 ** 28 - 91) / 46000
    assert 5835.5 < limit < 5835.6
    at = lambda duration: memory_problem(orifice.model_copy(update={  # noqa: E731
        "simulation": orifice.simulation.model_copy(update={"duration": duration})}))
    assert at(limit * (1 - 1e-9)) is None
    problem = at(limit * (1 + 1e-9))
    assert problem.key == "simulation.duration"
    assert problem.allowed.startswith("<= 5836 s at dt = 1e-05 s (T/1")
    assert "random_period = 0.001 s" in problem.allowed


def test_only_runs_the_named_checks_and_refuses_unknown_names():
    """The reference checks alone pass the gait with a valve too small for it (the flow
    check is left out) and still refuse a reference beyond the stroke."""
    from hydroknee.validation import REFERENCE_CHECKS

    import os

    gait = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "scenarios", "gait", "gait-physical-2026a.toml")
    small = load(gait, overrides={"plant.rated_flow": 2e-4})
    assert "plant.supply_pressure" in _keys(check(small))
    assert check(small, (), only=REFERENCE_CHECKS) == []
    beyond = load(gait, overrides={"reference.offset": 120.0})
    assert set(_keys(check(beyond, (), only=REFERENCE_CHECKS))) == {"reference.file"}
    with pytest.raises(ValueError, match="unknown checks"):
        check(small, only=["reference_flows"])


def test_a_start_on_a_reference_out_of_reach_is_reported_once_by_the_reference():
    """With initial.rod_position = "reference" there is no x1d(0) when the reference
    leaves the linkage's reach: the reference check reports it, the initial position
    check does not repeat it (with a number it would judge the number)."""
    sc = load(overrides={"reference.mean_angle": 0.5, "initial.rod_position": "reference"})
    keys = _keys(check(sc, "study"))
    assert "reference.mean_angle" in keys and "initial.rod_position" not in keys


def test_the_report_prints_the_number_a_start_on_the_reference_stands_for():
    from hydroknee.paper.report import _initial_text
    from hydroknee.reference_table import initial_rod_state

    def text(name):  # the analysis resolves the state, the report prints it
        config = presets.get(name)
        state = initial_rod_state(config.initial, config.reference, config.kinematics)
        return _initial_text(config.model_dump(mode="json"), state)

    assert text("physical-2026a") == ('x1 = -37.5063 mm (x1d(0): initial.rod_position = '
                                '"reference"), x2 = 0 m/s')
    assert text("paper") == "x1 = 0 mm, x2 = 0 m/s"


def test_a_linkage_side_whose_square_underflows_is_reported_not_raised():
    """The example hypothesis found: d1 = d2 = 5e-324 m with the leg makes the shorter
    side's square 0 in the rate mass J / min(d5, d6)^2; the checks report the reach
    (the reference cannot be reached) instead of dividing by zero."""
    from hydroknee.analysis.rates import rate_mass
    from hydroknee.params import Config
    from hydroknee.scenario import Scenario, apply_overrides
    from hydroknee.validation import check

    cfg = apply_overrides(Config(), {"kinematics.d1": 5e-324, "kinematics.d2": 5e-324,
                                     "plant.load": "leg"})
    assert rate_mass(cfg) == float("inf")
    problems = check(Scenario(**dict(cfg)))
    assert [p.key for p in problems if p.severity == "error"] == ["reference.amplitude",
                                                                   "initial.rod_position"]
