"""The laws' declarations and the registry that every consumer reads
(hydroknee.control.registry)."""

from __future__ import annotations

import typing

import numpy as np
import pytest

from hydroknee import presets
from hydroknee.control import registry
from hydroknee.control.declaration import Law, Style
from hydroknee.params import ALL_CONTROLLERS, Config, ControllerParams, with_controller
from hydroknee import layout as L
from hydroknee.sim.packing import pack


def test_kind_choices_tables_and_codes_come_from_the_declarations():
    kind = ControllerParams.model_fields["kind"].annotation
    assert typing.get_args(kind) == ("backstepping", "pid", "ladrc", "smc", "python")
    assert tuple(registry.LAWS) == typing.get_args(kind)
    # one [controller.<kind>] table per law with a record of its own, of that record's type
    for name, law in registry.LAWS.items():
        if law.record is None:
            assert name not in ControllerParams.model_fields
        else:
            assert ControllerParams.model_fields[name].annotation is law.record
    assert registry.CONTROLLER_KINDS == {"backstepping": 0, "pid": 1, "ladrc": 2, "smc": 3,
                                         "python": 4}


def test_every_module_with_a_declaration_is_a_law_and_nothing_else_is():
    """The registry finds the laws by their modules: the modules of hydroknee.control
    that end with a LAW, listed here by hand, each once."""
    import importlib
    import pkgutil

    import hydroknee.control as control
    declared = {}
    for info in pkgutil.iter_modules(control.__path__):
        module = importlib.import_module(f"hydroknee.control.{info.name}")
        if isinstance(getattr(module, "LAW", None), Law):
            declared[module.LAW.kind] = info.name
    assert declared == {"backstepping": "law", "pid": "pid", "ladrc": "ladrc", "smc": "smc",
                        "python": "python_law"}
    assert {k: x.module for k, x in registry.LAWS.items()} == {
        k: f"hydroknee.control.{m}" for k, m in declared.items()}


def test_every_named_controller_runs_the_law_that_declares_it():
    names = [n for law in registry.LAWS.values() for n in law.controllers]
    assert names + ["open-loop"] == list(ALL_CONTROLLERS)
    assert len(set(names)) == len(names)  # no name declared by two laws
    for name in names:
        assert registry.law_of(name).kind == ALL_CONTROLLERS[name]["kind"]
        assert with_controller(Config(), name).controller.kind == registry.law_of(name).kind
    assert set(registry.STYLES) == set(ALL_CONTROLLERS)
    assert registry.FAIR_CONTROLLERS == ("sf", "of", "sf-noblf", "sf-dbi", "pid", "ladrc",
                                         "smc")


def test_each_law_packs_its_own_slice_and_nothing_past_it():
    """Each law's slots are its slice from layout.LAW0, as many as it declares, each
    filled by its pack (the shared slots are below LAW0). A slot a law writes is read
    from its own record: doubling the PID's kp moves p[PID_KP] alone."""
    from hydroknee.control import pid
    for law in registry.LAWS.values():
        own = set(law.pack(Config().controller, 1e-5))
        assert own == set(range(L.LAW0, L.LAW0 + law.slots)), law.kind
    assert pid.PID_KP == L.LAW0 and L.N_PARAMS == L.LAW0 + L.LAW_WIDTH
    cfg = with_controller(presets.get("physical-2026a-pid"), "pid")
    p = pack(cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
        update={"dt": 1e-5})}))
    doubled = cfg.model_copy(update={"controller": cfg.controller.model_copy(update={
        "pid": cfg.controller.pid.model_copy(update={"kp": 2 * cfg.controller.pid.kp})})})
    q = pack(doubled.model_copy(update={"simulation": doubled.simulation.model_copy(
        update={"dt": 1e-5})}))
    assert np.flatnonzero(p != q).tolist() == [pid.PID_KP]
    assert q[pid.PID_KP] == 2 * p[pid.PID_KP]


