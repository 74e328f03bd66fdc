"""One name per section, the former names read with a warning, ``schema_version`` in
every written file and record, and ``hydroknee scenario upgrade``.

The oracles: a file in the new spelling written by hand (the old file must resolve to
the same scenario), the hand-written text an upgrade must produce, and the values the
files state (``tomllib`` reads them back)."""

from __future__ import annotations

import ast
import json
import re
import tomllib
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner

from hydroknee import presets
from hydroknee.cli import main
from hydroknee.params import Config, SimParams, LinkageParams
from hydroknee.scenario import (SCHEMA_VERSION, SECTIONS, ScenarioError, apply_overrides,
                                canonical_key, load, upgrade_text)

ROOT = Path(__file__).resolve().parents[1]

OLD = """\
# a scenario of the first layout
preset = "retuned"   # the base

[sim]                # the run
duration = 0.25      # [s]
seed = 3

[linkage]
d1 = 0.055           # [m]

[plant]
valve_gain = 2e-6
"""

#: ``OLD`` in the new spelling, written by hand.
NEW = """\
preset = "retuned"
schema_version = 3

[simulation]
duration = 0.25
seed = 3

[kinematics]
d1 = 0.055

[plant]
valve_gain = 2e-6
"""

#: What ``scenario upgrade`` must make of ``OLD``: every comment and line kept, the
#: tables renamed, the version inserted after the leading comment.
UPGRADED = f"""\
# a scenario of the first layout
# layout version of the scenario file; a file without it is version 1; this version of hydroknee writes 3 and reads 1 to 3
schema_version = {SCHEMA_VERSION}
preset = "retuned"   # the base

[simulation]                # the run
duration = 0.25      # [s]
seed = 3

[kinematics]
d1 = 0.055           # [m]

[plant]
valve_gain = 2e-6
"""


def _run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


def _no_warnings():
    ctx = warnings.catch_warnings()
    ctx.__enter__()
    warnings.simplefilter("error")
    return ctx


# ---- the former names still read, with a warning naming the new key ---------------------

def test_an_old_file_resolves_to_the_scenario_of_its_new_spelling():
    with pytest.warns(FutureWarning) as caught:
        old = load(text=OLD)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new = load(text=NEW)
    assert old == new
    assert (new.simulation.duration, new.simulation.seed, new.kinematics.d1) == (0.25, 3, 0.055)
    texts = [str(w.message) for w in caught]
    assert any("[sim]" in t and "write [simulation]" in t for t in texts), texts
    assert any("[linkage]" in t and "write [kinematics]" in t for t in texts), texts
    assert all("scenario upgrade" in t for t in texts), texts


@pytest.mark.parametrize("old, new, value", [
    ("sim.dt", "simulation.dt", 2e-5),
    ("sim.log_every", "simulation.log_every", 7),
    ("linkage.d7", "kinematics.d7", 0.23),
])
def test_old_override_keys_give_the_same_configuration(old, new, value):
    base = presets.get("paper")
    with pytest.warns(FutureWarning, match=rf"{re.escape(old)} is deprecated.*write "
                                           rf"{re.escape(new)} instead"):
        got = apply_overrides(base, {old: value})
    assert got == apply_overrides(base, {new: value})
    assert type(got) is Config
    section, field = new.split(".")
    assert getattr(getattr(got, section), field) == value


def test_a_preset_override_dict_in_the_old_spelling_is_the_preset():
    """The ``physical-2026a`` preset's overrides with the keys of the first layout (as the
    stored search records give them) give the preset itself."""
    overrides = dict(presets.PRESET_OVERRIDES["physical-2026a"])
    old = {("sim." + k.partition(".")[2] if k.startswith("simulation.") else k): v
           for k, v in overrides.items()}
    assert "sim.dt" in old and "simulation.dt" not in old
    with pytest.warns(FutureWarning) as caught:
        assert apply_overrides(Config(), old) == presets.get("physical-2026a")
    texts = {str(w.message) for w in caught}
    assert {"sim.dt is deprecated: it is read as simulation.dt; write simulation.dt instead",
            "sim.tolerance is deprecated: it is read as simulation.tolerance; write "
            "simulation.tolerance instead"} == texts


