"""A user's control law written in Python: its place in the compiled loop.

A user's law (``controller.kind = "python"``, docs/your-controller.md) is a Python class
named by its import path in the ``[controller.python]`` table. The simulator calls it
once per sample, outside the compiled kernel (:mod:`hydroknee.sim.python_loop`), or, for
a law with a numba-compiled ``step_array``, from a compiled loop
(:mod:`hydroknee.sim.compiled_law`), and writes its command into the sampler state
``S[S_UCMD]`` before the kernel integrates the next sample period. Inside the kernel, :func:`python_law_sample` takes the place of a
built-in law's sample function: it passes that command on to the delay line and keeps
the sampler's bookkeeping (the measured position for the next difference, the velocity
the sensor provided, the sample count) exactly as the built-in laws do. Everything
else, the sensor model, the delay line, the plant, the metrics, the events and the log,
is the built-in loop's own.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, field_validator

from .._jit import kernel
from ..fields import Record
from ..problems import Check, Problem
from ..sensors import difference_velocity
from .. import layout as L
from .declaration import Law


class PythonLawParams(Record):
    """A controller written in Python by its user (``controller.kind = "python"``)."""

    path: str = Field(
        "", description="import path of the law's class, package.module:Class (the page "
        "your-controller of the docs); the module is searched on sys.path, the current "
        "directory first")
    params: dict[str, Any] = Field(
        default_factory=dict, description="free table passed to the class as its params "
        "argument (the law's own gains, in the units its author documents)")

    @field_validator("params")
    @classmethod
    def _sorted(cls, value: dict) -> dict:
        """The table's keys in sorted order (nested tables too): the canonical form,
        and so the scenario's hash, does not depend on the order they were written in."""
        return _sorted_table(value)


def _sorted_table(value: dict) -> dict:
    return {k: _sorted_table(v) if isinstance(v, dict) else v
            for k, v in sorted(value.items())}


@kernel
def sensed_velocity(x1m, x2m, S, p):
    """The rod velocity the sensor provides at this sample [m/s]: the plant's
    (``sensor.velocity = "exact"``), the difference of the measured positions over the
    sample period (``"difference"``, 0 at the first sample), or NaN (``"observer"``:
    not measured; a user's law estimates it itself)."""
    mode = p[L.VEL_MODE]
    if mode == L.VEL_DIFFERENCE:
        return difference_velocity(x1m, S[L.S_X1M], S[L.S_COUNT], p[L.T_S])
    if mode == L.VEL_OBSERVER:
        return np.nan
    return x2m


@kernel
def python_law_sample(t, x1d, x1m, x2m, S, p):
    """One sample of a user's law inside the kernel: the command the law returned,
    written into ``S[S_UCMD]`` before this sample by the Python loop, and the sampler's
    bookkeeping (``S_X1M``, ``S_X2C``: the velocity the sensor provided, 0 where none;
    ``S_DHAT = 0``; ``S_COUNT``).

    Returns
    -------
    tuple
        ``(status, u [V], z1 [m])``: status ``CONTROLLER_ERROR`` for a command that is
        not finite (the loop writes NaN there when the law failed).
    """
    u = S[L.S_UCMD]
    if not np.isfinite(u):
        return L.CONTROLLER_ERROR, u, x1m - x1d
    x2c = sensed_velocity(x1m, x2m, S, p)
    S[L.S_X1M] = x1m
    S[L.S_X2C] = x2c if x2c == x2c else 0.0
    S[L.S_DHAT] = 0.0
    S[L.S_COUNT] += 1.0
    return L.OK, u, x1m - x1d


def _pack(controller, T: float) -> dict[int, float]:
    """A user's law has no slots of its own: its parameters stay in Python."""
    return {}


#: The switches of a user's Python law (``controller.kind = "python"``, named by its
#: import path): none of the backstepping law's parts.
USER_LAW: dict[str, object] = dict(kind="python", output_feedback=False,
                                   disturbance_observer=False, barrier=False,
                                   open_loop=False, deadband_inverse=False)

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


def _user_law(ctx) -> list[Problem]:
    """A user's law needs a sample period (it is called once per sample) and an import
    path of the form package.module:Class (the page your-controller); whether it imports
    is found when the run starts (the event controller_error). ``ctx`` is validation's
    :class:`hydroknee.validation.context.Context`; the check runs when a selected
    controller is a user's law."""
    sc = ctx.scenario
    users = [n for n, s in ctx.selected.items() if s.get("kind") == "python"]
    problems = []
    T = sc.controller.sample_period
    if T == 0.0:
        problems.append(Problem(
            "controller.sample_period", T, "> 0 s, a whole multiple of simulation.dt",
            f"a law written in Python ({', '.join(users)}) is called once per sample; "
            "continuous control (0) has no sample"))
    path = sc.controller.python.path if sc.controller.kind == "python" else None
    if path is not None and not import_path_ok(path):
        problems.append(Problem(
            "controller.python.path", path, "package.module:Class (dotted identifiers, "
            "one colon, a class name)", "the import path of the law's class"))
    return problems


#: The user law's own check (:attr:`hydroknee.control.declaration.Law.checks`), where
#: validation runs the sampled loop's checks.
USER_LAW_CHECK = Check("user_law", ("controller.kind", "controller.sample_period",
                                    "controller.python.path"), _user_law, stage="sampled")

#: The declaration of user laws (:mod:`hydroknee.control.registry`): no named
#: controllers (a user's law is named by its import path), sampled-data only; its check
#: is :data:`USER_LAW_CHECK`.
LAW = Law(
    kind="python", code=4, slots=0,
    summary="a law written in Python, named by controller.python.path",
    module=__name__, record=PythonLawParams, controllers={}, styles={},
    pack=_pack, sample=python_law_sample, sampled_only=True, checks=(USER_LAW_CHECK,),
)


__all__ = ["USER_LAW", "PythonLawParams", "python_law_sample", "sensed_velocity", "LAW",
           "is_import_path", "import_path_ok", "USER_LAW_CHECK"]
