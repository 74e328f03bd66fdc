"""Every key a cross-field check names is a key of a scenario.

The checks read keys (:attr:`Check.reads`), report problems on keys (``Problem(key)``,
``depends``) and name keys in their messages. The oracle is the scenario's own key
list, :func:`hydroknee.scenario.keys.all_keys` (built from the pydantic records, in
their canonical spelling): a misspelt or renamed key is not in it. The source is read
as written (every string constant of the checks and the rate analysis, docstrings
aside), and the checks are also run, so keys formed at run time are covered too.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import hydroknee
from hydroknee import analysis, validation
from hydroknee.scenario import SECTIONS, resolve
from hydroknee.scenario.keys import all_keys
from hydroknee.scenario.toml_io import raw_data

PACKAGE = Path(hydroknee.__file__).resolve().parent
# the checks, the rate analysis, and the laws' declarations (whose loop gains name the
# keys the sampled-loop check reports on)
SOURCES = sorted([*(PACKAGE / "validation").glob("*.py"), *(PACKAGE / "analysis").glob("*.py"),
                  *(PACKAGE / "control").glob("*.py")])
KEYS = set(all_keys())
#: The sub-tables (``controller.pid``, ``controller.python``), which a message may name.
TABLES = {k.rsplit(".", 1)[0] for k in KEYS if k.count(".") >= 2}
# a dotted name whose first part is a scenario section, not itself part of a longer
# dotted name (``hydroknee.validation.check`` is a module path, not a key)
_KEY_LIKE = re.compile(r"(?<![\w.])(?:%s)\.[a-z0-9_]+(?:\.[a-z0-9_]+)*(?![\w.(])"
                       % "|".join(SECTIONS))


def _unknown(keys) -> list[str]:
    return sorted({k for k in keys if k not in KEYS and k not in TABLES})


def _strings(path: Path) -> list[str]:
    """The string constants of a module, its docstrings left out (f-strings: their
    constant parts)."""
    tree = ast.parse(path.read_text(), str(path))
    docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                  if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef))
                  and node.body and isinstance(node.body[0], ast.Expr)
                  and isinstance(node.body[0].value, ast.Constant)}
    return [node.value for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and id(node) not in docstrings]


def _named_keys(text: str) -> list[str]:
    return _KEY_LIKE.findall(text)


def test_the_oracle_refuses_a_misspelt_key():
    assert _unknown(["plant.area_b", "plant.area_bb", "sim.dt", "kinematics.d9"]) == [
        "kinematics.d9", "plant.area_bb", "sim.dt"]
    assert _named_keys('f"plant.area_bb = {x}" and hydroknee.validation.check()') == [
        "plant.area_bb"]


def test_the_source_scan_finds_the_keys_of_the_checks():
    found = {k for path in SOURCES for s in _strings(path) for k in _named_keys(s)}
    # keys spelt out in full in the checks' source (a sample)
    assert {"controller.sample_period", "simulation.dt", "initial.rod_position",
            "controller.smc.switching_gain", "kinematics.d7", "controller.pid.kp"} <= found


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_key_in_the_source_is_a_scenario_key(path):
    assert _unknown(k for s in _strings(path) for k in _named_keys(s)) == []


def test_every_key_a_check_reads_is_a_scenario_key():
    reads = [k for item in validation.CHECKS for k in item.reads]
    assert len(reads) > 100
    assert _unknown(reads) == []


def test_every_key_group_is_made_of_scenario_keys():
    from hydroknee.analysis import rates
    from hydroknee.validation import context

    groups = {f"{m.__name__}.{name}": value for m in (rates, context)
              for name, value in vars(m).items()
              if name.endswith("_KEYS") and isinstance(value, tuple)}
    assert {"hydroknee.analysis.rates.PLANT_KEYS",
            "hydroknee.validation.context.STROKE_KEYS"} <= set(groups)
    assert {name: _unknown(keys) for name, keys in groups.items()} == {
        name: [] for name in groups}


# scenarios that make most checks report (with the presets' own), and their controllers
_VARIATIONS = [{}, {"simulation.dt": 1e-3}, {"controller.sample_period": 1.5e-5},
               {"controller.sample_period": 1e-3, "controller.delay_samples": 1},
               {"controller.sample_period": 2e-4, "sensor.velocity": "observer"},
               {"controller.backstepping.k2": 0.5, "controller.backstepping.kd": 0.2}, {"controller.kb": 1e-6},
               {"reference.amplitude": 3.0}, {"reference.mean_angle": 2.5},
               {"initial.rod_position": 0.5}, {"simulation.duration": 1e6},
               {"disturbance.random_period": 1.5e-5},
               {"plant.valve_model": "orifice", "plant.command_limit": 0.0},
               {"plant.pressure_clamp": True, "plant.max_pressure": 1.0},
               {"plant.stribeck_friction": 10.0, "plant.friction_velocity": 1.0},
               {"controller.open_loop": True, "input.kind": "chirp",
                "input.start_time": 20.0, "input.frequency_end": 1e6},
               {"controller.kind": "pid", "controller.sample_period": 0.0},
               {"controller.kind": "smc", "controller.sample_period": 1e-3},
               {"sensor.position_noise": 1e-6, "controller.sample_period": 0.0},
               {"simulation.dt": "auto", "controller.sample_period": 0.0},
               {"plant.bulk_modulus": 1e300}, {"simulation.dt": 20.0},
               {"plant.spool_bandwidth": 200.0, "plant.coulomb_friction": 30.0}]


def test_every_key_a_check_reports_or_a_rate_names_is_a_scenario_key():
    reported, named, rates = set(), set(), 0
    for preset in ("paper", "physical-2026a"):
        for overrides in _VARIATIONS:
            sc = resolve(raw_data(None, None, preset), overrides, origin="test").scenario
            for controllers in (None, "study", ("pid", "ladrc", "smc", "open-loop")):
                for p in validation.check(sc, controllers):
                    reported.update((p.key, *p.depends))
                    named.update(_named_keys(f"{p.allowed} {p.reason}"))
            for _, _, main, keys in analysis.rates.time_scales(sc, "study"):
                named.update((main, *keys))
                rates += 1
    assert len(reported) > 40 and len(named) > 40 and rates > 200
    assert _unknown(reported) == [] and _unknown(named) == []
