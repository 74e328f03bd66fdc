"""A law's own cross-field checks are declared in its module (Law.checks) and run by
validation's registry at their stage, for the laws the selected controllers run; the
record they return (Problem) lives in a leaf below the laws."""

from __future__ import annotations

from unittest import mock

from hydroknee import presets
from hydroknee.control import registry
from hydroknee.problems import Check, Problem


def test_problem_is_one_record_whichever_module_names_it():
    import hydroknee.scenario
    import hydroknee.scenario.problems
    import hydroknee.validation
    assert hydroknee.scenario.Problem is Problem
    assert hydroknee.scenario.problems.Problem is Problem
    assert hydroknee.validation.Problem is Problem
    assert hydroknee.validation.Check is Check


def test_the_checks_run_in_the_order_they_ran_before_the_laws_declared_theirs():
    """The order of validation's problems is that of the checks (docs pin messages in
    it): the backstepping law's three, from its module, at their former places; the
    user law's, from its module, at the sampled stage (before the baselines' sampling,
    after which it ran when validation listed it); the spool's start after the
    friction's."""
    from hydroknee.validation.registry import CHECKS
    assert [c.name for c in CHECKS] == [
        "reference_table", "reference_reach", "reference_stroke", "initial_position",
        "leg_arm", "leg_keys", "initial_barrier_error", "reference_flow",
        "stability_conditions", "auto_step", "step_horizon", "step_time_scale", "run_memory",
        "random_period_multiple", "sample_period_multiple", "chatter_frequency",
        "sampling_needs_a_period", "sampled_law_stability", "user_law", "baseline_sampling",
        "valve_orifice", "pressure_limits", "air_floor", "friction_smoothing", "spool_start",
        "sized_valve_keys", "spool_resonance", "stall_force", "open_loop_input"]
    own = registry.LAWS["backstepping"].checks
    assert [c.name for c in own] == ["initial_barrier_error", "stability_conditions",
                                     "sampled_law_stability"]
    assert all(c in CHECKS for c in own)
    assert all(c.run.__module__ == "hydroknee.control.law" for c in own)
    assert [c.run.__module__ for c in registry.LAWS["python"].checks] == [
        "hydroknee.control.python_law"]


def test_a_laws_check_runs_when_a_selected_controller_runs_that_law_only():
    """A check declared by the PID (added here) reports its problem when the PID is among
    the controllers and not for the backstepping law's sf."""
    from hydroknee.validation import registry as vreg

    flag = Check("always", ("controller.kind",), lambda ctx: [Problem(
        "controller.kind", "pid", "anything", "a test's problem", severity="warning")],
        stage="gains")
    checks = tuple(vreg.CHECKS) + (flag,)
    with mock.patch.object(vreg, "CHECKS", checks), \
            mock.patch.dict(vreg.LAW_OF_CHECK, {"always": "pid"}):
        sc = presets.get("retuned")
        assert "a test's problem" not in [p.reason for p in vreg.check(sc, ["sf"])]
        assert "a test's problem" in [p.reason for p in vreg.check(sc, ["sf", "pid"])]


def test_a_check_at_a_stage_validation_does_not_have_is_refused():
    import pytest
    with pytest.raises(ValueError, match="stage 'later'"):
        Check("x", (), lambda ctx: [], stage="later")


def test_the_user_laws_own_check_names_the_sample_period_and_the_path():
    """The python law's check (from hydroknee.control.python_law): a user's law with
    continuous control (sample_period = 0) and a path that is not package.module:Class
    are errors naming those keys; a well-formed path at 1 kHz passes."""
    from hydroknee.params import Config
    from hydroknee.scenario import Scenario, apply_overrides
    from hydroknee.validation import check

    def problems(**overrides):
        cfg = apply_overrides(Config(), {"controller.kind": "python",
                                         "controller.backstepping.disturbance_observer": False,
                                         "controller.backstepping.barrier": False, **overrides})
        return [p for p in check(Scenario(**dict(cfg))) if p.key in (
            "controller.sample_period", "controller.python.path")]

    found = problems(**{"controller.sample_period": 0.0,
                        "controller.python.path": "not a path"})
    assert [(p.key, p.allowed) for p in found] == [
        ("controller.sample_period", "> 0 s, a whole multiple of simulation.dt"),
        ("controller.python.path",
         "package.module:Class (dotted identifiers, one colon, a class name)")]
    assert "is called once per sample" in found[0].reason
    assert problems(**{"controller.sample_period": 1e-3, "simulation.dt": 1e-5,
                       "controller.python.path": "examples.p_feedforward:PFeedForward"}) == []
