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
- ``baseline_sampling``: the PID, LADRC and sliding-mode baselines need a sample period
  (they are sampled-data laws only), and their position loop ``kp T``, ``omega_c T`` or
  ``(lambda + K/phi) T`` (the boundary layer's linear gain) below the sampled loop's bound;
- ``open_loop_input``: the open-loop controller needs a sample period, a chirp a start
  before the end of the run, and (warning) the signal below half the sampling rate.

The step rule. RK4's stability limit on the imaginary axis is ``dt omega ~ 2.8``; on the
real axis ``2.78``. Measured on the ``retuned`` preset (0.3-0.5 s runs): the loop
diverges from ``dt omega_h ~ 1.0`` on (``omega_h ~ 1279 rad/s``, i.e. ``dt ~ 8e-4 s``),
where the held control and the hydraulic mode interact; with ``dt omega_h <= 0.77`` the
RMS error agrees with ``dt = 1e-5 s`` to 0.01 mm. Gains, the observer rate
``1/epsilon`` and the damping rate ``c/m`` diverged near ``dt rate ~ 3``. The rule
``dt <= 0.5 / omega_max`` keeps a factor of two below the first divergence; the default
``dt = 1e-5 s`` is at ``dt omega_max = 0.013``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .params import ALL_CONTROLLERS, CONTROLLERS
from .plant.cylinder import chamber_volumes, stroke_limits
from .plant.linkage import ReachError, geometry, rod_position
from .plant.servo_valve import expected_load_force, linearised_flow_gains, relief_pressure
from . import reference_table
from .scenario import Problem, Scenario, ScenarioError, controller_name, raw_data, resolve
from .scenario.keys import key_value
from .sensors import has_noise

#: ``dt * omega_max`` may not exceed this (see the module docstring).
DT_SAFETY = 0.5
#: The sampled law is refused from this fraction of the sampled loop's stability bound
#: (:func:`sampled_stability_bound`) and warned about from the second: measured on the
#: ``retuned`` preset, state feedback diverged from 0.94 (no delay), 0.67 (one sample) and
#: 0.69 (two samples) of the bound (docs/sampled-data.md).
SAMPLED_ERROR_FRACTION = 0.6
_MEASURED_ONSET = {0: "measured: the retuned state-feedback loop diverges from 0.94 of it",
                   1: "measured: the retuned state-feedback loop diverges from 0.67 of it",
                   2: "measured: the retuned state-feedback loop diverges from 0.69 of it"}
_UNMEASURED = "not measured at this delay"
SAMPLED_WARNING_FRACTION = 0.3
#: ``(delay + 1) T / epsilon`` from which the law fed by the high-gain observer is
#: refused (half of it: a warning); measured on the ``retuned`` preset, output feedback
#: diverged from 0.31 (no delay) and 0.39 (one sample) and ran at 0.24 and 0.31.
OBSERVER_SAMPLE_LIMIT = 0.3
#: Largest memory the arrays of one run may need [bytes].
MAX_RUN_BYTES = 2 * 1024 ** 3

#: The paper's stability conditions: lower bounds (strict) of the gains.
STABILITY_STATE = {"k1": 0.0, "k2": 1.0, "k3": 1.0, "kd": 1.0}
STABILITY_OUTPUT = {"k1": 0.0, "k2": 1.5, "k3": 1.5, "kd": 1.0}

_PLANT_KEYS = tuple(f"plant.{k}" for k in ("area_b", "area_s", "volume_b", "volume_s"))
_LINKAGE_KEYS = ("kinematics.d1", "kinematics.d2", "kinematics.d3", "kinematics.d4")
_TABLE_KEYS = tuple(f"reference.{k}" for k in (
    "kind", "file", "time_column", "angle_column", "angle_unit", "periodic", "smoothing",
    "offset"))
_REFERENCE_KEYS = ("reference.mean_angle", "reference.amplitude") + _TABLE_KEYS
_STROKE_KEYS = _LINKAGE_KEYS + ("kinematics.d7",) + _REFERENCE_KEYS + _PLANT_KEYS


class ScenarioWarning(UserWarning):
    """A warning about a scenario (the Python API's form of a CLI warning)."""


def selected_controllers(scenario: Scenario, controllers=None) -> dict[str, dict[str, bool]]:
    """The controllers a check is for, name -> switches (``output_feedback``,
    ``disturbance_observer``, ``barrier``, ``open_loop``).

    ``None``: the scenario's own switches; ``"study"``: the six of the study; otherwise
    an iterable of controller names (:data:`hydroknee.params.ALL_CONTROLLERS`), empty
    (``()``) for a command that runs none of them (``hydroknee bode`` on its base
    scenario, ``kinematics``, ``reference show``): the checks of a law then run only
    for the laws that run. The open-loop controller uses none of the law's parts: its
    other switches read false.
    """
    if controllers is None:
        ct = scenario.controller
        if ct.open_loop:
            return {controller_name(ct): dict(ALL_CONTROLLERS["open-loop"])}
        if ct.kind != "backstepping":
            return {controller_name(ct): dict(ALL_CONTROLLERS[ct.kind],
                                              deadband_inverse=ct.deadband_inverse,
                                              open_loop=False)}
        return {controller_name(ct): dict(output_feedback=ct.output_feedback,
                                          disturbance_observer=ct.disturbance_observer,
                                          barrier=ct.barrier, open_loop=False,
                                          kind="backstepping",
                                          deadband_inverse=ct.deadband_inverse)}
    if controllers == "study":
        return {name: ALL_CONTROLLERS[name] for name in CONTROLLERS}
    if isinstance(controllers, str):
        controllers = [controllers]
    return {name: ALL_CONTROLLERS[name] for name in controllers}


def _closed_loop(selected: dict) -> dict:
    """The selected controllers that run the law of section 3 (all but the open-loop one
    and the PID, LADRC and sliding-mode baselines)."""
    return {n: s for n, s in selected.items()
            if not s.get("open_loop") and s.get("kind", "backstepping") == "backstepping"}


def _baselines(selected: dict) -> dict:
    """The selected PID, LADRC and sliding-mode baselines."""
    return {n: s for n, s in selected.items()
            if not s.get("open_loop") and s.get("kind", "backstepping") != "backstepping"}


def _deg(x: float) -> str:
    return f"{math.degrees(x):.6g}"


def time_scales(scenario: Scenario, controllers=None,
                plant_only: bool = False) -> list[tuple[float, str, str, tuple]]:
    """Rates of the closed loop that bound the step, fastest first.

    With ``plant_only`` the rates of the controller (gains, observer, adaptation) are
    left out: under sampled-data control RK4 integrates the plant alone, and the law's
    rates bound the sample period instead (:func:`sampled_law_limit`).

    Returns
    -------
    list of tuple
        ``(rate [1/s], what, main key, keys read)``: the hydraulic natural frequency
        ``sqrt(beta_e/m (Ab^2/Vb0 + As^2/Vs0))`` at the initial rod position (chamber
        volumes ``Vb + Ab x1(0)``, ``Vs - As x1(0)``), the leakage rate
        ``beta_e (Cli + Cle) (1/Vb0 + 1/Vs0)`` (a bound on the pressure modes), the
        damping rate ``c/m``, the gains ``k1, k2, k3`` (and ``kd`` with the disturbance
        observer), the high-gain observer's fastest rate
        ``max(1, (beta1 + sqrt(beta1^2 - 4))/2) / epsilon`` (output feedback), the
        adaptation rate ``Phi_h sigma_h`` and the angular frequencies ``2 pi f`` of the
        reference and of the disturbances; on the rungs of the fidelity ladder also the
        spool's fastest rate ``2 pi f_spool max(1, zeta + sqrt(zeta^2 - 1))``, the
        friction's slope at rest ``(Fc + Fs)/(m v_f)`` and the orifice valve's laminar
        stiffness ``beta_e/V QN / sqrt(dpN delta)`` (the slope of the flow at ``dp = 0``
        on the smaller chamber at x1(0)). The open-loop controller adds no rate of its
        own.
    """
    with np.errstate(all="ignore"):  # extreme values give inf, reported by check()
        return _time_scales(scenario, controllers, plant_only)


def _time_scales(scenario: Scenario, controllers,
                 plant_only: bool) -> list[tuple[float, str, str, tuple]]:
    sel = selected_controllers(scenario, controllers)
    pl = _Floats(scenario.plant)
    ct = _Floats(scenario.controller)
    x0 = np.float64(initial_rod(scenario))
    vb0, vs0 = chamber_volumes(x0, pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
    out = []
    if vb0 > 0 and vs0 > 0:
        w_h = np.sqrt(pl.bulk_modulus / pl.mass
                      * (pl.area_b ** 2 / vb0 + pl.area_s ** 2 / vs0))
        out.append((w_h, "the hydraulic natural frequency sqrt(beta_e/m (Ab^2/Vb + As^2/Vs)) "
                    "at x1(0)", "plant.bulk_modulus",
                    ("plant.bulk_modulus", "plant.mass", *_PLANT_KEYS, "initial.rod_position")))
        leak = pl.bulk_modulus * (pl.internal_leakage + pl.external_leakage) * (1 / vb0 + 1 / vs0)
        out.append((leak, "the leakage rate beta_e (Cli + Cle) (1/Vb + 1/Vs) at x1(0)",
                    "plant.internal_leakage" if pl.internal_leakage >= pl.external_leakage
                    else "plant.external_leakage",
                    ("plant.internal_leakage", "plant.external_leakage", "plant.bulk_modulus",
                     *_PLANT_KEYS, "initial.rod_position")))
    out.append((pl.damping / pl.mass, "the damping rate c/m", "plant.damping",
                ("plant.damping", "plant.mass")))
    ref = _Floats(scenario.reference)
    if scenario.reference.kind == "table":
        try:
            span = reference_table.cycle(scenario.reference, scenario.simulation.duration)
            out.append((2 * np.pi / span, "the angular frequency of the reference's cycle "
                        "2 pi / span", "reference.file", _TABLE_KEYS))
        except ScenarioError:  # reported by the reference_table check
            pass
    else:
        out.append((2 * np.pi * ref.frequency, "the angular frequency of the reference "
                    "2 pi f", "reference.frequency", ("reference.frequency",)))
    dist = _Floats(scenario.disturbance)
    out.append((2 * np.pi * dist.frequency, "the angular frequency of the disturbances 2 pi f",
                "disturbance.frequency", ("disturbance.frequency",)))
    out += _ladder_time_scales(scenario, vb0, vs0)
    sel = _closed_loop(sel)
    if plant_only or not sel:
        return _fastest_first(out)
    for k in ("k1", "k2", "k3"):
        out.append((getattr(ct, k), f"the gain controller.{k}", f"controller.{k}",
                    (f"controller.{k}",)))
    if any(s["disturbance_observer"] for s in sel.values()):
        out.append((ct.kd, "the gain controller.kd", "controller.kd", ("controller.kd",)))
    if any(s["output_feedback"] for s in sel.values()):
        b = ct.observer_beta1
        rate = max(1.0, (b + np.sqrt(max(b * b - 4.0, 0.0))) / 2.0) / ct.observer_epsilon
        out.append((rate, "the high-gain observer rate max(1, (beta1 + sqrt(beta1^2 - 4))/2)"
                    "/epsilon", "controller.observer_epsilon",
                    ("controller.observer_epsilon", "controller.observer_beta1")))
    out.append((ct.adaptation_gain * ct.sigma, "the adaptation rate Phi_h sigma_h",
                "controller.adaptation_gain", ("controller.adaptation_gain", "controller.sigma")))
    return _fastest_first(out)


def _ladder_time_scales(scenario: Scenario, vb0, vs0) -> list:
    """The rates the ladder's rungs add to the plant (see :func:`time_scales`)."""
    pl = _Floats(scenario.plant)
    out = []
    if pl.spool_bandwidth > 0:
        z = pl.spool_damping
        rate = 2 * np.pi * pl.spool_bandwidth * max(1.0, z + np.sqrt(max(z * z - 1.0, 0.0)))
        out.append((rate, "the spool's fastest rate 2 pi spool_bandwidth max(1, zeta + "
                    "sqrt(zeta^2 - 1))", "plant.spool_bandwidth",
                    ("plant.spool_bandwidth", "plant.spool_damping")))
    if pl.coulomb_friction + pl.stribeck_friction > 0:
        rate = (pl.coulomb_friction + pl.stribeck_friction) / (pl.mass * pl.friction_velocity)
        out.append((rate, "the friction's slope at rest (Fc + Fs)/(m friction_velocity)",
                    "plant.friction_velocity",
                    ("plant.coulomb_friction", "plant.stribeck_friction", "plant.mass",
                     "plant.friction_velocity")))
    if scenario.plant.valve_model == "orifice" and pl.rated_flow > 0 and vb0 > 0 and vs0 > 0:
        rate = (pl.bulk_modulus / min(vb0, vs0) * pl.rated_flow
                / np.sqrt(pl.rated_pressure_drop * pl.laminar_pressure))
        out.append((rate, "the orifice valve's laminar stiffness beta_e/V QN/sqrt(dpN "
                    "laminar_pressure) on the smaller chamber at x1(0)", "plant.laminar_pressure",
                    ("plant.laminar_pressure", "plant.rated_flow", "plant.rated_pressure_drop",
                     "plant.bulk_modulus", *_PLANT_KEYS, "initial.rod_position")))
    return out


def initial_rod(scenario: Scenario) -> float:
    """The initial rod position x1(0) of a scenario [m]: ``initial.rod_position``, or for
    ``"reference"`` the desired x1d(0) (:func:`hydroknee.reference_table.initial_rod_state`);
    NaN when the reference cannot give it (a table that does not load, a reference
    outside the linkage's reach: the reference checks report those)."""
    try:
        return reference_table.initial_rod_state(scenario.initial, scenario.reference,
                                                 scenario.kinematics)[0]
    except ScenarioError:
        return math.nan


def _fastest_first(rates: list) -> list[tuple[float, str, str, tuple]]:
    # a rate that is not a number (degenerate values) sorts first too
    return [(float(r), *rest) for r, *rest in
            sorted(rates, key=lambda s: -s[0] if s[0] == s[0] else -math.inf)]


def sampled_stability_bound(delay_samples: int) -> float:
    """Largest ``k T`` for which ``z[n+1] = z[n] - k T z[n-d]`` is stable [-].

    The recurrence is a loop whose state integrates the held command of a proportional
    law of gain ``k`` [1/s], sampled at period ``T`` and applied ``d`` samples late:
    the backstepping errors are such loops (``z3`` integrates the command through (7)-
    (10), ``z2`` the held virtual law). Its characteristic polynomial
    ``lambda^(d+1) - lambda^d + kT`` has a root on the unit circle first at
    ``kT = 2 sin(pi / (2 (2d + 1)))``: 2 without delay, 1 with one sample of delay.
    """
    return 2.0 * math.sin(math.pi / (2.0 * (2 * delay_samples + 1)))


def sampled_law_limit(scenario: Scenario, controllers=None) -> tuple[float, str, tuple]:
    """The fastest loop of the sampled law: ``(rate [1/s], what, keys read)``, the largest
    of ``k1``, ``k2 + kd`` (``k2`` without the disturbance observer: ``D_hat = Z_hat +
    kd z2`` adds ``kd`` to the gain on ``z2`` in (31)) and ``k3``."""
    sel = _closed_loop(selected_controllers(scenario, controllers))
    ct = scenario.controller
    dob = any(s["disturbance_observer"] for s in sel.values())
    loops = [(ct.k1, "the gain controller.k1", ("controller.k1",)),
             (ct.k2 + ct.kd, "the gain on z2, controller.k2 + controller.kd",
              ("controller.k2", "controller.kd")) if dob else
             (ct.k2, "the gain controller.k2", ("controller.k2",)),
             (ct.k3, "the gain controller.k3", ("controller.k3",))]
    return max(loops, key=lambda item: item[0])


class _Floats:
    """A record's float fields as numpy scalars (inf/nan instead of exceptions)."""

    def __init__(self, record):
        self._record = record

    def __getattr__(self, name):
        value = getattr(self._record, name)
        return np.float64(value) if isinstance(value, float) else value


class _Context:
    """What the checks derive from a scenario, each quantity computed once.

    Attributes
    ----------
    scenario : Scenario
    selected : dict
        The controllers the run will use, name -> switches.
    """

    def __init__(self, scenario: Scenario, controllers):
        self.scenario = scenario
        self.controllers = controllers
        self.x0 = initial_rod(scenario)
        self.selected = selected_controllers(scenario, controllers)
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
    def initial_ok(self) -> bool:
        lo, hi = self.initial_range
        return lo < self.x0 < hi


@dataclass(frozen=True)
class Check:
    """One cross-field check.

    Attributes
    ----------
    name : str
        Short name (the list in the module docstring).
    reads : tuple of str
        Every key the check reads; it is skipped when one of them is invalid on its own,
        and its problems carry these keys as ``depends``.
    run : callable
        ``run(context) -> list of Problem``.
    """

    name: str
    reads: tuple[str, ...]
    run: Callable[[_Context], list[Problem]]


def _reference_table(ctx: _Context) -> list[Problem]:
    ref, sc = ctx.scenario.reference, ctx.scenario
    if ref.kind != "table":
        return []
    if ctx.table is None:
        return list(ctx.table_problems)
    problems = reference_table.unit_problems(ref, ctx.table)
    if not ref.periodic and sc.simulation.duration > ctx.table.span:
        problems.append(Problem(
            "simulation.duration", sc.simulation.duration,
            f"<= {ctx.table.span!r} s, the span of {ctx.table.path}, or reference.periodic "
            "= true", "a table that is not repeated ends before the run does"))
    return problems


def _table_reach(ctx: _Context) -> list[Problem]:
    ref, geom, table = ctx.scenario.reference, ctx.geom, ctx.table
    a_lo, a_hi = geom.angle_range
    problems = []
    for q, t, beyond in ((ctx.q_span[0], ctx.q_times[0], not ctx.q_span[0] > a_lo),
                         (ctx.q_span[1], ctx.q_times[1], not ctx.q_span[1] < a_hi)):
        if not beyond:
            continue
        hint = ""
        as_rad = np.asarray(table.angles) * (180.0 / math.pi)  # the same numbers read as rad
        if ref.angle_unit == "deg" and np.all((as_rad > a_lo) & (as_rad < a_hi)):
            hint = "; the table fits the reach if its angles are rad: check reference.angle_unit"
        problems.append(Problem(
            "reference.file", table.path,
            f"knee angles (column {ref.angle_column!r} + reference.offset) strictly inside the "
            f"linkage's reach ({_deg(a_lo)}, {_deg(a_hi)}) deg",
            f"{table.path}: column {ref.angle_column!r}, {ctx.table_row(t)}: at t = {t:.6g} s "
            f"the desired knee angle is {_deg(q)} deg, outside the reach{hint}"))
    return problems


def _reference_reach(ctx: _Context) -> list[Problem]:
    if ctx.scenario.reference.kind == "table":
        return _table_reach(ctx) if ctx.table is not None else []
    if ctx.reference_in_reach:
        return []
    ref, geom = ctx.scenario.reference, ctx.geom
    a_lo, a_hi = geom.angle_range
    q_lo, q_hi = ctx.q_span
    try:
        rod_position(np.array([q_lo, q_hi]), geom)
        detail = "the ends of the reach are singular (the linkage is folded or straight)"
    except ReachError as exc:
        detail = str(exc)
    mean_inside = a_lo < ref.mean_angle < a_hi
    key = "reference.amplitude" if mean_inside and ref.amplitude > 0 else "reference.mean_angle"
    return [Problem(
        key, getattr(ref, key.split(".")[1]),
        f"mean_angle +- amplitude strictly inside the linkage's reach ({_deg(a_lo)}, "
        f"{_deg(a_hi)}) deg = ({a_lo:.6g}, {a_hi:.6g}) rad",
        f"the desired knee angle (reference.mean_angle = {ref.mean_angle!r}, "
        f"reference.amplitude = {ref.amplitude!r} rad) spans [{_deg(q_lo)}, {_deg(q_hi)}] "
        f"deg; {detail}")]


def _reference_stroke(ctx: _Context) -> list[Problem]:
    if not ctx.reference_in_reach:
        return []
    xmin, xmax = ctx.stroke
    x_lo, x_hi = ctx.rod_span
    q_lo, q_hi = ctx.q_span
    d7 = ctx.scenario.kinematics.d7
    problems = []
    for x, q, beyond, end in ((x_hi, q_hi, x_hi >= xmax, "s"), (x_lo, q_lo, x_lo <= xmin, "b")):
        if not beyond:
            continue
        if ctx.table is not None:
            ref, t = ctx.scenario.reference, ctx.q_times[1 if end == "s" else 0]
            limit = f"Vs/As = {xmax:.6g} m" if end == "s" else f"-Vb/Ab = {xmin:.6g} m"
            problems.append(Problem(
                "reference.file", ctx.table.path,
                f"desired rod positions inside the chamber range ({xmin:.6g}, {xmax:.6g}) m "
                "(-Vb/Ab, Vs/As) for the mounting's kinematics.d7",
                f"{ctx.table.path}: column {ref.angle_column!r}, {ctx.table_row(t)}: with "
                f"kinematics.d7 = {d7!r} m the reference leaves the stroke at t = {t:.6g} s, "
                f"knee angle {_deg(q)} deg: x1 = {x:.6g} m, at or beyond the end stop of "
                f"chamber {end} at {limit}"))
            continue
        key = "reference.amplitude" if ctx.scenario.reference.amplitude > 0 \
            else "reference.mean_angle"
        limit = f"Vs/As = {xmax:.6g} m" if end == "s" else f"-Vb/Ab = {xmin:.6g} m"
        problems.append(Problem(
            key, _value(ctx.scenario, key),
            f"desired rod positions inside the chamber range ({xmin:.6g}, {xmax:.6g}) m "
            "(-Vb/Ab, Vs/As) for the mounting's kinematics.d7",
            f"with kinematics.d7 = {d7!r} m the reference leaves the stroke of the fixed "
            f"mechanism: at the knee angle {_deg(q)} deg the desired rod position is "
            f"x1 = {x:.6g} m, at or beyond the end stop of chamber {end} at {limit}"))
    return problems


def _initial_position(ctx: _Context) -> list[Problem]:
    if ctx.initial_ok:
        return []
    x0 = ctx.x0
    on_reference = ctx.scenario.initial.rod_position == "reference"
    if on_reference and not math.isfinite(x0):
        return []  # no x1d(0): the reference checks say why
    xmin, xmax = ctx.stroke
    r_lo, r_hi = ctx.geom.rod_range
    where = []
    if not xmin < x0 < xmax:
        where.append(f"outside the chamber range (-Vb/Ab, Vs/As) = ({xmin:.6g}, {xmax:.6g}) "
                     "m, where a chamber volume is zero or negative")
    if not r_lo < x0 < r_hi:
        where.append(f"outside the linkage's reach ({r_lo:.6g}, {r_hi:.6g}) m")
    lo, hi = ctx.initial_range
    what = (f"the reference's x1d(0) = {x0:.6g} m" if on_reference
            else "the initial rod position")
    return [Problem("initial.rod_position", ctx.scenario.initial.rod_position,
                    f"({lo:.6g}, {hi:.6g}) m", f"{what} is " + " and ".join(where))]


def _initial_barrier_error(ctx: _Context) -> list[Problem]:
    barrier = [name for name, s in ctx.selected.items() if s["barrier"]]
    if not (barrier and ctx.reference_in_reach and ctx.initial_ok):
        return []
    ref, ct = ctx.scenario.reference, ctx.scenario.controller
    x0 = ctx.x0
    qd0 = float(reference_table.knee_reference_series(ref, 0.0)[0][0])
    x1d0 = float(rod_position(qd0, ctx.geom)) if math.isfinite(qd0) else math.nan
    z10 = x0 - x1d0  # nan (an absurd frequency) is reported by the step check
    if not abs(z10) >= ct.kb:
        return []
    return [Problem(
        "controller.kb", ct.kb,
        f"> |z1(0)| = {abs(z10):.6g} m, or initial.rod_position inside "
        f"({x1d0 - ct.kb:.6g}, {x1d0 + ct.kb:.6g}) m",
        f"the initial tracking error z1(0) = x1(0) - x1d(0) = {x0:.6g} - ({x1d0:.6g}) "
        f"= {z10:.6g} m is already at or beyond kb; the barrier law of "
        f"{', '.join(barrier)} is undefined there")]


def _reference_flow(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.reference.kind != "table":
        return []  # the paper's sinusoid: the ladder's report shows its margins
    if not (ctx.reference_in_reach and ctx.stroke[0] < ctx.rod_span[0]
            and ctx.rod_span[1] < ctx.stroke[1]):
        return []
    pl = sc.plant
    if pl.valve_model == "orifice" and (_valve_orifice(ctx) or pl.command_limit == 0.0):
        return []  # valve_orifice says why
    from .flow import flow_margin

    fm = flow_margin(sc.config())
    problems = []
    for label, area in (("extend", "Ab"), ("retract", "As")):
        d = fm[label]
        if not d["min_margin"] < 1.0:
            continue
        orifice = pl.valve_model == "orifice"
        valve = ("the orifice valve at full command (plant.command_limit = "
                 f"{pl.command_limit!r} V, supply {pl.supply_pressure:.4g} Pa) against the "
                 "load" if orifice else
                 f"the paper's valve at plant.command_limit = {pl.command_limit!r} V")
        problems.append(Problem(
            "plant.supply_pressure" if orifice else "plant.command_limit",
            pl.supply_pressure if orifice else pl.command_limit,
            "a valve whose flow covers the reference's everywhere (margin >= 1)",
            f"{label}ing, the reference needs up to {d['peak_need'] * 6e4:.4g} L/min "
            f"({area} x {d['peak_speed']:.4g} m/s at the peak) but {valve} gives "
            f"{d['available_at_peak'] * 6e4:.4g} L/min there; the smallest margin over the "
            f"cycle is {d['min_margin']:.3g} (hydroknee reference show plots it)",
            severity="error" if orifice else "warning"))
    return problems


def _stability_conditions(ctx: _Context) -> list[Problem]:
    families = {False: ("state feedback", STABILITY_STATE, "section 3.1, after eq 44"),
                True: ("output feedback", STABILITY_OUTPUT, "section 3.2, after eq 68")}
    problems = []
    for k in ("k1", "k2", "k3", "kd"):
        value = getattr(ctx.scenario.controller, k)
        broken, strictest = [], -math.inf
        for of, (label, cond, where) in families.items():
            names = [n for n, s in _closed_loop(ctx.selected).items()
                     if s["output_feedback"] == of
                     and (k != "kd" or s["disturbance_observer"])]
            if not names:
                continue
            strictest = max(strictest, cond[k])
            if not value > cond[k]:
                broken.append(f"{k} > {cond[k]:g} for {label} ({', '.join(names)}; {where})")
        if broken:
            problems.append(Problem(
                f"controller.{k}", value, f"> {strictest:g} 1/s",
                "violates the paper's stability condition " + " and ".join(broken),
                severity="warning", depends=(f"controller.{k}",)))
    return problems


def _auto_step(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.simulation.dt != "auto" or sc.controller.sample_period > 0.0:
        return []
    return [Problem("simulation.dt", "auto", "a step in seconds under continuous control, "
                    "or controller.sample_period > 0",
                    'the automatic step is a whole fraction of the sample period; '
                    "controller.sample_period = 0 (continuous control) has none")]


def _step_horizon(ctx: _Context) -> list[Problem]:
    sim = ctx.scenario.simulation
    if sim.dt == "auto":
        return []
    if not sim.dt > sim.duration:
        return []
    return [Problem("simulation.dt", sim.dt, f"<= simulation.duration = {sim.duration!r} s",
                    "the integration step is longer than the horizon")]


def _step_time_scale(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.simulation.dt == "auto":
        return []  # the automatic step is chosen within the rule
    xmin, xmax = ctx.stroke
    if not xmin < ctx.x0 < xmax:
        return []  # the hydraulic frequency needs positive chamber volumes
    sampled = sc.controller.sample_period > 0.0
    rate, what, main, keys = time_scales(sc, ctx.controllers, plant_only=sampled)[0]
    if not math.isfinite(rate):
        return [Problem(
            main, _value(sc, main), "values for which the rate is a finite number",
            f"{what} is not a finite number ({rate!r}): the values overflow or are "
            "degenerate", depends=("simulation.dt",) + keys)]
    dt = sc.simulation.dt
    if not dt > DT_SAFETY / rate:
        return []
    return [Problem(
        "simulation.dt", dt,
        f"0 < dt <= {DT_SAFETY / rate:.3g} s ({DT_SAFETY:g}/omega, omega = {rate:.4g} 1/s)",
        f"too large for the fastest time scale of the closed loop, {what} = "
        f"{rate:.4g} 1/s (set by {main} = {_value(sc, main)!r}); fixed-step RK4 diverges "
        "in this closed loop from dt*omega ~ 1", depends=("simulation.dt",) + keys)]


def _sample_period_multiple(ctx: _Context) -> list[Problem]:
    ct, sim = ctx.scenario.controller, ctx.scenario.simulation
    T, dt = ct.sample_period, sim.dt
    if T == 0.0 or dt == "auto":
        return []
    ratio = T / dt
    if not math.isfinite(ratio) or ratio > 1e15:
        return [Problem("controller.sample_period", T, "a whole multiple of simulation.dt",
                        f"the sample period is {ratio!r} integration steps of {dt!r} s")]
    n = round(ratio)
    if n >= 1 and abs(n * dt - T) <= 1e-9 * T:
        return []
    lo = max(1, math.floor(ratio))
    return [Problem(
        "controller.sample_period", T,
        f"a whole multiple of simulation.dt = {dt!r} s (e.g. {lo * dt:.6g} or "
        f"{(lo + 1) * dt:.6g} s), or 0 for continuous control",
        f"the sample period is {T / dt:.6g} integration steps; the plant is sub-stepped "
        "under the held command, so a sample must fall on a step")]


def _sampling_needs_a_period(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    if sc.controller.sample_period > 0.0:
        return []
    sn = sc.sensor
    problems = []
    for key, value, default in (("controller.delay_samples", sc.controller.delay_samples, 0),
                                ("sensor.position_resolution", sn.position_resolution, 0.0),
                                ("sensor.position_noise", sn.position_noise, 0.0),
                                ("sensor.pressure_noise", sn.pressure_noise, 0.0),
                                ("sensor.velocity", sn.velocity, "exact")):
        if value != default:
            problems.append(Problem(
                key, value, f"{default!r} under continuous control, or a "
                "controller.sample_period > 0",
                "delays and the sensor model belong to sampled-data control; "
                "controller.sample_period = 0 (continuous control) evaluates the law on "
                "the exact state at every RK4 stage"))
    return problems


def _sampled_law_stability(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    ct = sc.controller
    T, d = ct.sample_period, ct.delay_samples
    if T == 0.0 or not _closed_loop(ctx.selected):
        return []
    delay = "no delay" if d == 0 else f"{d} sample{'s' if d > 1 else ''} of delay"
    deps = ("controller.sample_period", "controller.delay_samples")
    problems = []
    rate, what, keys = sampled_law_limit(sc, ctx.controllers)
    bound = sampled_stability_bound(d)
    kT = rate * T
    if kT >= SAMPLED_WARNING_FRACTION * bound:
        error = kT >= SAMPLED_ERROR_FRACTION * bound
        limit = (SAMPLED_ERROR_FRACTION if error else SAMPLED_WARNING_FRACTION) * bound / rate
        verdict = ("the sampled law is unstable" if error
                   else "close to the sampled law's stability limit")
        problems.append(Problem(
            "controller.sample_period", T,
            f"< {limit:.4g} s at {delay}, or smaller gains",
            f"{verdict}: {what} = {rate:.4g} 1/s times the sample period {T!r} s is {kT:.3g}, "
            f"{kT / bound:.2f} of the bound kT = {bound:.3g} of the sampled loop "
            f"z[n+1] = z[n] - kT z[n-d] with {delay} ({_MEASURED_ONSET.get(d, _UNMEASURED)}; "
            f"refused from {SAMPLED_ERROR_FRACTION:g})",
            severity="error" if error else "warning", depends=deps + keys))
    observed = [n for n, s_ in ctx.selected.items() if s_["output_feedback"]]
    if sc.sensor.velocity == "observer":
        observed = list(_closed_loop(ctx.selected))
    if observed:
        ratio = (d + 1) * T / ct.observer_epsilon
        if ratio >= 0.5 * OBSERVER_SAMPLE_LIMIT:
            error = ratio >= OBSERVER_SAMPLE_LIMIT
            limit = (1.0 if error else 0.5) * OBSERVER_SAMPLE_LIMIT * ct.observer_epsilon / (d + 1)
            verdict = ("the sampled law with the high-gain observer is unstable" if error
                       else "close to the stability limit of the sampled law with the "
                       "high-gain observer")
            problems.append(Problem(
                "controller.sample_period", T, f"< {limit:.4g} s at {delay} "
                f"(epsilon = {ct.observer_epsilon!r} s), or a slower observer",
                f"{verdict} ({', '.join(observed)}): (delay + 1) T / epsilon = {ratio:.3g} "
                f"(measured: the retuned output-feedback loop diverges from 0.31 without "
                f"delay and 0.39 with one sample; refused from {OBSERVER_SAMPLE_LIMIT:g})",
                severity="error" if error else "warning",
                depends=deps + ("controller.observer_epsilon",)))
    return problems


def _baseline_sampling(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    ct = sc.controller
    base = _baselines(ctx.selected)
    if not base:
        return []
    T, d = ct.sample_period, ct.delay_samples
    names = ", ".join(base)
    if T == 0.0:
        return [Problem(
            "controller.sample_period", T, "> 0 s, a whole multiple of simulation.dt",
            f"the baselines ({names}) are sampled-data laws only; continuous control (0) "
            "is implemented for the backstepping law of section 3")]
    problems = []
    bound = sampled_stability_bound(d)
    kinds = {s["kind"] for s in base.values()}
    limit = SAMPLED_ERROR_FRACTION * bound / T  # the largest loop gain accepted [1/s]
    loops = []  # (key, its value, the loop gain [1/s], what the gain is, requirement)
    if "pid" in kinds:
        loops.append(("controller.pid.kp", ct.pid.kp, ct.pid.kp, "controller.pid.kp",
                      f"< {limit:.4g} 1/s"))
    if "ladrc" in kinds:
        wc = ct.ladrc.controller_bandwidth
        loops.append(("controller.ladrc.controller_bandwidth", wc, wc,
                      "controller.ladrc.controller_bandwidth", f"< {limit:.4g} 1/s"))
    if "smc" in kinds:
        # inside the boundary layer the switching term is linear, K s / phi: the position
        # loop's proportional gain is lambda + K/phi
        sm = ct.smc
        loops.append(("controller.smc.switching_gain", sm.switching_gain,
                      sm.surface_bandwidth + sm.switching_gain / sm.boundary_layer,
                      "the boundary layer's gain controller.smc.surface_bandwidth + "
                      "controller.smc.switching_gain / controller.smc.boundary_layer",
                      f"< {(limit - sm.surface_bandwidth) * sm.boundary_layer:.4g} m/s "
                      f"(lambda + K/phi < {limit:.4g} 1/s)"))
    for key, value, rate, what, requirement in loops:
        kT = rate * T
        if kT >= SAMPLED_ERROR_FRACTION * bound:
            depends = ("controller.sample_period", "controller.delay_samples", key)
            if key.startswith("controller.smc."):
                depends += ("controller.smc.surface_bandwidth", "controller.smc.boundary_layer")
            problems.append(Problem(
                key, value, f"{requirement} at controller.sample_period = {T!r} s",
                f"the sampled position loop e[n+1] = e[n] - kT e[n-d] of {names} is unstable "
                f"from kT = {bound:.3g}: {what} times the sample period is {kT:.3g} "
                f"(refused from {SAMPLED_ERROR_FRACTION:g} of the bound)",
                depends=depends))
    return problems


def _run_memory(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    sim, T = sc.simulation, sc.controller.sample_period
    if sim.dt == "auto" and not T > 0.0:
        return []  # no automatic step under continuous control: auto_step reports it
    problem = memory_problem(sc.config(), None if sim.dt == "auto" else sim.dt)
    return [] if problem is None else [problem]


def memory_problem(config, dt: float | None = None) -> Problem | None:
    """The memory problem of a run at the plant step ``dt``, or ``None`` if it fits.

    Parameters
    ----------
    config : Config
    dt : float, optional
        The plant step [s]; default: ``simulation.dt``, and for ``"auto"`` the step the
        chooser tries first (:func:`hydroknee.sim.step.first_candidate`), the largest it
        may take. Memory grows as the step shrinks, so a run that does not fit at that
        step fits at none; the chooser itself refuses a smaller step that does not fit
        (:func:`hydroknee.sim.step.resolve_step`).

    Returns
    -------
    Problem or None
        On ``simulation.duration``: the memory the random samples, the sensor noise
        and the log of the run would take, against :data:`MAX_RUN_BYTES`.
    """
    sim, period = config.sim, config.disturbance.random_period
    T = config.controller.sample_period
    first = dt is None and sim.dt == "auto"
    if first:
        from .sim.step import StepError, first_candidate

        try:
            N = first_candidate(config)
        except StepError:
            return None  # no candidate step at all: random_period_multiple reports it
        dt = T / N
        at = f"dt = {dt!r} s (T/{N}, the automatic step's largest candidate)"
    else:
        dt = sim.dt if dt is None else dt
        at = f"dt = {dt!r} s"
    ratio = np.float64(sim.duration) / np.float64(dt)
    steps = max(1.0, float(np.round(ratio))) if ratio < 1e15 else float(ratio)
    # numpy division, as for ratio: a denormal period underflows dt to 0 without raising
    noise = 3.0 / max(1.0, float(np.float64(T) / np.float64(dt))) \
        if has_noise(config.sensor) else 0.0
    draws = float(np.float64(sim.duration) / np.float64(period))  # one per random_period
    need = _run_bytes(steps, draws, sim.log_every, noise)
    if need <= MAX_RUN_BYTES:
        return None
    per_second = _run_bytes(max(1.0, float(1.0 / np.float64(dt))),
                            float(1.0 / np.float64(period)), sim.log_every, noise)
    return Problem(
        "simulation.duration", sim.duration,
        f"<= {MAX_RUN_BYTES / per_second:.4g} s at {at}, log_every = "
        f"{sim.log_every}, random_period = {period!r} s",
        f"{steps:.4g} steps would need about {need / 2 ** 30:.3g} GiB for the random samples, "
        f"the sensor noise and the log (limit {MAX_RUN_BYTES / 2 ** 30:.3g} GiB); raise log_every or "
        "disturbance.random_period, or shorten the run")


def _random_period_multiple(ctx: _Context) -> list[Problem]:
    from .disturbance import random_term_varies, whole_ratio
    from .sim.step import MAX_SUBSTEPS, min_substeps

    sc = ctx.scenario
    P, dt, T = sc.disturbance.random_period, sc.simulation.dt, sc.controller.sample_period
    if not random_term_varies(sc.disturbance):
        return []  # a constant term (not drawn, or scaled to 0): the period has no effect
    if dt == "auto":
        if not T > 0.0 or min_substeps(P, T) is not None:
            return []  # (no automatic step under continuous control: auto_step reports it)
        return [Problem(
            "disturbance.random_period", P,
            f"a whole multiple of controller.sample_period / N = {T!r} s / N for a power of "
            f"two N <= {MAX_SUBSTEPS} (e.g. {T!r} s, the sample period)",
            'with simulation.dt = "auto" the step is controller.sample_period / N, and the '
            "random term changes only between integration steps: its period must be a "
            "whole number of steps")]
    if whole_ratio(P, dt) is not None:
        return []
    ratio = P / dt
    if not math.isfinite(ratio) or ratio > 1e15:
        return [Problem("disturbance.random_period", P, "a whole multiple of simulation.dt",
                        f"the period is {ratio!r} integration steps of {dt!r} s")]
    lo = max(1, math.floor(ratio))
    return [Problem(
        "disturbance.random_period", P,
        f"a whole multiple of simulation.dt = {dt!r} s (e.g. {lo * dt:.6g} or "
        f"{(lo + 1) * dt:.6g} s)",
        f"disturbance.random_period / simulation.dt = {ratio:.6g} is not a whole number: "
        "the random term changes only between integration steps, so its period must be "
        "a whole number of steps")]


def _valve_orifice(ctx: _Context) -> list[Problem]:
    pl = ctx.scenario.plant
    if pl.valve_model != "orifice":
        return []
    problems = []
    if not pl.supply_pressure > pl.tank_pressure:
        problems.append(Problem(
            "plant.supply_pressure", pl.supply_pressure,
            f"> plant.tank_pressure = {pl.tank_pressure!r} Pa",
            "the orifice valve drives the chambers from supply to tank: a supply pressure "
            "at or below the tank pressure reverses or stops every flow"))
    if not pl.rated_flow > 0.0:
        problems.append(Problem(
            "plant.rated_flow", pl.rated_flow, "> 0 m^3/s (e.g. 3.333e-4 for 20 L/min per land)",
            "the orifice valve's flows are rated_flow x opening x sqrt(dp/rated_pressure_drop): "
            "without a rated flow the valve passes nothing"))
    band = max(pl.deadband_upper, pl.deadband_lower)
    if not pl.command_limit > band:
        problems.append(Problem(
            "plant.command_limit", pl.command_limit,
            f"> max(plant.deadband_upper, plant.deadband_lower) = {band!r} V",
            "the orifice valve's opening is E(u) / E(command_limit): the full command must "
            "open it, i.e. lie beyond the deadband (the spool overlap); 0 (no limit) has no "
            "full opening"))
    if problems:
        return problems
    kv_ext, kv_ret = linearised_flow_gains(pl, expected_load_force(ctx.scenario.config()))
    if not (kv_ext > 0.0 and kv_ret > 0.0):
        problems.append(Problem(
            "plant.supply_pressure", pl.supply_pressure,
            "a supply pressure at which the valve can move the expected load both ways",
            f"the flow gains linearised at the expected load are {kv_ext:.3g} (extending) "
            f"and {kv_ret:.3g} m^3/(s V) (retracting): the supply cannot drive the rod "
            "against its average load in both directions"))
    return problems


def _pressure_limits(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    pl = sc.plant
    if not pl.pressure_clamp:
        return []
    lo, hi = pl.min_pressure, relief_pressure(pl)
    if not hi > lo:
        what = ("plant.max_pressure = 0 means 1.1 x plant.supply_pressure = "
                f"{hi!r} Pa; set plant.max_pressure or plant.supply_pressure"
                if pl.max_pressure == 0.0 else "the clamp would leave no pressure at all")
        return [Problem("plant.max_pressure", pl.max_pressure,
                        f"> plant.min_pressure = {lo!r} Pa",
                        f"the relief pressure must exceed the cavitation floor: {what}")]
    problems = []
    if pl.valve_model == "orifice" and pl.supply_pressure > hi:
        problems.append(Problem(
            "plant.max_pressure", pl.max_pressure,
            f">= plant.supply_pressure = {pl.supply_pressure!r} Pa (or 0: 1.1 x supply)",
            f"the relief pressure {hi!r} Pa is below the supply pressure: the relief valve "
            "would bleed the supply itself"))
    for key in ("initial.pressure_b", "initial.pressure_s"):
        value = getattr(sc.initial, key.split(".")[1])
        if not lo <= value <= hi:
            problems.append(Problem(
                key, value, f"[{lo!r}, {hi!r}] Pa (plant.min_pressure, relief pressure)",
                "the initial chamber pressure lies outside the pressure clamp"))
    return problems


def _friction_smoothing(ctx: _Context) -> list[Problem]:
    pl = ctx.scenario.plant
    if not (pl.stribeck_friction > 0.0 and pl.friction_velocity >= pl.stribeck_velocity / 3):
        return []
    return [Problem(
        "plant.friction_velocity", pl.friction_velocity,
        f"< plant.stribeck_velocity / 3 = {pl.stribeck_velocity / 3:.4g} m/s",
        "the tanh regularisation of the friction's sign spans the Stribeck peak, which then "
        "never shows its breakaway force", severity="warning")]


def _open_loop_input(ctx: _Context) -> list[Problem]:
    sc = ctx.scenario
    if not any(s.get("open_loop") for s in ctx.selected.values()):
        return []
    problems = []
    T = sc.controller.sample_period
    if T == 0.0:
        problems.append(Problem(
            "controller.sample_period", T, "> 0 s, a whole multiple of simulation.dt",
            "the open-loop input is applied by the sampler, as a DAC would; continuous "
            "control (0) evaluates a law on the state, which the open-loop controller has "
            "not"))
    inp = sc.input
    if inp.kind in ("sine", "chirp"):
        f_max = max(inp.frequency, inp.frequency_end) if inp.kind == "chirp" else inp.frequency
        key = "input.frequency_end" if inp.kind == "chirp" and inp.frequency_end >= \
            inp.frequency else "input.frequency"
        if T > 0.0 and f_max >= 0.5 / T:
            problems.append(Problem(
                key, f_max, f"< {0.5 / T:.6g} Hz, half the sampling rate of "
                f"controller.sample_period = {T!r} s",
                "the input is sampled and held at the sample period: above half the "
                "sampling rate it aliases", severity="warning"))
    if inp.kind == "chirp" and not inp.start_time < sc.simulation.duration:
        problems.append(Problem(
            "input.start_time", inp.start_time,
            f"< simulation.duration = {sc.simulation.duration!r} s",
            "the chirp sweeps from start_time to the end of the run"))
    return problems


_TIME_KEYS = ("simulation.dt", "simulation.duration")
_ORIFICE_KEYS = tuple(f"plant.{k}" for k in (
    "valve_model", "supply_pressure", "tank_pressure", "rated_flow", "rated_pressure_drop",
    "command_limit", "deadband_upper", "deadband_lower", "area_b", "area_s", "mass"))
_CLAMP_KEYS = tuple(f"plant.{k}" for k in (
    "pressure_clamp", "min_pressure", "max_pressure", "supply_pressure", "valve_model")) \
    + ("initial.pressure_b", "initial.pressure_s")

#: The cross-field checks, in the order their problems are reported.
CHECKS: tuple[Check, ...] = (
    Check("reference_table", _TABLE_KEYS + ("simulation.duration",), _reference_table),
    Check("reference_reach", _LINKAGE_KEYS + _REFERENCE_KEYS, _reference_reach),
    Check("reference_stroke", _STROKE_KEYS, _reference_stroke),
    Check("initial_position", ("initial.rod_position", "kinematics.d7") + _LINKAGE_KEYS
          + _PLANT_KEYS, _initial_position),
    Check("initial_barrier_error", ("controller.kb", "initial.rod_position",
                                    "reference.frequency") + _STROKE_KEYS,
          _initial_barrier_error),
    Check("reference_flow", _STROKE_KEYS + _ORIFICE_KEYS + (
        "reference.frequency", "simulation.duration", "plant.damping") + tuple(
        f"disturbance.{k}" for k in ("scale", "frequency", "fd_sin", "fd_cos", "fd_random",
                                     "fd_const", "fe_sin", "fe_cos", "fe_const")),
        _reference_flow),
    Check("stability_conditions", ("controller.k1", "controller.k2", "controller.k3",
                                   "controller.kd"), _stability_conditions),
    Check("auto_step", ("simulation.dt", "controller.sample_period"), _auto_step),
    Check("step_horizon", _TIME_KEYS, _step_horizon),
    Check("step_time_scale", ("simulation.dt", "initial.rod_position") + _PLANT_KEYS,
          _step_time_scale),
    Check("run_memory", _TIME_KEYS + ("simulation.log_every", "disturbance.random_period",
                                      "controller.sample_period"), _run_memory),
    Check("random_period_multiple", ("disturbance.random_period", "simulation.dt",
                                     "controller.sample_period", "disturbance.random",
                                     "disturbance.scale", "disturbance.fd_random"),
          _random_period_multiple),
    Check("sample_period_multiple", ("controller.sample_period", "simulation.dt"),
          _sample_period_multiple),
    Check("sampling_needs_a_period", ("controller.sample_period", "controller.delay_samples",
                                      "sensor.position_resolution", "sensor.position_noise",
                                      "sensor.pressure_noise", "sensor.velocity"),
          _sampling_needs_a_period),
    Check("sampled_law_stability", ("controller.sample_period", "controller.delay_samples",
                                    "controller.k1", "controller.k2", "controller.k3",
                                    "controller.kd", "controller.observer_epsilon",
                                    "sensor.velocity"), _sampled_law_stability),
    Check("baseline_sampling", ("controller.kind", "controller.sample_period",
                                "controller.delay_samples", "controller.pid.kp",
                                "controller.ladrc.controller_bandwidth",
                                "controller.smc.surface_bandwidth",
                                "controller.smc.switching_gain",
                                "controller.smc.boundary_layer"), _baseline_sampling),
    Check("valve_orifice", _ORIFICE_KEYS, _valve_orifice),
    Check("pressure_limits", _CLAMP_KEYS, _pressure_limits),
    Check("friction_smoothing", ("plant.stribeck_friction", "plant.stribeck_velocity",
                                 "plant.friction_velocity"), _friction_smoothing),
    Check("open_loop_input", ("controller.open_loop", "controller.sample_period",
                              "input.kind", "input.frequency", "input.frequency_end",
                              "input.start_time", "simulation.duration"), _open_loop_input),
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
        ctx = _Context(scenario, controllers)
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


def _run_bytes(steps: float, draws: float, log_every: int, noise_per_step: float = 0.0) -> float:
    """Memory of a run's ``draws`` random samples, sensor noise, log and logged series
    (three copies) over ``steps`` steps [bytes]."""
    from .sim import layout as L

    steps = float(steps)
    return 8.0 * (draws + 1 + noise_per_step * steps
                  + 3 * (steps / log_every + 2) * (L.N_CHANNELS + 1))


def _value(scenario: Scenario, key: str) -> Any:
    return key_value(scenario, key)


def split(problems: Iterable[Problem], strict: bool) -> tuple[list[Problem], list[Problem]]:
    """``(errors, warnings)``; with ``strict`` every warning is an error."""
    errors, warnings = [], []
    for p in problems:
        if p.severity == "error":
            errors.append(p)
        elif strict:
            errors.append(p.as_error("a warning, an error under --strict / validation.strict"))
        else:
            warnings.append(p)
    return errors, warnings


def load_validated(path: str | os.PathLike | None = None, *, text: str | None = None,
                   preset: str | None = None, overrides: Mapping[str, Any] | None = None,
                   controllers=None, strict: bool | None = None,
                   only: Iterable[str] | None = None) -> tuple[Scenario, list[Problem]]:
    """Load, resolve and fully validate a scenario: field checks and :func:`check`.

    Parameters
    ----------
    path, text : optional
        A scenario file or TOML text; neither: the preset alone.
    preset : str, optional
        Base preset when the file does not name one (``paper``).
    overrides : mapping, optional
        Dotted-key overrides (``--set``), applied last.
    controllers : None, "study" or iterable of str
        Controllers the run will use (see :func:`selected_controllers`).
    strict : bool, optional
        Treat warnings as errors; default the scenario's ``validation.strict``.
    only : iterable of str, optional
        The cross-field checks to run (see :func:`check`); default all.

    Returns
    -------
    (Scenario, list of Problem)
        The scenario and its warnings.

    Raises
    ------
    ScenarioError
        With every error found, field-level and cross-field together.
    """
    raw = raw_data(path, text, preset)
    res = resolve(raw, overrides, origin=str(path) if path is not None else "scenario")
    cross = check(res.scenario, controllers, invalid=res.invalid, only=only)
    strict = bool(strict) or res.scenario.validation.strict
    errors, warnings = split(cross, strict)
    errors = res.problems + errors
    if errors:
        raise ScenarioError(errors, warnings)
    return res.scenario, warnings


def validate(scenario: Scenario, controllers=None, strict: bool | None = None) -> list[Problem]:
    """Validate a :class:`Scenario` object for the controllers that will run; return its
    warnings or raise :class:`ScenarioError` with its errors."""
    strict = bool(strict) or scenario.validation.strict
    errors, warnings = split(check(scenario, controllers), strict)
    if errors:
        raise ScenarioError(errors, warnings)
    return warnings


__all__ = ["SAMPLED_ERROR_FRACTION", "SAMPLED_WARNING_FRACTION", "OBSERVER_SAMPLE_LIMIT",
           "CHECKS", "Check", "check", "load_validated", "validate", "time_scales",
           "memory_problem", "MAX_RUN_BYTES", "REFERENCE_CHECKS",
           "sampled_law_limit", "sampled_stability_bound",
           "selected_controllers", "split", "ScenarioWarning", "DT_SAFETY", "STABILITY_STATE",
           "STABILITY_OUTPUT"]
