"""The one compilation switch of hydroknee.

Every kernel is a plain Python function decorated with :func:`kernel`. With numba's
``NUMBA_DISABLE_JIT=1`` the same source runs uncompiled, which the tests use to
check the compiled path against the interpreted one.

Compiled kernels are cached on disk. numba invalidates a cached function only when
its own file changes, but the kernels also freeze constants of other modules (the
array layout of :mod:`hydroknee.layout`) at compile time; :func:`_drop_stale_cache`
therefore discards the package's cache whenever any of its source files changed.
"""

from __future__ import annotations

import ast
import hashlib
import inspect
import os
import textwrap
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


def _indexes_arrays(fn) -> bool:
    """Whether ``fn``'s body subscripts anything: it takes arrays (a state, a parameter
    vector), as opposed to a scalar kernel that numpy arrays may also be passed to."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    except (OSError, TypeError, SyntaxError):
        return False
    return any(isinstance(node, ast.Subscript) for node in ast.walk(tree))


def kernel(fn=None, *, allocates=False, **options):
    """Compile ``fn`` with numba in nopython mode, cached on disk.

    A kernel that indexes arrays is compiled without numba's reference-counting
    runtime (NRT), unless it allocates arrays or runs in parallel. With the runtime
    on, every array a kernel passes down to an inlined helper costs an atomic
    incref/decref pair through a function pointer, which LLVM cannot remove: the
    plant's right-hand side took 60-98 ns per call with it and 15 ns without
    (``benchmarks/sampled.py``, the profile). Scalar kernels keep the runtime, so that
    numpy arrays can be passed to them from Python (vectorised, which allocates); with
    scalar arguments the runtime costs nothing. The outer loops that own their work
    arrays are marked ``allocates=True``.

    Parameters
    ----------
    fn : callable, optional
        The function to compile. Without it, returns a decorator.
    allocates : bool
        The kernel creates arrays (``np.empty`` and the like) or slices them into new
        views: it needs the runtime. Implied by ``parallel=True``.
    **options
        Extra options for :func:`numba.njit` (``parallel=True`` for batch kernels).
    """
    def compile_(f):
        runtime = allocates or options.get("parallel", False) or not _indexes_arrays(f)
        opts = dict(cache=True, nogil=True, error_model="numpy", _nrt=bool(runtime))
        opts.update(options)
        return numba.njit(**opts)(f)

    if fn is None:
        return compile_
    return compile_(fn)
