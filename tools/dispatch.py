"""Write the compiled dispatch of the control laws, ``src/hydroknee/control/dispatch.py``,
from the registry: ``python tools/dispatch.py`` (``--check``: exit 1 if the file differs).

numba compiles a call through a branch on a constant into a direct call that it can
inline, where a table of functions would be a first-class function type that it calls
indirectly. So the dispatch is an if-chain on ``p[CTRL_KIND]``, one branch per law in
the order of the laws' codes, written here from the laws' declarations
(:mod:`hydroknee.control.registry`): adding a law is its module, its test and a run of
this script, which ``tests/control-laws/test_dispatch.py`` checks was made.
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from tools._generated import generated_main
from tools._path import ROOT

# Bootstrapping: the package imports the dispatch, so a dispatch that names a sample
# function that no longer exists stops this script too; replace the file's body by
# ``law_sample = None`` and run it again.

#: The file this script writes.
TARGET = ROOT / "src" / "hydroknee" / "control" / "dispatch.py"

#: Every argument the dispatch receives; a law's sample function takes those its
#: parameter names ask for, in this order.
ARGUMENTS = ("t", "x1d", "dx1d", "ddx1d", "x1m", "x2m", "Pbm", "Psm", "X", "S", "p")

_HEAD = '''"""The compiled dispatch of the control laws: one sample of the law ``p[CTRL_KIND]``.

Written by ``python tools/dispatch.py`` from the laws' declarations
(:mod:`hydroknee.control.registry`); do not edit it by hand. It is an if-chain on the
law's code because numba compiles a branch on a constant into a direct call that it can
inline, where a table of functions would be called indirectly.
"""

from __future__ import annotations

from .._jit import kernel
from .. import layout as L
{imports}


@kernel
def law_sample(t, x1d, dx1d, ddx1d, x1m, x2m, Pbm, Psm, X, S, p):
    """One control sample: the open-loop controller's (``p[OPEN_LOOP]``,
    :func:`~hydroknee.control.open_loop.open_loop_sample`) or the law of
    ``p[CTRL_KIND]``: {laws}.

    Parameters
    ----------
    t : float
        Time of the sample [s].
    x1d, dx1d, ddx1d : float
        Desired rod position [m], velocity [m/s] and acceleration [m/s^2] at the sample
        time (:func:`hydroknee.sim.closed_loop.reference_at`).
    x1m, x2m, Pbm, Psm : float
        Measured rod position [m], the plant's velocity [m/s] (a law reads it only where
        ``sensor.velocity = "exact"``), measured chamber pressures [Pa].
    X : ndarray
        Controller states at their layout positions; advanced by one period in place.
    S : ndarray
        Sampler state (layout ``S_*``).
    p : ndarray
        Parameter vector.

    Returns
    -------
    tuple
        ``(status, u [V], z1 [m])`` of the law's sample function.
    """
    if p[L.OPEN_LOOP] != 0.0:
        return open_loop_sample(t, x1d, x1m, x2m, S, p)
    kind = p[L.CTRL_KIND]
{branches}


__all__ = ["law_sample"]
'''


def arguments(fn) -> list[str]:
    """The arguments of :data:`ARGUMENTS` a law's sample function asks for by its
    parameter names, in their order; ``ValueError`` for a name it cannot be given."""
    names = list(inspect.signature(getattr(fn, "py_func", fn)).parameters)
    unknown = [n for n in names if n not in ARGUMENTS]
    if unknown:
        raise ValueError(f"{fn.__module__}.{fn.__name__} asks for {unknown}: a sample "
                         f"function takes some of {', '.join(ARGUMENTS)}")
    return [n for n in ARGUMENTS if n in names]


def _call(fn) -> str:
    """``name(args)``: the call of a law's sample function with its :func:`arguments`."""
    return f"{fn.__name__}({', '.join(arguments(fn))})"


def render() -> str:
    """The text of the dispatch module for the laws of the registry."""
    from hydroknee.control.registry import LAWS

    laws = sorted(LAWS.values(), key=lambda x: x.code)
    imports = sorted([f"from {x.sample.__module__.replace('hydroknee.control', '')} import "
                      f"{x.sample.__name__}" for x in laws]
                     + ["from .open_loop import open_loop_sample"])
    default, *others = laws  # the law of code 0 is the one a zero vector selects
    branches = [f"    if kind == {x.code}:  # {x.kind}\n        return {_call(x.sample)}"
                for x in others]
    branches.append(f"    # {default.kind}: code 0, the law a zero vector selects\n"
                    f"    return {_call(default.sample)}")
    names = ", ".join(f"{x.kind} (:func:`~{x.sample.__module__}.{x.sample.__name__}`)"
                      for x in laws)
    return _HEAD.format(imports="\n".join(imports), laws=names,
                        branches="\n".join(branches))


def main(argv: Sequence[str] | None = None) -> int:
    """Write the compiled dispatch of the control laws from the registry."""
    return generated_main(argv, prog="python tools/dispatch.py", description=main.__doc__,
                          target=TARGET, render=render, source="the registry's")


if __name__ == "__main__":
    sys.exit(main())
