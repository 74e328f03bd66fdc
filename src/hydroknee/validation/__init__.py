"""Physics checks of a scenario across fields, before any simulation starts.

The records of :mod:`hydroknee.params` check each field on its own (types, finite
values, signs). :func:`check` adds what needs several fields. It runs :data:`CHECKS`, a
list of small checks, each naming the keys it reads; a check that reads a key already
reported invalid at the field level is skipped. Every problem names its key, the value,
the allowed range and the reason:

- ``reference_table`` (``reference.kind = "table"``): the table read and checked
  (:func:`hydroknee.reference_table.read_table`: file, columns, numbers, increasing
  time, enough rows, units, a closed cycle), a warning for a ``deg`` table that looks
  like radians (:func:`hydroknee.reference_table.unit_problems`) and a run no longer
  than a table that is not repeated; the reach and stroke checks then name the table's worst time, angle
  and row;
- ``reference_reach``: the reference's knee angles strictly inside the linkage's reach
  ``(q1 + q3, q1 + q3 + pi)`` (via :func:`hydroknee.plant.linkage.geometry`);
- ``reference_stroke``: the desired rod positions of the fixed mechanism (``d7`` is
  ``kinematics.d7``) strictly inside the chamber range ``(-Vb/Ab, Vs/As)``
  (:func:`~hydroknee.plant.cylinder.stroke_limits`);
- ``initial_position``: the initial rod position strictly inside the chamber range and
  the linkage's reach (``"reference"``: x1d(0), inside them when the reference is);
- ``leg_arm`` (``plant.load = "leg"``): the linkage's moment arm ``r = dx1/dq`` at
  least :data:`hydroknee.plant.leg.MIN_ARM` over the reference and at the start, where
  the leg's terms in ``1/r`` stay bounded;
- ``leg_keys``: ``controller.mass = "leg"`` and a ``[human]`` table need the leg; the
  human's table read and checked (:mod:`hydroknee.human_table`);
- ``initial_barrier_error``: for a barrier controller, ``|z1(0)| < kb``;
- ``reference_flow`` (table references): the flow the reference needs against the
  valve's at full command (:func:`hydroknee.flow.flow_margin`): an error on the orifice
  valve, a warning on the paper's valve with a ``plant.command_limit`` (without one it
  has no bound);
- ``stability_conditions`` (warnings): the paper's conditions ``k1 > 0, k2 > 1,
  k3 > 1, kd > 1`` for state feedback (section 3.1, after (44)) and ``k2, k3 > 3/2,
  kd > 1`` for output feedback (section 3.2, after (68)); ``--strict`` or
  ``validation.strict = true`` makes them errors;
- ``step_horizon``: ``dt <= duration``;
- ``step_time_scale``: ``dt`` against the fastest time scale of the closed loop (see
  :func:`time_scales`), ``dt <= DT_SAFETY / omega_max``;
- ``run_memory``: the memory the run's arrays would take at its plant step; for
  ``simulation.dt = "auto"`` at the largest step the chooser may take, its first
  candidate (:func:`memory_problem`; the chooser refuses a smaller step that does not
  fit);
- ``random_period_multiple``: ``disturbance.random_period`` a whole multiple of
  ``simulation.dt`` (with ``"auto"``: of some candidate step ``sample_period / N``),
  unless the random term is constant (not drawn, or scaled to 0);
- ``sample_period_multiple``, ``sampling_needs_a_period``, ``sampled_law_stability``:
  the sampled-data controller's period, delay and sensor model;
- ``valve_orifice``: the orifice valve's supply above its tank, a rated flow, a command
  limit beyond the deadband (its full opening) and a supply that moves the expected
  load both ways;
- ``pressure_limits``: with the pressure clamp, a relief pressure above the cavitation
  floor and (orifice valve) at or above the supply, and initial pressures inside them;
- ``friction_smoothing`` (warning): the friction's tanh regularisation narrower than the
  Stribeck peak;
- ``sized_valve_keys``: ``plant.null_leakage`` only on the orifice valve without an
  overlap (deadbands 0), ``plant.spool_slew_rate`` only with spool dynamics;
- ``spool_resonance`` (warning): the spool's bandwidth at least 3 times the highest
  hydraulic resonance over the reference's stroke (with the leg's ``J/r^2 + m_rod``);
- ``stall_force`` (warning): the orifice valve's stall force ``Psup max(Ab, As)`` at most
  3 times the largest load the reference asks of the rod
  (:mod:`hydroknee.analysis.sizing`);
- ``baseline_sampling``: the PID, LADRC and sliding-mode baselines need a sample period
  (they are sampled-data laws only), and their position loop ``kp T``, ``omega_c T`` or
  ``(lambda + K/phi) T`` (the boundary layer's linear gain) below the sampled loop's bound;
- ``open_loop_input``: the open-loop controller needs a sample period, a chirp a start
  before the end of the run, and (warning) the signal below half the sampling rate.

The checks live in modules by topic: :mod:`~hydroknee.validation.reference` (the
reference and its reach), :mod:`~hydroknee.validation.valve` (the valve and the
pressures), :mod:`~hydroknee.validation.sizing` (the actuator's size), :mod:`~hydroknee.validation.sampling` (the step, sampling and delay),
:mod:`~hydroknee.validation.memory` (a run's outputs) and
:mod:`~hydroknee.validation.laws` (the checks of each control law);
:mod:`~hydroknee.validation.registry` lists them in the order they report. The rates
and time scales they judge are :mod:`hydroknee.analysis.rates`; the step rule is
explained there. Loading a scenario file and validating it in one call is
:func:`hydroknee.scenario.loading.load_validated`.
"""

from __future__ import annotations

from ..analysis.rates import (DT_SAFETY, sampled_law_limit,
                              sampled_stability_bound, selected_controllers)
from ..analysis.rates import time_scales as _config_time_scales
from ..scenario import Scenario, ScenarioError
from ..scenario.problems import Problem, ScenarioWarning, split
from .context import Check
from .laws import (OBSERVER_SAMPLE_LIMIT, SAMPLED_ERROR_FRACTION, SAMPLED_WARNING_FRACTION,
                   STABILITY_OUTPUT, STABILITY_STATE)
from .memory import MAX_RUN_BYTES, memory_problem
from .registry import CHECKS, REFERENCE_CHECKS, check


def time_scales(scenario: Scenario, controllers=None,
                plant_only: bool = False) -> list[tuple[float, str, str, tuple]]:
    """The rates of a scenario's closed loop that bound the step, fastest first
    (:func:`hydroknee.analysis.rates.time_scales` of its configuration)."""
    return _config_time_scales(scenario, controllers, plant_only)


def validate(scenario: Scenario, controllers=None, strict: bool | None = None) -> list[Problem]:
    """Validate a :class:`Scenario` object for the controllers that will run; return its
    warnings or raise :class:`ScenarioError` with its errors."""
    strict = bool(strict) or scenario.validation.strict
    errors, warnings = split(check(scenario, controllers), strict)
    if errors:
        raise ScenarioError(errors, warnings)
    return warnings


__all__ = ["SAMPLED_ERROR_FRACTION", "SAMPLED_WARNING_FRACTION", "OBSERVER_SAMPLE_LIMIT",
           "CHECKS", "Check", "check", "validate", "time_scales",
           "memory_problem", "MAX_RUN_BYTES", "REFERENCE_CHECKS",
           "sampled_law_limit", "sampled_stability_bound",
           "selected_controllers", "split", "ScenarioWarning", "DT_SAFETY", "STABILITY_STATE",
           "STABILITY_OUTPUT"]
