"""Scenario files: parsing, resolution, round trips and hashing (property-based), and the
shipped example files."""

from __future__ import annotations

import math
import types
import typing
import random
import re
from pathlib import Path

import pytest
import tomllib
from annotated_types import Ge, Gt, Le, Lt
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hydroknee import presets
from hydroknee.params import Config
from hydroknee.scenario import (SECTIONS, TOP_LEVEL, OutputParams, Problem, Scenario,
                                ScenarioError, ValidationParams, all_keys, coerce, from_preset,
                                load, parse_toml, resolve, to_toml)
from hydroknee.scenario.keys import key_field, leaf_keys, subrecord
from hydroknee.control.registry import LAW_TABLES, law_table_of

ROOT = Path(__file__).resolve().parents[1]
FAST = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


# ---- strategies ---------------------------------------------------------------------------

def _bounds(info):
    lo = hi = None
    lo_open = hi_open = False
    for m in info.metadata:
        if isinstance(m, Gt):
            lo, lo_open = m.gt, True
        elif isinstance(m, Ge):
            lo = m.ge
        elif isinstance(m, Lt):
            hi, hi_open = m.lt, True
        elif isinstance(m, Le):
            hi = m.le
    return lo, lo_open, hi, hi_open


_NAME = st.from_regex(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,10}", fullmatch=True).filter(
    lambda s: s not in (".", "..") and ".." not in s)
_REL = st.lists(_NAME, min_size=1, max_size=3).map("/".join)


def value_strategy(section: str, name: str, record=None):
    """Values that pass the field's own validation (``record``: of a sub-table such as
    ``[controller.pid]``, default the section's)."""
    record = SECTIONS[section] if record is None else record
    info = record.model_fields[name]
    ann = info.annotation
    if ann is bool:
        return st.booleans()
    if typing.get_origin(ann) is typing.Literal:
        return st.sampled_from(typing.get_args(ann))
    members = typing.get_args(ann)
    if typing.get_origin(ann) in (typing.Union, types.UnionType) and len(members) == 2:
        # a number with bounds, or one of some words (simulation.dt: seconds or "auto")
        choice = next(m for m in members if typing.get_origin(m) is typing.Literal)
        number = next(m for m in members if m is not choice)
        bounds = [c for m in number.__metadata__ for c in getattr(m, "metadata", [m])]
        gt = next((c.gt for c in bounds if isinstance(c, Gt)), None)
        ge = next((c.ge for c in bounds if isinstance(c, Ge)), None)
        lo = gt if gt is not None else ge
        return st.sampled_from(typing.get_args(choice)) | st.floats(
            min_value=lo, exclude_min=gt is not None, max_value=1e3, allow_nan=False,
            allow_infinity=False)
    if typing.get_origin(ann) is dict:  # a free table (controller.python.params)
        return st.dictionaries(st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True),
                               st.floats(allow_nan=False, allow_infinity=False)
                               | st.integers(-10**6, 10**6) | st.booleans()
                               | st.text(max_size=5), max_size=3)
    if ann is str:
        if section == "output":
            return st.just("") | _REL if name == "directory" else _REL
        return st.text(max_size=20)
    lo, lo_open, hi, hi_open = _bounds(info)
    if ann is int:
        return st.integers(min_value=int(lo) + (1 if lo_open else 0) if lo is not None else -10**9,
                           max_value=int(hi) if hi is not None else 10**9)
    return st.floats(min_value=lo, max_value=hi, exclude_min=lo_open and lo is not None,
                     exclude_max=hi_open and hi is not None, allow_nan=False,
                     allow_infinity=False)


def table_strategy(section: str, record):
    """Some keys of a table with field-valid values, sub-tables (``[controller.pid]``) as
    tables of their own."""
    fields = list(record.model_fields)

    @st.composite
    def draw_table(draw):
        chosen = draw(st.lists(st.sampled_from(fields), unique=True, max_size=len(fields)))
        return {name: draw(table_strategy(section, subrecord(record, name))
                           if subrecord(record, name) is not None
                           else value_strategy(section, name, record)) for name in chosen}
    return draw_table()


