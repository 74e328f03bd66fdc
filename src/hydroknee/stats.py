"""The intervals every report states: Wilson's for a proportion (how many runs reached
``kb``), Student's for a mean (of a settled error over seeds or draws)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Two-sided 95 % normal quantile, Phi^-1(0.975).
Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    ``(p + z^2/(2n) -+ z sqrt(p (1 - p)/n + z^2/(4 n^2))) / (1 + z^2/n)`` with
    ``p = k/n``; ``(nan, nan)`` for ``n = 0``.

    Parameters
    ----------
    k : int
        Successes (runs with ``|z1| >= kb``).
    n : int
        Trials (runs).
    z : float
        Normal quantile of the confidence level (default 95 %).
    """
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, centre - half)  # exact bounds at k = 0 and k = n
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def mean_interval(values: Sequence[float]) -> tuple[float, float, float]:
    """Mean and its 95 % Student interval (``(mean, mean)`` for one value)."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    m = float(np.mean(x))
    if x.size < 2:
        return m, m, m
    h = float(stats.t.ppf(0.975, x.size - 1) * np.std(x, ddof=1) / math.sqrt(x.size))
    return m, m - h, m + h


__all__ = ["Z95", "wilson_interval", "mean_interval"]
