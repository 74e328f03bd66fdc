"""The optional dependencies, imported in one place with one message when missing.

Each is an extra of the package (``pip install 'hydroknee[EXTRA]'``); the part of
hydroknee that needs it says so and how to install it, instead of a bare
``ModuleNotFoundError``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: Module -> (the distribution that provides it, the package's extra that installs it).
OPTIONAL: dict[str, tuple[str, str]] = {
    "control": ("control (python-control)", "bench"),
    "gymnasium": ("gymnasium", "gym"),
    "optuna": ("optuna", "tune"),
}


def missing_message(module: str, needed_by: str) -> str:
    """What to say when ``module`` is missing: who needs it and how to install it."""
    distribution, extra = OPTIONAL[module]
    return (f"{needed_by} needs the optional dependency {distribution}: "
            f"pip install 'hydroknee[{extra}]'")


def require(module: str, needed_by: str) -> ModuleType:
    """Import the optional dependency ``module`` for ``needed_by`` (the part of hydroknee
    that uses it, named in the message).

    Raises
    ------
    ImportError
        When it is not installed, saying who needs it and the extra that installs it.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(missing_message(module, needed_by)) from exc
