"""A user's control law written in Python: finding it by its import path, checking it
keeps the protocol, and naming its source for provenance.

The protocol (docs/your-controller.md)::

    class MyLaw:
        def __init__(self, params: dict, sample_period: float): ...
        def reset(self, seed: int) -> None: ...
        def step(self, t: float, y: Mapping[str, float]) -> float: ...  # volts
        def state(self) -> Mapping[str, float]: ...  # optional, logged as columns

or, in place of ``step``, a numba-compiled ``step_array(t, y, state) -> volts`` with
``initial_state() -> array`` (:mod:`hydroknee.sim.compiled_law`).

A law is named by its import path ``package.module:Class``. The module is imported
from ``sys.path`` with the current working directory first (as ``python -m`` does), so
a module file beside the scenario's run directory is found without installing it. The
run loop is :mod:`hydroknee.sim.python_loop`; this module imports nothing of the
package.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import sys

#: The channels of the float64 array ``y`` a compiled ``step_array`` reads, in this
#: order (SI units: m, Pa, Pa, rad, m/s, rad/s, m, m/s, m/s^2, rad; see
#: docs/your-controller.md).
#: ``x2`` and ``q_dot`` are NaN where the sensor provides no velocity
#: (``sensor.velocity = "observer"``). Index it by name: ``Y_CHANNELS.index("x1d")``.
Y_CHANNELS = ("x1", "Pb", "Ps", "q", "x2", "q_dot", "x1d", "dx1d", "ddx1d", "q_ref")
#: The methods a user's law must have.
REQUIRED_METHODS = ("reset", "step")
#: The optional method whose values are logged as extra columns.
STATE_METHOD = "state"
#: The numba-compiled function a law may offer instead of ``step``
#: (:mod:`hydroknee.sim.compiled_law`): ``step_array(t, y, state) -> volts``.
COMPILED_STEP = "step_array"


class UserLawError(RuntimeError):
    """A user's law that cannot be used: it does not import, lacks a method, or failed."""


def split_path(path: str) -> tuple[str, str]:
    """``(module, class)`` of an import path ``package.module:Class``.

    Raises
    ------
    UserLawError
        For a path without exactly that form.
    """
    module, colon, name = str(path).partition(":")
    if not (colon and module and name.isidentifier()
            and all(part.isidentifier() for part in module.split("."))):
        raise UserLawError(f"{path!r} is not an import path package.module:Class")
    return module, name


def _import(module: str):
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.insert(0, cwd)
    return importlib.import_module(module)


def load(path: str) -> type:
    """The class an import path names, checked to have the protocol's methods.

    Raises
    ------
    UserLawError
        The module does not import (the exception's type and message are quoted), it
        has no such class, or the class lacks ``reset`` or ``step``.
    """
    module_name, name = split_path(path)
    try:
        module = _import(module_name)
    except Exception as exc:  # noqa: BLE001 - any failure of the user's module
        raise UserLawError(f"{path}: import of {module_name} failed: "
                           f"{type(exc).__name__}: {exc}") from exc
    cls = getattr(module, name, None)
    if cls is None:
        raise UserLawError(f"{path}: module {module_name} ({getattr(module, '__file__', '?')})"
                           f" has no attribute {name}")
    missing = [m for m in REQUIRED_METHODS if not callable(getattr(cls, m, None))
               and not (m == "step" and getattr(cls, COMPILED_STEP, None) is not None)]
    if missing:
        raise UserLawError(f"{path}: {name} lacks the method{'s' if len(missing) > 1 else ''} "
                           f"{', '.join(missing)} (the protocol: __init__(params, "
                           "sample_period), reset(seed), step(t, y) -> volts, or a "
                           "numba-compiled step_array(t, y, state) -> volts)")
    return cls


def source(path: str) -> dict:
    """What names a user's law's code for provenance: its import path, its module's
    file and that file's SHA-256 (``None`` where the module does not import or has no
    file)."""
    out = {"path": str(path), "module_file": None, "sha256": None}
    try:
        module = _import(split_path(path)[0])
    except Exception:  # noqa: BLE001 - provenance records what it can
        return out
    file = getattr(module, "__file__", None)
    if file and os.path.isfile(file):
        with open(file, "rb") as fh:
            out["sha256"] = hashlib.sha256(fh.read()).hexdigest()
        out["module_file"] = os.path.abspath(file)
    return out


__all__ = ["UserLawError", "Y_CHANNELS", "REQUIRED_METHODS", "STATE_METHOD",
           "COMPILED_STEP", "split_path", "load", "source"]
