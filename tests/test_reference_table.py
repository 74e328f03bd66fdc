"""Table references (``reference.kind = "table"``): the spline against closed forms, the
periodic wrap, and bad tables refused before anything runs."""

import math
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from hydroknee.cli import main
from hydroknee.gait import table_rows
from hydroknee.params import ReferenceParams
from hydroknee.plant.linkage import geometry, rod_from_angle
from hydroknee.reference import rod_reference
from hydroknee.reference_table import knee_reference_series, load
from hydroknee.scenario import load as load_scenario
from hydroknee import layout as L
from hydroknee.control.law import W1
from hydroknee.sim.closed_loop import rod_reference_table
from hydroknee.sim.packing import pack

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GAIT = os.path.join(ROOT, "scenarios", "gait", "synthetic_gait.csv")
PAPER = ReferenceParams()


def _write_sine_table(path, rows_per_period):
    """The paper's sinusoid 90 + 27 sin(2 pi t) deg, one period, exact float text."""
    t = np.arange(rows_per_period + 1) / rows_per_period
    q = 90.0 + 27.0 * np.sin(2 * math.pi * t)
    with open(path, "w") as f:
        f.write("# the paper's reference, tabulated\ntime,knee_angle\n")
        for a, b in zip(t, q):
            f.write(f"{float(a)!r},{float(b)!r}\n")
    return 1.0 / rows_per_period


def _table_config(path, **ref):
    sc = load_scenario(overrides={"reference.kind": "table", "reference.file": str(path),
                                  **{f"reference.{k}": v for k, v in ref.items()}})
    return sc


def test_dense_sine_table_reproduces_the_sine_path(tmp_path):
    """The table path on the tabulated sinusoid against the sine path's closed form.

    Oracle: ``rod_reference`` (the sinusoid's closed-form derivatives through the linkage).
    Tolerance from the spacing ``h``: for the periodic cubic spline interpolating a
    periodic ``f`` in C^4 (Hall & Meyer 1976) the errors are at most
    ``e0 = 5/384 h^4 M4``, ``e1 = 1/24 h^3 M4``, ``e2 = 3/8 h^2 M4`` in value, slope
    and curvature, ``M4 = max|f''''| = A w^4`` (``A = 27 deg``, ``w = 2 pi``). Through
    ``x = g(q)``: ``dx = g' q'``, ``ddx = g'' q'^2 + g' q''``, so to first order in the
    errors ``|D x| <= G1 e0``, ``|D dx| <= G2 Q1 e0 + G1 e1``, ``|D ddx| <= G3 Q1^2 e0 +
    2 G2 Q1 e1 + G2 Q2 e0 + G1 e2`` with ``Gk = max|g^(k)|`` over the angles and
    ``Qk = max|q^(k)| = A w^k``; a factor 2 covers the second-order terms.
    """
    h = _write_sine_table(tmp_path / "sine.csv", 200)
    cfg = _table_config(tmp_path / "sine.csv")
    p = pack(cfg)
    g = geometry(cfg.kinematics)
    A, w = PAPER.amplitude, 2 * math.pi
    M4 = A * w ** 4
    e0, e1, e2 = 5 / 384 * h ** 4 * M4, h ** 3 / 24 * M4, 3 / 8 * h ** 2 * M4
    q = np.linspace(PAPER.mean_angle - A, PAPER.mean_angle + A, 2001)
    _, J, H = rod_from_angle(q, g.d5, g.d6, g.d7, g.q_offset)
    G1, G2 = np.max(np.abs(J)), np.max(np.abs(H))
    G3 = np.max(np.abs(np.gradient(H, q)))  # g''' by differences of the tested Hessian
    Q1, Q2 = A * w, A * w * w
    tol = 2 * np.array([G1 * e0, G2 * Q1 * e0 + G1 * e1,
                        G3 * Q1 ** 2 * e0 + 2 * G2 * Q1 * e1 + G2 * Q2 * e0 + G1 * e2])
    worst = np.zeros(3)
    for t in np.linspace(0.0, 3.0, 1777):  # three periods: the wrap included
        got = np.array(rod_reference_table(t, p))
        want = np.array(rod_reference(t, PAPER.mean_angle, PAPER.amplitude, PAPER.frequency,
                                      g.d5, g.d6, g.d7, g.q_offset))
        worst = np.maximum(worst, np.abs(got - want))
    assert np.all(worst <= tol), (worst, tol)
    assert np.all(worst > 0)  # the comparison is not between two copies of one path


