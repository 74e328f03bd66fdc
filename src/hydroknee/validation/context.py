"""What the checks share: the record of one check, the quantities derived from a
scenario once for all of them, and the key groups the checks read."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from .. import reference_table
from ..analysis.rates import (closed_loop_laws, initial_rod, sampled_law_limit,
                              sampled_stability_bound, selected_controllers)
from ..plant.cylinder import stroke_limits
from ..plant.linkage import geometry, rod_position
from ..problems import (LINKAGE_KEYS, PLANT_KEYS, REFERENCE_KEYS, STROKE_KEYS,  # noqa: F401
                        TABLE_KEYS, Check)
from ..scenario import Problem, Scenario, ScenarioError
from ..scenario.keys import key_value

TIME_KEYS = ("simulation.dt", "simulation.duration")
ORIFICE_KEYS = tuple(f"plant.{k}" for k in (
    "valve_model", "supply_pressure", "tank_pressure", "rated_flow", "rated_pressure_drop",
    "command_limit", "deadband_upper", "deadband_lower", "area_b", "area_s", "mass"))
CLAMP_KEYS = tuple(f"plant.{k}" for k in (
    "pressure_clamp", "min_pressure", "max_pressure", "supply_pressure", "valve_model")) \
    + ("initial.pressure_b", "initial.pressure_s")


def deg(x: float) -> str:
    return f"{math.degrees(x):.6g}"


def value_of(scenario: Scenario, key: str) -> Any:
    return key_value(scenario, key)


class Context:
    """What the checks derive from a scenario, each quantity computed once.

    Attributes
    ----------
    scenario : Scenario
    config : Config
        The scenario's configuration (:meth:`~hydroknee.scenario.Scenario.config`).
    controllers : None, "study" or iterable of str
        The controllers asked for (:func:`~hydroknee.analysis.rates.selected_controllers`).
    selected : dict
        The controllers the run will use, name -> switches.
    x0 : float
        The initial rod position [m] (:func:`~hydroknee.analysis.rates.initial_rod`).

    A law's own checks (:attr:`hydroknee.control.declaration.Law.checks`) read what they
    need of the analysis through it (:attr:`closed_loop_laws`, :meth:`desired_rod_at`,
    :meth:`sampled_law_limit`, :meth:`sampled_stability_bound`): the laws sit below
    the analysis and validation and import neither.
    """

    def __init__(self, scenario: Scenario, controllers):
        self.scenario = scenario
        self.config = scenario
        self.controllers = controllers
        self.x0 = initial_rod(self.config)
        self.selected = selected_controllers(self.config, controllers)
        pl = scenario.plant
        self.geom = geometry(scenario.kinematics)
        self.stroke = stroke_limits(pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
        ref = scenario.reference
        self.table, self.table_problems = None, []
        self.q_times = (0.0, 0.0)
        if ref.kind == "table":
            try:
                self.table = reference_table.load(ref)[0]
            except ScenarioError as exc:
                self.table_problems = exc.problems
            if self.table is not None:
                t, q = self.reference_samples()[:2]
                i, j = int(np.argmin(q)), int(np.argmax(q))
                self.q_span = (float(q[i]), float(q[j]))
                self.q_times = (float(t[i]), float(t[j]))
            else:  # reported by reference_table; the other reference checks are skipped
                self.q_span = (math.nan, math.nan)
        else:
            self.q_span = (ref.mean_angle - ref.amplitude, ref.mean_angle + ref.amplitude)

    def reference_samples(self, per_interval: int = 16) -> tuple[np.ndarray, ...]:
        """``(t, qd, dqd, ddqd)`` of a table reference over its cycle (a period, or the
        run), ``per_interval`` samples between rows and at least 2001 [s, rad, ...]."""
        ref = self.scenario.reference
        span = reference_table.cycle(ref, self.scenario.simulation.duration)
        n = max(2001, per_interval * len(self.table.times))
        t = np.linspace(0.0, span, n)
        return (t, *reference_table.knee_reference_series(ref, t))

    def table_row(self, t: float) -> str:
        """The row of the table nearest to run time ``t``, as ``row r (line l)``."""
        table = self.table
        tau = table.times[0] + (t % table.span if self.scenario.reference.periodic else t)
        i = int(np.argmin(np.abs(table.times - tau)))
        return f"row {i + 1} (line {table.lines[i]})"

    @functools.cached_property
    def reference_in_reach(self) -> bool:
        """Whether every reference angle lies strictly inside the linkage's reach."""
        if self.scenario.reference.kind == "table" and self.table is None:
            return False
        a_lo, a_hi = self.geom.angle_range
        return a_lo < self.q_span[0] and self.q_span[1] < a_hi

    @functools.cached_property
    def rod_span(self) -> tuple[float, float]:
        """Desired rod positions at the smallest and largest reference angle [m]."""
        lo, hi = rod_position(np.array(self.q_span), self.geom)
        return float(lo), float(hi)

    @functools.cached_property
    def initial_range(self) -> tuple[float, float]:
        """Open interval of valid initial rod positions: chamber range and reach [m]."""
        r_lo, r_hi = self.geom.rod_range
        return max(self.stroke[0], r_lo), min(self.stroke[1], r_hi)

    @property
    def closed_loop_laws(self) -> dict:
        """The selected controllers that run the law of section 3
        (:func:`~hydroknee.analysis.rates.closed_loop_laws`)."""
        return closed_loop_laws(self.selected)

    def desired_rod_at(self, t: float) -> float:
        """The reference's rod position x1d at time ``t`` [m] (NaN where the knee angle is
        not finite)."""
        qd = float(reference_table.knee_reference_series(self.scenario.reference, t)[0][0])
        return float(rod_position(qd, self.geom)) if math.isfinite(qd) else math.nan

    def sampled_law_limit(self) -> tuple[float, str, tuple]:
        """The fastest loop of the sampled backstepping law, ``(rate [1/s], what, keys)``
        (:func:`~hydroknee.analysis.rates.sampled_law_limit`)."""
        return sampled_law_limit(self.config, self.controllers)

    @staticmethod
    def sampled_stability_bound(delay_samples: int) -> float:
        """The sampled loop's bound on ``kT`` (:func:`~hydroknee.analysis.rates.
        sampled_stability_bound`)."""
        return sampled_stability_bound(delay_samples)

    @property
    def initial_ok(self) -> bool:
        lo, hi = self.initial_range
        return lo < self.x0 < hi
