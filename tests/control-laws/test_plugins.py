"""A law registered by an installed package under the entry-point group
``hydroknee.controllers`` runs by its plain name. The package here is a real
distribution's metadata (a ``.dist-info`` folder with ``entry_points.txt``) on
``sys.path``, which ``importlib.metadata`` finds as it finds a pip-installed one."""

from __future__ import annotations

import json
import textwrap

import pytest
from click.testing import CliRunner

from hydroknee import presets, simulate
from hydroknee.cli import main
from hydroknee.control import registry
from hydroknee.scenario import apply_overrides

MODULE = textwrap.dedent("""\
    class Hold:
        def __init__(self, params, sample_period):
            self.u = float(params.get("u", 1.5))

        def reset(self, seed):
            pass

        def step(self, t, y):
            return self.u
    """)


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """An installed distribution ``kneeplug`` registering ``holdlaw`` (and, against
    the rules, the built-in name ``pid`` and a malformed path), its module beside it."""
    (tmp_path / "kneeplug_laws.py").write_text(MODULE)
    info = tmp_path / "kneeplug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: kneeplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[hydroknee.controllers]\nholdlaw = kneeplug_laws:Hold\npid = kneeplug_laws:Hold\n"
        "broken = kneeplug_laws\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    registry.plugin_laws.cache_clear()
    yield tmp_path
    registry.plugin_laws.cache_clear()


def test_a_plugins_law_is_found_by_its_name_and_built_in_names_win(plugin):
    assert registry.plugin_laws() == {"holdlaw": "kneeplug_laws:Hold"}
    assert registry.is_user_law("holdlaw") and not registry.is_user_law("pid")
    assert registry.user_law_path("holdlaw") == "kneeplug_laws:Hold"
    assert registry.user_law_path("pid") is None
    assert registry.style_of("holdlaw").label == "holdlaw"


def test_a_plugins_law_runs_as_its_import_path_does(plugin):
    """By name or by path, the same configuration and the same run (the law holds
    1.5 V: its RMS command is 1.5 V, a hand value)."""
    cfg = apply_overrides(presets.get("physical-2026a"), {"simulation.duration": 0.05})
    by_name, by_path = cfg.with_controller("holdlaw"), cfg.with_controller("kneeplug_laws:Hold")
    assert by_name == by_path and by_name.controller.python.path == "kneeplug_laws:Hold"
    a, b = simulate(by_name), simulate(by_path)
    assert a.metrics == b.metrics and a.metrics["rms_u"] == pytest.approx(1.5)


def test_the_cli_takes_a_plugins_name(plugin):
    res = CliRunner().invoke(main, ["simulate", "--preset", "physical-2026a", "--controller",
                                    "holdlaw", "--duration", "0.05", "--out", "run",
                                    "--quiet"])
    assert res.exit_code == 0, res.output
    prov = json.loads((plugin / "run" / "provenance.json").read_text())
    assert prov["controllers"] == ["kneeplug_laws:Hold"]  # the run names what it ran
    assert prov["user_controller"]["path"] == "kneeplug_laws:Hold"
    assert prov["user_controllers"][0]["module_file"].endswith("kneeplug_laws.py")
    bad = CliRunner().invoke(main, ["simulate", "--preset", "physical-2026a", "--controller",
                                    "holdlaww", "--duration", "0.05", "--out", "x"])
    assert bad.exit_code == 2 and "'holdlaw'" in bad.output  # the plugin's name is listed
