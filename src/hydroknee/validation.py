"""Physics checks of a scenario across fields, before any simulation starts.

The records of :mod:`hydroknee.params` check each field on its own (types, finite
values, signs). :func:`check` adds what needs several fields, each problem naming its
key, the value, the allowed range and the reason:

- the linkage: ``d7`` (placed by ``kinematics.extension_at_max_angle``) must be a
  positive length; the reference ``mean_angle +- amplitude`` must lie strictly inside
  the linkage's reach, and the desired rod positions strictly inside the chamber range
  ``(-Vb/Ab, Vs/As)`` (both via :func:`hydroknee.plant.linkage.geometry`,
  :func:`~hydroknee.plant.linkage.rod_position` and
  :func:`~hydroknee.plant.cylinder.stroke_limits`);
- the initial rod position strictly inside the chamber range and the linkage's reach;
- for a barrier controller, the initial tracking error ``|z1(0)| < kb``;
- the step ``dt`` against the fastest time scale of the closed loop (see
  :func:`time_scales`): ``dt <= DT_SAFETY / omega_max``; ``dt <= duration``; and the
  memory the run's arrays would take;
- as warnings, the paper's stability conditions: ``k1 > 0, k2 > 1, k3 > 1, kd > 1`` for
  state feedback (section 3.1, after (44)) and ``k2, k3 > 3/2, kd > 1`` for output
  feedback (section 3.2, after (68)). ``--strict`` or ``validation.strict = true``
  makes warnings errors.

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

import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .params import CONTROLLERS
from .plant.cylinder import chamber_volumes, stroke_limits
from .plant.linkage import ReachError, geometry, rod_position
from .reference import knee_reference
from .scenario import (Problem, Scenario, ScenarioError, _raw, controller_name,
                       resolve as resolve_fields)
from .sim.packing import n_steps

#: ``dt * omega_max`` may not exceed this (see the module docstring).
DT_SAFETY = 0.5
#: Largest memory the arrays of one run may need [bytes].
MAX_RUN_BYTES = 2 * 1024 ** 3

#: The paper's stability conditions: lower bounds (strict) of the gains.
STABILITY_STATE = {"k1": 0.0, "k2": 1.0, "k3": 1.0, "kd": 1.0}
STABILITY_OUTPUT = {"k1": 0.0, "k2": 1.5, "k3": 1.5, "kd": 1.0}

_PLANT_KEYS = tuple(f"plant.{k}" for k in ("area_b", "area_s", "volume_b", "volume_s"))
_GEOM_KEYS = ("kinematics.d1", "kinematics.d2", "kinematics.d3", "kinematics.d4",
              "kinematics.extension_at_max_angle", "reference.mean_angle",
              "reference.amplitude")


class ScenarioWarning(UserWarning):
    """A warning about a scenario (the Python API's form of a CLI warning)."""


def selected_controllers(scenario: Scenario, controllers=None) -> dict[str, dict[str, bool]]:
    """The controllers a check is for, name -> switches.

    ``None``: the scenario's own switches; ``"study"``: the six of the study; otherwise
    an iterable of study controller names.
    """
    if controllers is None:
        ct = scenario.controller
        return {controller_name(ct): dict(output_feedback=ct.output_feedback,
                                          disturbance_observer=ct.disturbance_observer,
                                          barrier=ct.barrier)}
    if controllers == "study":
        return dict(CONTROLLERS)
    if isinstance(controllers, str):
        controllers = [controllers]
    return {name: CONTROLLERS[name] for name in controllers}


def _deg(x: float) -> str:
    return f"{math.degrees(x):.6g}"


def time_scales(scenario: Scenario, controllers=None) -> list[tuple[float, str, str, tuple]]:
    """Rates of the closed loop that bound the step, fastest first.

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
        reference and of the disturbances.
    """
    with np.errstate(all="ignore"):  # extreme values give inf, reported by check()
        return _time_scales(scenario, controllers)


def _time_scales(scenario: Scenario, controllers) -> list[tuple[float, str, str, tuple]]:
    sel = selected_controllers(scenario, controllers)
    pl = _Floats(scenario.plant)
    ct = _Floats(scenario.controller)
    x0 = np.float64(scenario.initial.rod_position)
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
    ref = _Floats(scenario.reference)
    out.append((2 * np.pi * ref.frequency, "the angular frequency of the reference 2 pi f",
                "reference.frequency", ("reference.frequency",)))
    dist = _Floats(scenario.disturbance)
    out.append((2 * np.pi * dist.frequency, "the angular frequency of the disturbances 2 pi f",
                "disturbance.frequency", ("disturbance.frequency",)))
    out.append((ct.adaptation_gain * ct.sigma, "the adaptation rate Phi_h sigma_h",
                "controller.adaptation_gain", ("controller.adaptation_gain", "controller.sigma")))
    # fastest first; a rate that is not a number (degenerate values) sorts first too
    return [(float(r), *rest) for r, *rest in
            sorted(out, key=lambda s: -s[0] if s[0] == s[0] else -math.inf)]


class _Floats:
    """A record's float fields as numpy scalars (inf/nan instead of exceptions)."""

    def __init__(self, record):
        self._record = record

    def __getattr__(self, name):
        value = getattr(self._record, name)
        return np.float64(value) if isinstance(value, float) else value


def check(scenario: Scenario, controllers=None) -> list[Problem]:
    """Cross-field problems of a (field-valid) scenario, errors and warnings.

    Parameters
    ----------
    scenario : Scenario
    controllers : None, "study" or iterable of str
        Which controllers will run (:func:`selected_controllers`); the barrier and
        stability checks depend on it.

    Returns
    -------
    list of Problem
    """
    with np.errstate(all="ignore"):  # extreme values give inf/nan: reported, not raised
        return _check(scenario, controllers)


def _check(scenario: Scenario, controllers) -> list[Problem]:
    sel = selected_controllers(scenario, controllers)
    problems: list[Problem] = []
    pl, ref, ini, ct, sim = (scenario.plant, scenario.reference, scenario.initial,
                             scenario.controller, scenario.simulation)
    geom = geometry(scenario.kinematics, ref)
    xmin, xmax = stroke_limits(pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
    q_lo, q_hi = ref.mean_angle - ref.amplitude, ref.mean_angle + ref.amplitude
    geom_ok = True

    # ---- linkage and reference -----------------------------------------------------------
    if not geom.d7 > 0:
        l_max = geom.d7 + scenario.kinematics.extension_at_max_angle
        problems.append(Problem(
            "kinematics.extension_at_max_angle", scenario.kinematics.extension_at_max_angle,
            f"< {l_max:.6g} m (the actuator length at the largest reference angle)",
            f"it places d7, the actuator length at x1 = 0, at {geom.d7:.6g} m; a length "
            "must be positive", depends=_GEOM_KEYS))
        geom_ok = False
    a_lo, a_hi = geom.angle_range
    reach_ok = a_lo < q_lo and q_hi < a_hi
    if geom_ok and not reach_ok:
        try:
            rod_position(np.array([q_lo, q_hi]), geom)
            detail = "the ends of the reach are singular (the linkage is folded or straight)"
        except ReachError as exc:
            detail = str(exc)
        mean_inside = a_lo < ref.mean_angle < a_hi
        key = "reference.amplitude" if mean_inside and ref.amplitude > 0 else "reference.mean_angle"
        problems.append(Problem(
            key, getattr(ref, key.split(".")[1]),
            f"mean_angle +- amplitude strictly inside the linkage's reach ({_deg(a_lo)}, "
            f"{_deg(a_hi)}) deg = ({a_lo:.6g}, {a_hi:.6g}) rad",
            f"the desired knee angle (reference.mean_angle = {ref.mean_angle!r}, "
            f"reference.amplitude = {ref.amplitude!r} rad) spans [{_deg(q_lo)}, {_deg(q_hi)}] "
            f"deg; {detail}", depends=_GEOM_KEYS))
        geom_ok = False
    stroke_keys = _GEOM_KEYS + _PLANT_KEYS
    if geom_ok:
        x_lo, x_hi = (float(v) for v in rod_position(np.array([q_lo, q_hi]), geom))
        if x_hi >= xmax:
            problems.append(Problem(
                "kinematics.extension_at_max_angle", scenario.kinematics.extension_at_max_angle,
                f"< {xmax:.6g} m (Vs/As, where chamber s is empty)",
                f"the desired rod position reaches x1 = {x_hi:.6g} m at the largest reference "
                f"angle {_deg(q_hi)} deg, at or beyond the end stop of chamber s",
                depends=stroke_keys))
        if x_lo <= xmin:
            problems.append(Problem(
                "reference.amplitude", ref.amplitude,
                f"desired rod positions inside the chamber range ({xmin:.6g}, {xmax:.6g}) m "
                "(-Vb/Ab, Vs/As)",
                f"the desired rod position reaches x1 = {x_lo:.6g} m at the smallest "
                f"reference angle {_deg(q_lo)} deg, at or beyond the end stop of chamber b "
                f"at -Vb/Ab = {xmin:.6g} m", depends=stroke_keys))

    # ---- initial state --------------------------------------------------------------------
    x0 = ini.rod_position
    r_lo, r_hi = geom.rod_range
    lo, hi = max(xmin, r_lo), min(xmax, r_hi)
    if not geom_ok:  # the reach depends on d7, itself placed by the invalid reference
        lo, hi = xmin, xmax
    x0_ok = lo < x0 < hi and geom.d7 > 0
    if geom.d7 > 0 and not x0_ok:
        where = []
        if not xmin < x0 < xmax:
            where.append(f"outside the chamber range (-Vb/Ab, Vs/As) = ({xmin:.6g}, {xmax:.6g}) "
                         "m, where a chamber volume is zero or negative")
        if geom_ok and not r_lo < x0 < r_hi:
            where.append(f"outside the linkage's reach ({r_lo:.6g}, {r_hi:.6g}) m")
        problems.append(Problem(
            "initial.rod_position", x0, f"({lo:.6g}, {hi:.6g}) m",
            "the initial rod position is " + " and ".join(where),
            depends=("initial.rod_position",) + stroke_keys))

    barrier = [name for name, s in sel.items() if s["barrier"]]
    if barrier and geom_ok and x0_ok:
        qd0 = float(knee_reference(0.0, ref.mean_angle, ref.amplitude, ref.frequency)[0])
        x1d0 = float(rod_position(qd0, geom)) if math.isfinite(qd0) else math.nan
        z10 = x0 - x1d0  # nan (an absurd frequency) is reported by the step check
        if abs(z10) >= ct.kb:
            problems.append(Problem(
                "controller.kb", ct.kb,
                f"> |z1(0)| = {abs(z10):.6g} m, or initial.rod_position inside "
                f"({x1d0 - ct.kb:.6g}, {x1d0 + ct.kb:.6g}) m",
                f"the initial tracking error z1(0) = x1(0) - x1d(0) = {x0:.6g} - ({x1d0:.6g}) "
                f"= {z10:.6g} m is already at or beyond kb; the barrier law of "
                f"{', '.join(barrier)} is undefined there",
                depends=("controller.kb", "initial.rod_position", "reference.frequency")
                + _GEOM_KEYS))

    # ---- the paper's stability conditions (warnings) ---------------------------------------
    families = {False: ("state feedback", STABILITY_STATE, "section 3.1, after eq 44"),
                True: ("output feedback", STABILITY_OUTPUT, "section 3.2, after eq 68")}
    for k in ("k1", "k2", "k3", "kd"):
        value = getattr(ct, k)
        broken, strictest = [], -math.inf
        for of, (label, cond, where) in families.items():
            names = [n for n, s in sel.items() if s["output_feedback"] == of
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

    # ---- integration step -----------------------------------------------------------------
    if sim.dt > sim.duration:
        problems.append(Problem(
            "simulation.dt", sim.dt, f"<= simulation.duration = {sim.duration!r} s",
            "the integration step is longer than the horizon",
            depends=("simulation.dt", "simulation.duration")))
    if xmin < x0 < xmax:
        rate, what, main, keys = time_scales(scenario, controllers)[0]
        if not math.isfinite(rate):
            problems.append(Problem(
                main, _value(scenario, main), "values for which the rate is a finite number",
                f"{what} is not a finite number ({rate!r}): the values overflow or are "
                "degenerate", depends=("simulation.dt",) + keys))
        elif sim.dt > DT_SAFETY / rate:
            dt_max = DT_SAFETY / rate
            main_value = _value(scenario, main)
            problems.append(Problem(
                "simulation.dt", sim.dt,
                f"0 < dt <= {dt_max:.3g} s ({DT_SAFETY:g}/omega, omega = {rate:.4g} 1/s)",
                f"too large for the fastest time scale of the closed loop, {what} = "
                f"{rate:.4g} 1/s (set by {main} = {main_value!r}); fixed-step RK4 diverges "
                "in this closed loop from dt*omega ~ 1", depends=("simulation.dt",) + keys))

    # ---- memory ---------------------------------------------------------------------------
    ratio = np.float64(sim.duration) / np.float64(sim.dt)
    steps = n_steps(scenario.config()) if ratio < 1e15 else float(ratio)
    need = _run_bytes(steps, scenario.disturbance.hold_steps, sim.log_every)
    if not need <= MAX_RUN_BYTES:
        per_second = _run_bytes(max(1.0, float(1.0 / np.float64(sim.dt))),
                                scenario.disturbance.hold_steps, sim.log_every)
        problems.append(Problem(
            "simulation.duration", sim.duration,
            f"<= {MAX_RUN_BYTES / per_second:.4g} s at dt = {sim.dt!r} s, log_every = "
            f"{sim.log_every}, hold_steps = {scenario.disturbance.hold_steps}",
            f"{steps:.4g} steps would need about {need / 2 ** 30:.3g} GiB for the random samples "
            f"and the log (limit {MAX_RUN_BYTES / 2 ** 30:.3g} GiB); raise log_every or "
            "disturbance.hold_steps, or shorten the run",
            depends=("simulation.duration", "simulation.dt", "simulation.log_every",
                     "disturbance.hold_steps")))
    return problems


def _run_bytes(steps: int, hold_steps: int, log_every: int) -> float:
    """Memory of a run's random samples, log and logged series (three copies) [bytes]."""
    from .sim import layout as L

    steps = float(steps)
    return 8.0 * (steps / hold_steps + 1 + 3 * (steps / log_every + 2) * (L.N_CHANNELS + 1))


def _value(scenario: Scenario, key: str) -> Any:
    sec, _, name = key.partition(".")
    return getattr(getattr(scenario, sec), name) if name else getattr(scenario, sec)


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


def resolve(path: str | os.PathLike | None = None, *, text: str | None = None,
            preset: str | None = None, overrides: Mapping[str, Any] | None = None,
            controllers=None, strict: bool | None = None) -> tuple[Scenario, list[Problem]]:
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

    Returns
    -------
    (Scenario, list of Problem)
        The scenario and its warnings.

    Raises
    ------
    ScenarioError
        With every error found, field-level and cross-field together.
    """
    raw = _raw(path, text, preset)
    res = resolve_fields(raw, overrides, origin=str(path) if path is not None else "scenario")
    cross = [p for p in check(res.scenario, controllers)
             if not ({p.key, *p.depends} & res.invalid)]
    strict = bool(strict) or res.scenario.validation.strict
    errors, warnings = split(cross, strict)
    errors = res.problems + errors
    if errors:
        raise ScenarioError(errors, warnings)
    return res.scenario, warnings


def ensure_valid(scenario: Scenario, controllers=None, strict: bool | None = None) -> list[Problem]:
    """Validate a :class:`Scenario` object; return its warnings or raise
    :class:`ScenarioError` with its errors."""
    strict = bool(strict) or scenario.validation.strict
    errors, warnings = split(check(scenario, controllers), strict)
    if errors:
        raise ScenarioError(errors, warnings)
    return warnings


__all__ = ["check", "resolve", "ensure_valid", "time_scales", "selected_controllers", "split",
           "ScenarioWarning", "DT_SAFETY", "STABILITY_STATE", "STABILITY_OUTPUT"]