def test_spline_error_falls_as_h_to_the_fourth(tmp_path):
    """Measured order of the value error: halving h divides it by about 2^4."""
    errs = []
    for n in (50, 100, 200):
        _write_sine_table(tmp_path / f"s{n}.csv", n)
        ref = _table_config(tmp_path / f"s{n}.csv").reference
        t = np.linspace(0.0, 1.0, 5001)
        q = knee_reference_series(ref, t)[0]
        errs.append(np.max(np.abs(q - (PAPER.mean_angle + PAPER.amplitude
                                       * np.sin(2 * math.pi * t)))))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


@pytest.mark.parametrize("smoothing", [0.0, 0.2])
def test_periodic_table_is_continuous_across_the_wrap(smoothing):
    """Value, slope and curvature across the wrap (t = k T) differ by no more than the
    next derivative's bound times the gap 2 delta (the mean value theorem); the
    asymmetric gait makes a non-periodic spline's ends differ by far more."""
    cfg = _table_config(GAIT, angle_column="knee_flexion", offset=60.0, smoothing=smoothing)
    ref = cfg.reference
    T = load(ref)[0].span
    t = np.linspace(0.0, T, 20001)
    q, dq, ddq = knee_reference_series(ref, t)
    bounds = [np.max(np.abs(dq)), np.max(np.abs(ddq)),
              np.max(np.abs(np.diff(ddq) / np.diff(t)))]  # q''' is piecewise constant
    delta = 1e-7
    for k in (1, 2, 5):
        a = knee_reference_series(ref, [k * T - delta])
        b = knee_reference_series(ref, [k * T + delta])
        for i in range(3):
            assert abs(a[i][0] - b[i][0]) <= 2 * delta * bounds[i] * 1.01 + 1e-9, (k, i)
    # not vacuous: the same table without the periodic condition has a curvature jump
    # between its ends of the order of the curvature itself
    open_ref = ref.model_copy(update={"periodic": False})
    end = knee_reference_series(open_ref, [T])[2][0]
    start = knee_reference_series(open_ref, [0.0])[2][0]
    assert abs(end - start) > 1e3 * 2 * delta * bounds[2]


def test_the_sine_path_packs_nothing_more():
    """The sine reference's parameter vector is the layout's, with no spline."""
    p = pack(load_scenario())
    assert p.shape == (L.N_PARAMS,) and p[L.REF_KIND] == L.REF_SINE


def test_shipped_gait_table_is_its_formula():
    """scenarios/gait/synthetic_gait.csv holds hydroknee.gait's formula, rounded."""
    with open(GAIT) as f:
        lines = [ln for ln in f.read().splitlines() if not ln.startswith("#")]
    assert lines[0] == "time,knee_flexion"
    data = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]])
    t, q = table_rows()
    np.testing.assert_array_equal(data[:, 0], t)
    np.testing.assert_array_equal(data[:, 1], q)


def test_write_table_writes_the_shipped_file_and_nothing_on_failure(tmp_path):
    """hydroknee.gait.write_table regenerates scenarios/gait/synthetic_gait.csv byte for
    byte, and a write into a missing directory leaves nothing behind."""
    from hydroknee.gait import write_table
    from hydroknee.outputs import OutputPathError

    out = tmp_path / "gait.csv"
    write_table(out)
    assert out.read_bytes() == Path(GAIT).read_bytes()
    with pytest.raises(OutputPathError):
        write_table(tmp_path / "missing" / "gait.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gait.csv"]


