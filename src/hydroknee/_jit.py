"""The one compilation switch of hydroknee.

Every kernel is a plain Python function decorated with :func:`kernel`. With numba's
``NUMBA_DISABLE_JIT=1`` the same source runs uncompiled, which the tests use to
check the compiled path against the interpreted one.

Compiled kernels are cached on disk. numba invalidates a cached function only when
its own file changes, but the kernels also freeze constants of other modules (the
array layout of :mod:`hydroknee.sim.layout`) at compile time; :func:`_drop_stale_cache`
therefore discards the package's cache whenever any of its source files changed.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_PACKAGE = Path(__file__).resolve().parent

# numba's built-in work queue runs the parallel batch kernel and stays usable in a
# process forked after it (a multiprocessing pool); GNU OpenMP, numba's default where
# it is installed, deadlocks or aborts there. A layer the user chose is kept.
if not os.environ.get("NUMBA_THREADING_LAYER"):
    numba.config.THREADING_LAYER = "workqueue"
_STAMP = "hydroknee-sources.sha256"


def _drop_stale_cache() -> None:
    """Delete the package's numba cache files if its sources differ from the stamp."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return  # a cache the user placed elsewhere is theirs to manage
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(path.read_bytes())
    value = digest.hexdigest()
    stamp = _PACKAGE / "__pycache__" / _STAMP
    try:
        if stamp.read_text() == value:
            return
    except OSError:
        pass
    try:
        for cached in _PACKAGE.rglob("__pycache__/*.nb[ic]"):
            cached.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(value)
    except OSError:  # a read-only installation: numba uses its own fallback cache
        pass


_drop_stale_cache()


def kernel(fn=None, **options):
    """Compile ``fn`` with numba in nopython mode, cached on disk.

    Parameters
    ----------
    fn : callable, optional
        The function to compile. Without it, returns a decorator.
    **options
        Extra options for :func:`numba.njit` (``parallel=True`` for batch kernels).
    """
    opts = dict(cache=True, nogil=True, error_model="numpy")
    opts.update(options)
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)
