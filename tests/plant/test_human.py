"""The wearer's torque table ([human], kind = "table") and the ``hydroknee leg``
command: each with an oracle outside the code (a hand calculation of Winter's
fractions, the sealed rest with a constant torque, the RMS of a known signal)."""

from __future__ import annotations

import math

import pytest
from click.testing import CliRunner

from hydroknee import simulate
from hydroknee.cli import main
from hydroknee.plant.leg import arm_at
from hydroknee.plant.linkage import angle_from_rod, geometry, rod_position
from hydroknee.scenario import ScenarioError, load

SEATED = math.pi / 2


def _sealed(tmp_path, table: str, **sets):
    """The leg on a sealed cylinder (the open-loop controller at 0 V in the paper
    valve's deadband: no flow; no leakage, no disturbances, no friction, no passive
    terms), with the human's torque table ``table``."""
    (tmp_path / "torque.csv").write_text(table)
    base = {"plant.load": "leg", "plant.mass": 1.0, "plant.internal_leakage": 0.0,
            "plant.external_leakage": 0.0, "disturbance.scale": 0.0,
            "controller.open_loop": True, "input.kind": "constant", "input.offset": 0.0,
            "controller.sample_period": 1e-4, "simulation.dt": 1e-4,
            "simulation.log_every": 10, "human.kind": "table",
            "human.file": str(tmp_path / "torque.csv")}
    return load(preset="paper", overrides={**base, **sets})


def test_a_constant_human_torque_is_held_by_the_sealed_cylinder(tmp_path):
    """A wearer pushing 6 N m into extension, gravity off (a horizontal shank's torque
    is carried elsewhere: leg.gravity = 0): the sealed rod comes to rest where
    Pb Ab - Ps As = -tau_h / r(q), the force that holds the torque through the arm; the
    interaction metrics are that constant torque, RMS and peak, 6 N m (by hand)."""
    table = "time,knee_torque\n0,6.0\n1,6.0\n2,6.0\n3,6.0\n"
    sc = _sealed(tmp_path, table, **{"leg.gravity": 0.0, "plant.bulk_modulus": 1e7,
                                     "plant.damping": 2000.0, "simulation.duration": 2.0,
                                     "human.periodic": False,
                                     "initial.rod_position": float(rod_position(
                                         SEATED, geometry(load(preset="paper").kinematics)))})
    run = simulate(sc, "open-loop")
    assert not run.stopped_early
    g = geometry(sc.kinematics)
    x = run.series["x1"][-1]
    q = float(angle_from_rod(x, g.d5, g.d6, g.d7, g.q_offset))
    held = run.series["Pb"][-1] * sc.plant.area_b - run.series["Ps"][-1] * sc.plant.area_s
    assert held == pytest.approx(-6.0 / float(arm_at(q, g)), rel=1e-4)
    assert run.metrics["interaction_torque_rms"] == pytest.approx(6.0, rel=1e-9)
    assert run.metrics["interaction_torque_peak"] == pytest.approx(6.0, rel=1e-9)


def test_a_periodic_torque_tables_rms_is_the_signals(tmp_path):
    """A sine of amplitude 4 N m at 1 Hz, tabulated every 10 ms over one cycle and
    repeated: over 2 s its RMS is 4 / sqrt(2) = 2.828 N m and its peak 4 N m (by hand,
    within the spline's and the sampling's error)."""
    rows = "\n".join(f"{k / 100:.2f},{4.0 * math.sin(2 * math.pi * k / 100):.12f}"
                     for k in range(101))
    sc = _sealed(tmp_path, "time,knee_torque\n" + rows + "\n",
                 **{"simulation.duration": 2.0, "plant.bulk_modulus": 1e7,
                    "plant.damping": 5000.0})
    run = simulate(sc, "open-loop")
    assert run.metrics["interaction_torque_rms"] == pytest.approx(4.0 / math.sqrt(2), rel=2e-3)
    assert run.metrics["interaction_torque_peak"] == pytest.approx(4.0, rel=1e-3)


@pytest.mark.parametrize("sets, key", [
    ({"human.torque_column": "tau"}, "human.torque_column"),
    ({"human.periodic": False, "simulation.duration": 5.0}, "simulation.duration"),
    ({"plant.load": "paper"}, "human.kind"),
])
def test_a_bad_human_table_is_refused_by_the_key_that_names_it(tmp_path, sets, key):
    """A column the table lacks, a table shorter than the run that does not repeat, a
    table without the leg: validation's error names the key."""
    from hydroknee.validation import check

    table = "time,knee_torque\n0,1.0\n1,2.0\n2,1.5\n3,1.0\n"
    try:
        sc = _sealed(tmp_path, table, **sets)
    except ScenarioError as exc:  # refused while loading
        problems = exc.problems
    else:
        problems = [p for p in check(sc, ["open-loop"]) if p.severity == "error"]
    assert key in [p.key for p in problems], [str(p) for p in problems]


def test_the_leg_command_prints_winters_fractions_for_a_wearer():
    """75 kg, 1.75 m, by hand from Winter's Table 4.1: shank 0.0465 x 75 = 3.4875 kg,
    length 0.246 x 1.75 = 0.4305 m, centre 0.433 x 0.4305 = 0.18641 m from the knee;
    foot 0.0145 x 75 = 1.0875 kg at the ankle, 0.4305 m. Mass 4.575 kg; centre
    (3.4875 x 0.18641 + 1.0875 x 0.4305) / 4.575 = 0.24443 m. Inertia: the shank's
    3.4875 ((0.302 x 0.4305)^2 + 0.18641^2) = 0.18013, the foot's 1.0875 ((0.475 x
    0.266)^2 + 0.4305^2) = 0.21891 (foot length 0.152 x 1.75 = 0.266 m): 0.39904 kg m^2."""
    res = CliRunner().invoke(main, ["leg", "--body-mass", "75", "--height", "1.75"])
    assert res.exit_code == 0, res.output
    values = {line.split("=")[0].strip(): float(line.split("=")[1].split("#")[0])
              for line in res.output.splitlines() if "=" in line and not line.startswith("#")}
    assert values["mass"] == pytest.approx(4.575, rel=1e-6)
    assert values["com_distance"] == pytest.approx(0.24443, rel=1e-4)
    assert values["inertia"] == pytest.approx(0.18013 + 0.21891, rel=1e-4)
    # a link of 2 kg over the shank's length adds 2 x 0.4305^2 / 3 to the inertia
    res = CliRunner().invoke(main, ["leg", "--body-mass", "75", "--height", "1.75",
                                    "--exo-mass", "2"])
    linked = {line.split("=")[0].strip(): float(line.split("=")[1].split("#")[0])
              for line in res.output.splitlines() if "=" in line and not line.startswith("#")}
    assert linked["mass"] == pytest.approx(6.575, rel=1e-6)
    assert linked["inertia"] - values["inertia"] == pytest.approx(2 * 0.4305 ** 2 / 3, rel=1e-4)


@pytest.mark.parametrize("args, name", [
    (["--body-mass", "-3", "--height", "1.75"], "--body-mass"),
    (["--body-mass", "75", "--height", "0"], "--height"),
    (["--body-mass", "75", "--height", "1.75", "--exo-mass", "500"], "--exo-mass"),
    (["--body-mass", "75", "--height", "1.75", "--exo-length", "-1"], "--exo-length"),
])
def test_the_leg_command_refuses_a_bad_wearer_by_name(args, name):
    res = CliRunner().invoke(main, ["leg", *args])
    assert res.exit_code == 2 and name in res.output and "Traceback" not in res.output
