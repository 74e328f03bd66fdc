"""The one compilation switch of hydroknee.

Every kernel is a plain Python function decorated with :func:`kernel`. With numba's
``NUMBA_DISABLE_JIT=1`` the same source runs uncompiled, which the tests use to
check the compiled path against the interpreted one.
"""

from __future__ import annotations

import numba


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
