"""What a control law declares about itself, once, in its own module.

Each law module of :mod:`hydroknee.control` ends with one :class:`Law`; the registry
(:mod:`hydroknee.control.registry`) collects them, and everything that needs to know the
laws reads the registry: the choices of ``controller.kind`` and the ``[controller.<law>]``
tables (:mod:`hydroknee.params`), the named controllers, the packing of the law's
parameters (:mod:`hydroknee.sim.packing`), validation's sampled-loop check
(:mod:`hydroknee.validation.laws`), the fair search's box (:mod:`hydroknee.experiments.tuning.fair`)
and the figures' styles (:mod:`hydroknee.experiments.plotting`).

A law also declares what it keeps between samples (:class:`State`, :attr:`Law.states`:
names, units, slots in the controller's block of the state vector from
:data:`hydroknee.layout.X_LAW0`, initial values, which are logged), which
:func:`hydroknee.sim.packing.initial_state`, the log
(:func:`hydroknee.sim.accounting.log_row`) and a run's columns
(:func:`hydroknee.sim.results.run_columns`: ``<kind>.<state>``) read, and its own
cross-field checks (:attr:`Law.checks`, :class:`hydroknee.problems.Check` records),
which validation's registry (:mod:`hydroknee.validation.registry`) runs at their stage
for the laws the selected controllers run. The records a check returns and is
(:class:`hydroknee.problems.Problem`, :class:`~hydroknee.problems.Check`) live in a leaf
below the laws, so that a law imports neither the analysis nor validation.

The compiled dispatch, :func:`hydroknee.control.dispatch.law_sample`, is an if-chain on
``p[CTRL_KIND]`` (the law's :attr:`Law.code`) written from the declarations by
``python tools/dispatch.py``: numba compiles a call through a branch on a constant into
a direct call, and a function table would have to be a first-class function type, which
numba calls indirectly and cannot inline. A law's own slots are its module's names from
:data:`hydroknee.layout.LAW0` on; :attr:`Law.pack` fills them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..layout import LAW_WIDTH
from ..problems import Check


@dataclass(frozen=True)
class LoopGain:
    """The position loop's gain of a sampled law, checked against the sampled loop
    ``e[n+1] = e[n] - kT e[n-d]`` by :mod:`hydroknee.validation.laws`.

    Attributes
    ----------
    key : str
        The dotted key the problem names (the gain a user lowers).
    value : callable
        ``value(controller) -> float``: that key's value.
    rate : callable
        ``rate(controller) -> float``: the loop gain k [1/s].
    what : str
        How the loop gain is made of the keys (for the message).
    requirement : callable
        ``requirement(controller, limit) -> str``: what ``key`` must satisfy when the
        loop gain must stay below ``limit`` [1/s].
    depends : tuple of str
        Keys besides the sample period, the delay and ``key`` the verdict depends on.
    """

    key: str
    value: Callable[[Any], float]
    rate: Callable[[Any], float]
    what: str
    requirement: Callable[[Any, float], str]
    depends: tuple[str, ...] = ()


@dataclass(frozen=True)
class State:
    """One of a law's states: what it keeps between samples in the state vector ``X``.

    Every law's states sit in the controller's block of ``X``, from
    :data:`hydroknee.layout.X_LAW0` on (the plant's states come first); only one law
    runs in a run, so the laws' states may share slots, as the laws' parameters share
    ``p[LAW0:]``. The law's module names each index (``X_LAW0 + slot``); nothing outside
    it does.

    Attributes
    ----------
    name : str
        Its name: a logged state is the column ``<kind>.<name>`` of a run's series.
    unit : str
        Its SI unit.
    slot : int
        Its first slot, relative to :data:`hydroknee.layout.X_LAW0`.
    description : str
        What it is (the column's description).
    initial : float or callable
        Its initial value, or ``initial(config, x0) -> float`` of the configuration and
        the initial rod position ``x0`` [m].
    count : int or callable
        How many slots it takes (an array such as the network's weights):
        a number, or ``count(controller) -> int`` of the ``[controller]`` record.
    logged : bool
        Whether a run logs it: the column ``<kind>.<name>`` (SI unit :attr:`unit`),
        the value after the sample at the row's time; only a state of one slot.
    """

    name: str
    unit: str
    slot: int
    description: str
    initial: float | Callable[[Any, float], float] = 0.0
    count: int | Callable[[Any], int] = 1
    logged: bool = False

    def size(self, controller) -> int:
        """How many slots it takes under ``controller`` (the ``[controller]`` record)."""
        return self.count(controller) if callable(self.count) else int(self.count)

    def value(self, config, x0: float) -> float:
        """Its initial value for ``config`` with the initial rod position ``x0`` [m]."""
        return float(self.initial(config, x0)) if callable(self.initial) \
            else float(self.initial)


@dataclass(frozen=True)
class Style:
    """How a named controller is drawn: matplotlib colour, legend label, line style."""

    colour: str
    label: str
    dashes: str = "-"


@dataclass(frozen=True)
class Law:
    """One control law family, as the rest of the package sees it.

    Attributes
    ----------
    kind : str
        Its value of ``controller.kind``.
    code : int
        Its value of ``p[CTRL_KIND]``, unique among the laws; the laws are listed in the
        order of their codes (:data:`hydroknee.control.registry.CONTROLLER_KINDS`).
    slots : int
        How many slots of the parameter vector it uses, from
        :data:`hydroknee.layout.LAW0` on (its module names them); at most
        :data:`hydroknee.layout.LAW_WIDTH`.
    summary : str
        One line for the key table and ``controller.kind``'s description.
    module : str
        The module that implements it.
    record : type or None
        Its parameter record, the scenario table ``[controller.<kind>]`` (a
        :class:`hydroknee.fields.Record`), which a scenario gives only while
        ``controller.kind`` names this law (a discriminated union on the law's name);
        ``None`` for a law without parameters of its own.
    controllers : mapping
        The named controllers it runs, name -> the ``controller.*`` switches that select
        them (``kind`` included), in the order they are listed everywhere.
    styles : mapping
        Name -> :class:`Style` for each of :attr:`controllers`.
    pack : callable
        ``pack(controller, T) -> {slot: value}``: its own entries of the parameter
        vector (slots ``LAW0`` to ``LAW0 + slots - 1``), from the ``[controller]`` record and the sample period ``T`` [s] (0 under
        continuous control).
    sample : callable
        Its compiled sample function, called by the compiled dispatch
        :func:`hydroknee.control.dispatch.law_sample` with the arguments its parameter
        names ask for, among ``t, x1d, dx1d, ddx1d, x1m, x2m, Pbm, Psm, X, S, p``.
    barrier : bool
        Whether it has the barrier Lyapunov function: ``controller.backstepping.barrier`` then sets
        the shared switch :data:`hydroknee.layout.BLF`, and the run stops at
        ``|z1| >= kb``.
    sampled_only : bool
        Whether it runs only under sampled-data control (``controller.sample_period > 0``).
    loop_gain : LoopGain or None
        Its position loop's gain for validation's sampled-loop check.
    search_box : mapping or None
        The fair search's box: dotted key -> (log10 lower, log10 upper); ``None`` where
        the box is the plant presets' own search box (the backstepping law).
    search_start : mapping or None
        The fair search's starting point, dotted key -> value.
    fair : tuple of str
        The named controllers of :attr:`controllers` the fair comparison tunes.
    states : tuple of State
        What it keeps between samples in the state vector, in the order of their slots
        (:class:`State`); the registry checks that they do not overlap.
    checks : tuple of Check
        Its own cross-field checks (:class:`hydroknee.problems.Check`: a name, the keys
        it reads and ``run(context) -> list of Problem``), run by validation's registry
        (:mod:`hydroknee.validation.registry`) at the place :attr:`Check.stage` names
        when one of the selected controllers runs this law.
    """

    kind: str
    code: int
    slots: int
    summary: str
    module: str
    record: type | None
    controllers: Mapping[str, Mapping[str, object]]
    styles: Mapping[str, Style]
    pack: Callable[[Any, float], Mapping[int, float]]
    sample: Callable | None = None
    sampled_only: bool = True
    barrier: bool = False
    loop_gain: LoopGain | None = None
    search_box: Mapping[str, tuple[float, float]] | None = None
    search_start: Mapping[str, float] | None = None
    fair: tuple[str, ...] = field(default=())
    states: tuple[State, ...] = ()
    checks: tuple[Check, ...] = ()

    def __post_init__(self):
        if not 0 <= self.slots <= LAW_WIDTH:
            raise ValueError(f"law {self.kind!r}: {self.slots} slots, the law's slice holds "
                             f"0 to {LAW_WIDTH} (hydroknee.layout.LAW_WIDTH)")
        missing = set(self.controllers) - set(self.styles)
        if missing:
            raise ValueError(f"law {self.kind!r}: no style for {sorted(missing)}")
        if not set(self.fair) <= set(self.controllers):
            raise ValueError(f"law {self.kind!r}: fair names {self.fair} it does not run")
        names = [x.name for x in self.states]
        if len(set(names)) != len(names):
            raise ValueError(f"law {self.kind!r}: two states named alike in {names}")
        fixed = [x for x in self.states if not callable(x.count)]
        taken = [i for x in fixed for i in range(x.slot, x.slot + x.count)]
        if len(set(taken)) != len(taken) or any(i < 0 for i in taken):
            raise ValueError(f"law {self.kind!r}: its states' slots overlap or are "
                             f"negative: {[(x.name, x.slot) for x in self.states]}")
        arrays = [x for x in self.states if callable(x.count)]
        if len(arrays) > 1 or (arrays and taken and max(taken) >= arrays[0].slot):
            raise ValueError(f"law {self.kind!r}: one state of variable size at most, "
                             "after the others")
        if any(x.logged and callable(x.count) for x in self.states):
            raise ValueError(f"law {self.kind!r}: only a state of one slot is logged")
        logged = [x.slot for x in self.states if x.logged]
        if logged and logged != list(range(logged[0], logged[0] + len(logged))):
            raise ValueError(f"law {self.kind!r}: its logged states take consecutive "
                             f"slots (the log keeps one run of them), not {logged}")

    def logged_states(self) -> tuple[State, ...]:
        """Its logged states, in the order of their slots (consecutive)."""
        return tuple(x for x in self.states if x.logged)

    def columns(self) -> dict[str, State]:
        """The columns its logged states add to a run's series, name -> state."""
        return {f"{self.kind}.{x.name}": x for x in self.logged_states()}

    def state(self, name: str) -> State:
        """Its state ``name``.

        Raises
        ------
        KeyError
            For a name it does not declare.
        """
        for x in self.states:
            if x.name == name:
                return x
        raise KeyError(f"law {self.kind!r} has no state {name!r}; it has "
                       f"{[x.name for x in self.states]}")


__all__ = ["Law", "LoopGain", "State", "Style"]