def test_relative_table_path_is_read_beside_the_scenario(tmp_path, monkeypatch):
    (tmp_path / "sub").mkdir()
    _write_sine_table(tmp_path / "sub" / "t.csv", 40)
    (tmp_path / "sub" / "s.toml").write_text('[reference]\nkind = "table"\nfile = "t.csv"\n')
    monkeypatch.chdir(tmp_path)
    sc = load_scenario(tmp_path / "sub" / "s.toml")
    assert sc.reference.file == str(tmp_path / "sub" / "t.csv")


# ---- bad tables ---------------------------------------------------------------------------

GOOD = "time,knee_angle\n0.0,90\n0.25,117\n0.5,90\n0.75,63\n1.0,90\n"

#: (id, file text or None for no file, extra --set, texts the message must hold:
#:  the file, the column, the row)
BAD_TABLES = [
    ("missing-file", None, [], ["{file}", "reference table not found"]),
    ("missing-time-column", GOOD.replace("time,", "t,"), [],
     ["reference.time_column = 'time'", "{file}", "no column 'time'", "line 1"]),
    ("missing-angle-column", GOOD.replace(",knee_angle", ",q"), [],
     ["reference.angle_column = 'knee_angle'", "{file}", "'q'", "line 1"]),
    ("non-numeric-cell", GOOD.replace("0.5,90", "0.5,ninety"), [],
     ["{file}", "column 'knee_angle', row 3 (line 4)", "'ninety' is not a finite number"]),
    ("empty-cell", GOOD.replace("0.25,117", ",117"), [],
     ["{file}", "column 'time', row 2 (line 3)", "is not a finite number"]),
    ("nan-cell", GOOD.replace("0.75,63", "0.75,nan"), [],
     ["{file}", "column 'knee_angle', row 4 (line 5)", "not a finite number"]),
    ("unsorted-time", GOOD.replace("0.5,90", "0.2,90"), [],
     ["{file}", "column 'time', row 3 (line 4)", "does not increase"]),
    ("one-point", "time,knee_angle\n0.0,90\n", [],
     ["{file}", "1 row(s)", "at least 4 rows"]),
    ("out-of-reach", GOOD.replace("0.25,117", "0.25,240"), [],
     ["{file}", "column 'knee_angle', row 2 (line 3)", "outside the reach"]),
    ("out-of-stroke", GOOD.replace("0.25,117", "0.25,140"), [],
     ["{file}", "column 'knee_angle', row 2 (line 3)", "leaves the stroke", "chamber s"]),
    ("degrees-declared-rad", GOOD, ["reference.angle_unit=rad"],
     ["reference.angle_unit = 'rad'", "{file}", "column 'knee_angle', row 2 (line 3)",
      "these are degrees"]),
    ("radians-declared-deg", "time,knee_angle\n0.0,1.5708\n0.25,2.0420\n0.5,1.5708\n"
     "0.75,1.0996\n1.0,1.5708\n", [],
     ["{file}", "column 'knee_angle'", "outside the reach", "if its angles are rad"]),
    ("open-cycle", GOOD.replace("1.0,90", "1.0,100"), [],
     ["reference.periodic = true", "{file}", "row 5 (line 6)", "closes the cycle"]),
    ("outlasted", GOOD, ["reference.periodic=false", "simulation.duration=2.0"],
     ["simulation.duration = 2.0", "{file}", "ends before the run does"]),
]


def test_bad_table_cases_are_distinct():
    ids = [c[0] for c in BAD_TABLES]
    assert len(set(ids)) == len(ids)


@pytest.mark.parametrize("text, extra, expected", [c[1:] for c in BAD_TABLES],
                         ids=[c[0] for c in BAD_TABLES])
@pytest.mark.parametrize("command", ["scenario-check", "simulate"])
def test_bad_table_exits_2_naming_file_column_row(text, extra, expected, command, tmp_path):
    table = tmp_path / "gait.csv"
    if text is not None:
        table.write_text(text)
    scen = tmp_path / "s.toml"
    scen.write_text('[reference]\nkind = "table"\nfile = "gait.csv"\n'
                    '[simulation]\nduration = 0.02\n')
    sets = [a for item in extra for a in ("--set", item)]
    out = tmp_path / "out"
    if command == "simulate":
        args = ["simulate", "--controller", "sf", "--scenario", str(scen), *sets,
                "--out", str(out)]
    else:
        args = ["scenario", "check", str(scen), *sets]
    res = CliRunner().invoke(main, args, catch_exceptions=False)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    for want in expected:
        want = want.format(file=str(table))
        assert want in res.stderr, f"{want!r} not in:\n{res.stderr}"
    assert not out.exists()