@st.composite
def scenarios(draw):
    """Field-valid scenarios (not necessarily physically consistent)."""
    data = {"preset": draw(st.sampled_from(presets.PRESETS)),
            "description": draw(st.text(max_size=30))}
    for sec, record in SECTIONS.items():
        data[sec] = draw(table_strategy(sec, record))
    out = data["output"]
    ts = out.get("timeseries", OutputParams().timeseries)
    if "metrics" in out:
        assume(out["metrics"] != ts)
    assume(ts not in ("scenario.toml", "provenance.json")
           and out.get("metrics", "metrics.json") not in ("scenario.toml", "provenance.json"))
    if "metrics" not in out:
        assume(ts != "metrics.json")
    res = resolve(data)
    assert res.problems == [], [str(p) for p in res.problems]
    return res.scenario


_SCALARS = (st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8))
_TOML_SCALARS = st.booleans() | st.integers(min_value=-2**63, max_value=2**63 - 1) \
    | st.floats() | st.text(max_size=8)
_KEY = st.sampled_from(list(SECTIONS) + list(TOP_LEVEL) + ["plnt", "sim", "x", ""]) | st.text(
    max_size=8)
_LEAVES = sorted({k.rpartition(".")[2] for k in all_keys()} | {"mas", "kb", "pid_kp"})
_FIELD = st.sampled_from(_LEAVES + ["pid", "ladrc"]) | st.text(max_size=8)
junk = st.dictionaries(
    _KEY, _SCALARS | st.dictionaries(
        _FIELD, _SCALARS | st.lists(_SCALARS, max_size=2)
        | st.dictionaries(st.sampled_from(_LEAVES) | st.text(max_size=4), _SCALARS,
                          max_size=3), max_size=6), max_size=6)


# ---- properties of the parser --------------------------------------------------------------

@FAST
@given(scenarios())
def test_round_trip_through_commented_and_canonical_toml(sc):
    for text in (to_toml(sc, header=["a header"]), sc.canonical_toml()):
        again = load(text=text)
        assert again == sc
        assert again.sha256() == sc.sha256()
        assert again.canonical_toml() == sc.canonical_toml()


@FAST
@given(scenarios(), st.randoms(use_true_random=False))
def test_hash_ignores_key_order_comments_and_base(sc, rnd):
    data = sc.to_data()
    lines = [f"preset = {tomllib_repr(data['preset'])}  # base",
             f"description = {tomllib_repr(data['description'])}"]
    sections = list(SECTIONS)
    rnd.shuffle(sections)
    for sec in sections:
        items = [(k, v) for k, v in data[sec].items() if not isinstance(v, dict)]
        tables = [(k, v) for k, v in data[sec].items() if isinstance(v, dict)]
        rnd.shuffle(items)
        rnd.shuffle(tables)
        lines.append(f"\n# section {sec}\n[{sec}]")
        lines += [f"{k} = {tomllib_repr(v)}" for k, v in items]
        for name, table in tables:  # a sub-table ([controller.pid]) after the plain keys
            _shuffled_table(lines, f"{sec}.{name}", table, rnd)
    again = load(text="\n".join(lines) + "\n")
    assert again.sha256() == sc.sha256()


def _shuffled_table(lines, name, table, rnd):
    """``[name]`` with its keys in a random order, its own tables after them (the free
    table controller.python.params inside [controller.python])."""
    sub = [(k, v) for k, v in table.items() if not isinstance(v, dict)]
    rnd.shuffle(sub)
    lines.append(f"[{name}]")
    lines += [f"{k} = {tomllib_repr(v)}" for k, v in sub]
    for k, v in table.items():
        if isinstance(v, dict):
            _shuffled_table(lines, f"{name}.{k}", v, rnd)


def tomllib_repr(value) -> str:
    import tomli_w

    return tomli_w.dumps({"v": value})[4:].rstrip("\n")


@FAST
@given(junk)
def test_any_parsed_data_resolves_or_reports_problems(raw):
    res = resolve(raw)
    assert isinstance(res.scenario, Scenario)  # invalid keys fall back to the base values
    for p in res.problems:
        assert isinstance(p, Problem)
        assert p.key and str(p).startswith(p.key)
        assert p.reason and p.severity == "error"
    if not res.problems:
        assert Scenario.model_validate(res.scenario.to_data()) == res.scenario


