"""The points of a long series worth drawing: each bucket's smallest and largest sample.

Shared by the static figures (:mod:`hydroknee.experiments.plotting`) and the
interactive page (:mod:`hydroknee.report_html`); it needs only numpy, so that the page
can be built without importing matplotlib.
"""

from __future__ import annotations

import numpy as np

#: Buckets of a drawn series: about one per pixel column of a 7.5 in figure at 150 dpi.
DRAW_BUCKETS = 1000


def envelope(t, y, buckets: int = DRAW_BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """The points of ``(t, y)`` to draw: per bucket of consecutive samples, the one with
    the smallest and the one with the largest ``y`` (in time order), and the first and
    last samples.

    Drawn at a resolution of about one bucket per pixel column, the line covers the same
    pixels as the full series: every bucket's extremes are kept, so a one-sample spike
    shows. The arguments are not modified; a series of at most ``2 * buckets`` samples
    is returned as it is.

    Parameters
    ----------
    t, y : array_like
        Equal-length time [s] and value series.
    buckets : int
        Number of buckets.

    Returns
    -------
    t, y : ndarray
        At most ``2 * buckets + 2`` samples of the input, in order.
    """
    t = np.asarray(t)
    y = np.asarray(y)
    n = y.size
    if n <= 2 * buckets:
        return t, y
    size = -(-n // buckets)  # samples per bucket, the last bucket shorter
    full = n // size
    blocks = y[:full * size].reshape(full, size)
    starts = np.arange(full) * size
    keep = [np.array([0, n - 1]), starts + blocks.argmin(axis=1),
            starts + blocks.argmax(axis=1)]
    if full * size < n:  # the remainder is a bucket of its own
        rest = y[full * size:]
        keep.append(np.array([full * size + rest.argmin(), full * size + rest.argmax()]))
    idx = np.unique(np.concatenate(keep))
    return t[idx], y[idx]


__all__ = ["DRAW_BUCKETS", "envelope"]
