"""The fidelity ladder's rungs per top preset (hydroknee.experiments.ladder_rungs).

Oracles, none of them the rung builder itself: every dotted key of a scenario compared
one by one between neighbouring rungs (each rung changes exactly the keys it declares);
the top preset's own configuration (the top rung is it); the paper's defaults
(``Config()``, the bottom rung); the controllers' model mass and the paper valve's gain
by hand (the linkage's arm by a central difference of the rod-from-angle map, the steady
pressures by a linear solve of the flow and force balances); validation's own refusals
for the orders the ladder avoids; and the ``physical-2026a`` ladder's seven rungs as they were
written before the rungs took their titles from the top.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroknee.experiments import ladder_rungs as lr
from hydroknee.params import CONTROLLERS, Config
from hydroknee.plant.linkage import geometry, rod_position
from hydroknee.presets import get
from hydroknee.scenario import apply_overrides
from hydroknee.scenario.keys import all_keys, key_value
from hydroknee.sim.packing import controller_model
from hydroknee.validation import check

#: Every leaf key of a configuration (the scenario's [output] and [validation] aside).
KEYS = [k for k in all_keys() if k.split(".")[0] in Config.model_fields]


def _changed(a: Config, b: Config) -> set[str]:
    return {k for k in KEYS if key_value(a, k) != key_value(b, k)}


@pytest.mark.parametrize("top", sorted(lr.LADDERS))
def test_each_rung_changes_exactly_its_declared_keys_and_the_top_is_the_preset(top):
    ladder = lr.LADDERS[top]
    preset = get(top)
    rungs = lr.ladder_rungs(ladder)
    configs = lr.rung_configs(preset, ladder=ladder)
    assert [r.name for r in rungs] == list(ladder.rungs) and len(configs) == len(rungs)
    assert configs[-1] == preset  # the top rung is the preset, every key
    for i in range(1, len(rungs)):
        changed = _changed(configs[i - 1], configs[i])
        declared = set(rungs[i].keys)
        assert changed <= declared, (rungs[i].name, changed - declared)
        # a declared key that the rung does not change has the same value below and at
        # the top (so the rung brings it unchanged)
        for k in declared - changed:
            assert key_value(configs[0], k) == key_value(preset, k), (rungs[i].name, k)
    # below, every key of a rung is the paper's default (the paper valve's gain aside)
    paper = Config()
    for k in {k for r in rungs for k in r.keys} - {"plant.valve_gain"}:
        assert key_value(configs[0], k) == key_value(paper, k), k
    # and what no rung declares is the preset's on every rung
    rest = set(KEYS) - {k for r in rungs for k in r.keys}
    for cfg in configs:
        assert not _changed(cfg, preset) & rest


def test_the_physical_ladder_is_its_seven_rungs_as_they_were():
    """The titles and keys the physical-2026a ladder had while they were written out by hand."""
    assert [(r.name, r.title, r.keys) for r in lr.ladder_rungs("physical-2026a")] == [
        ("paper", "the paper's valve (3)-(4), unbounded command", ()),
        ("saturation", "+ the valve's rated input, +-10 V", ("plant.command_limit",)),
        ("orifice", "+ critically lapped 4/3 servo valve: orifice flow, 14 MPa supply, "
         "tank, 20 L/min at 3.5 MPa per land",
         ("plant.valve_model", "plant.supply_pressure", "plant.tank_pressure",
          "plant.rated_flow", "plant.rated_pressure_drop", "plant.laminar_pressure")),
        ("spool", "+ spool dynamics, second order, 100 Hz",
         ("plant.spool_bandwidth", "plant.spool_damping")),
        ("cavitation", "+ cavitation floor and relief valve",
         ("plant.pressure_clamp", "plant.min_pressure", "plant.max_pressure")),
        ("friction", "+ Coulomb and Stribeck seal friction",
         ("plant.coulomb_friction", "plant.stribeck_friction", "plant.stribeck_velocity",
          "plant.friction_velocity")),
        ("sampled", "+ 1 kHz sampled-data control, 1 um position quantisation, 10 kPa "
         "pressure noise, velocity by difference",
         ("controller.sample_period", "controller.delay_samples",
          "sensor.position_resolution", "sensor.position_noise", "sensor.pressure_noise",
          "sensor.velocity")),
    ]
    assert lr.RUNGS == lr.ladder_rungs("physical-2026a")
    # the retuned gains climb the same ladder; the physical gains their own
    assert lr.ladder_of("retuned") is lr.ladder_of("physical-2026a") is lr.LADDERS["physical-2026a"]
    assert lr.ladder_of("physical") is lr.LADDERS["physical"]
    assert lr.ladder_of("a scenario's label") is lr.LADDERS["physical-2026a"]
    # a tuned preset climbs its plant's ladder
    assert lr.ladder_of("physical-sf") is lr.LADDERS["physical"]
    assert lr.ladder_of("physical-2026a-pid") is lr.LADDERS["physical-2026a"]
    assert lr.ladder_of("retuned-sf") is lr.LADDERS["physical-2026a"]


def test_every_rung_of_the_exo_ladder_is_a_plant_validation_accepts():
    for rung, cfg in zip(lr.ladder_rungs("physical"), lr.rung_configs(get("physical"), ladder="physical")):
        assert check(cfg, list(CONTROLLERS)) == [], rung.name


@pytest.mark.parametrize("order, refused", [
    # air below the cavitation floor: air needs the clamp with a floor >= 1 kPa
    (("paper", "leg", "saturation", "orifice", "lap", "spool", "slew", "air", "cavitation",
      "friction", "sampled"), "plant.air_fraction"),
    # the lap below the orifice valve: null leakage needs it
    (("paper", "leg", "saturation", "lap", "orifice", "spool", "slew", "cavitation", "air",
      "friction", "sampled"), "plant.null_leakage"),
    # the slew limit below the spool: it needs spool dynamics
    (("paper", "leg", "saturation", "orifice", "lap", "slew", "spool", "cavitation", "air",
      "friction", "sampled"), "plant.spool_slew_rate"),
])
def test_the_orders_the_exo_ladder_avoids_are_refused_by_validation(order, refused):
    ladder = lr.Ladder("physical", order, extra_keys=lr.LADDERS["physical"].extra_keys,
                       paper_valve_gain=True)
    errors = [str(p) for cfg in lr.rung_configs(get("physical"), ladder=ladder)
              for p in check(cfg, list(CONTROLLERS)) if p.severity == "error"]
    assert any(refused in e for e in errors), errors


def test_the_leg_rung_gives_the_controllers_the_legs_equivalent_mass():
    """Below the leg the law's model mass is the paper's 10 kg; from the leg rung on
    J / r(q_mean)^2 + m_rod, r by a central difference of the linkage's map."""
    exo = get("physical")
    names = lr.LADDERS["physical"].rungs
    configs = lr.rung_configs(exo, ladder="physical")
    geom = geometry(exo.kinematics)
    q, h = exo.reference.mean_angle, 1e-6
    r = (float(rod_position(q + h, geom)) - float(rod_position(q - h, geom))) / (2 * h)
    by_hand = exo.leg.inertia / r ** 2 + exo.plant.mass
    for name, cfg in zip(names, configs):
        mass = controller_model(cfg)["mass"]
        if names.index(name) < names.index("leg"):
            assert cfg.plant.load == "paper" and mass == Config().plant.mass == 10.0
        else:
            assert cfg.plant.load == "leg" and mass == pytest.approx(by_hand, rel=1e-6)
    assert f"model mass {float(f'{by_hand:.3g}'):g} kg" in lr.ladder_rungs("physical")[1].title


