"""The figures' envelope: fewer points to draw, every bucket's extremes kept."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from hydroknee.experiments.plotting import DRAW_BUCKETS, envelope


@settings(max_examples=200, deadline=None)
@given(y=arrays(np.float64, st.integers(1, 3000),
                elements=st.floats(-1e6, 1e6, allow_nan=False)),
       buckets=st.integers(1, 200))
def test_envelope_keeps_each_buckets_extremes(y, buckets):
    """Oracle: split the samples into the same buckets by hand (ceil(n / buckets) samples
    each, the last shorter) and take each bucket's min and max; the kept points hold the
    same min and max in every bucket, in time order, the ends included."""
    t = np.arange(y.size) * 1e-3
    original = y.copy()
    tk, yk = envelope(t, y, buckets)
    assert np.array_equal(y, original)  # the data are not touched
    if y.size <= 2 * buckets:
        assert tk is t or np.array_equal(tk, t)
        assert np.array_equal(yk, y)
        return
    assert yk.size <= 2 * buckets + 2
    idx = np.round(tk / 1e-3).astype(int)
    assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == y.size - 1
    assert np.array_equal(yk, y[idx])
    size = -(-y.size // buckets)
    for start in range(0, y.size, size):
        inside = (idx >= start) & (idx < start + size)
        bucket = y[start:start + size]
        assert yk[inside].max() == bucket.max() and yk[inside].min() == bucket.min()


def test_a_one_sample_spike_in_a_long_series_is_drawn():
    """10 s at 1 kHz with one 1 ms spike of 5 mm on a 0.1 mm sine: the envelope has
    about 2 * DRAW_BUCKETS points and the spike's sample is among them."""
    t = np.linspace(0.0, 10.0, 10001)
    y = 0.1 * np.sin(2 * np.pi * t)
    y[6543] = 5.0
    tk, yk = envelope(t, y)
    assert yk.size <= 2 * DRAW_BUCKETS + 2 < t.size / 4
    assert yk.max() == 5.0 and tk[yk.argmax()] == t[6543]
    assert yk.min() == pytest.approx(-0.1, abs=1e-6)
