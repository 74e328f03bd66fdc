"""The registry of the cross-field checks and :func:`check`, which runs them."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from ..control.registry import LAWS
from ..problems import STAGES
from ..scenario import Problem, Scenario
from . import laws, leg, memory, reference, sampling, sizing, valve
from .context import Check, Context

#: Validation's own checks and the stages of the laws' (:data:`hydroknee.problems.STAGES`),
#: in the order their problems are reported.
_ORDER: tuple[Check | str, ...] = (
    reference.REFERENCE_TABLE,
    reference.REFERENCE_REACH,
    reference.REFERENCE_STROKE,
    reference.INITIAL_POSITION,
    leg.LEG_ARM,
    leg.LEG_KEYS,
    "initial",
    reference.REFERENCE_FLOW,
    "gains",
    sampling.AUTO_STEP,
    sampling.STEP_HORIZON,
    sampling.STEP_TIME_SCALE,
    memory.RUN_MEMORY,
    sampling.RANDOM_PERIOD_MULTIPLE,
    sampling.SAMPLE_PERIOD_MULTIPLE,
    sampling.CHATTER_FREQUENCY,
    sampling.SAMPLING_NEEDS_A_PERIOD,
    "sampled",
    laws.BASELINE_SAMPLING,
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
assert set(STAGES) == {item for item in _ORDER if isinstance(item, str)}

#: The kind of the law that declares each of the laws' own checks, by the check's name.
LAW_OF_CHECK: dict[str, str] = {item.name: kind for kind, law in LAWS.items()
                                for item in law.checks}

#: The cross-field checks, in the order their problems are reported: validation's own
#: and, at each stage, every law's own checks of that stage
#: (:attr:`hydroknee.control.declaration.Law.checks`), the laws in the order of their codes.
CHECKS: tuple[Check, ...] = tuple(
    found for item in _ORDER
    for found in ((item,) if isinstance(item, Check) else
                  (c for law in LAWS.values() for c in law.checks if c.stage == item)))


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
        # the laws the selected controllers run: a law's own checks run for these only
        active = {str(s.get("kind", "backstepping")) for s in ctx.selected.values()}
        for item in CHECKS:
            if only is not None and item.name not in only:
                continue
            if item.name in LAW_OF_CHECK and LAW_OF_CHECK[item.name] not in active:
                continue
            if invalid & set(item.reads):
                continue
            for problem in item.run(ctx):
                if not problem.depends:
                    problem = dataclasses.replace(problem, depends=item.reads)
                if not ({problem.key, *problem.depends} & invalid):
                    out.append(problem)
    return out
