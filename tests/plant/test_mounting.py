"""The mounting helper: d1-d4, d7 from the cylinder's pins and lengths, and back."""

import math

import numpy as np
import pytest
from click.testing import CliRunner

from hydroknee.cli import main
from hydroknee.params import LinkageParams, PlantParams
from hydroknee.plant.linkage import actuator_length, geometry
from hydroknee.plant.mounting import (Mounting, MountingError, linkage_from_mounting,
                                      mounting_from_linkage, stroke_of_chambers)

PLANT = PlantParams()


def _pin_distance(mounting, q):
    """The oracle: the pin-to-pin distance by plane vectors. Thigh pin at (along, off) in
    the thigh frame; the shank frame is rotated by q and its pin's offset points back
    towards the thigh, so the shank pin is at R(q) (along, -off)."""
    (ta, to), (sa, so) = mounting.thigh, mounting.shank
    c, s = math.cos(q), math.sin(q)
    px, py = c * sa + s * so, s * sa - c * so
    return math.hypot(ta - px, to - py)


def test_paper_geometry_recovered_from_its_own_mounting_points():
    """The paper's pins (section 4 and the reconstruction: thigh 25 cm along, 5 cm off;
    shank 8 cm along, 6 cm off) and the cylinder that puts x1 = 0 at d7 give back the
    default [kinematics]; the cylinder's lengths are those of Table 1's chambers."""
    paper = LinkageParams()
    vb_ab = PLANT.volume_b / PLANT.area_b  # 92 cm^3 / 7 cm^2
    mounting = Mounting(thigh=(0.25, 0.05), shank=(0.08, 0.06),
                        retracted_length=paper.d7 - vb_ab,
                        stroke=vb_ab + PLANT.volume_s / PLANT.area_s)
    got = linkage_from_mounting(mounting, PLANT)
    for k in ("d1", "d2", "d3", "d4"):
        assert getattr(got, k) == getattr(paper, k)
    assert got.d7 == pytest.approx(paper.d7, rel=1e-15)
    assert mounting.stroke == pytest.approx(0.092 / 0.7 + 0.007 / 0.3, rel=1e-12)


@pytest.mark.parametrize("thigh, shank, retracted", [
    ((0.25, 0.05), (0.08, 0.06), 0.1), ((0.30, 0.03), (0.12, 0.04), 0.2),
    ((0.18, 0.07), (0.06, 0.05), 0.05)])
def test_round_trip_mounts_linkage_mounts(thigh, shank, retracted):
    m = Mounting(thigh, shank, retracted, stroke_of_chambers(PLANT))
    back = mounting_from_linkage(linkage_from_mounting(m, PLANT), PLANT)
    assert back.thigh == m.thigh and back.shank == m.shank
    assert back.retracted_length == pytest.approx(retracted, rel=1e-14, abs=1e-16)
    assert back.stroke == m.stroke


@pytest.mark.parametrize("thigh, shank", [((0.25, 0.05), (0.08, 0.06)),
                                          ((0.30, 0.03), (0.12, 0.04))])
def test_linkage_length_is_the_pin_distance(thigh, shank):
    """(11)-(12) on the derived lengths against the plane geometry of the pins."""
    m = Mounting(thigh, shank, 0.1, stroke_of_chambers(PLANT))
    g = geometry(linkage_from_mounting(m, PLANT))
    for q in np.linspace(g.angle_range[0] + 0.05, g.angle_range[1] - 0.05, 17):
        assert float(actuator_length(q, g.d5, g.d6, g.q_offset)) == pytest.approx(
            _pin_distance(m, q), rel=1e-12)


def test_rod_ends_are_the_cylinder_ends():
    """x1 = -Vb/Ab is the retracted length, x1 = Vs/As the extended one."""
    m = Mounting((0.25, 0.05), (0.08, 0.06), 0.1, stroke_of_chambers(PLANT))
    k = linkage_from_mounting(m, PLANT)
    assert k.d7 - PLANT.volume_b / PLANT.area_b == pytest.approx(0.1, rel=1e-14)
    assert k.d7 + PLANT.volume_s / PLANT.area_s == pytest.approx(0.1 + m.stroke, rel=1e-14)


@pytest.mark.parametrize("thigh, shank, retracted, stroke, what", [
    ((0.25, 0.05), (0.08, 0.06), 0.1, 0.16, "--stroke"),
    ((0.25, -0.05), (0.08, 0.06), 0.1, None, "--thigh"),
    ((0.25, 0.05), (0.0, 0.06), 0.1, None, "--shank"),
    ((0.25, 0.05), (0.08, 0.06), -0.1, None, "--retracted")])
def test_bad_mountings_are_refused(thigh, shank, retracted, stroke, what):
    stroke = stroke_of_chambers(PLANT) if stroke is None else stroke
    with pytest.raises(MountingError) as exc:
        linkage_from_mounting(Mounting(thigh, shank, retracted, stroke), PLANT)
    assert [p[0] for p in exc.value.problems] == [what]


def test_stroke_mismatch_names_the_matching_volume():
    m = Mounting((0.25, 0.05), (0.08, 0.06), 0.1, 0.16)
    with pytest.raises(MountingError, match=r"plant.volume_s = 8.57143e-06 m\^3"):
        linkage_from_mounting(m, PLANT)  # As (0.16 - Vb/Ab) = 3e-4 (0.16 - 0.131429)


def test_cli_prints_a_section_that_loads_and_refuses_bad_input(tmp_path):
    from hydroknee.scenario import load

    stroke = repr(stroke_of_chambers(PLANT))
    args = ["kinematics", "--from-mounts", "--thigh", "0.25,0.05", "--shank", "0.08,0.06",
            "--retracted", "0.09843153256532372", "--stroke", stroke]
    res = CliRunner().invoke(main, args, catch_exceptions=False)
    assert res.exit_code == 0, res.output
    sc = load(text=res.stdout)
    assert sc.kinematics.d1 == 0.05 and sc.kinematics.d7 == pytest.approx(
        LinkageParams().d7, rel=1e-15)
    bad = CliRunner().invoke(main, args[:-1] + ["0.2"], catch_exceptions=False)
    assert bad.exit_code == 2 and "--stroke = 0.2" in bad.stderr and "Traceback" not in \
        bad.output
    # a mounting on which the reference leaves the stroke: the section is printed, the
    # check fails with the reference's knee angle
    short = CliRunner().invoke(main, args[:7] + ["0.08", "--stroke", stroke],
                               catch_exceptions=False)
    assert short.exit_code == 2 and "[kinematics]" in short.stdout
    assert "leaves the stroke" in short.stderr
    out = tmp_path / "kin"
    ok = CliRunner().invoke(main, args + ["--out", str(out)], catch_exceptions=False)
    assert ok.exit_code == 0 and (out / "kinematics.png").is_file()
    again = CliRunner().invoke(main, args + ["--out", str(out)], catch_exceptions=False)
    assert again.exit_code == 2 and "--force" in again.stderr
