"""Simulation-error fit of a plant's parameters to a record (``hydroknee identify``).

The measured channels are compared with the scenario's plant driven by the recorded
command (:func:`~.identify_data.replay_overrides`); the residuals, each channel weighted
by ``1 / sigma``, are minimised by :func:`scipy.optimize.least_squares` (``trf``, the
parameters' boxes as bounds) in the unit box: a parameter ``theta`` in ``[lo, hi]`` is
``z = (theta - lo) / (hi - lo)``, or ``log(theta / lo) / log(hi / lo)`` for a box on a
log scale. The Jacobian is forward differences of :data:`FD_STEP` in ``z``, its
columns independent runs on the batch runner's threads
(:func:`hydroknee.sim.batch.simulate_many`); the plant step is fixed once (an
automatic step chosen at the scenario's values) so that every run integrates on the
same grid.

- **shooting**: ``single`` runs the whole record from its first sample;
  ``multiple:SECONDS`` cuts it into segments, each started from the measured rod
  position and pressures (its velocity the slope of the measured position,
  :func:`~.identify_data.velocity_at`), for long records or plants that drift;
- **starts**: the scenario's values, then seeded uniform draws in the box; the best
  fit is kept;
- **intervals**: the covariance ``s^2 (J^T J)^-1`` at the optimum, ``s^2 = |r|^2 / (m -
  n)`` the residuals' own variance, through the scaling to each parameter; 95 %
  intervals from Student's t (asymmetric on a log box); the correlation matrix from the
  same covariance;
- **identifiability**: a parameter whose Jacobian column is zero (below
  :data:`ZERO_COLUMN` of the largest) does not move the output: it cannot be fitted
  from this record (:class:`NotIdentifiable`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..scenario import Problem, ScenarioError, apply_overrides
from ..scenario.keys import key_value
from .identify_data import Record, start_overrides, velocity_at

#: Forward-difference step of the Jacobian, in the unit box [-].
FD_STEP = 1e-4
#: least_squares' tolerances on the cost's relative change and the step [-]: a change
#: of 1e-8 of a cost of m / 2 (m residuals at their noise) is far below the change of 0.5
#: that one standard error of a parameter makes.
FTOL, XTOL = 1e-8, 1e-8
#: A Jacobian column below this fraction of the largest column's norm is zero [-].
ZERO_COLUMN = 1e-9
#: A pair of parameters correlated beyond this is not separately identifiable [-].
STRONG_CORRELATION = 0.95
#: Default box: a factor of this either side of the scenario's value [-].
BOX_FACTOR = 4.0
#: Keys whose default box is log-scaled: quantities that span decades.
LOG_KEYS = frozenset(f"plant.{k}" for k in (
    "internal_leakage", "external_leakage", "bulk_modulus", "valve_gain", "rated_flow",
    "coulomb_friction", "stribeck_friction", "air_fraction", "damping", "laminar_pressure",
    "stribeck_velocity", "friction_velocity"))
#: An excitation that moves each kind of parameter (:class:`NotIdentifiable`).
HINTS = {"leakage": "hold a pressure difference: steps with dwell times long against "
                    "the rod's settling",
         "bulk_modulus": "excite the hydraulic resonance: a chirp or multisine up to and "
                         "beyond it",
         "friction": "move slowly and reverse: steps or a low-frequency chirp of small "
                     "amplitude",
         "mass": "accelerate the rod: a chirp or PRBS whose band reaches the resonance",
         "deadband": "cross the overlap slowly in both directions: a slow chirp about 0 V"}


class NotIdentifiable(Exception):
    """Parameters whose Jacobian column is zero: the record does not move the output."""

    def __init__(self, keys, hints):
        self.keys, self.hints = list(keys), dict(hints)
        super().__init__("; ".join(f"{k}: does not move the output of this record (a zero "
                                   f"Jacobian column); {hints[k]}" for k in self.keys))


def hint(key: str, scenario) -> str:
    """What excitation would move ``key`` (or why nothing can)."""
    pl = scenario.plant
    name = key.split(".")[-1]
    if name in ("rated_flow", "rated_pressure_drop", "laminar_pressure", "supply_pressure") \
            and pl.valve_model != "orifice":
        return f"it does not enter the paper's valve (plant.valve_model = {pl.valve_model!r})"
    if name == "valve_gain" and pl.valve_model == "orifice":
        return "the orifice valve does not use it (its flow is plant.rated_flow)"
    if name.startswith("spool") and pl.spool_bandwidth == 0:
        return "the spool follows the command instantly (plant.spool_bandwidth = 0)"
    for word, text in HINTS.items():
        if word in name:
            return "suggested excitation: " + text
    return "suggested excitation: a chirp or multisine over the plant's band, large " \
           "enough to leave the valve's overlap"


@dataclass(frozen=True)
class Box:
    """The search box of one fitted key: ``[lo, hi]`` [the key's unit], on a log scale
    or not."""

    key: str
    lo: float
    hi: float
    log: bool

    def value(self, z):
        """The parameter at ``z`` in the unit box."""
        z = np.asarray(z, dtype=float)
        if self.log:
            return self.lo * np.exp(z * math.log(self.hi / self.lo))
        return self.lo + z * (self.hi - self.lo)

    def unit(self, theta) -> float:
        """``z`` of the parameter ``theta``, clipped to the box."""
        if self.log:
            z = math.log(theta / self.lo) / math.log(self.hi / self.lo) if theta > 0 else 0.0
        else:
            z = (theta - self.lo) / (self.hi - self.lo)
        return min(1.0, max(0.0, z))


def parse_fit(items, scenario) -> list[Box]:
    """The boxes of ``--fit`` items: ``KEY[,KEY...]`` (each in its default box) or
    ``KEY=LOW:HIGH[:log]``.

    Raises
    ------
    ScenarioError
        Naming ``--fit`` or the key: an unknown key or one that is not a number, a key
        given twice, a default box around 0, a box whose ends are not numbers with ``LOW
        < HIGH`` (``LOW > 0`` on a log scale) or that the key's range refuses.
    """
    boxes: dict[str, Box] = {}
    for item in items:
        parts = [item] if "=" in item else [p for p in item.split(",") if p.strip()]
        for part in parts:
            key, sep, spec = part.partition("=")
            key = key.strip()
            try:
                value = key_value(scenario, key)
            except (KeyError, ValueError, AttributeError):
                value = None
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ScenarioError([Problem("--fit", part, "a numeric key of the scenario "
                                             "(plant.bulk_modulus, plant.rated_flow, ...)",
                                             f"{key!r} is not a number of the scenario")])
            if key in boxes:
                raise ScenarioError([Problem("--fit", part, "each key once",
                                             f"{key} is fitted twice")])
            boxes[key] = _box(key, float(value), spec if sep else None, part)
    if not boxes:
        raise ScenarioError([Problem("--fit", "", "KEY[,KEY...] or KEY=LOW:HIGH[:log]",
                                     "no parameter to fit")])
    for b in boxes.values():  # the key's own range, at both ends
        for end in (b.lo, b.hi):
            try:
                apply_overrides(scenario, {b.key: end})
            except ScenarioError as exc:
                raise ScenarioError([p.within(f"--fit {b.key}'s box [{b.lo:g}, {b.hi:g}]")
                                     for p in exc.problems]) from None
    return list(boxes.values())


def _box(key: str, value: float, spec: str | None, text: str) -> Box:
    if spec is None:
        if not value > 0:
            raise ScenarioError([Problem(
                "--fit", text, f"{key}=LOW:HIGH[:log]", f"{key} is {value!r} in the scenario: "
                f"no default box (a factor {BOX_FACTOR:g} around it); give its box")])
        return Box(key, value / BOX_FACTOR, value * BOX_FACTOR, key in LOG_KEYS)
    fields = spec.split(":")
    log = len(fields) == 3 and fields[2].strip() == "log"
    try:
        lo, hi = float(fields[0]), float(fields[1])
        ok = len(fields) == 2 or log
    except (ValueError, IndexError):
        ok = False
    if not ok or not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) \
            or (log and not lo > 0):
        raise ScenarioError([Problem("--fit", text, "KEY=LOW:HIGH[:log], numbers with LOW < "
                                     "HIGH (LOW > 0 for log)", "not a box")])
    return Box(key, lo, hi, log)


def segments(record: Record, shooting: str, lead: int = 0) -> list[tuple[int, int, int]]:
    """``(first sample, samples, lead-in)`` of each shooting segment: the whole record, or
    pieces of ``multiple:SECONDS`` (the last one takes the remainder), each after its
    ``lead`` samples of lead-in (none for the first): the segment's run starts there, so
    that the spool and the delay line, which start at rest, have caught up with the
    command when its residuals begin."""
    n = len(record.t)
    if shooting == "single":
        return [(0, n, 0)]
    seconds = float(shooting.partition(":")[2])
    m = max(8, int(round(seconds / record.period)))
    starts = list(range(0, n, m))
    if len(starts) > 1 and n - starts[-1] < m // 2:
        starts.pop()
    return [(st, (starts[i + 1] if i + 1 < len(starts) else n) - st, min(st, lead))
            for i, st in enumerate(starts)]


def lead_in(scenario, period: float) -> int:
    """Samples for the spool (five of its time constants ``1 / (zeta w)``) and the delay
    line to catch up with the command, at least 2."""
    pl = scenario.plant
    tc = 5.0 / (pl.spool_damping * 2 * math.pi * pl.spool_bandwidth) \
        if pl.spool_bandwidth > 0 else 0.0
    return max(2, math.ceil(tc / period) + scenario.controller.delay_samples)


#: The measured channels' initial states, fitted alongside as nuisance parameters.
STATE_KEYS = {"x1": "initial.rod_position", "Pb": "initial.pressure_b",
              "Ps": "initial.pressure_s"}


def nuisance_boxes(record: Record, sigma: dict, segs) -> list[tuple[int, Box]]:
    """``(segment, Box)`` of each segment's initial state: the measured rod position and
    pressures within 20 sigma of their measurement at the segment's start, and (with
    ``x1``) the rod velocity about its estimate (:func:`~.identify_data.velocity_at`)."""
    out = []
    for k, (first, _, lead) in enumerate(segs):
        i = first - lead
        for name, key in STATE_KEYS.items():
            if name in record.y:
                y, w = float(record.y[name][i]), 20.0 * sigma[name]
                lo = max(0.0, y - w) if name != "x1" else y - w
                out.append((k, Box(key, lo, max(y + w, lo + w), False)))
        if "x1" in record.y:
            v = velocity_at(record, i)
            w = max(1e-3, 20.0 * sigma["x1"] / record.period)
            out.append((k, Box("initial.rod_velocity", v - w, v + w, False)))
    return out


@dataclass
class Objective:
    """The residual function of a fit: the replay scenario, the fitted boxes, each
    segment's nuisance boxes (its initial state), the record, the sigmas and the
    segments; every run counted."""

    replay: object
    boxes: list
    record: Record
    sigma: dict
    segs: list
    nuisance: list = field(default_factory=list)
    threads: int | None = None
    runs: int = 0
    _cache: dict = field(default_factory=dict, repr=False)
    _jac: tuple | None = field(default=None, repr=False)

    @property
    def size(self) -> int:
        return len(self.boxes) + len(self.nuisance)

    def config(self, z, k: int):
        """The run of segment ``k`` at ``z`` (the fitted values, then the nuisances)."""
        n = len(self.boxes)
        over = {b.key: float(b.value(zi)) for b, zi in zip(self.boxes, z[:n])}
        first, count, lead = self.segs[k]
        i = first - lead
        if i > 0:
            over.update(start_overrides(self.record, i))
            over["initial.rod_velocity"] = velocity_at(self.record, i)
            over["initial.spool_position"] = float(self.record.u[i - 1])
        for (seg, b), zi in zip(self.nuisance, z[n:]):
            if seg == k:
                over[b.key] = float(b.value(zi))
        over["input.table_start"] = float(self.record.t[i] - self.record.t[0])
        over["simulation.duration"] = (count + lead) * self.record.period
        return apply_overrides(self.replay, over)

    def segment_sim(self, k: int, run) -> dict:
        """``{channel: simulated samples}`` of segment ``k`` (a run stopped by an event
        holds its last value)."""
        first, count, lead = self.segs[k]
        i = first - lead
        tt = self.record.t[first:first + count] - self.record.t[i]
        s = run.series
        return {name: np.interp(tt, s["t"], s[name]) for name in self.record.y}

    def simulated(self, sims) -> dict:
        """The segments' samples joined over the whole record."""
        return {name: np.concatenate([sm[name] for sm in sims]) for name in self.record.y}

    def residual_of(self, sim) -> np.ndarray:
        """Weighted residuals, channel after channel [-]."""
        return np.concatenate([(sim[n] - self.record.y[n]) / self.sigma[n]
                               for n in self.record.y])

    def _sims(self, jobs) -> list[dict]:
        """Run ``(z, segment)`` jobs in one parallel batch; their segments' samples."""
        from ..sim.batch import simulate_many

        runs = simulate_many([self.config(z, k) for z, k in jobs], threads=self.threads)
        self.runs += len(runs)
        return [self.segment_sim(k, run) for (_, k), run in zip(jobs, runs)]

    def segment_sims(self, z) -> list[dict]:
        return self._sims([(z, k) for k in range(len(self.segs))])

    def fun(self, z) -> np.ndarray:
        key = np.asarray(z, dtype=float).tobytes()
        if key not in self._cache:
            sims = self.segment_sims(np.asarray(z, dtype=float))
            self._cache = {key: (sims, self.residual_of(self.simulated(sims)))}
        return self._cache[key][1]

    def jac(self, z) -> np.ndarray:
        """Forward differences: a fitted value's column re-runs every segment, a
        nuisance's only its own segment (the last one kept: the identifiability check
        and the first iteration share it)."""
        z = np.asarray(z, dtype=float)
        if self._jac is not None and self._jac[0] == z.tobytes():
            return self._jac[1]
        r0 = self.fun(z)
        base = self._cache[z.tobytes()][0]
        n = len(self.boxes)
        jobs, where = [], []
        for j in range(self.size):
            h = FD_STEP if z[j] + FD_STEP <= 1.0 else -FD_STEP
            zj = z.copy()
            zj[j] += h
            ks = range(len(self.segs)) if j < n else [self.nuisance[j - n][0]]
            for k in ks:
                jobs.append((zj, k))
                where.append((j, k, h))
        sims = self._sims(jobs)
        J = np.zeros((r0.size, self.size))
        for (j, k, h), sm in zip(where, sims):
            col = list(base)
            col[k] = sm
            J[:, j] = (self.residual_of(self.simulated(col)) - r0) / h
        self._jac = (z.tobytes(), J)
        return J


