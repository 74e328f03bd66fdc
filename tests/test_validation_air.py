"""Validation of the entrained air (plant.air_fraction, docs/fluid.md): the key's range,
the cavitation floor it needs, and the rates that read the effective modulus at the
initial pressures."""

from __future__ import annotations

import math

import pytest

from hydroknee.scenario import ScenarioError, load
from hydroknee.validation import check, time_scales


def _errors(sc, key):
    return [p for p in check(sc, "study") if p.key == key and p.severity == "error"]


def test_air_needs_a_floor_of_at_least_one_kilopascal():
    """The physical-2026a preset's floor is 0 Pa: 1 % air is refused there, naming the floor's
    key and the range; a 1 kPa floor is accepted, and so is no air at 0 Pa."""
    sc = load(preset="physical-2026a", overrides={"plant.air_fraction": 0.01})
    (p,) = _errors(sc, "plant.min_pressure")
    assert p.value == 0.0 and ">= 1000 Pa" in p.allowed and "plant.air_fraction" in p.allowed
    sc = load(preset="physical-2026a", overrides={"plant.air_fraction": 0.01,
                                            "plant.min_pressure": 999.0})
    assert _errors(sc, "plant.min_pressure")
    sc = load(preset="physical-2026a", overrides={"plant.air_fraction": 0.01,
                                            "plant.min_pressure": 1e3})
    assert not [p for p in check(sc, "study") if p.severity == "error"]
    assert not _errors(load(preset="physical-2026a"), "plant.min_pressure")


def test_air_needs_the_clamp():
    sc = load(overrides={"plant.air_fraction": 0.01})
    (p,) = _errors(sc, "plant.pressure_clamp")
    assert "plant.min_pressure >= 1000 Pa" in p.allowed


@pytest.mark.parametrize("key,value,allowed", [
    ("plant.air_fraction", -0.01, ">= 0 and <= 0.2"),
    ("plant.air_fraction", 0.5, ">= 0 and <= 0.2"),
    ("plant.polytropic_exponent", 0.9, ">= 1 and <= 1.4"),
    ("plant.polytropic_exponent", 1.67, ">= 1 and <= 1.4")])
def test_ranges_of_the_air_keys(key, value, allowed):
    with pytest.raises(ScenarioError) as err:
        load(preset="physical-2026a", overrides={key: value, "plant.min_pressure": 1e3})
    assert key in str(err.value) and allowed in str(err.value)


def test_hydraulic_frequency_uses_the_modulus_at_the_initial_pressures():
    """The physical-2026a preset at x1(0) = 0 with 1 % air (n = 1.4): chamber b at 3 MPa,
    a = 0.01 (101325/3e6)^(1/1.4) = 8.8919e-4, x = 8.8919e-4/(8.8919e-4 + 0.99)
    = 8.9737e-4, 1/beta_b = (1 - x)/0.9e9 + x/(1.4 x 3e6) = 1.11011e-9 + 2.13660e-10,
    beta_b = 0.75542 GPa; chamber s at 7 MPa: a = 0.01 (101325/7e6)^(1/1.4) = 4.8546e-4,
    x = 4.9013e-4, 1/beta_s = 1.11057e-9 + 5.00129e-11, beta_s = 0.86164 GPa. The
    hydraulic frequency is sqrt((beta_b Ab^2/Vb + beta_s As^2/Vs)/m) with Table 1's
    areas, volumes and mass; without air both moduli are 0.9 GPa."""
    over = {"initial.rod_position": 0.0, "plant.min_pressure": 1e3}
    bb, bs = 0.75542e9, 0.86164e9
    expected = math.sqrt((bb * 7e-4 ** 2 / 92e-6 + bs * 3e-4 ** 2 / 7e-6) / 10.0)
    sc = load(preset="physical-2026a", overrides={**over, "plant.air_fraction": 0.01})
    rates = {what: rate for rate, what, _, _ in time_scales(sc, "study", plant_only=True)}
    (w_h,) = [r for w, r in rates.items() if w.startswith("the hydraulic natural")]
    assert w_h == pytest.approx(expected, rel=1e-4)
    no_air = {what: rate for rate, what, _, _ in
              time_scales(load(preset="physical-2026a", overrides=over), "study", plant_only=True)}
    (w0,) = [r for w, r in no_air.items() if w.startswith("the hydraulic natural")]
    assert w0 == pytest.approx(math.sqrt(0.9e9 * (7e-4 ** 2 / 92e-6 + 3e-4 ** 2 / 7e-6) / 10.0),
                               rel=1e-12)
    assert w_h < w0
