"""The presets are data: scenario files in the package, and compact copies of the fair
search records."""

from __future__ import annotations

import json
from importlib import resources

import pytest

from hydroknee import presets
from hydroknee.scenario import load


@pytest.mark.parametrize("name", presets.PLANT_PRESETS)
def test_each_plant_preset_file_is_a_scenario_file_of_that_preset(name):
    """Loaded by the scenario loader as a user's file (on the paper's defaults), a
    preset's own file gives the preset: the loader and the presets read one format."""
    path = resources.files("hydroknee").joinpath("data", "presets", f"{name}.toml")
    scenario = load(str(path))
    assert scenario.preset == "paper"
    assert scenario.same_configuration(presets.get(name))


def test_the_presets_are_the_plant_files_and_one_per_tuned_controller():
    data = resources.files("hydroknee").joinpath("data")
    files = sorted(p.name for p in data.joinpath("presets").iterdir())
    assert files == sorted(f"{n}.toml" for n in presets.PLANT_PRESETS)
    tuned = []
    for plant in presets.FAIR_PLANTS:
        record = json.loads(data.joinpath("fair", f"{plant}.json").read_text())
        assert record["plant"] == plant
        tuned += [f"{plant}-{name}" for name in record["controllers"]]
    assert presets.PRESETS == (*presets.PLANT_PRESETS, *tuned)
