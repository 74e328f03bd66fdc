"""The control laws of hydroknee, each declared once in its own module
(:class:`~hydroknee.control.declaration.Law`), collected here.

Everything that needs to know the laws reads this module: ``controller.kind``'s choices
and codes and the ``[controller.<law>]`` tables (:mod:`hydroknee.params`), the named
controllers, the parameter vector's packing (:mod:`hydroknee.sim.packing`), the laws'
states (the initial state, the log and a run's columns, :data:`STATE_COLUMNS`),
validation's sampled-loop check and the laws' own checks
(:mod:`hydroknee.validation.registry`), the fair search's boxes, the figures' styles, and the compiled
dispatch (:mod:`hydroknee.control.dispatch`, written from here by
``python tools/dispatch.py``). A law is found by its module: every module of
:mod:`hydroknee.control` that defines ``LAW`` is one, listed in the order of the laws'
codes. Adding a law is its module, its test and a run of that script.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil
import zlib

from . import law, open_loop, python_law
from .python_law import import_path_ok, is_import_path
from .declaration import Law, State, Style

#: The modules of the package that are not laws (the dispatch is written from the laws,
#: so it cannot be read to find them).
_NOT_LAWS = frozenset({"declaration", "dispatch", "registry"})


def _declared_laws() -> list[Law]:
    """Every module's ``LAW``, in the order of their codes; codes are unique."""
    laws = []
    for info in pkgutil.iter_modules(importlib.import_module(__package__).__path__):
        if info.name in _NOT_LAWS:
            continue
        found = getattr(importlib.import_module(f"{__package__}.{info.name}"), "LAW", None)
        if isinstance(found, Law):
            laws.append(found)
    laws.sort(key=lambda x: x.code)
    codes = [x.code for x in laws]
    if len(set(codes)) != len(codes) or len({x.kind for x in laws}) != len(laws):
        raise ImportError("two laws declare one code or kind: "
                          + ", ".join(f"{x.kind}={x.code}" for x in laws))
    if codes[:1] != [0]:
        raise ImportError("no law declares code 0, the law a zero parameter vector selects")
    return laws


#: Every law, by its ``controller.kind``, in the order of their codes.
LAWS: dict[str, Law] = {x.kind: x for x in _declared_laws()}

#: The law tables of ``[controller]``: ``[controller.<kind>]`` for each law with a record.
LAW_TABLES: tuple[str, ...] = tuple(k for k, x in LAWS.items() if x.record is not None)

#: The columns the laws' logged states add to a run's series, ``<kind>.<state>`` ->
#: its declaration (:attr:`hydroknee.control.declaration.State.logged`).
STATE_COLUMNS: dict[str, State] = {name: x for law in LAWS.values()
                                   for name, x in law.columns().items()}

#: ``controller.kind`` -> the law's value of ``p[CTRL_KIND]``.
CONTROLLER_KINDS: dict[str, int] = {k: x.code for k, x in LAWS.items()}

#: The six controllers of the paper's study (the backstepping law's switch sets, which
#: the study's figures and claims name).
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

def switch_keys(switches) -> dict[str, object]:
    """The ``[controller]`` keys, dotted from ``controller.``, that select a named
    controller's switches (an entry of :data:`ALL_CONTROLLERS`): ``kind``, ``open_loop``
    and ``deadband_inverse`` as they are, the backstepping law's switches
    (:data:`hydroknee.control.law.SWITCHES`) as keys of its table
    ``backstepping.<switch>`` where the controller runs that law; another law has none of
    them (each is ``False`` in its set) and none is given.

    Raises
    ------
    ValueError
        A set that turns a backstepping switch on for another law.
    """
    kind = str(switches["kind"])
    out: dict[str, object] = {}
    for key, value in switches.items():
        if key not in law.SWITCHES:
            out[key] = value
        elif kind == "backstepping":
            out[f"backstepping.{key}"] = value
        elif value:
            raise ValueError(f"{key} = true: a switch of the backstepping law, which the "
                             f"{kind} law does not have")
    return out


def law_table_of(key: str) -> str | None:
    """The law whose table ``[controller.<kind>]`` holds the dotted key ``key``
    (``controller.pid.kp`` -> ``pid``), else ``None`` (a key every law shares, or one of
    another section)."""
    parts = key.strip().split(".")
    if len(parts) > 2 and parts[0] == "controller" and parts[1] in LAW_TABLES:
        return parts[1]
    return None


def has_switches(controller, switches) -> bool:
    """Whether the ``[controller]`` record ``controller`` has a named controller's
    ``switches`` (:func:`switch_keys`)."""
    return all(functools.reduce(getattr, key.split("."), controller) == value
               for key, value in switch_keys(switches).items())