def test_a_key_under_both_names_in_a_file_is_a_problem():
    with pytest.warns(FutureWarning):
        with pytest.raises(ScenarioError) as exc:
            load(text="[sim]\ndt = 2e-5\n[simulation]\ndt = 1e-5\n")
    assert "simulation.dt" in exc.value.message()
    assert "both sim.dt and simulation.dt" in exc.value.message()


def test_the_python_names_are_the_sections_and_the_old_ones_warn():
    cfg = presets.get("retuned")
    assert set(Config.model_fields) == {s for s in SECTIONS if s not in ("output",
                                                                         "validation")}
    with pytest.warns(FutureWarning, match="Config.sim is deprecated.*Config.simulation"):
        assert cfg.sim is cfg.simulation
    with pytest.warns(FutureWarning, match="Config.linkage is deprecated.*Config.kinematics"):
        assert cfg.linkage is cfg.kinematics
    with pytest.warns(FutureWarning) as caught:
        old = Config(sim=SimParams(duration=2.0), linkage=LinkageParams(d1=0.06))
    assert sorted(str(w.message) for w in caught) == [
        "linkage is deprecated: it is read as kinematics; write kinematics instead",
        "sim is deprecated: it is read as simulation; write simulation instead"]
    assert old == Config(simulation=SimParams(duration=2.0), kinematics=LinkageParams(d1=0.06))
    # a copy updated under a former name holds it in the new section, not beside it
    with pytest.warns(FutureWarning, match="model_copy.*'sim'.*'simulation'"):
        copied = cfg.model_copy(update={"sim": SimParams(duration=2.0)})
    assert copied.simulation.duration == 2.0 and "sim" not in copied.__dict__
    assert copied == cfg.model_copy(update={"simulation": SimParams(duration=2.0)})
    with pytest.raises(ValueError, match="give simulation only"):
        cfg.model_copy(update={"sim": SimParams(), "simulation": SimParams()})


def test_one_with_controller_for_configurations_and_scenarios():
    from hydroknee import params

    sc = load(preset="retuned")
    assert params.with_controller is Config.with_controller
    of = sc.with_controller("of")
    assert type(of) is type(sc) and of.preset == "retuned" and of.controller_name == "of"
    assert of.same_configuration(presets.get("retuned").with_controller("of"))


def test_a_sweep_spec_reads_the_old_names_with_a_warning():
    from hydroknee.sweep.spec import parse

    spec = ('preset = "retuned"\ncontrollers = ["sf"]\n[sim]\nduration = 0.01\n'
            '[grid]\n"linkage.d1" = [0.05, 0.055]\n')
    with pytest.warns(FutureWarning) as caught:
        old, problems = parse(text=spec)
    assert problems == []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new, problems = parse(text=spec.replace("[sim]", "[simulation]")
                              .replace('"linkage.d1"', '"kinematics.d1"'))
    assert problems == []
    assert list(old.grid) == ["kinematics.d1"] and old.base == new.base
    assert old.sha256() == new.sha256()
    texts = [str(w.message) for w in caught]
    assert any("write kinematics.d1" in t for t in texts) and any(
        "write [simulation]" in t for t in texts), texts


# ---- scenario upgrade ------------------------------------------------------------------------

def test_upgrade_keeps_the_comments_and_reloads_to_the_same_scenario_without_warning():
    up = upgrade_text(OLD)
    assert up.text == UPGRADED
    assert up.comments_kept and up.old_version == 1
    with pytest.warns(FutureWarning):
        old = load(text=OLD)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = load(text=up.text)
    assert again == old
    data = tomllib.loads(up.text)
    assert data["schema_version"] == 3 and not {"sim", "linkage"} & set(data)
    assert upgrade_text(up.text).text == up.text  # nothing more to do


