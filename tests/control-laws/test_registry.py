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
    assert {k: x.code for k, x in registry.LAWS.items()} == L.CONTROLLER_KINDS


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


def test_the_laws_pack_disjoint_slots_that_complete_the_vector():
    """Each law fills its own slots; with the shared ones every slot is written once
    (pack asserts the count). A slot a law writes is read from its own record: doubling
    the PID's kp moves p[PID_KP] alone."""
    own = [set(law.pack(Config().controller, 1e-5)) for law in registry.LAWS.values()]
    for i, a in enumerate(own):
        for b in own[i + 1:]:
            assert not a & b
    cfg = with_controller(presets.get("physical-pid"), "pid")
    p = pack(cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
        update={"dt": 1e-5})}))
    doubled = cfg.model_copy(update={"controller": cfg.controller.model_copy(update={
        "pid": cfg.controller.pid.model_copy(update={"kp": 2 * cfg.controller.pid.kp})})})
    q = pack(doubled.model_copy(update={"simulation": doubled.simulation.model_copy(
        update={"dt": 1e-5})}))
    assert np.flatnonzero(p != q).tolist() == [L.PID_KP]
    assert q[L.PID_KP] == 2 * p[L.PID_KP]


def test_the_sliding_modes_loop_gain_is_lambda_plus_k_over_phi():
    """Inside the boundary layer the switching term is linear, K s / phi, so the
    position loop's gain is lambda + K / phi: 20 + 0.02 / 0.001 = 40 1/s by hand."""
    g = registry.LAWS["smc"].loop_gain
    ct = Config().controller
    assert g.rate(ct) == pytest.approx(40.0, rel=1e-15)
    # the largest K for a loop gain below 100 1/s: (100 - 20) x 0.001 = 0.08 m/s
    assert g.requirement(ct, 100.0).startswith("< 0.08 m/s")


def test_a_declaration_names_a_style_for_each_controller_and_fair_ones_it_runs():
    kw = dict(kind="x", code=9, summary="", module="m", record=None,
              controllers={"x1": {"kind": "x"}}, pack=lambda c, T: {})
    with pytest.raises(ValueError, match="no style for"):
        Law(styles={}, **kw)
    with pytest.raises(ValueError, match="fair names"):
        Law(styles={"x1": Style("k", "x")}, fair=("x2",), **kw)
