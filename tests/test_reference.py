"""Reference of section 4: qd(t) = 90 deg + 27 deg sin(2 pi t) and the rod motion it implies."""

import math

import numpy as np
import pytest

from hydroknee.params import ReferenceParams
from hydroknee.reference import knee_reference, rod_reference

DEG = math.pi / 180.0
REF = ReferenceParams()


def rod_ref(t, g, ref=REF):
    return rod_reference(t, ref.mean_angle, ref.amplitude, ref.frequency,
                         g.d5, g.d6, g.d7, g.q_offset)


def test_published_reference_values():
    # qd = 0.6 pi/4 sin(2 pi t) 180/pi + 90 deg
    assert REF.mean_angle == pytest.approx(90 * DEG)
    assert REF.amplitude == pytest.approx(27 * DEG)
    for t, q_deg in [(0.0, 90.0), (0.25, 117.0), (0.5, 90.0), (0.75, 63.0), (1.0, 90.0)]:
        qd, _, _ = knee_reference(t, REF.mean_angle, REF.amplitude, REF.frequency)
        assert qd == pytest.approx(q_deg * DEG, abs=1e-12)
    qd, dqd, ddqd = knee_reference(0.0, REF.mean_angle, REF.amplitude, REF.frequency)
    assert dqd == pytest.approx(27 * DEG * 2 * math.pi)
    assert ddqd == pytest.approx(0.0, abs=1e-12)


def test_knee_reference_derivatives_vs_finite_differences():
    h = 1e-6
    for t in np.linspace(0.0, 1.0, 13):
        q, dq, ddq = knee_reference(t, REF.mean_angle, REF.amplitude, 1.3)
        qp, dqp, _ = knee_reference(t + h, REF.mean_angle, REF.amplitude, 1.3)
        qm, dqm, _ = knee_reference(t - h, REF.mean_angle, REF.amplitude, 1.3)
        assert dq == pytest.approx((qp - qm) / (2 * h), rel=1e-7, abs=1e-8)
        assert ddq == pytest.approx((dqp - dqm) / (2 * h), rel=1e-7, abs=1e-6)


@pytest.mark.parametrize("t", [0.0, 0.1, 0.2, 0.25, 0.37, 0.5, 0.61, 0.75, 0.9])
def test_rod_reference_derivatives_vs_finite_differences(geom, t):
    x, dx, ddx = rod_ref(t, geom)
    h = 1e-5
    xp, dxp, _ = rod_ref(t + h, geom)
    xm, dxm, _ = rod_ref(t - h, geom)
    # truncation error h^2/6 x''' (x''' ~ 1e2 m/s^3 here) ~ 2e-9; rounding ~ 1e-17/h
    assert dx == pytest.approx((xp - xm) / (2 * h), abs=1e-8)
    assert ddx == pytest.approx((dxp - dxm) / (2 * h), abs=1e-6)
    h2 = 1e-4
    x2p = rod_ref(t + h2, geom)[0]
    x2m = rod_ref(t - h2, geom)[0]
    assert ddx == pytest.approx((x2p - 2 * x + x2m) / h2 ** 2, abs=1e-4)


def test_rod_reference_range_over_one_period(geom):
    t = np.linspace(0.0, 1.0, 4001)
    x, dx, ddx = rod_ref(t, geom)
    assert x[0] == pytest.approx(-0.0375, abs=5e-5)  # SPEC: x1d(0) = -37.5 mm
    assert x[0] == pytest.approx(0.19235384 - 0.22986010, abs=1e-8)  # L(90 deg) - d7
    assert x.max() == pytest.approx(0.0080, abs=1e-9)  # at t = 0.25 s (117 deg)
    assert t[np.argmax(x)] == pytest.approx(0.25, abs=1e-3)
    assert x.min() == pytest.approx(-0.0695, abs=5e-5)  # at t = 0.75 s (63 deg)
    assert t[np.argmin(x)] == pytest.approx(0.75, abs=1e-3)
    # periodic, and the velocity vanishes at the turning points
    np.testing.assert_allclose(rod_ref(1.0, geom), rod_ref(0.0, geom), atol=1e-12)
    assert rod_ref(0.25, geom)[1] == pytest.approx(0.0, abs=1e-12)
    # speed at t = 0 (q = 90 deg, dq/dt at its largest, 0.15 pi * 2 pi = 0.3 pi^2 =
    # 2.9608813 rad/s): dx1/dq = d5 d6 sin(q2)/L with d5 d6 sin(q2) = d5 d6 cos(q1 + q3)
    # = d2 d3 - d1 d4 = 0.02 - 0.003 = 0.017 m^2 and L = sqrt(0.037) = 0.19235384 m, so
    # dx1/dq = 0.0883789 m/rad and dx1d(0) = 0.0883789 * 2.9608813 = 0.2616791 m/s
    assert dx[0] == pytest.approx(0.2616791, abs=1e-7)
    # and never faster than d6 |dq/dt|max: by the law of sines dx1/dq = d6 sin(angle at
    # the shank mount) <= d6 = 0.1 m/rad, so |dx1d/dt| <= 0.29608813 m/s
    assert dx[0] <= np.abs(dx).max() <= 0.29608813


def test_the_mechanism_does_not_move_when_the_reference_changes():
    """d7 is a length of [kinematics]: a scenario that changes only [reference] gives the
    same x1 for the same knee angle. With amplitude 0 the desired rod position is the rod
    position at 90 deg, -37.5 mm (x1d(0) = -37.5 mm by (11) at 90 deg), not +8 mm (which the
    old rule, d7 placed at the reference's largest angle, gave)."""
    from hydroknee import simulate
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    short = {"simulation.duration": 0.02, "simulation.log_every": 1, "controller.backstepping.barrier": False}
    base = simulate(apply_overrides(get("paper"), short), None)
    still = simulate(apply_overrides(get("paper"), {**short, "reference.amplitude": 0.0}), None)
    assert np.all(np.abs(still.series["x1d"] + 0.0375) < 5e-5)
    # the same knee angle maps to the same rod position in both runs
    assert still.series["x1d"][0] == base.series["x1d"][0]
    from hydroknee.sim.packing import pack
    from hydroknee import layout as L
    assert pack(still.config)[L.D7] == pack(base.config)[L.D7] == get("paper").kinematics.d7