def test_upgrade_turns_hold_steps_into_the_period_it_is_read_as():
    text = "[simulation]\ndt = 2e-5\n\n[disturbance]\nhold_steps = 3  # per draw\n"
    up = upgrade_text(text)
    assert up.comments_kept
    data = tomllib.loads(up.text)
    assert data["disturbance"] == {"random_period": 6e-5}  # 3 x 2e-5 s, by hand
    assert "# was hold_steps = 3" in up.text
    with pytest.warns(FutureWarning):
        old = load(text=text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load(text=up.text) == old


def test_upgrade_without_comments_when_the_text_defeats_the_rewrite():
    # a multi-line string holding a line that looks like a table header
    text = 'description = """\n[sim]\n"""\n[sim]\nseed = 4\n'
    up = upgrade_text(text)
    assert not up.comments_kept
    assert tomllib.loads(up.text) == {"schema_version": 3, "description": "[sim]\n",
                                      "simulation": {"seed": 4}}


def test_upgrade_command_refuses_to_overwrite_without_force(tmp_path):
    old = tmp_path / "old.toml"
    old.write_text(OLD)
    res = _run(["scenario", "upgrade", str(old)])  # in place, no --force
    assert res.exit_code == 2 and "--force" in res.stderr and "Traceback" not in res.output
    assert old.read_text() == OLD
    taken = tmp_path / "taken.toml"
    taken.write_text("x")
    res = _run(["scenario", "upgrade", str(old), "--out", str(taken)])
    assert res.exit_code == 2 and "exists" in res.stderr and "--force" in res.stderr
    assert taken.read_text() == "x"
    res = _run(["scenario", "upgrade", str(old), "--out", str(taken), "--force"])
    assert res.exit_code == 0, res.output
    assert taken.read_text() == UPGRADED and old.read_text() == OLD
    res = _run(["scenario", "upgrade", str(old), "--force"])
    assert res.exit_code == 0, res.output
    assert old.read_text() == UPGRADED
    res = _run(["scenario", "upgrade", str(old)])  # current now: nothing to overwrite
    assert res.exit_code == 0 and "nothing to do" in res.stdout
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check = _run(["scenario", "check", str(old)])
    assert check.exit_code == 0, check.output


@pytest.mark.parametrize("text, words", [
    ("preset = \n", ["not valid TOML"]),
    ("schema_version = 4\n", ["schema_version = 4", "newer version", "1 to 3"]),
    ("schema_version = \"2\"\n", ["schema_version = '2'", "an integer from 1 to 3"]),
    ("[sim]\nstep = 1e-5\n", ["simulation.step", "unknown key", "did you mean"]),
    ("[linkage]\nd1 = -1.0\n", ["kinematics.d1 = -1.0", "> 0"]),
    ("[sim]\nseed = 1\n[simulation]\nseed = 2\n", ["both sim.seed and simulation.seed"]),
])
def test_upgrade_of_a_bad_file_exits_2_naming_the_problem(text, words, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    res = _run(["scenario", "upgrade", str(bad), "--out", str(tmp_path / "new.toml")])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and res.stderr.startswith("error: ")
    for word in words:
        assert word in res.stderr, res.stderr
    assert not (tmp_path / "new.toml").exists() and bad.read_text() == text


def test_upgrade_of_a_missing_file_exits_2(tmp_path):
    res = _run(["scenario", "upgrade", str(tmp_path / "none.toml"), "--out",
                str(tmp_path / "new.toml")])
    assert res.exit_code == 2 and "not found" in res.stderr


def test_a_layout_this_version_does_not_read_is_refused_when_loading():
    with pytest.raises(ScenarioError) as exc:
        load(text="schema_version = 4\n")
    assert "schema_version = 4" in exc.value.message()
    assert load(text="schema_version = 1\n") == load(text="schema_version = 2\n") \
        == load(text="schema_version = 3\n")


# ---- schema_version in what is written -------------------------------------------------------

def test_written_results_carry_the_schema_version(tmp_path):
    out = tmp_path / "run"
    res = _run(["simulate", "--preset", "paper", "--controller", "sf", "--duration", "0.005",
                "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert tomllib.loads((out / "scenario.toml").read_text())["schema_version"] == 3
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["scenario_schema_version"] == 3
    csv = tmp_path / "run.csv"
    res = _run(["simulate", "--preset", "paper", "--controller", "sf", "--duration", "0.005",
                "--out", str(csv)])
    assert res.exit_code == 0, res.output
    assert tomllib.loads((tmp_path / "run.scenario.toml").read_text())["schema_version"] == 3
    assert json.loads((tmp_path / "run.provenance.json").read_text())[
        "scenario_schema_version"] == 3
    show = _run(["scenario", "show", "--preset", "physical-2026a"])
    assert tomllib.loads(show.stdout)["schema_version"] == 3


def test_the_shipped_scenarios_are_of_the_current_layout():
    for path in [ROOT / "scenarios" / "paper.toml", *(ROOT / "scenarios" / "gait").glob(
            "*.toml")]:
        data = tomllib.loads(path.read_text())
        assert not {"sim", "linkage"} & set(data), path
    assert tomllib.loads((ROOT / "scenarios" / "paper.toml").read_text())[
        "schema_version"] == SCHEMA_VERSION


# ---- the key strings of the checks -----------------------------------------------------------

def _key_tokens(path: Path) -> set[str]:
    """Every ``section.key`` named in a string of ``path`` (messages and key names)."""
    sections = "|".join(sorted(set(SECTIONS) | {"sim", "linkage"}, key=len, reverse=True))
    token = re.compile(rf"(?<![\w.])(?:{sections})\.[a-z_][a-z0-9_]*(?:\.[a-z_][a-z0-9_]*)?")
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            found |= set(token.findall(node.value))
    return found


def test_every_key_string_of_the_checks_is_a_key():
    """The checks (validation/) and the rates (analysis/rates.py) name keys in its messages and problems: each is a key of the
    scenario in its one spelling (a table such as ``controller.pid`` counts; a module
    path such as ``plant.servo_valve`` is not a key and is left out)."""
    import hydroknee.plant as plant_pkg
    from hydroknee.scenario.keys import table_record

    modules = {p.stem for p in Path(plant_pkg.__file__).parent.glob("*.py")}
    src = Path(__file__).resolve().parents[1] / "src" / "hydroknee"
    files = [*sorted((src / "validation").glob("*.py")), src / "analysis" / "rates.py"]
    tokens = set().union(*(_key_tokens(f) for f in files))
    assert len(tokens) > 30  # the checks name many keys
    for tok in sorted(tokens):
        sec, _, rest = tok.partition(".")
        if sec == "plant" and rest.partition(".")[0] in modules:
            continue
        assert sec not in ("sim", "linkage"), f"{tok}: a former section name"
        full = canonical_key(tok)
        assert full == tok or table_record(tok) is not None, f"{tok} is not a key"


# ---- layout 3: the law's table, a discriminated union on the law's name ----------------------

#: A file of layout 2: the backstepping law's keys in [controller] itself, and a table of a
#: law that does not run (a layout-2 dump held every law's table).
LAYOUT2 = """\
schema_version = 2
preset = "retuned"

[controller]
k1 = 8.0        # the virtual law's gain
sample_period = 1e-4

[controller.pid]
kp = 30.0
"""

#: The same run written in layout 3 by hand.
LAYOUT3 = """\
schema_version = 3
preset = "retuned"

[controller]
sample_period = 1e-4

[controller.backstepping]
k1 = 8.0
"""


def test_a_layout_2_file_is_read_as_its_layout_3_spelling_with_a_warning():
    with pytest.warns(FutureWarning) as caught:
        old = load(text=LAYOUT2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new = load(text=LAYOUT3)
    assert old.sha256() == new.sha256()
    assert new.controller.backstepping.k1 == 8.0 and new.controller.kind == "backstepping"
    texts = [str(w.message) for w in caught]
    assert any("k1" in t and "[controller.backstepping]" in t for t in texts), texts
    assert any("[controller.pid]" in t and "left out" in t for t in texts), texts


def test_upgrade_moves_the_backstepping_keys_and_comments_out_the_other_laws_table():
    up = upgrade_text(LAYOUT2)
    assert up.comments_kept and up.old_version == 2
    assert "backstepping.k1 = 8.0        # the virtual law's gain" in up.text
    assert "# [controller.pid]" in up.text and "# kp = 30.0" in up.text
    data = tomllib.loads(up.text)
    assert data["controller"] == {"backstepping": {"k1": 8.0}, "sample_period": 1e-4}
    assert data["schema_version"] == 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = load(text=up.text)
    assert again.sha256() == load(text=LAYOUT3).sha256()
    assert upgrade_text(up.text).changes == []  # current now


def test_a_table_of_a_law_that_does_not_run_is_refused():
    text = LAYOUT3.replace("[controller]\n", '[controller]\nkind = "pid"\n')
    with pytest.raises(ScenarioError) as exc:
        load(text=text)
    msg = exc.value.message()
    assert "controller.backstepping" in msg and "'pid'" in msg
    # the same table with the law that runs it is fine
    assert load(text=LAYOUT3).controller.backstepping.k1 == 8.0
    with pytest.raises(ScenarioError) as exc:  # a --set key of another law's table
        load(text=LAYOUT3, overrides={"controller.pid.kp": "3"})
    assert "controller.pid.kp" in exc.value.message()
    assert "'backstepping'" in exc.value.message()


def test_a_set_of_another_laws_key_exits_2_on_the_command_line():
    res = _run(["scenario", "show", "--preset", "physical-sf",
                "--set", "controller.pid.kp=3"])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "controller.pid.kp" in res.stderr and "pid law" in res.stderr
    res = _run(["scenario", "show", "--preset", "physical", "--set", "controller.k1=3"])
    assert res.exit_code == 2 and "controller.backstepping.k1" in res.stderr


def test_a_tuned_preset_carries_its_laws_table_only():
    shown = tomllib.loads(_run(["scenario", "show", "--preset", "physical-pid"]).stdout)
    laws = {k for k, v in shown["controller"].items() if isinstance(v, dict)}
    assert shown["controller"]["kind"] == "pid" and laws == {"pid"}
    # its gains are the fair tuning's record (data/fair/physical.json), read directly
    record = json.loads((ROOT / "src/hydroknee/data/fair/physical.json").read_text())
    gains = record["controllers"]["pid"]["gains"]
    assert shown["controller"]["pid"]["kp"] == gains["controller.pid.kp"]


def test_a_plant_preset_carries_a_table_per_law_and_a_switch_finds_it():
    """``physical`` names its own PID gains; ``--controller pid`` on it runs them, and
    the dump then holds the PID's table, not the backstepping law's."""
    own = tomllib.loads((ROOT / "src/hydroknee/data/presets/physical.toml").read_text())
    sc = load(preset="physical", overrides={"controller.kind": "pid"})
    assert sc.controller.pid.kp == own["controller"]["pid"]["kp"]
    data = tomllib.loads(sc.canonical_toml())
    assert "pid" in data["controller"] and "backstepping" not in data["controller"]


def test_the_hash_does_not_see_the_tables_of_laws_that_do_not_run():
    base = presets.get("physical-sf")
    other = apply_overrides(base, {"controller.pid.kp": 1.0, "controller.smc.surface_bandwidth": 9.0})
    assert other.controller.pid.kp == 1.0  # kept, for a switch to the PID
    from hydroknee.scenario import Scenario

    assert Scenario(**dict(base)).sha256() == Scenario(**dict(other)).sha256()
    assert Scenario(**dict(base.with_controller("pid"))).sha256() != \
        Scenario(**dict(other.with_controller("pid"))).sha256()
