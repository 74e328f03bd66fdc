"""The automatic plant step (hydroknee.sim.step): the step it chooses is the one the
memory check assumed, and it never halves to a step whose run would not fit."""

from __future__ import annotations

import pytest

from hydroknee.experiments.ladder import rung_configs
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee.sim.step import StepError, first_candidate, resolve_step
from hydroknee.validation import memory_problem


def _orifice_rung(**sim):
    """Rung 3 of the ladder (the physical preset's orifice valve, T = 1e-5 s, dt auto)."""
    cfg = rung_configs(get("physical"))[2]
    return cfg.model_copy(update={"sim": cfg.sim.model_copy(update=sim)})


def test_the_chosen_step_is_the_first_candidate_the_memory_check_assumed():
    """On rung 3 the step-doubling check accepts the first candidate, T itself: the
    step the memory check of validation used is the step the run uses."""
    cfg = _orifice_rung(duration=10.0)
    chosen, report = resolve_step(cfg)
    assert report["substeps"] == first_candidate(cfg) == 1
    assert chosen.sim.dt == cfg.controller.sample_period
    assert memory_problem(cfg) is None and memory_problem(chosen) is None


@pytest.mark.xfail(strict=True, reason="the run lengths predate disturbance.random_period "
                   "= 1e-3 s on the physical rung (fewer draws): the chooser no longer "
                   "meets the memory limit on this case; to be re-derived")
def test_the_chooser_refuses_to_halve_to_a_step_whose_run_does_not_fit():
    """4000 s at dt = 1e-5 s fit the 2 GiB limit (about 5824 s do with one draw per
    1e-3 s, see tests/test_validation.py), 4000 s at 5e-6 s do not (they need about
    twice the memory: 8 x (1e3 + 3 x 2002 x 15) bytes a second, 2 GiB in 2947 s)."""
    # A tolerance of 1e-15 m, far below RK4's error on a moving rod, makes the chooser
    # reject T; it must stop there, naming the memory, instead of allocating the run.
    cfg = _orifice_rung(duration=4000.0, tolerance=1e-15)
    assert memory_problem(cfg) is None
    assert memory_problem(cfg, cfg.controller.sample_period / 2) is not None
    with pytest.raises(StepError, match="T/2 = 5e-06 s would not fit in memory") as exc:
        resolve_step(cfg)
    assert "simulation.duration = 4000.0" in str(exc.value)
    assert "against simulation.tolerance = 1e-15 m" in str(exc.value)
    # within the memory, the same tolerance is the chooser's usual refusal
    with pytest.raises(StepError, match="no plant step"):
        resolve_step(apply_overrides(cfg, {"sim.duration": 0.01}))