def test_the_sliding_modes_loop_gain_is_lambda_plus_k_over_phi():
    """Inside the boundary layer the switching term is linear, K s / phi, so the
    position loop's gain is lambda + K / phi: 20 + 0.02 / 0.001 = 40 1/s by hand."""
    g = registry.LAWS["smc"].loop_gain
    ct = Config().controller
    assert g.rate(ct) == pytest.approx(40.0, rel=1e-15)
    # the largest K for a loop gain below 100 1/s: (100 - 20) x 0.001 = 0.08 m/s
    assert g.requirement(ct, 100.0).startswith("< 0.08 m/s")


def test_a_declaration_names_a_style_for_each_controller_and_fair_ones_it_runs():
    kw = dict(kind="x", code=9, slots=0, summary="", module="m", record=None,
              controllers={"x1": {"kind": "x"}}, pack=lambda c, T: {})
    with pytest.raises(ValueError, match="no style for"):
        Law(styles={}, **kw)
    with pytest.raises(ValueError, match="fair names"):
        Law(styles={"x1": Style("k", "x")}, fair=("x2",), **kw)


def test_a_declaration_that_needs_more_slots_than_the_slice_holds_is_refused():
    kw = dict(kind="x", code=9, summary="", module="m", record=None,
              controllers={}, styles={}, pack=lambda c, T: {})
    Law(slots=L.LAW_WIDTH, **kw)
    with pytest.raises(ValueError, match=f"0 to {L.LAW_WIDTH}"):
        Law(slots=L.LAW_WIDTH + 1, **kw)


def test_a_pack_outside_its_declared_slots_is_refused():
    """A law whose pack writes past the slots it declared would overwrite another
    quantity: pack refuses it (the declaration of the PID is changed for this test)."""
    import dataclasses
    from unittest import mock
    cfg = with_controller(presets.get("physical-2026a-pid"), "pid")
    cfg = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"dt": 1e-5})})
    narrow = dataclasses.replace(registry.LAWS["pid"], slots=5)
    with mock.patch.dict(registry.LAWS, {"pid": narrow}):
        with pytest.raises(RuntimeError, match="outside its 5"):
            pack(cfg)


@pytest.mark.parametrize("kind", ["smc", "ladrc"])
def test_no_code_outside_a_laws_module_names_it(kind):
    """Adding a law touches its module, its tests, its docs and the dispatch that
    ``python tools/dispatch.py`` writes: no other source file of the package names it
    (its tuned gains are data, src/hydroknee/data). The sliding mode's addition touched
    11 source files before the laws declared themselves (CONTRIBUTING.md)."""
    import re
    from pathlib import Path

    import hydroknee
    root = Path(hydroknee.__file__).parent
    word = re.compile(rf"\b{kind}\b")
    naming = sorted(p.relative_to(root).as_posix() for p in root.rglob("*.py")
                    if word.search(p.read_text()))
    assert naming == ["control/dispatch.py", f"control/{kind}.py"]


def test_a_users_law_is_drawn_in_a_colour_of_its_own_that_its_path_fixes():
    """A user's law gets a colour none of the built-in controllers has, the same one
    each time for one path (a figure and the next agree), labelled with its class."""
    from hydroknee.experiments.plotting import DASHES, STYLE

    a = registry.style_of("my_pkg.laws:Fancy")
    assert a == registry.style_of("my_pkg.laws:Fancy")
    assert a.colour in registry.USER_COLOURS
    assert a.colour not in {st.colour for st in registry.STYLES.values()}
    assert a.label == "Fancy (my_pkg.laws)" and a.dashes == "-"
    assert STYLE["my_pkg.laws:Fancy"] == (a.colour, a.label)
    assert DASHES["my_pkg.laws:Fancy"] == "-"
    assert registry.style_of("pid") == registry.STYLES["pid"]
    with pytest.raises(KeyError):
        registry.style_of("mpc")
    with pytest.raises(KeyError):
        STYLE["mpc"]
