"""The comparison's statistics against hand calculations, and its choice of gains."""

from __future__ import annotations

import math

import pytest

from hydroknee.experiments.compare import _mean_interval, controller_config, tuned_preset
from hydroknee import presets
from hydroknee.presets import PRESETS


def test_mean_interval_of_two_values_is_the_cauchy_quantile():
    """With one degree of freedom Student's t is the Cauchy distribution, whose 97.5 %
    quantile is tan(pi (0.975 - 1/2)) = 12.706; for (1, 3): mean 2, s = sqrt 2, half-width
    12.706 sqrt(2)/sqrt(2)."""
    m, lo, hi = _mean_interval([1.0, 3.0])
    h = math.tan(math.pi * 0.475)
    assert m == 2.0
    assert (lo, hi) == pytest.approx((2.0 - h, 2.0 + h), rel=1e-9)


def test_tuned_gains_come_from_the_controllers_preset():
    for plant in ("retuned", "physical"):
        for name in ("sf", "pid", "ladrc"):
            preset = tuned_preset(plant, name)
            assert preset == (f"{plant}-{name}" if f"{plant}-{name}" in PRESETS else plant)
            chosen, cfg = controller_config(plant, name)
            assert chosen == preset
            assert cfg.controller.kind == ("backstepping" if name == "sf" else name)
    with pytest.raises(ValueError, match="unknown controller 'lqr'"):
        controller_config("retuned", "lqr")


def test_name_at_preset_runs_that_presets_gains():
    chosen, cfg = controller_config("physical", "sf@retuned")
    assert chosen == "retuned"
    assert cfg.controller.k1 == presets.get("retuned").controller.k1
    assert cfg.plant == presets.get("retuned").plant
    with pytest.raises(ValueError, match="unknown preset 'nope'"):
        controller_config("retuned", "sf@nope")
