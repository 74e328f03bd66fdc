"""Knee linkage, eqs (11)-(12): geometry, the SPEC's numbers, analytic Jacobian and
Hessian against finite differences, the inverse map and the reach checks."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydroknee.params import LinkageParams
from hydroknee.plant.linkage import (
    d7_for_extension,
    ReachError,
    actuator_length,
    angle_from_rod,
    geometry,
    knee_angle,
    rod_from_angle,
    rod_position,
)

DEG = math.pi / 180.0


def x1_of(q, g):
    return rod_from_angle(q, g.d5, g.d6, g.d7, g.q_offset)[0]


def rot(a):
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def mount_points(q, link=LinkageParams()):
    """Independent geometry of the knee: the knee joint at the origin, the thigh axis
    along +x, the shank axis rotated by the knee angle q. The thigh mount sits d2 along
    the thigh and d1 off it, the shank mount d3 along the shank and d4 off it, both
    offsets on the side between the two segments (so that q1 = atan(d1/d2) and
    q3 = atan(d4/d3) add to the angle between the mount directions, eq (11))."""
    thigh = np.array([link.d2, link.d1])
    shank = rot(q) @ np.array([link.d3, -link.d4])
    return thigh, shank


def test_geometry_from_d1_to_d4_by_hand(geom):
    """d5 = |thigh mount| = sqrt(0.05^2 + 0.25^2) = sqrt(0.065) = 0.25495098 m;
    d6 = |shank mount| = sqrt(0.08^2 + 0.06^2) = sqrt(0.01) = 0.1 m (a 6-8-10 triangle);
    tan(q1 + q3) = (1/5 + 3/4) / (1 - 3/20) = 19/17, q1 + q3 = 48.179830 deg, where
    q2 = 0 (mounts aligned, the linkage folded)."""
    assert geom.d5 == pytest.approx(0.25495098, abs=5e-9)  # 8 decimals
    assert geom.d6 == pytest.approx(0.1, rel=1e-14)
    assert math.degrees(geom.q_offset) == pytest.approx(48.179830, abs=5e-7)
    thigh, shank = mount_points(geom.q_offset)
    cross = thigh[0] * shank[1] - thigh[1] * shank[0]
    assert cross == pytest.approx(0.0, abs=1e-16)  # collinear at q2 = 0
    assert np.dot(thigh, shank) > 0


def test_actuator_length_is_the_distance_between_the_mounts(geom):
    """The kernel's law of cosines (12) against the Euclidean distance of the mount
    points placed with rotation matrices, over the whole reach."""
    lo, hi = geom.angle_range
    for q in np.linspace(lo, hi, 201):
        thigh, shank = mount_points(q)
        L = float(np.linalg.norm(shank - thigh))
        assert actuator_length(q, geom.d5, geom.d6, geom.q_offset) == pytest.approx(
            L, rel=1e-12, abs=1e-15)
        assert x1_of(q, geom) == pytest.approx(L - geom.d7, abs=1e-14)


def test_actuator_lengths_at_the_study_angles_by_hand(geom):
    """Mount points by hand. Thigh mount T = (0.25, 0.05).
    q = 90 deg: shank mount S = R(90)(0.08, -0.06) = (0.06, 0.08); S - T = (-0.19, 0.03);
    L^2 = 0.0361 + 0.0009 = 0.037, L = 0.19235384 m.
    q = 117 deg (cos = -0.45399050, sin = 0.89100652):
    S = (0.08 cos + 0.06 sin, 0.08 sin - 0.06 cos) = (0.01714115, 0.09851995);
    S - T = (-0.23285885, 0.04851995); L^2 = 0.05422324 + 0.00235419 = 0.05657743,
    L = 0.23786010 m. The default d7 is L(117 deg) - 8 mm = 0.22986010 m, so
    x1d(0) = x1(90 deg) = 0.19235384 - 0.22986010 = -0.03750626 m (SPEC: -37.5 mm)."""
    assert actuator_length(math.radians(90.0), geom.d5, geom.d6, geom.q_offset) == \
        pytest.approx(0.19235384, abs=5e-9)
    assert actuator_length(math.radians(117.0), geom.d5, geom.d6, geom.q_offset) == \
        pytest.approx(0.23786010, abs=5e-9)
    assert geom.d7 == pytest.approx(0.22986010, abs=5e-9)
    assert x1_of(math.radians(117.0), geom) == pytest.approx(0.008, abs=1e-12)
    assert x1_of(math.radians(90.0), geom) == pytest.approx(-0.03750626, abs=1e-8)  # two 8-decimal roundings


def test_spec_rod_range_over_the_study(geom):
    """SPEC: the desired rod displacement spans about -69.5 mm ... +8.0 mm over
    63 ... 117 deg, and x1d(0) (q = 90 deg) = -37.5 mm."""
    assert x1_of(117 * DEG, geom) == pytest.approx(0.0080, abs=1e-12)
    assert x1_of(63 * DEG, geom) == pytest.approx(-0.0695, abs=5e-5)
    assert x1_of(90 * DEG, geom) == pytest.approx(-0.0375, abs=5e-5)
    q = np.linspace(63, 117, 1001) * DEG
    x1 = x1_of(q, geom)
    assert np.all(np.diff(x1) > 0)  # monotonic over the study's range
    assert x1.min() == pytest.approx(-0.0695, abs=5e-5)
    assert x1.max() == pytest.approx(0.0080, abs=1e-12)


def test_d7_for_extension_places_the_rod_at_the_given_angle():
    """The helper's d7 puts x1 = extension at the given knee angle: x1 = L(q) - d7 with the
    law-of-cosines length checked independently from the mount coordinates."""
    base = LinkageParams()
    for q_deg, ext in ((117.0, 0.008), (117.0, 0.0), (100.0, -0.01)):
        d7 = d7_for_extension(base, math.radians(q_deg), ext)
        g = geometry(base.model_copy(update={"d7": d7}))
        assert x1_of(q_deg * DEG, g) == pytest.approx(ext, abs=1e-13)
    # the default mechanism is L(117 deg) - 8 mm, written as a number
    assert base.d7 == d7_for_extension(base, math.radians(117.0), 0.008)


@pytest.mark.parametrize("q_deg", [55.0, 63.0, 75.0, 90.0, 105.0, 117.0, 150.0, 200.0])
def test_jacobian_and_hessian_vs_central_differences(geom, q_deg):
    q = q_deg * DEG
    x, J, H = rod_from_angle(q, geom.d5, geom.d6, geom.d7, geom.q_offset)
    h = 1e-5
    J_fd = (x1_of(q + h, geom) - x1_of(q - h, geom)) / (2 * h)
    assert J == pytest.approx(J_fd, rel=1e-8, abs=1e-12)
    # Hessian: central difference of the analytic Jacobian, and second difference of x1
    J_p = rod_from_angle(q + h, geom.d5, geom.d6, geom.d7, geom.q_offset)[1]
    J_m = rod_from_angle(q - h, geom.d5, geom.d6, geom.d7, geom.q_offset)[1]
    assert H == pytest.approx((J_p - J_m) / (2 * h), rel=1e-7, abs=1e-10)
    h2 = 1e-3
    H_fd = (x1_of(q + h2, geom) - 2 * x + x1_of(q - h2, geom)) / h2 ** 2
    assert H == pytest.approx(H_fd, rel=1e-5, abs=1e-8)


def test_jacobian_sign_and_vectorised(geom):
    q = np.linspace(63, 117, 7) * DEG
    x, J, H = rod_from_angle(q, geom.d5, geom.d6, geom.d7, geom.q_offset)
    assert x.shape == J.shape == H.shape == (7,)
    assert np.all(J > 0)  # the actuator lengthens as the knee angle grows here
    for i in range(7):
        xi, Ji, Hi = rod_from_angle(float(q[i]), geom.d5, geom.d6, geom.d7, geom.q_offset)
        assert (x[i], J[i], H[i]) == pytest.approx((xi, Ji, Hi), rel=1e-14)


@settings(max_examples=300, deadline=None)
@given(frac=st.floats(0.01, 0.99))
def test_round_trip_angle_rod_angle(geom, frac):
    lo, hi = geom.angle_range
    q = lo + frac * (hi - lo)
    x1 = rod_position(q, geom)
    q_back = knee_angle(x1, geom)
    # arccos is ill-conditioned towards the ends of the reach: dq/dx1 = 1/J grows
    J = rod_from_angle(q, geom.d5, geom.d6, geom.d7, geom.q_offset)[1]
    assert float(q_back) == pytest.approx(q, abs=1e-15 / abs(J) * 50 + 1e-13)


@settings(max_examples=300, deadline=None)
@given(frac=st.floats(0.0, 1.0))
def test_round_trip_rod_angle_rod(geom, frac):
    lo, hi = geom.rod_range
    x1 = lo + frac * (hi - lo)
    q = knee_angle(x1, geom)
    assert float(rod_position(q, geom)) == pytest.approx(x1, abs=1e-12)


def test_reach_ends(geom):
    lo, hi = geom.rod_range
    q_lo, q_hi = geom.angle_range
    assert knee_angle(lo, geom) == pytest.approx(q_lo, abs=1e-7)
    assert knee_angle(hi, geom) == pytest.approx(q_hi, abs=1e-7)
    assert hi - lo == pytest.approx(2 * min(geom.d5, geom.d6), rel=1e-14)
    # folded linkage: L = d5 - d6 = 0.254950976 - 0.1, x1 = 0.154950976 - 0.229860104
    # = -0.074909128 m (5.4 mm below the study's -69.5 mm); stretched: L = d5 + d6,
    # x1 = 0.354950976 - 0.229860104 = +0.125090872 m
    assert lo == pytest.approx(-0.074909128, abs=2e-9)
    assert hi == pytest.approx(0.125090872, abs=2e-9)


def test_reach_errors(geom):
    lo, hi = geom.rod_range
    q_lo, q_hi = geom.angle_range
    for x in (lo - 1e-6, hi + 1e-6, float("nan"), float("inf")):
        with pytest.raises(ReachError):
            knee_angle(x, geom)
    with pytest.raises(ReachError):
        knee_angle(np.array([0.0, hi + 1e-3]), geom)  # one bad element suffices
    for q in (q_lo - 1e-6, q_hi + 1e-6, float("nan")):
        with pytest.raises(ReachError):
            rod_position(q, geom)
    with pytest.raises(ValueError):  # ReachError is a ValueError
        rod_position(np.array([90 * DEG, 10 * DEG]), geom)


def test_ends_of_reach_are_finite(geom):
    """Regression: at x1 = rod_range[1], d7 + x1 rounds to a hair above d5 + d6 and the
    arccos argument to a hair below -1; the inverse map must still return the end
    angle (it returned NaN, and knee_angle then failed the round trip)."""
    lo, hi = geom.rod_range
    q = angle_from_rod(np.array([lo, hi]), geom.d5, geom.d6, geom.d7, geom.q_offset)
    assert np.all(np.isfinite(q))
    np.testing.assert_allclose(q, geom.angle_range, atol=1e-7)


def test_the_ends_of_the_reach_survive_round_off():
    """A displacement computed as lo + 1.0 * (hi - lo) may miss hi by an ulp: it is the
    end of the reach, not outside it (found by the property test of the round trip)."""
    from hydroknee.params import LinkageParams
    from hydroknee.plant.linkage import geometry, knee_angle, rod_position

    geom = geometry(LinkageParams())
    lo, hi = geom.rod_range
    for x in (np.nextafter(hi, np.inf), np.nextafter(lo, -np.inf), lo + 1.0 * (hi - lo)):
        q = knee_angle(x, geom)
        assert np.isfinite(q)
        assert float(rod_position(q, geom)) == pytest.approx(x, abs=1e-9)
    with pytest.raises(ReachError):
        knee_angle(hi + 1e-9, geom)