def test_flow_check_on_a_table_reference():
    """The orifice valve's flow at full command is proportional to its rated flow, so
    halving ``plant.rated_flow`` halves every margin: the shipped physical-2026a gait
    (smallest margin 1.18 retracting) passes, at half the rated flow it is refused; the
    paper's valve at a command limit it cannot follow gets a warning, not an error."""
    from hydroknee.flow import flow_margin
    from hydroknee.validation import check

    path = os.path.join(ROOT, "scenarios", "gait", "gait-physical-2026a.toml")
    sc = load_scenario(path)
    fm = flow_margin(sc)
    assert min(fm["extend"]["min_margin"], fm["retract"]["min_margin"]) > 1.0
    assert "plant.supply_pressure" not in [p.key for p in check(sc, "study")]
    half = load_scenario(path, overrides={"plant.rated_flow": sc.plant.rated_flow / 2})
    assert flow_margin(half)["retract"]["min_margin"] == pytest.approx(
        fm["retract"]["min_margin"] / 2, rel=1e-9)
    errs = [p for p in check(half, "study") if p.key == "plant.supply_pressure"]
    assert errs and all(p.severity == "error" and "L/min" in p.reason for p in errs)
    assert any("retracting" in p.reason for p in errs)
    paper = load_scenario(os.path.join(ROOT, "scenarios", "gait", "gait-retuned.toml"),
                          overrides={"plant.command_limit": 2.0})
    warns = [p for p in check(paper, "study") if p.key == "plant.command_limit"]
    assert warns and all(p.severity == "warning" for p in warns)


def test_table_time_is_counted_from_its_first_row(tmp_path):
    """Shifting the time column by 5 s changes nothing: run time 0 is the first row."""
    _write_sine_table(tmp_path / "a.csv", 80)
    lines = (tmp_path / "a.csv").read_text().splitlines()
    shifted = lines[:2] + [f"{float(ln.split(',')[0]) + 5.0!r},{ln.split(',')[1]}"
                           for ln in lines[2:]]
    (tmp_path / "b.csv").write_text("\n".join(shifted) + "\n")
    t = np.linspace(0.0, 2.5, 501)
    a = knee_reference_series(_table_config(tmp_path / "a.csv").reference, t)
    b = knee_reference_series(_table_config(tmp_path / "b.csv").reference, t)
    for x, y in zip(a, b):  # the same spline up to the rounding of the shifted times
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-9 * np.max(np.abs(x)))


def test_open_table_follows_the_sine_inside_its_span(tmp_path):
    """A table that is not repeated (not-a-knot spline, two periods) against the closed
    form: the interpolation error is O(h^4) in value up to the ends too; within the
    periodic bound 5/384 h^4 M4 times 10 for the end conditions."""
    n = 200
    t_rows = np.arange(2 * n + 1) / n
    with open(tmp_path / "o.csv", "w") as f:
        f.write("time,knee_angle\n")
        for a in t_rows:
            f.write(f"{float(a)!r},{float(90.0 + 27.0 * np.sin(2 * math.pi * a))!r}\n")
    ref = _table_config(tmp_path / "o.csv", periodic=False).reference
    t = np.linspace(0.0, 2.0, 4001)
    q = knee_reference_series(ref, t)[0]
    want = PAPER.mean_angle + PAPER.amplitude * np.sin(2 * math.pi * t)
    bound = 10 * 5 / 384 * (1.0 / n) ** 4 * PAPER.amplitude * (2 * math.pi) ** 4
    assert np.max(np.abs(q - want)) < bound