@dataclass(frozen=True)
class Fit:
    """A fit's result (:func:`fit`).

    Attributes
    ----------
    boxes : list of Box
    values : ndarray
        The fitted parameters [their units].
    intervals : ndarray, shape (n, 2)
        95 % intervals [their units].
    std_unit : ndarray
        Standard errors in the unit box [-].
    correlation : ndarray, shape (n, n)
    cost : float
        Half the sum of the squared weighted residuals [-].
    scale : float
        ``s``, the residuals' RMS in sigmas (about 1 when the sigmas are right) [-].
    residuals : ndarray
        The weighted residuals at the optimum [-].
    simulated : dict
        ``{channel: samples}`` at the optimum [SI].
    starts : list of dict
        Per start: its point, the cost reached, the runs.
    at_bound : list of str
        Keys fitted at an end of their box (their interval is not reliable).
    runs : int
        Simulations made.
    states : list of dict
        The fitted initial states (nuisance parameters): segment, key, value.
    """

    boxes: list
    values: np.ndarray
    intervals: np.ndarray
    std_unit: np.ndarray
    correlation: np.ndarray
    cost: float
    scale: float
    residuals: np.ndarray = field(repr=False)
    simulated: dict = field(repr=False)
    starts: list = field(repr=False)
    at_bound: list
    runs: int
    states: list = field(default_factory=list, repr=False)

    def correlated_pairs(self, limit: float = STRONG_CORRELATION) -> list[tuple[str, str, float]]:
        """Pairs of keys correlated beyond ``limit``: not separately identifiable."""
        n = len(self.boxes)
        return [(self.boxes[i].key, self.boxes[j].key, float(self.correlation[i, j]))
                for i in range(n) for j in range(i + 1, n)
                if abs(self.correlation[i, j]) > limit]


