"""The project's number formatter: every number a report, a table or a documentation
page prints goes through :func:`sig`."""

from __future__ import annotations

import math

#: Significant digits of a printed number.
DIGITS = 3


def sig(x: float, digits: int = DIGITS) -> str:
    """``x`` rounded to ``digits`` significant digits, in fixed notation.

    An integer part with more digits than that is printed whole (``1796``, not
    ``1.80e+03``), so that every printed number has an exact last digit.
    """
    x = float(x)
    if x == 0.0 or not math.isfinite(x):
        return f"{x:g}"
    e = math.floor(math.log10(abs(float(f"{x:.{digits - 1}e}"))))  # after rounding
    if e >= digits - 1:
        return f"{x:.0f}"
    return f"{x:.{digits - 1 - e}f}"


__all__ = ["DIGITS", "sig"]