def test_a_nul_in_the_table_path_is_a_problem_not_an_exception():
    """A case the validation property test drew: ``reference.file = "\\x00"``. The OS
    refuses such a path with ValueError; validation reports it instead."""
    from hydroknee.scenario import load as load_sc
    from hydroknee.validation import check

    sc = load_sc(overrides={"reference.kind": "table", "reference.file": "\x00"})
    problems = [p for p in check(sc) if p.key == "reference.file"]
    assert problems and problems[0].severity == "error"
    assert "NUL" in problems[0].reason


@pytest.mark.parametrize("values, warned", [
    ((0.5, 1.0, 3.6, 0.5), True),      # span 3.1 < pi, all within 2 pi: radians-like
    ((0.5, 1.0, 3.7, 0.5), False),     # span 3.2 > pi: a motion of degrees
    ((0.0, 6.0, 6.3, 0.0), False),     # span above pi and a value beyond 2 pi
    ((89.0, 90.0, 91.0, 89.0), False),  # a small motion in degrees beyond 2 pi
])
def test_a_degree_table_that_looks_like_radians_is_warned_about(tmp_path, values, warned):
    """The warning's boundaries (reference_table.unit_problems): a deg column spanning
    less than pi, every value within +-2 pi; none in rad, where read_table checks the
    opposite mistake."""
    from hydroknee.reference_table import DEGREE_SPAN_LIMIT, RADIAN_LIMIT, unit_problems

    assert DEGREE_SPAN_LIMIT == math.pi and RADIAN_LIMIT == 2 * math.pi
    path = tmp_path / "t.csv"
    path.write_text("time,knee_angle\n" + "".join(f"{i},{v}\n" for i, v in enumerate(values)))
    ref = ReferenceParams(kind="table", file=str(path), offset=90.0)
    problems = unit_problems(ref, load(ref)[0])
    assert [p.key for p in problems] == (["reference.angle_unit"] if warned else [])
    assert all(p.severity == "warning" for p in problems)
    rad = ReferenceParams(kind="table", file=str(path), angle_unit="rad", offset=0.0)
    if max(values) <= 2 * math.pi:
        assert unit_problems(rad, load(rad)[0]) == []


# ---- initial.rod_position = "reference" ------------------------------------------------------

def test_starting_on_the_paper_sine_is_its_x1d0_and_its_rod_speed():
    """The paper's sine starts at qd(0) = 90 deg, where the actuator length is
    L = sqrt(d5^2 + d6^2 - 2 d5 d6 cos(90 deg - q1 - q3)) = sqrt(0.037) m
    (tests/plant/test_linkage.py), so x1d(0) = sqrt(0.037) - d7; its speed is the central
    difference of x1d over +-h (the reach-checked rod_position of qd(+-h)), an oracle
    independent of the Jacobian initial_rod_state uses."""
    from hydroknee.params import Config, InitialState
    from hydroknee.plant.linkage import rod_position
    from hydroknee.reference_table import initial_rod_state

    cfg = Config()
    start = InitialState(rod_position="reference", rod_velocity="reference")
    x0, v0 = initial_rod_state(start, cfg.reference, cfg.kinematics)
    assert x0 == pytest.approx(math.sqrt(0.037) - cfg.kinematics.d7, abs=1e-12)
    g = geometry(cfg.kinematics)
    h = 1e-6
    q = knee_reference_series(cfg.reference, np.array([-h, h]))[0]
    speed = (float(rod_position(q[1], g)) - float(rod_position(q[0], g))) / (2 * h)
    assert v0 == pytest.approx(speed, rel=1e-8)
    assert v0 > 0.25  # the sine rises at t = 0: 27 deg x 2 pi /s through J ~ 0.056 m/rad
    # a number stays the number, "reference" for one key leaves the other alone
    assert initial_rod_state(InitialState(rod_position=-0.01, rod_velocity="reference"),
                             cfg.reference, cfg.kinematics) == (-0.01, v0)