@FAST
@given(st.text(max_size=200))
def test_any_text_parses_or_gives_a_scenario_error(text):
    try:
        parse_toml(text)
    except ScenarioError as exc:
        assert "not valid TOML" in str(exc)
        return
    try:
        load(text=text)
    except ScenarioError as exc:
        assert exc.problems and all(str(p) in str(exc) for p in exc.problems)


@FAST
@given(st.dictionaries(st.sampled_from(all_keys()[2:]), _TOML_SCALARS | st.none(), max_size=5))
def test_overrides_never_raise_anything_but_scenario_error(overrides):
    try:
        load(overrides=overrides)
    except ScenarioError as exc:
        for p in exc.problems:
            assert p.key in overrides or p.key.partition(".")[0] in ("output",)


@FAST
@given(st.data())
def test_set_strings_convert_like_typed_values(data):
    key = data.draw(st.sampled_from([k for k in all_keys()[2:]
                                     if not k.startswith(("output.", "validation."))]))
    record, name = key_field(key)
    value = data.draw(value_strategy(key.partition(".")[0], name, record))
    text = (("true" if value else "false") if isinstance(value, bool)
            else value if isinstance(value, str)
            else "{" + ", ".join(f"{k} = {tomllib_repr(v)}" for k, v in value.items()) + "}"
            if isinstance(value, dict)  # a free table: a TOML inline table
            else repr(value))
    law = law_table_of(key)  # a key of a law's table: with that law running
    run = {"controller.kind": law} if law else {}
    typed = resolve(None, {**run, key: value})
    from_text = resolve(None, {**run, key: text})
    assert typed.problems == from_text.problems == []
    assert typed.scenario == from_text.scenario


@FAST
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_coerce_floats_exactly(x):
    assert coerce(repr(x), float) == x
    assert coerce(f" {x!r} ", float) == x


def test_coerce_rejects_what_does_not_fit():
    for text, ann in (("1.5", int), ("abc", float), ("maybe", bool), ("", float)):
        with pytest.raises(ValueError):
            coerce(text, ann)
    assert coerce("1e3", int) == 1000 and coerce("On", bool) is True


# ---- resolution rules ----------------------------------------------------------------------

def test_file_overrides_base_and_set_overrides_file():
    sc = load(text='preset = "retuned"\n[plant]\nvalve_gain = 1e-6\nmass = 12\n',
              overrides={"plant.mass": "11", "simulation.seed": "4"})
    base = presets.get("retuned")
    assert sc.controller.backstepping.k3 == base.controller.backstepping.k3  # from the preset
    assert sc.plant.valve_gain == 1e-6  # from the file
    assert sc.plant.mass == 11.0  # --set wins
    assert sc.simulation.seed == 4
    assert isinstance(sc.plant.mass, float)


def test_the_replaced_hold_steps_is_read_as_a_random_period_with_a_warning():
    """An old file's ``disturbance.hold_steps`` (draws held over that many steps) is
    ``random_period = hold_steps * dt``: 4 steps of 2.5e-6 s = 1e-5 s (the same draws at
    the same times as before), with a FutureWarning naming the new key."""
    text = "[disturbance]\nhold_steps = 4\n[simulation]\ndt = 2.5e-6\n"
    with pytest.warns(FutureWarning, match="write disturbance.random_period = 1e-05"):
        sc = load(text=text)
    assert sc.disturbance.random_period == 1e-05
    with pytest.warns(FutureWarning, match="disturbance.random_period = 3e-05"):
        assert load(overrides={"disturbance.hold_steps": "3"}).disturbance.random_period == 3e-5


@pytest.mark.parametrize("text, overrides, words", [
    # the automatic step is not known when the file is read
    ('preset = "physical-2026a"\n[disturbance]\nhold_steps = 2\n', {}, ['simulation.dt = \'auto\'',
                                                                  "write disturbance.random_period"]),
    ("[disturbance]\nhold_steps = 2\nrandom_period = 1e-5\n", {}, ["give only"]),
    ("", {"disturbance.hold_steps": "2", "disturbance.random_period": "2e-5"}, ["give only"]),
    ("", {"disturbance.hold_steps": "0"}, [">= 1"]),
])
def test_the_replaced_hold_steps_is_refused_where_it_cannot_be_converted(text, overrides, words):
    with pytest.raises(ScenarioError) as err:
        load(text=text, overrides=overrides)
    message = str(err.value)
    assert "disturbance.hold_steps" in message and "disturbance.random_period" in message
    for word in words:
        assert word in message, message


