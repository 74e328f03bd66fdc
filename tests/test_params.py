"""Parameter records: published defaults, immutability, the study's controller switches."""

import pydantic
import pytest

from hydroknee.params import CONTROLLERS, Config, PlantParams, with_controller


def test_published_defaults():
    c = Config()
    p = c.plant
    assert (p.mass, p.damping, p.area_b, p.area_s) == (10.0, 1000.0, 7e-4, 3e-4)
    assert (p.bulk_modulus, p.volume_b, p.volume_s) == (0.9e9, 92e-6, 7e-6)
    assert (p.deadband_upper, p.deadband_lower) == (1.5, 1.5)
    k = c.controller.backstepping
    assert c.controller.kb == 0.05
    assert (k.k1, k.k2, k.k3, k.kd) == (20.0, 60.0, 100.0, 5.0)
    assert (k.rbf_nodes, k.rbf_center_min, k.rbf_center_max) == (11, -1.5, 1.5)
    assert (k.adaptation_gain, k.sigma, k.observer_epsilon) == (120.0, 0.01, 0.002)
    assert k.direction_aware_gain is False  # the published law divides by g(x1)


def test_records_are_frozen_and_strict():
    with pytest.raises(pydantic.ValidationError):
        Config().plant.mass = 3.0
    with pytest.raises(pydantic.ValidationError):
        PlantParams(mass=-1.0)
    with pytest.raises(pydantic.ValidationError):
        PlantParams(unknown=1.0)


def test_with_controller_switches():
    base = Config()
    for name, switches in CONTROLLERS.items():
        c = with_controller(base, name)
        for key, value in switches.items():  # the study's: the backstepping law's own
            assert getattr(c.controller.backstepping, key) is value
        assert c.plant == base.plant
    assert with_controller(base, "of-noblf").controller.backstepping.barrier is False
    with pytest.raises(ValueError, match="unknown controller"):
        with_controller(base, "lqr")