def zero_columns(J, boxes) -> list[str]:
    """The keys whose Jacobian column is zero (below :data:`ZERO_COLUMN` of the largest)."""
    norms = np.linalg.norm(J, axis=0)
    top = float(np.max(norms)) if norms.size else 0.0
    return [b.key for b, nj in zip(boxes, norms) if not nj > ZERO_COLUMN * top or top == 0]


def fit(problem: Objective, scenario, starts: int = 1, seed: int = 0, max_nfev: int = 30,
        progress=None) -> Fit:
    """Fit ``problem``'s boxes (module docstring), the first start at ``scenario``'s
    values.

    Raises
    ------
    NotIdentifiable
        A Jacobian column is zero at the first start or at the optimum.
    """
    from scipy.optimize import least_squares
    from scipy.stats import t as student

    boxes = problem.boxes
    n = len(boxes)
    zn = np.array([b.unit(_start(problem, k, b)) for k, b in problem.nuisance])
    z0 = np.concatenate([[b.unit(float(key_value(scenario, b.key))) for b in boxes], zn])
    zero = zero_columns(problem.jac(z0)[:, :n], boxes)
    if zero:
        raise NotIdentifiable(zero, {k: hint(k, scenario) for k in zero})
    rng = np.random.default_rng(seed)
    points = [z0] + [np.concatenate([rng.uniform(0.0, 1.0, n), zn])
                     for _ in range(max(0, starts - 1))]
    best, tried = None, []
    for i, z in enumerate(points):
        before = problem.runs
        res = least_squares(problem.fun, z, jac=problem.jac, bounds=(0.0, 1.0), method="trf",
                            x_scale=1.0, max_nfev=max_nfev, xtol=XTOL, ftol=FTOL,
                            gtol=1e-8)
        tried.append({"start": [float(b.value(zi)) for b, zi in zip(boxes, z)],
                      "cost": float(res.cost), "runs": problem.runs - before,
                      "status": int(res.status)})
        if best is None or res.cost < best.cost:
            best = res
        if progress is not None:
            progress(i + 1, len(points))
    z = best.x
    J = best.jac  # at the optimum
    zero = zero_columns(J[:, :n], boxes)
    if zero:
        raise NotIdentifiable(zero, {k: hint(k, scenario) for k in zero})
    r = best.fun
    dof = max(1, r.size - problem.size)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)[:n, :n]
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = cov / np.outer(std, std) if np.all(std > 0) else np.eye(n)
    q = float(student.ppf(0.975, dof))
    values = np.array([float(b.value(zi)) for b, zi in zip(boxes, z)])
    intervals = np.empty((n, 2))
    for j, b in enumerate(boxes):
        if b.log:
            w = q * std[j] * math.log(b.hi / b.lo)
            intervals[j] = values[j] * math.exp(-w), values[j] * math.exp(w)
        else:
            w = q * std[j] * (b.hi - b.lo)
            intervals[j] = values[j] - w, values[j] + w
    at_bound = [b.key for b, zi in zip(boxes, z) if zi < 1e-6 or zi > 1 - 1e-6]
    problem.fun(z)
    sim = problem.simulated(problem._cache[z.tobytes()][0])
    states = [{"segment": k, "key": b.key, "value": float(b.value(zi))}
              for (k, b), zi in zip(problem.nuisance, z[n:])]
    return Fit(boxes=boxes, values=values, intervals=intervals, std_unit=std,
               correlation=corr, cost=float(best.cost), scale=math.sqrt(s2), residuals=r,
               simulated=sim, starts=tried, at_bound=at_bound, runs=problem.runs,
               states=states)


def _start(problem: Objective, k: int, box: Box) -> float:
    """The measured (or estimated) initial state a nuisance starts from."""
    first, _, lead = problem.segs[k]
    i = first - lead
    if box.key == "initial.rod_velocity":
        return velocity_at(problem.record, i)
    name = {v: n for n, v in STATE_KEYS.items()}[box.key]
    return float(problem.record.y[name][i])


__all__ = ["FD_STEP", "ZERO_COLUMN", "STRONG_CORRELATION", "BOX_FACTOR", "LOG_KEYS", "HINTS",
           "NotIdentifiable", "hint", "Box", "parse_fit", "segments", "lead_in", "STATE_KEYS",
           "nuisance_boxes", "Objective", "Fit", "zero_columns", "fit"]
