"""Expansion and chunking: chunks tile the run array exactly once, each run's
configuration is the base with its point applied by the one override applier."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hydroknee.scenario import apply_overrides
from hydroknee.sweep import load
from hydroknee.sweep.plan import chunk_shape


@pytest.mark.parametrize("shape, target", [((2, 2, 3, 2), 5), ((6, 5, 30, 1), 128),
                                           ((3, 7), 4), ((10000,), 128), ((1, 1), 1),
                                           ((4, 3, 2), 1000)])
def test_chunk_shape_bounds_and_tiles(shape, target):
    cs = chunk_shape(shape, target)
    assert np.prod(cs) <= max(target, 1)
    assert all(1 <= c <= n for c, n in zip(cs, shape))
    # filled from the last dimension: a dimension is split only if all later ones are whole
    split = [c < n for c, n in zip(cs, shape)]
    for d in range(len(shape)):
        if cs[d] > 1:
            assert all(cs[e] == shape[e] for e in range(d + 1, len(shape)))
    del split


def test_regions_cover_every_run_once(small_spec):
    plan, _ = load(small_spec)
    seen = np.zeros(plan.shape, dtype=int)
    for c in range(plan.n_chunks):
        seen[plan.region(c)] += 1
        assert plan.chunk_runs(c) == len(list(plan.indices(c)))
    assert (seen == 1).all()
    assert plan.n_chunks == 8 and plan.chunk_shape == (1, 1, 2, 2)


def test_run_configuration_is_the_point_applied_to_the_base(small_spec):
    plan, _ = load(small_spec)
    base = plan.spec.base
    for index in itertools.product(*(range(n) for n in plan.shape)):
        controller, overrides, seed = plan.point(index)
        expected = apply_overrides(base.with_controller(controller),
                                   {**overrides, "simulation.seed": seed})
        assert plan.config(index) == expected
    controller, overrides, seed = plan.point((1, 0, 2, 1))
    assert controller == "of" and seed == 1
    assert overrides["controller.kb"] == 0.04
    assert overrides["plant.mass"] == float(plan.samples["plant.mass"][2])


def test_a_key_of_a_laws_table_varies_that_laws_runs_only(tmp_path):
    """Per-law sweep keys: along controller.pid.kp the PID's runs take each value, the
    state feedback's are one configuration (its law has no such key)."""
    spec = tmp_path / "spec.toml"
    spec.write_text('preset = "physical"\ncontrollers = ["sf", "pid"]\nduration = 0.02\n'
                    'seeds = [0]\n\n[grid]\n"controller.pid.kp" = [100.0, 200.0]\n')
    plan, problems = load(spec)
    assert not problems
    sf = [plan.config((0, i, 0)) for i in range(2)]
    pid = [plan.config((1, i, 0)) for i in range(2)]
    assert [c.controller.pid.kp for c in pid] == [100.0, 200.0]
    assert sf[0] == sf[1] == plan.base_config("sf")
    assert sf[0].controller.kind == "backstepping" and pid[0].controller.kind == "pid"


def test_a_warning_whose_numbers_move_with_the_draw_is_printed_once(tmp_path):
    """The spool warning quotes each draw's own resonance: one warning stands for every
    point it holds at, their number counted here point by point with the checks."""
    from hydroknee.validation import check

    spec = tmp_path / "spec.toml"
    spec.write_text('preset = "physical"\ncontrollers = ["pid"]\nduration = 0.02\n'
                    'seeds = [0]\n\n[random]\nsamples = 12\nseed = 1\n'
                    '"plant.bulk_modulus" = { dist = "uniform", low = 1.2e9, high = 2.4e9 }\n')
    plan, warnings = load(spec)
    spool = [w for w in warnings if w.key == "plant.spool_bandwidth"]
    by_point = [any(p.key == "plant.spool_bandwidth" and p.severity == "warning"
                    for p in check(plan.config((0, s, 0)), ["pid"]))
                for s in range(12)]
    n = sum(by_point)
    assert 1 < n < 12  # the draws straddle the bound, so the texts differ
    assert len(spool) == 1
    first = by_point.index(True)
    assert f"at {n} points, first sample {first}" in str(spool[0])