def test_the_exo_paper_valve_is_its_orifice_valve_linearised():
    """kv of rungs 1-3 by hand: the steady pressures of motion against the expected load
    solved as two linear equations each way, the lands' gains at them, their geometric
    mean (docs/fidelity.md, section 2)."""
    exo = get("physical")
    pl, ds = exo.plant, exo.disturbance
    F = pl.mass * ds.scale * (ds.fd_const + 0.5 * ds.fd_random + ds.fe_const)
    Ab, As, Psup, Pt = pl.area_b, pl.area_s, pl.supply_pressure, pl.tank_pressure
    t2 = (Ab / As) ** 2
    # extending: Psup - Pb = t2 (Ps - Pt), Pb Ab - Ps As = F
    Pb_e, _ = np.linalg.solve([[1.0, t2], [Ab, -As]], [Psup + t2 * Pt, F])
    # retracting: Pb - Pt = t2 (Psup - Ps), Pb Ab - Ps As = F
    _, Ps_r = np.linalg.solve([[1.0, t2], [Ab, -As]], [Pt + t2 * Psup, F])
    full = pl.command_limit  # zero lap: the full command opens fully
    kv_e = pl.rated_flow * math.sqrt((Psup - Pb_e) / pl.rated_pressure_drop) / full
    kv_r = pl.rated_flow * math.sqrt((Psup - Ps_r) / pl.rated_pressure_drop) / full
    kv = math.sqrt(kv_e * kv_r)
    configs = lr.rung_configs(exo, ladder="physical")
    names = lr.LADDERS["physical"].rungs
    for name, cfg in zip(names, configs):
        if names.index(name) < names.index("orifice"):
            assert cfg.plant.valve_model == "paper"
            assert cfg.plant.valve_gain == pytest.approx(kv, rel=1e-12)
        else:
            assert cfg.plant.valve_gain == exo.plant.valve_gain  # the preset's, unread
    assert f"kv = {kv:.4g} m^3/(s V)" in lr.ladder_rungs("physical")[0].title
    # the physical-2026a ladder keeps its preset's own plant.valve_gain on every rung
    assert {c.plant.valve_gain for c in lr.rung_configs(get("physical-2026a"))} == \
        {get("physical-2026a").plant.valve_gain}


