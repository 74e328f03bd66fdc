"""The control laws of hydroknee, each declared once in its own module
(:class:`~hydroknee.control.declaration.Law`), collected here.

Everything that needs to know the laws reads this module: ``controller.kind``'s choices
and the ``[controller.<law>]`` tables (:mod:`hydroknee.params`), the named controllers,
the parameter vector's packing (:mod:`hydroknee.sim.packing`), validation's sampled-loop
check, the fair search's boxes, and the figures' styles. Adding a law is its module
(ending with its ``LAW``), one line in :data:`LAWS` below, its slots in
:mod:`hydroknee.layout` and its branch in
:func:`hydroknee.control.law.law_sample` (the compiled dispatch; see
:mod:`hydroknee.control.declaration` for why it is an if-chain).
"""

from __future__ import annotations

from . import ladrc, law, open_loop, pid, python_law, smc
from .. import layout as L
from .declaration import Law, Style

#: Every law, by its ``controller.kind``, in the order they are listed everywhere.
LAWS: dict[str, Law] = {x.kind: x for x in (law.LAW, pid.LAW, ladrc.LAW, smc.LAW,
                                              python_law.LAW)}

if {k: x.code for k, x in LAWS.items()} != L.CONTROLLER_KINDS:
    raise ImportError("the laws' codes differ from hydroknee.layout.CONTROLLER_KINDS")

#: The six controllers of the paper's study (the backstepping law's switch sets).
STUDY_CONTROLLERS: dict[str, dict[str, bool]] = law.STUDY_CONTROLLERS

#: Every named feedback controller, name -> its ``controller.*`` switches (``kind``
#: included), law by law.
FEEDBACK_CONTROLLERS: dict[str, dict[str, object]] = {
    name: dict(switches) for x in LAWS.values() for name, switches in x.controllers.items()}

#: The named controllers the paper's law is compared with (docs/comparison.md): every
#: feedback controller outside the study.
BASELINES: dict[str, dict[str, object]] = {
    name: switches for name, switches in FEEDBACK_CONTROLLERS.items()
    if name not in STUDY_CONTROLLERS}

#: Every named controller: the feedback ones (``open_loop = False``) and the open-loop
#: controller (:data:`hydroknee.control.open_loop.CONTROLLERS`).
ALL_CONTROLLERS: dict[str, dict[str, object]] = {
    **{name: dict(switches, open_loop=False) for name, switches in FEEDBACK_CONTROLLERS.items()},
    **open_loop.CONTROLLERS,
}

#: How each named controller is drawn.
STYLES: dict[str, Style] = {
    **{name: style for x in LAWS.values() for name, style in x.styles.items()},
    **open_loop.STYLES,
}

#: The controllers the fair comparison tunes, law by law.
FAIR_CONTROLLERS: tuple[str, ...] = tuple(name for x in LAWS.values() for name in x.fair)


def law_of(name: str) -> Law:
    """The law a named controller runs.

    Raises
    ------
    KeyError
        For a name that is not a named controller (:data:`ALL_CONTROLLERS`).
    """
    return LAWS[str(ALL_CONTROLLERS[name]["kind"])]


def sampled_laws() -> tuple[str, ...]:
    """The kinds that run only under sampled-data control."""
    return tuple(k for k, x in LAWS.items() if x.sampled_only)


def is_import_path(name: str) -> bool:
    """Whether a controller's name is a user law's import path (``package.module:Class``:
    a name with a colon), not a named controller."""
    return ":" in str(name)


def import_path_ok(path: str) -> bool:
    """Whether ``path`` has the form ``package.module:Class`` (dotted identifiers, one
    colon, a class name)."""
    module, colon, cls = str(path).partition(":")
    return bool(colon and module and cls.isidentifier()
                and all(part.isidentifier() for part in module.split(".")))


def user_law_overrides(path: str) -> dict[str, object]:
    """The ``controller.*`` overrides that run the user's law at ``path``: its kind and
    path, with the switches of :data:`hydroknee.control.python_law.USER_LAW`."""
    return {"controller.python.path": path,
            **{f"controller.{k}": v for k, v in python_law.USER_LAW.items()}}


__all__ = ["is_import_path", "import_path_ok", "user_law_overrides", "LAWS", "STUDY_CONTROLLERS", "FEEDBACK_CONTROLLERS", "BASELINES",
           "ALL_CONTROLLERS", "STYLES", "FAIR_CONTROLLERS", "law_of", "sampled_laws"]
