"""The registry of the cross-field checks and :func:`check`, which runs them."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from ..scenario import Problem, Scenario
from . import laws, leg, memory, reference, sampling, sizing, valve
from .context import Check, Context

#: The cross-field checks, in the order their problems are reported.
CHECKS: tuple[Check, ...] = (
    reference.REFERENCE_TABLE,
    reference.REFERENCE_REACH,
    reference.REFERENCE_STROKE,
    reference.INITIAL_POSITION,
    leg.LEG_ARM,
    leg.LEG_KEYS,
    laws.INITIAL_BARRIER_ERROR,
    reference.REFERENCE_FLOW,
    laws.STABILITY_CONDITIONS,
    sampling.AUTO_STEP,
    sampling.STEP_HORIZON,
    sampling.STEP_TIME_SCALE,
    memory.RUN_MEMORY,
    sampling.RANDOM_PERIOD_MULTIPLE,
    sampling.SAMPLE_PERIOD_MULTIPLE,
    sampling.CHATTER_FREQUENCY,
    sampling.SAMPLING_NEEDS_A_PERIOD,
    laws.SAMPLED_LAW_STABILITY,
    laws.BASELINE_SAMPLING,
    laws.USER_LAW,
    valve.VALVE_ORIFICE,
    valve.PRESSURE_LIMITS,
    valve.AIR_FLOOR,
    valve.FRICTION_SMOOTHING,
    valve.SPOOL_START,
    sizing.VALVE_KEYS,
    sizing.SPOOL_RESONANCE,
    sizing.STALL_FORCE,
    laws.OPEN_LOOP_INPUT,
)


#: The checks of what ``hydroknee reference show`` evaluates, which simulates nothing: the
#: table, the reference's reach and stroke through the linkage and the orifice valve's
#: own keys (without which its flow is undefined). The reference's flow margin is not
#: among them: showing it is the command's purpose, also (above all) when it is below 1.
REFERENCE_CHECKS = ("reference_table", "reference_reach", "reference_stroke",
                    "valve_orifice")


def check(scenario: Scenario, controllers=None, invalid: Iterable[str] = (),
          only: Iterable[str] | None = None) -> list[Problem]:
    """Cross-field problems of a (field-valid) scenario, errors and warnings.

    Parameters
    ----------
    scenario : Scenario
    controllers : None, "study" or iterable of str
        Which controllers will run (:func:`selected_controllers`); the barrier and
        stability checks depend on it.
    invalid : iterable of str
        Keys already reported invalid at the field level (their base value stands in
        the scenario): checks that read one are skipped, and so are problems whose
        ``depends`` name one.
    only : iterable of str, optional
        Names of the checks to run (:data:`CHECKS`), for a command that evaluates part
        of a scenario and runs nothing (:data:`REFERENCE_CHECKS`); default all.

    Returns
    -------
    list of Problem
    """
    invalid = set(invalid)
    names = {item.name for item in CHECKS}
    only = None if only is None else set(only)
    if only is not None and not only <= names:
        raise ValueError(f"unknown checks {sorted(only - names)}; expected names of "
                         f"validation.CHECKS: {', '.join(sorted(names))}")
    out: list[Problem] = []
    with np.errstate(all="ignore"):  # extreme values give inf/nan: reported, not raised
        ctx = Context(scenario, controllers)
        for item in CHECKS:
            if only is not None and item.name not in only:
                continue
            if invalid & set(item.reads):
                continue
            for problem in item.run(ctx):
                if not problem.depends:
                    problem = dataclasses.replace(problem, depends=item.reads)
                if not ({problem.key, *problem.depends} & invalid):
                    out.append(problem)
    return out
