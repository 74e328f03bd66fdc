"""The parameter vector's one declaration (hydroknee.layout): every shared slot is either
a key's value (KEYED) or a declared derived value (DERIVED), and docs/parameter-vector.md
is written from them by ``python tools/layout_docs.py``."""

from __future__ import annotations

import math

import pytest

from hydroknee import layout as L
from hydroknee import presets
from hydroknee.sim.packing import pack
from hydroknee.sim.simulate import resolve_step
from tools import layout_docs as writer


def test_every_shared_slot_is_declared_once():
    keyed, derived = set(L.KEYED), set(L.DERIVED)
    assert keyed & derived == set()
    assert keyed | derived == set(range(L.LAW0))


def test_each_derived_slot_has_a_unit_and_a_meaning():
    assert all(unit and what for unit, what in L.DERIVED.values())


def test_the_page_is_the_one_the_declarations_write():
    """A slot added, moved or redescribed without running ``python tools/layout_docs.py``
    fails here."""
    assert writer.TARGET.read_text() == writer.render()
    assert writer.main(["--check"]) == 0


def test_the_page_names_every_slot_by_its_layout_name():
    """The names the page reads from the layout's source are the layout's own: each
    name's value is its slot."""
    names = writer._shared_names()
    assert [getattr(L, names[slot]) for slot in range(L.LAW0)] == list(range(L.LAW0))


def test_the_derived_slots_hold_what_they_declare_on_the_physical_preset():
    """Hand calculations from the scenario's keys, one per kind of derived slot."""
    cfg, _ = resolve_step(presets.get("physical-2026a"))
    p = pack(cfg)
    pl, kin = cfg.plant, cfg.kinematics
    assert p[L.TAU] == pytest.approx(pl.area_b / pl.area_s, rel=1e-15)
    d5, d6 = math.hypot(kin.d1, kin.d2), math.hypot(kin.d3, kin.d4)
    assert p[L.D5] == pytest.approx(d5, rel=1e-15)
    assert p[L.LINK_K] == pytest.approx(d5 * d6, rel=1e-14)
    assert p[L.LINK_SQ] == pytest.approx(d5 ** 2 + d6 ** 2, rel=1e-14)
    assert p[L.Q_OFF] == pytest.approx(math.atan(kin.d1 / kin.d2) + math.atan(kin.d4 / kin.d3),
                                       rel=1e-14)
    assert p[L.SP_W] == pytest.approx(2 * math.pi * pl.spool_bandwidth, rel=1e-15)
    assert p[L.T_S] == pytest.approx(cfg.controller.sample_period, rel=1e-12)
    assert p[L.SAMPLE_N] == round(cfg.controller.sample_period / cfg.simulation.dt)
    assert p[L.INV_SQRT_DPN] == pytest.approx(pl.rated_pressure_drop ** -0.5, rel=1e-15)
    # the ends of the stroke: where a chamber's volume Vb + Ab x or Vs - As x reaches 0
    assert p[L.X_MIN] == pytest.approx(-pl.volume_b / pl.area_b, rel=1e-15)
    assert p[L.X_MAX] == pytest.approx(pl.volume_s / pl.area_s, rel=1e-15)
    assert p[L.VALVE_MODEL] == L.VALVE_MODELS[pl.valve_model]
