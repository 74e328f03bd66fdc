"""A sweep expanded: its labelled run array, its chunks, and the check of every point.

The runs of a sweep form an array with the dimensions ``controller``, each grid key in
the spec's order, ``sample`` (with a ``[random]`` table) and ``seed``. A run is one
index into it: its controller's switches, its grid values, its sample's draws and its
seed applied to the base scenario by the one override applier
(:func:`hydroknee.scenario.apply_overrides`).

Chunks are blocks of that array, filled from the last dimension: a chunk holds up to
``spec.chunk`` runs of one controller and one grid point (unless a whole dimension fits
in it). A chunk is the unit of work (one call of :func:`hydroknee.sim.batch.simulate_many`,
in this process or in one Dask task) and of storage (one chunk of every array of the
Zarr store), so writing a chunk never touches another chunk's files.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator

import numpy as np

from ..params import Config
from ..scenario import Problem, apply_overrides, for_law, resolve
from ..validation import check, split
from . import distributions as D
from .spec import SweepError, SweepSpec, parse

#: The dimensions every sweep has, before and after the grid keys and ``sample``.
CONTROLLER, SAMPLE, SEED = "controller", "sample", "seed"


def _plain(value):
    """A numpy scalar as the Python value a scenario key takes."""
    if isinstance(value, np.generic):
        return value.item()
    return value


class SweepPlan:
    """The expansion of a :class:`~hydroknee.sweep.spec.SweepSpec`.

    Parameters
    ----------
    spec : SweepSpec

    Attributes
    ----------
    spec : SweepSpec
    samples : dict
        Random key -> its ``spec.random.samples`` draws (ndarray).
    dims : tuple of str
        ``("controller", *grid keys, "sample", "seed")`` (``sample`` only with
        ``[random]``).
    shape : tuple of int
    chunk_shape : tuple of int
        Extent of a chunk along each dimension.
    """

    def __init__(self, spec: SweepSpec):
        self.spec = spec
        rnd = spec.random
        self.samples = ({k: D.draw(d, rnd.samples, rnd.seed, k)
                         for k, d in rnd.parameters.items()} if rnd else {})
        for k, v in self.samples.items():
            if v.dtype == object:  # a choice: give the coordinate a plain dtype
                self.samples[k] = np.asarray(v.tolist())
        self.dims = (CONTROLLER, *spec.grid, *((SAMPLE,) if rnd else ()), SEED)
        self.shape = (len(spec.controllers), *(len(v) for v in spec.grid.values()),
                      *((rnd.samples,) if rnd else ()), len(spec.seeds))
        self.chunk_shape = chunk_shape(self.shape, spec.chunk)
        self._configs: dict | None = None

    def __getstate__(self):  # the per-controller configurations are rebuilt where used
        state = dict(self.__dict__)
        state["_configs"] = None
        return state

    # ---- the run array ------------------------------------------------------------------
    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return math.prod(self.shape)

    @property
    def chunk_grid(self) -> tuple[int, ...]:
        """Number of chunks along each dimension."""
        return tuple(-(-n // c) for n, c in zip(self.shape, self.chunk_shape))

    @property
    def n_chunks(self) -> int:
        """Number of chunks."""
        return math.prod(self.chunk_grid)

    def coords(self) -> dict[str, np.ndarray]:
        """Coordinate values of every dimension."""
        out = {CONTROLLER: np.asarray(self.spec.controllers)}
        for k, v in self.spec.grid.items():
            out[k] = np.asarray(v)
        if self.spec.random:
            out[SAMPLE] = np.arange(self.spec.random.samples)
        out[SEED] = np.asarray(self.spec.seeds, dtype=np.int64)
        return out

    def region(self, chunk: int) -> tuple[slice, ...]:
        """The block of the run array that chunk ``chunk`` covers."""
        pos = np.unravel_index(chunk, self.chunk_grid)
        return tuple(slice(int(p) * c, min((int(p) + 1) * c, n))
                     for p, c, n in zip(pos, self.chunk_shape, self.shape))

    def chunk_runs(self, chunk: int) -> int:
        """Number of runs in chunk ``chunk``."""
        return math.prod(s.stop - s.start for s in self.region(chunk))

    def indices(self, chunk: int) -> Iterator[tuple[int, ...]]:
        """Indices of the runs of a chunk, in C order (the order of its arrays)."""
        reg = self.region(chunk)
        for local in np.ndindex(*(s.stop - s.start for s in reg)):
            yield tuple(s.start + i for s, i in zip(reg, local))

    def point(self, index: tuple[int, ...]) -> tuple[str, dict, int]:
        """``(controller, overrides, seed)`` of the run at ``index``: the overrides are
        its grid values and its sample's draws, as dotted keys."""
        spec = self.spec
        controller = spec.controllers[index[0]]
        overrides = {k: _plain(v[i]) for (k, v), i in zip(spec.grid.items(), index[1:])}
        if spec.random:
            s = index[1 + len(spec.grid)]
            overrides.update({k: _plain(v[s]) for k, v in self.samples.items()})
        return controller, overrides, int(spec.seeds[index[-1]])

    def base_config(self, controller: str) -> Config:
        """The base scenario with ``controller``'s switches, as a configuration."""
        if self._configs is None:
            self._configs = {c: self.spec.base.with_controller(c)
                             for c in self.spec.controllers}
        return self._configs[controller]

    def config(self, index: tuple[int, ...]) -> Config:
        """The configuration of the run at ``index``."""
        controller, overrides, seed = self.point(index)
        base = self.base_config(controller)  # the keys of its law's table only
        return apply_overrides(base, {**for_law(overrides, base.controller.kind),
                                      "simulation.seed": seed})

    def chunk_configs(self, chunk: int) -> tuple[list[Config], list[str]]:
        """Configurations and controller names of a chunk's runs, in C order."""
        configs, names = [], []
        for index in self.indices(chunk):
            configs.append(self.config(index))
            names.append(self.spec.controllers[index[0]])
        return configs, names

    def describe(self) -> str:
        """``3 controllers x 2 plant.valve_gain x 200 samples x 100 seeds = 120000 runs``."""
        parts = [f"{n} {d}{'s' if d in (CONTROLLER, SAMPLE, SEED) and n != 1 else ''}"
                 for d, n in zip(self.dims, self.shape)]
        return " x ".join(parts) + f" = {self.n_runs} runs"


