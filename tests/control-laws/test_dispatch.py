"""The compiled dispatch (hydroknee.control.dispatch), written from the registry by
``python tools/dispatch.py``."""

from __future__ import annotations

import numpy as np
import pytest

from hydroknee import presets
from hydroknee.control import dispatch, registry
from hydroknee.control.open_loop import open_loop_sample
from hydroknee.params import with_controller
from hydroknee.sim.packing import initial_state, pack, sampler_state
from hydroknee import layout as L
from tools import dispatch as writer


def test_the_dispatch_file_is_the_one_the_registry_writes():
    """A law added, removed or renumbered without running ``python tools/dispatch.py``
    fails here."""
    assert writer.TARGET.read_text() == writer.render()
    assert writer.main(["--check"]) == 0


def test_one_branch_per_law_in_the_order_of_codes():
    text = writer.render()
    branches = [line.split("# ")[1] for line in text.splitlines()
                if line.startswith("    if kind == ")]
    assert branches == [k for k, x in sorted(registry.LAWS.items(), key=lambda kv: kv[1].code)
                        if x.code != 0]
    assert "    return backstepping_law_sample(t, x1d, dx1d, ddx1d, x1m, x2m, Pbm, Psm, X, S, p)" \
        in text


def test_a_sample_function_asking_for_an_unknown_argument_is_refused():
    def bad_law_sample(t, x1m, velocity):
        return 0, 0.0, 0.0
    with pytest.raises(ValueError, match=r"asks for \['velocity'\]"):
        writer._call(bad_law_sample)


@pytest.mark.parametrize("name", ["sf", "of", "pid", "ladrc", "smc"])
def test_the_dispatch_runs_the_law_its_code_names(name):
    """One sample through the dispatch equals one sample through the law's own sample
    function on copies of the same state: the branch for each code calls that law."""
    cfg = with_controller(presets.get("physical-2026a"), name)
    cfg = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"dt": 1e-5})})
    p, X0, S0 = pack(cfg), initial_state(cfg), sampler_state(cfg)
    args = dict(t=0.01, x1d=X0[L.XP] + 1e-4, dx1d=0.02, ddx1d=0.3, x1m=X0[L.XP], x2m=0.0,
                Pbm=1.0e6, Psm=1.2e6)
    Xa, Sa, Xb, Sb = X0.copy(), S0.copy(), X0.copy(), S0.copy()
    a = dispatch.law_sample(*args.values(), Xa, Sa, p)
    law = registry.LAWS[cfg.controller.kind]
    full = dict(args, X=Xb, S=Sb, p=p)
    b = law.sample(*(full[n] for n in writer.arguments(law.sample)))
    assert a == b
    assert np.array_equal(Xa, Xb) and np.array_equal(Sa, Sb)
    assert a[1] != 0.0  # the error moved the command: the law ran


def test_the_open_loop_switch_comes_before_the_law():
    cfg = with_controller(presets.get("physical-2026a"), "open-loop")
    cfg = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"dt": 1e-5}),
                                 "input": cfg.input.model_copy(update={"offset": 0.7})})
    p, X, S = pack(cfg), initial_state(cfg), sampler_state(cfg)
    st, u, z1 = dispatch.law_sample(0.0, 0.0, 0.0, 0.0, 0.001, 0.0, 1e6, 1e6, X, S, p)
    assert (st, u, z1) == (L.OK, 0.7, 0.001)
    assert open_loop_sample(0.0, 0.0, 0.001, 0.0, sampler_state(cfg), p) == (L.OK, 0.7, 0.001)