def test_a_scenario_is_its_configuration_plus_its_settings():
    for name in presets.PRESETS:
        sc = from_preset(name)
        cfg = presets.get(name)
        assert isinstance(sc, Config) and sc.same_configuration(cfg)
        assert all(getattr(sc, s) == getattr(cfg, s) for s in Config.model_fields)
        assert Scenario(**dict(cfg), preset=name) == sc
        assert (sc.preset, sc.description, sc.output, sc.validation) == (
            name, "", OutputParams(), ValidationParams())
    assert from_preset("paper").sha256() != from_preset("retuned").sha256()


def test_controller_name_follows_the_switches():
    sc = from_preset("paper")
    assert sc.controller_name == "sf"
    assert sc.with_controller("of-noblf").controller_name == "of-noblf"
    odd = sc.model_copy(update={"controller": sc.controller.model_copy(
        update={"backstepping": sc.controller.backstepping.model_copy(update={
            "output_feedback": True, "disturbance_observer": False, "barrier": False})})})
    assert odd.controller_name == "custom"


def test_set_cannot_change_the_base_preset():
    with pytest.raises(ScenarioError, match="--preset"):
        load(overrides={"preset": "retuned"})


def test_output_paths_are_confined():
    bad = ["../x", "a/../../x", "/abs", "C:\\x", "..\\x", "~/x", "a\x00b"]
    for path in bad:
        with pytest.raises(ScenarioError, match="output.timeseries"):
            load(overrides={"output.timeseries": path})
        with pytest.raises(ScenarioError, match="output.directory"):
            load(overrides={"output.directory": path})
    ok = load(overrides={"output.directory": "a/b", "output.timeseries": "c/d.csv"})
    assert ok.output.directory == "a/b"


# ---- the shipped files -----------------------------------------------------------------------

def test_paper_scenario_file_is_the_paper_preset_complete():
    path = ROOT / "scenarios" / "paper.toml"
    raw = tomllib.loads(path.read_text())
    for sec, record in SECTIONS.items():
        assert_complete(raw[sec], record, sec)
    assert set(TOP_LEVEL) <= set(raw)
    sc = load(path)
    assert sc.same_configuration(presets.get("paper"))
    assert sc.preset == "paper"


def assert_complete(table: dict, record, name: str):
    """``table`` holds every key of ``record``, and every key of its sub-tables; of the
    laws' tables of ``[controller]``, exactly the one of its ``kind``."""
    fields = set(record.model_fields)
    if name == "controller":
        fields -= {law for law in LAW_TABLES if law != table["kind"]}
    assert set(table) == fields, f"[{name}] is not complete"
    for field in fields:
        if subrecord(record, field) is not None:
            assert_complete(table[field], subrecord(record, field), f"{name}.{field}")


