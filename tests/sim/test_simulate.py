"""hydroknee.simulate, the low-level Python entry: it validates the configuration for
the controller that runs, unless told to trust it."""

from __future__ import annotations

import warnings

import pytest

from hydroknee import simulate
from hydroknee.presets import get
from hydroknee.scenario import ScenarioError, apply_overrides
from hydroknee.sim.step import StepError
from hydroknee.validation import ScenarioWarning


def _physical(**overrides):
    return apply_overrides(get("physical-2026a"), {"simulation.duration": 0.01, **overrides})


def test_a_start_outside_the_linkages_reach_is_a_reach_error():
    """x1(0) = -0.1 m is below the linkage's reach, |d5 - d6| - d7 = sqrt(0.065) - 0.1 -
    0.22986010 = -0.0749091 m (tests/test_cli.py works it out from the mount points).
    Unvalidated, the automatic step's check runs from there and every candidate stops
    at once ("estimates inf m"); validated, the error names the key and the range."""
    cfg = _physical(**{"initial.rod_position": -0.1})
    with pytest.raises(ScenarioError) as exc:
        simulate(cfg, "sf")
    (problem,) = exc.value.problems
    assert problem.key == "initial.rod_position" and problem.value == -0.1
    assert "(-0.0749091," in problem.allowed and "reach" in problem.reason
    with pytest.raises(StepError, match="estimates inf m"):
        simulate(cfg, "sf", validate=False)


def test_warnings_concern_the_controller_that_runs_and_strict_makes_them_errors():
    """The physical-2026a preset's 1 kHz law: k3 T = 1180 x 1e-3 = 1.18, 0.59 of the bound 2
    (no delay), a warning from 0.3 of it. The open-loop controller has no such law."""
    with pytest.warns(ScenarioWarning, match="controller.sample_period = 0.001"):
        simulate(_physical(), "sf")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the plant's own sizing warnings (docs/exoskeleton.md) concern every controller
        warnings.filterwarnings("ignore", message=r"plant\.(spool_bandwidth|area_b) = ")
        simulate(_physical(**{"input.kind": "step", "input.amplitude": 1.0}), "open-loop")
    with pytest.raises(ScenarioError, match="--strict"):
        simulate(_physical(), "sf", strict=True)


def test_the_physical_preset_starts_on_the_reference_where_its_copied_number_did():
    """The preset carried x1(0) = -0.03750626337718169 m, copied from reference show;
    "reference" resolves to that number bit for bit (so no result of the preset moved),
    and its runs start with z1 = 0 exactly."""
    from hydroknee import layout as L
    from hydroknee.sim.packing import initial_state

    assert get("physical-2026a").initial.rod_position == "reference"
    assert initial_state(get("physical-2026a"))[L.XP] == -0.03750626337718169
    r = simulate(_physical(), "sf", validate=False)
    assert r.series["z1"][0] == 0.0