def test_the_titles_are_the_tops_values():
    exo = get("physical")
    titles = {r.name: r.title for r in lr.ladder_rungs("physical")}
    assert titles["orifice"].endswith("7 MPa supply, tank, 1.1 L/min at 3.5 MPa per land")
    assert titles["lap"] == "+ zero-lapped valve (no overlap), null leakage 3 % of the " \
        "rated flow"  # 5.521e-7 / 1.84e-5 = 3.0 %
    assert titles["spool"] == "+ spool dynamics, second order, 120 Hz"
    assert titles["slew"] == "+ the spool's slew-rate limit, 2400 V/s"
    assert titles["cavitation"] == "+ cavitation floor at 1 kPa and relief valve"
    assert titles["air"] == "+ 1 % entrained air in the oil, polytropic exponent 1.4"
    assert "the command 1 sample late" in titles["sampled"]
    # another top's values give other titles
    other = apply_overrides(exo, {"plant.supply_pressure": 1.05e7, "plant.air_fraction": 0.02,
                                  "plant.spool_bandwidth": 150.0,
                                  "controller.delay_samples": 2})
    titles = {r.name: r.title for r in lr.ladder_rungs("physical", other)}
    assert "10.5 MPa supply" in titles["orifice"] and "2 % entrained air" in titles["air"]
    assert "150 Hz" in titles["spool"] and "the command 2 samples late" in titles["sampled"]


@pytest.mark.parametrize("top, kept", [
    ("physical-2026a", {"plant.valve_gain"}),
    # the sized cylinder and its oil (docs/fidelity.md, the physical ladder)
    ("physical", {"plant.area_b", "plant.area_s", "plant.volume_b", "plant.volume_s",
             "plant.bulk_modulus", "plant.damping"}),
])
def test_the_plant_keys_a_ladder_leaves_to_its_base_are_the_documented_ones(top, kept):
    """Of the plant's, the leg's and the sensors' keys in which the top preset is not
    the paper's model, the ladder's bottom rung keeps only these at the preset's value."""
    preset, paper = get(top), Config()
    differs = {k for k in KEYS if k.split(".")[0] in ("plant", "leg", "human", "sensor")
               and key_value(preset, k) != key_value(paper, k)}
    bottom = lr.rung_configs(preset, ladder=top)[0]
    assert {k for k in differs if key_value(bottom, k) == key_value(preset, k)} == kept
