"""The automatic plant step (hydroknee.sim.step): the step it chooses is the one the
memory check assumed, and it never halves to a step whose run would not fit."""

from __future__ import annotations

import pytest

from hydroknee.experiments.ladder import rung_configs
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee.sim.simulate import resolve_step
from hydroknee.sim.step import StepError, first_candidate
from hydroknee.validation import memory_problem


def _orifice_rung(**sim):
    """Rung 3 of the ladder (the physical-2026a preset's orifice valve, T = 1e-5 s, dt auto)."""
    cfg = rung_configs(get("physical-2026a"))[2]
    return cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update=sim)})


def test_the_chosen_step_is_the_first_candidate_the_memory_check_assumed():
    """On rung 3 the step-doubling check accepts the first candidate, T itself: the
    step the memory check of validation used is the step the run uses."""
    cfg = _orifice_rung(duration=10.0)
    chosen, report = resolve_step(cfg)
    assert report["substeps"] == first_candidate(cfg) == 1
    assert chosen.simulation.dt == cfg.controller.sample_period
    assert memory_problem(cfg) is None and memory_problem(chosen) is None


def test_the_chooser_refuses_to_halve_to_a_step_whose_run_does_not_fit():
    """4000 s at dt = 1e-5 s fit the 2 GiB limit, 4000 s at 5e-6 s do not. With one
    random draw per 1e-3 s, log_every = 100 and 15 logged channels, a run of D seconds at
    dt needs 8 x (1e3 D + 1 + 3 x (D / (100 dt) + 2) x 15) bytes: at dt = 1e-5 s that is
    8 x (46000 D + 91), 2 GiB in (2**28 - 91) / 46000 = 5835.6 s; at 5e-6 s it is
    8 x (91000 D + 91), 2 GiB in 2949.8 s."""
    # A tolerance of 1e-15 m, far below RK4's error on a moving rod, makes the chooser
    # reject T; it must stop there, naming the memory, instead of allocating the run.
    cfg = _orifice_rung(duration=4000.0, tolerance=1e-15)
    assert memory_problem(cfg) is None
    assert memory_problem(cfg, cfg.controller.sample_period / 2) is not None
    with pytest.raises(StepError, match="T/2 = 5e-06 s would not fit in memory") as exc:
        resolve_step(cfg)
    assert "simulation.duration = 4000.0" in str(exc.value)
    assert "against simulation.tolerance = 1e-15 m" in str(exc.value)
    # Within the memory, a tolerance no step can meet is the chooser's usual refusal. The
    # rod starts on the reference, so over the 50 checked samples RK4's estimate is small
    # (about 1e-14 m at T, 16-fold less at T/2, the order-4 ratio) and soon meets the
    # rounding of a 0.0375 m position, 2**-52 x 0.0375 = 8e-18 m a step, which adds up
    # over the steps: no estimate down to T/1024 falls below 1e-17 m, and 1e-20 m is
    # three orders below that.
    with pytest.raises(StepError, match="no plant step"):
        resolve_step(apply_overrides(cfg, {"simulation.duration": 0.01, "simulation.tolerance": 1e-20}))
