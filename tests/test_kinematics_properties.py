"""Property-based tests of the linkage map as the scenario checks use it: a round trip
within the reach, a clean error outside it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from hydroknee.params import LinkageParams
from hydroknee.plant.linkage import ReachError, geometry, knee_angle, rod_position
from hydroknee.scenario import ScenarioError
from hydroknee.scenario.loading import load_validated

SETTINGS = settings(max_examples=150, deadline=None)

lengths = st.floats(min_value=0.01, max_value=0.5)


@st.composite
def geometries(draw):
    linkage = LinkageParams(d1=draw(lengths), d2=draw(lengths), d3=draw(lengths),
                            d4=draw(lengths), d7=draw(st.floats(0.01, 0.5)))
    geom = geometry(linkage)
    lo, hi = geom.length_range
    assume(hi - lo > 1e-3)
    return geom


@SETTINGS
@given(geometries(), st.floats(1e-4, 1 - 1e-4))
def test_angle_to_rod_to_angle_within_reach(geom, s):
    lo, hi = geom.angle_range
    q = lo + s * (hi - lo)
    x1 = rod_position(q, geom)
    r_lo, r_hi = geom.rod_range
    assert r_lo <= x1 <= r_hi
    assert float(knee_angle(x1, geom)) == pytest.approx(q, abs=1e-8)


@SETTINGS
@given(geometries(), st.floats(0.0, 1.0))
def test_rod_to_angle_to_rod_within_reach(geom, s):
    """The round trip returns the rod position within 1e-9 m, or, closer to an end of
    the reach than that, within the distance to the end: there the law of cosines'
    cosine rounds to +-1 and the angle is the end's (s = 1e-9 of a 1.4 m range maps
    -0.4999999986 m onto the end at -0.5 m)."""
    r_lo, r_hi = geom.rod_range
    x1 = r_lo + s * (r_hi - r_lo)
    q = knee_angle(x1, geom)
    lo, hi = geom.angle_range
    assert lo - 1e-12 <= q <= hi + 1e-12
    to_end = min(x1 - r_lo, r_hi - x1)
    assert float(rod_position(q, geom)) == pytest.approx(x1, abs=max(1e-9, 1.01 * to_end))


def test_the_round_trip_at_a_hair_from_the_reachs_end():
    """The example that showed the ends' rounding: 1e-9 of the range from the lower end
    the round trip lands on or near the end, not farther than that distance."""
    geom = geometry(LinkageParams())
    r_lo, r_hi = geom.rod_range
    x1 = r_lo + 1e-9 * (r_hi - r_lo)
    back = float(rod_position(knee_angle(x1, geom), geom))
    assert r_lo <= back and abs(back - x1) <= 1.01 * (x1 - r_lo) + 1e-12


@SETTINGS
@given(geometries(), st.floats(1e-6, 10.0), st.booleans())
def test_outside_the_reach_is_a_reach_error(geom, beyond, above):
    lo, hi = geom.angle_range
    q = hi + beyond if above else lo - beyond
    with pytest.raises(ReachError, match="outside the linkage's reach"):
        rod_position(q, geom)
    r_lo, r_hi = geom.rod_range
    x1 = r_hi + beyond if above else r_lo - beyond
    with pytest.raises(ReachError, match="outside the linkage's reach"):
        knee_angle(x1, geom)
    with pytest.raises(ReachError):
        knee_angle(np.array([0.5 * (r_lo + r_hi), x1]), geom)


@SETTINGS
@given(st.floats(-10.0, 10.0), st.floats(0.0, 4.0))
def test_scenario_reference_outside_reach_is_a_clean_error(mean, amplitude):
    geom = geometry(LinkageParams())
    lo, hi = geom.angle_range
    inside = lo < mean - amplitude and mean + amplitude < hi
    overrides = {"reference.mean_angle": mean, "reference.amplitude": amplitude,
                 "controller.backstepping.barrier": False}
    try:
        load_validated(overrides=overrides)
    except ScenarioError as exc:
        keys = [p.key for p in exc.problems]
        if not inside:
            assert {"reference.mean_angle", "reference.amplitude"} & set(keys)
            text = str(exc)
            assert "linkage's reach" in text and "deg" in text
        return
    assert inside


def test_reach_limits_are_the_triangle_inequality():
    geom = geometry(LinkageParams())
    lo, hi = geom.length_range
    assert lo == pytest.approx(abs(geom.d5 - geom.d6))
    assert hi == pytest.approx(geom.d5 + geom.d6)
    assert geom.angle_range[1] - geom.angle_range[0] == pytest.approx(math.pi)