def chunk_shape(shape: tuple[int, ...], target: int) -> tuple[int, ...]:
    """Block shape of at most ``target`` runs (at least one), filled from the last
    dimension: the last dimensions are taken whole while they fit, the next one in equal
    parts (``ceil(n / ceil(n / room))``), the rest one at a time."""
    out = [1] * len(shape)
    room = max(1, int(target))
    for d in range(len(shape) - 1, -1, -1):
        n = max(1, shape[d])
        take = n if n <= room else -(-n // -(-n // room))  # equal parts of at most room
        out[d] = take
        room //= take
        if take < n or room <= 1:
            break
    return tuple(out)


# ---- checking every point ---------------------------------------------------------------

def _label(plan: SweepPlan, grid_point: dict, sample: int | None) -> str:
    parts = []
    if grid_point:
        parts.append("grid point " + ", ".join(f"{k}={v!r}" for k, v in grid_point.items()))
    if sample is not None:
        parts.append(f"sample {sample}")
    return ", ".join(parts) or "the base scenario"


def check_points(plan: SweepPlan, strict: bool = False,
                 progress: Callable[[int, int], None] | None = None
                 ) -> tuple[list[Problem], list[Problem]]:
    """Check every draw and every (grid point, sample) of a sweep, for its controllers.

    Each draw is checked as a value of its key (range, type); each combination of a
    grid point and a sample is resolved on the base scenario and checked across fields
    (:func:`hydroknee.validation.check`) for every controller of the spec. Seeds do not
    change what is valid, so they are not combined.

    Returns
    -------
    (errors, warnings)
        Every error names its point. A warning found at many points is listed once,
        with the number of points and the first of them.
    """
    spec = plan.spec
    errors: list[Problem] = []
    warned: dict[tuple, list] = {}
    n_samples = spec.random.samples if spec.random else 0
    bad_samples: set[int] = set()
    for key, values in plan.samples.items():
        seen: dict = {}
        for i, v in enumerate(values):
            v = _plain(v)
            if repr(v) not in seen:
                seen[repr(v)] = resolve(None, {key: v}, base=spec.base, any_law=True).problems
            if seen[repr(v)]:
                bad_samples.add(i)
                errors += [p.within(f"sample {i}") for p in seen[repr(v)]]
    grid_points = [dict(zip(spec.grid, combo)) for combo in
                   _product(list(spec.grid.values()))]
    samples = range(n_samples) if n_samples else [None]
    total = len(grid_points) * len(samples)
    done = 0
    for gp in grid_points:
        for s in samples:
            done += 1
            if s in bad_samples:
                continue
            overrides = dict(gp)
            if s is not None:
                overrides.update({k: _plain(v[s]) for k, v in plan.samples.items()})
            res = resolve(None, overrides, base=spec.base, any_law=True)  # per-law keys
            errs, warns = split(check(res.scenario, list(spec.controllers),
                                      invalid=res.invalid), strict)
            label = _label(plan, gp, s)
            errors += [p.within(label) for p in res.problems + errs]
            for w in warns:
                entry = warned.setdefault(_warning_shape(w), [w, 0, label])
                entry[1] += 1
            if progress is not None and (done % 200 == 0 or done == total):
                progress(done, total)
    warnings = [w.within(label if n == 1 else f"at {n} points, first {label}, whose "
                         "numbers these are")
                for w, n, label in warned.values()]
    return errors, warnings


#: A number in a warning's text (a point's own resonance, limit, ...).
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _warning_shape(w: Problem) -> tuple:
    """What makes two points' warnings one: the key, its value, and the reason and the
    allowed range with their numbers left out (a draw of the load moves the resonance a
    spool warning quotes); the first point's warning stands for them, with its numbers."""
    return (w.key, repr(w.value), w.severity, _NUMBER.sub("#", w.reason),
            _NUMBER.sub("#", w.allowed))


def _product(lists: list[tuple]) -> Iterator[tuple]:
    import itertools

    return itertools.product(*lists)


def load(path=None, *, text: str | None = None, strict: bool | None = None,
         overrides: dict | None = None,
         progress: Callable[[int, int], None] | None = None) -> tuple[SweepPlan, list[Problem]]:
    """Parse, expand and check a sweep spec: the one entry of ``sweep check`` and
    ``sweep run``.

    Parameters
    ----------
    path, text
        The spec file, or its text.
    strict : bool, optional
        Warnings are errors (default: the base scenario's ``validation.strict``).
    overrides : dict, optional
        Dotted-key overrides of the base scenario.
    progress : callable, optional
        ``progress(points_checked, points_total)``.

    Returns
    -------
    (SweepPlan, list of Problem)
        The plan and its warnings.

    Raises
    ------
    SweepError
        With every problem of the spec, its values and its points.
    """
    spec, problems = parse(path, text=text, overrides=overrides)
    if spec is None or problems:
        raise SweepError(problems)
    strict = bool(strict) or spec.strict
    plan = SweepPlan(spec)
    errors, warnings = check_points(plan, strict, progress)
    if errors:
        raise SweepError(errors, warnings)
    return plan, warnings


__all__ = ["SweepPlan", "chunk_shape", "check_points", "load", "CONTROLLER", "SAMPLE", "SEED"]