#: How each named controller is drawn.
STYLES: dict[str, Style] = {
    **{name: style for x in LAWS.values() for name, style in x.styles.items()},
    **open_loop.STYLES,
}

#: The controllers the fair comparison tunes, law by law.
FAIR_CONTROLLERS: tuple[str, ...] = tuple(name for x in LAWS.values() for name in x.fair)


#: Colours of users' laws (named by their import paths), none of them a built-in's.
USER_COLOURS: tuple[str, ...] = ("#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173",
                                 "#3182bd")


def style_of(name: str) -> Style:
    """How a controller is drawn: a named controller's declared :class:`Style`; a user's
    law in a colour of :data:`USER_COLOURS` that depends on its name alone (its
    CRC-32), solid, labelled with its class and module (a plugin's law: its name).

    Raises
    ------
    KeyError
        For a name that is neither a named controller nor an import path.
    """
    if name in STYLES:
        return STYLES[name]
    if not is_user_law(name):
        raise KeyError(name)
    colour = USER_COLOURS[zlib.crc32(name.encode()) % len(USER_COLOURS)]
    if not is_import_path(name):  # a plugin's law: its registered name
        return Style(colour, name, "-")
    module, _, cls = name.partition(":")
    return Style(colour, f"{cls} ({module})", "-")


def law_of(name: str) -> Law:
    """The law a named controller runs.

    Raises
    ------
    KeyError
        For a name that is not a named controller (:data:`ALL_CONTROLLERS`).
    """
    return LAWS[str(ALL_CONTROLLERS[name]["kind"])]


def law_kind(name: str) -> str:
    """The law a controller's name runs: its named controller's ``kind``, ``python`` for
    a user's law; ``""`` for an unknown name."""
    if is_user_law(name):
        return "python"
    return str(ALL_CONTROLLERS.get(str(name), {}).get("kind", ""))


def sampled_laws() -> tuple[str, ...]:
    """The kinds that run only under sampled-data control."""
    return tuple(k for k, x in LAWS.items() if x.sampled_only)


#: The entry-point group under which an installed package registers its laws by plain
#: names (``[project.entry-points."hydroknee.controllers"] mylaw = "pkg.mod:MyLaw"``).
ENTRY_POINT_GROUP = "hydroknee.controllers"


@functools.cache
def plugin_laws() -> dict[str, str]:
    """Name -> import path of each law an installed package registers under
    :data:`ENTRY_POINT_GROUP`, read once per process (``plugin_laws.cache_clear()``
    reads them again). A name a built-in controller has, or a value that is not of the
    form ``package.module:Class``, is left out: the built-in name runs the built-in law."""
    from importlib.metadata import entry_points

    out: dict[str, str] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name not in ALL_CONTROLLERS and import_path_ok(ep.value):
            out.setdefault(ep.name, ep.value)
    return out


def is_user_law(name: str) -> bool:
    """Whether a controller's name runs a user's law: an import path
    (:func:`is_import_path`) or a plain name registered by a plugin
    (:func:`plugin_laws`)."""
    return is_import_path(name) or str(name) in plugin_laws()


def names_user_law(name: str) -> bool:
    """Whether ``name`` names a user's law that can run as it is given: an import path of
    the form ``package.module:Class`` (:func:`import_path_ok`) or a plugin's name
    (:func:`plugin_laws`). :func:`is_user_law` also answers for a malformed path, which
    validation then refuses by its key."""
    return import_path_ok(name) or str(name) in plugin_laws()


def user_law_path(name: str) -> str | None:
    """The import path a controller's name runs: the name itself where it is an import
    path, a plugin's registered path for its name, else ``None`` (a built-in
    controller or an unknown name)."""
    name = str(name)
    return name if is_import_path(name) else plugin_laws().get(name)


def user_law_overrides(name: str) -> dict[str, object]:
    """The ``controller.*`` overrides that run the user's law ``name`` (an import path,
    or a plugin's name, :func:`user_law_path`): its kind and path, with the switches of
    :data:`hydroknee.control.python_law.USER_LAW`."""
    path = user_law_path(name) or name
    return {"controller.python.path": path,
            **{f"controller.{k}": v for k, v in switch_keys(python_law.USER_LAW).items()}}


__all__ = ["LAW_TABLES", "law_kind", "switch_keys", "has_switches", "law_table_of", "CONTROLLER_KINDS", "STATE_COLUMNS", "USER_COLOURS", "style_of", "ENTRY_POINT_GROUP", "plugin_laws",
           "is_user_law", "names_user_law", "user_law_path", "is_import_path", "import_path_ok",
           "user_law_overrides", "LAWS", "STUDY_CONTROLLERS", "FEEDBACK_CONTROLLERS", "BASELINES",
           "ALL_CONTROLLERS", "STYLES", "FAIR_CONTROLLERS", "law_of", "sampled_laws"]