@pytest.mark.parametrize("offset", [60.0, 75.0])
def test_starting_on_a_table_follows_its_offset(offset, tmp_path):
    """An interpolating spline passes through the table's first row, so x1d(0) is the
    linkage's rod position at (first angle + offset) deg, for every offset: the start
    moves with the offset and z1(0) = 0, where a copied number would be stale."""
    from hydroknee.plant.linkage import rod_position
    from hydroknee.sim.packing import initial_state

    cfg = _table_config(GAIT, time_column="time", angle_column="knee_flexion",
                        offset=offset, smoothing=0.0)
    cfg = cfg.model_copy(update={"initial": cfg.initial.model_copy(
        update={"rod_position": "reference", "observer": "rod"})})
    first = float(next(line for line in open(GAIT) if line[0].isdigit()).split(",")[1])
    x1d0 = float(rod_position(math.radians(first + offset), geometry(cfg.kinematics)))
    X = initial_state(cfg)
    assert X[L.XP] == pytest.approx(x1d0, abs=1e-15) and X[W1] == X[L.XP]


def test_the_flow_margins_load_holds_the_leg_against_gravity():
    """With the leg as the load, the flow margin's load includes the force that holds it:
    on a still reference (amplitude 0) with the disturbance off, the load is the hold
    F = m g d sin(theta_t + q - pi) / r(q), worked out here from the leg's keys and the
    linkage's moment arm r = dx1/dq by a central difference of the rod position."""
    from hydroknee import presets
    from hydroknee.flow import flow_margin
    from hydroknee.plant.linkage import geometry, rod_from_angle
    from hydroknee.scenario import apply_overrides

    q = math.radians(100.0)
    cfg = apply_overrides(presets.get("physical"), {
        "reference.amplitude": 0.0, "reference.mean_angle": q, "disturbance.scale": 0.0})
    g, leg = geometry(cfg.kinematics), cfg.leg
    h = 1e-6
    r = (rod_from_angle(q + h, g.d5, g.d6, g.d7, g.q_offset)[0]
         - rod_from_angle(q - h, g.d5, g.d6, g.d7, g.q_offset)[0]) / (2 * h)
    hold = leg.mass * leg.gravity * leg.com_distance * math.sin(leg.thigh_pitch + q - math.pi) / r
    margin = flow_margin(cfg)
    load = margin["load_force"]
    assert abs(hold) > 1.0  # the leg does weigh on the rod here
    assert load["min"] == pytest.approx(hold, rel=1e-6)
    assert load["max"] == pytest.approx(hold, rel=1e-6)
    # a still reference needs no flow: its margins are infinite, not a division by zero
    assert margin["extend"]["peak_need"] == margin["retract"]["peak_need"] == 0.0
    assert margin["extend"]["min_margin"] == margin["retract"]["min_margin"] == math.inf


def test_the_flow_margins_load_uses_the_references_own_acceleration():
    """On the paper's sine with the disturbance off the load is F = m x1d'' + c x1d', with
    x1d' = r q' and x1d'' = r q'' + r' q'^2 worked out here from q(t) = q0 + A sin(w t)
    and the linkage's r = dx1/dq, r' = d2x1/dq2 (rod_from_angle); a finite difference of
    the velocity would miss it by about 1e-8."""
    from hydroknee import presets
    from hydroknee.flow import flow_margin
    from hydroknee.plant.linkage import geometry, rod_from_angle
    from hydroknee.scenario import apply_overrides

    cfg = apply_overrides(presets.get("physical-2026a"), {"disturbance.scale": 0.0})
    out = flow_margin(cfg, series=True)["series"]
    ref, g, pl = cfg.reference, geometry(cfg.kinematics), cfg.plant
    w = 2 * math.pi * ref.frequency
    t = out["t"]
    q = ref.mean_angle + ref.amplitude * np.sin(w * t)
    dq = ref.amplitude * w * np.cos(w * t)
    ddq = -ref.amplitude * w * w * np.sin(w * t)
    _, r, dr = rod_from_angle(q, g.d5, g.d6, g.d7, g.q_offset)
    F = pl.mass * (r * ddq + dr * dq * dq) + pl.damping * r * dq
    np.testing.assert_allclose(out["F"], F, rtol=1e-10, atol=1e-9)