def test_docs_example_is_complete_and_loads():
    text = (ROOT / "docs" / "scenarios.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    assert blocks, "docs/scenarios.md has no TOML example"
    full = max(blocks, key=len)
    sc = load(text=full)
    assert sc.same_configuration(presets.get("paper"))
    raw = tomllib.loads(full)
    for sec, record in SECTIONS.items():
        assert_complete(raw[sec], record, sec)
    for block in blocks:  # every example in the documentation is valid
        load(text=block)


def test_every_key_is_documented_with_its_unit():
    for sec, section_record in SECTIONS.items():
        for key, record, name in leaf_keys(section_record, sec):
            info = record.model_fields[name]
            assert info.description, f"{key} has no description"
            if info.annotation is float and name not in (
                    "rbf_center_min", "rbf_center_max", "rbf_width", "adaptation_gain", "sigma",
                    "initial_weight", "observer_beta1", "scale"):
                assert re.search(r"\[[^\]]+\]", info.description), f"{key} has no unit"


def test_non_finite_numbers_are_rejected_everywhere():
    for key in [k for k in all_keys()[2:]]:
        record, name = key_field(key)
        if record.model_fields[name].annotation is not float:
            continue
        for bad in (math.inf, -math.inf, math.nan):
            res = resolve(None, {key: bad})
            assert any(p.key == key for p in res.problems), key


def test_random_sample_of_presets_resolves_identically():
    rnd = random.Random(0)
    for _ in range(5):
        name = rnd.choice(presets.PRESETS)
        assert load(preset=name) == load(text=f'preset = "{name}"\n')


def test_shipped_example_comments_match_the_code():
    """The example's comments are what `scenario show` writes now (no stale units)."""
    text = (ROOT / "scenarios" / "paper.toml").read_text()
    header, body = text.split("\n\n", 1)
    header_lines = [line[2:] if line.startswith("# ") else "" for line in header.splitlines()]
    assert to_toml(load(text=text), header=header_lines) == text
    docs = (ROOT / "docs" / "scenarios.md").read_text()
    assert text in docs, "docs/scenarios.md does not show the current scenarios/paper.toml"


def test_docs_key_table_lists_every_key():
    docs = (ROOT / "docs" / "scenarios.md").read_text()
    for key in all_keys():
        assert f"| `{key}` |" in docs, key


def test_docs_key_table_is_the_generated_one():
    """docs/scenarios.md shows exactly the table the records generate (defaults, ranges
    and descriptions cannot go stale)."""
    from hydroknee.scenario.keys import key_table

    docs = (ROOT / "docs" / "scenarios.md").read_text()
    assert key_table() in docs


# ---- the baselines' sub-tables [controller.pid] and [controller.ladrc] ----------------------

def test_pid_and_ladrc_keys_are_three_part_dotted_keys():
    from hydroknee.scenario import canonical_key

    keys = all_keys()
    pid = [k for k in keys if k.startswith("controller.pid.")]
    assert pid == ["controller.pid.kp", "controller.pid.ki", "controller.pid.kd",
                   "controller.pid.derivative_filter",
                   "controller.pid.acceleration_feedforward", "controller.pid.anti_windup"]
    assert [k for k in keys if k.startswith("controller.ladrc.")] == [
        "controller.ladrc.controller_bandwidth", "controller.ladrc.observer_bandwidth",
        "controller.ladrc.acceleration_feedforward", "controller.ladrc.observer"]
    assert not any(k.startswith(("controller.pid_", "controller.ladrc_")) for k in keys)
    # the sub-tables follow every plain key of [controller]
    ctrl = [k for k in keys if k.startswith("controller.")]
    assert ctrl.index("controller.valve_gain") < ctrl.index("controller.pid.kp")
    assert canonical_key(" controller.pid.kp ") == "controller.pid.kp"
    assert canonical_key("controller.pid") is None  # a table, not a key
    assert canonical_key("controller.pid_kp") is None
    assert canonical_key("controller.kb.x") is None


def test_scenario_with_a_pid_table_round_trips_through_toml():
    text = ('schema_version = 3\npreset = "retuned-pid"\n[controller]\nsample_period = 2e-4\n'
            "[controller.pid]\nkp = 31.5\nanti_windup = false\n")
    sc = load(text=text)
    base = presets.get("retuned-pid").controller
    assert sc.controller.sample_period == 2e-4
    assert sc.controller.pid.kp == 31.5 and sc.controller.pid.anti_windup is False
    assert sc.controller.pid.ki == base.pid.ki  # the rest of the table: the preset's
    with pytest.raises(ScenarioError, match="controller.ladrc"):  # not the law that runs
        load(text=text + "[controller.ladrc]\nobserver_bandwidth = 450.0\n")
    for written in (to_toml(sc, header=["round trip"]), sc.canonical_toml()):
        raw = tomllib.loads(written)
        assert raw["controller"]["pid"]["kp"] == 31.5
        assert "pid_kp" not in raw["controller"]
        assert {k for k, v in raw["controller"].items() if isinstance(v, dict)} == {"pid"}
        assert written.index("[controller]") < written.index("[controller.pid]") \
            < written.index("[sensor]")
        again = load(text=written)
        assert again == sc and again.sha256() == sc.sha256()
    commented = to_toml(sc)
    assert "[controller.pid]  # Gains of the PID baseline" in commented
    assert "# kp: proportional gain of the PID's velocity demand on the rod position error " \
        "[1/s]; a number > 0 1/s\nkp = 31.5\n" in commented


def test_set_reaches_config_controller_pid():
    from hydroknee.params import Config
    from hydroknee.scenario import apply_overrides

    sc = load(preset="retuned-pid", overrides={"controller.pid.kp": "30"})
    assert sc.controller.pid.kp == 30.0
    cfg = apply_overrides(Config(), {"controller.pid.kp": 30, "controller.ladrc.observer_bandwidth": 90})
    assert cfg.controller.pid.kp == 30.0 and cfg.controller.ladrc.observer_bandwidth == 90.0
    assert cfg.controller.pid.ki == Config().controller.pid.ki
    # a file's partial table and --set on top: both apply, key by key
    sc = load(text='schema_version = 3\n[controller]\nkind = "pid"\n[controller.pid]\nki = 5.0\n',
              overrides={"controller.pid.kp": "30"})
    assert (sc.controller.pid.kp, sc.controller.pid.ki) == (30.0, 5.0)


def _problems(raw=None, overrides=None):
    res = resolve(raw, overrides)
    return [str(p) for p in res.problems]


def test_flat_spelling_of_a_baseline_key_hints_at_its_sub_table():
    from hydroknee.scenario import suggest_key

    assert suggest_key("controller.pid_kp") == "; did you mean controller.pid.kp?"
    assert suggest_key("controller.ladrc_observer_bandwidth") == \
        "; did you mean controller.ladrc.observer_bandwidth?"
    assert suggest_key("controller.pid.kpp") == "; did you mean controller.pid.kp?"
    assert suggest_key("controller.pid.KP") == "; did you mean controller.pid.kp?"
    assert suggest_key("controller.kp") == "; did you mean controller.pid.kp?"
    assert "[controller.pid] is a table" in suggest_key("controller.pid")
    for msgs in (_problems(None, {"controller.pid_kp": 20.0}),
                 _problems({"controller": {"pid_kp": 20.0}})):
        assert len(msgs) == 1 and msgs[0].startswith("controller.pid_kp = 20.0: unknown key")
        assert "did you mean controller.pid.kp?" in msgs[0]


def test_bad_values_of_a_sub_table_name_the_full_key_and_its_range():
    pid = {"controller.kind": "pid"}
    for raw, overrides in (({"controller": {"kind": "pid", "pid": {"kp": -1.0}}}, None),
                           (None, {**pid, "controller.pid.kp": -1.0}),
                           (None, {**pid, "controller.pid.kp": "-1"})):
        msgs = _problems(raw, overrides)
        assert len(msgs) == 1, msgs
        assert msgs[0].startswith("controller.pid.kp = -1.0: out of range")
        assert msgs[0].endswith("allowed: a number > 0 1/s")
    (msg,) = _problems({"controller": {"pid": {"kp": "x"}}})
    assert msg.startswith("controller.pid.kp = 'x': wrong type") and "> 0 1/s" in msg
    (msg,) = _problems(None, {**pid, "controller.pid.kp": "x"})
    assert msg.startswith("controller.pid.kp = 'x': expected a number (from --set)")
    (msg,) = _problems({"controller": {"pid": {"kpp": 1.0}}})
    assert msg.startswith("controller.pid.kpp = 1.0: unknown key; did you mean controller.pid.kp?")
    assert "a key of [controller.pid]: kp, ki, kd" in msg
    (msg,) = _problems({"controller": {"pid": 3}})
    assert msg.startswith("controller.pid = 3") and "a table [controller.pid]" in msg
    (msg,) = _problems(None, {"controller.pid": 3})
    assert msg.startswith("controller.pid = 3: unknown key; [controller.pid] is a table")
    (msg,) = _problems(None, {"controller.kind": "ladrc",
                              "controller.ladrc.observer_bandwidth": 0.0})
    assert msg.startswith("controller.ladrc.observer_bandwidth = 0.0: out of range")
    # a bad key of a sub-table leaves the others of the file applied
    res = resolve({"controller": {"pid": {"kp": -1.0, "ki": 7.0}}})
    assert res.scenario.controller.pid.ki == 7.0
    assert res.scenario.controller.pid.kp == Scenario().controller.pid.kp
    assert res.invalid == {"controller.pid.kp"}
