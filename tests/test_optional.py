"""The optional dependencies (hydroknee.optional): one import helper, one message."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from hydroknee import optional

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def test_each_optional_dependency_is_in_the_extra_its_message_names():
    """The message's ``pip install 'hydroknee[EXTRA]'`` installs the module: pyproject's
    extra lists its distribution (the oracle is the project's own metadata)."""
    extras = tomllib.loads(PYPROJECT.read_text())["project"]["optional-dependencies"]
    for module, (distribution, extra) in optional.OPTIONAL.items():
        names = [req.split(">")[0].split("<")[0].split("=")[0].strip() for req in extras[extra]]
        assert distribution.split()[0] in names, (module, extra, names)


def test_an_installed_dependency_is_the_module_itself():
    import control

    assert optional.require("control", "a test") is control


def test_a_missing_one_names_who_needs_it_and_how_to_install_it(monkeypatch):
    monkeypatch.setitem(optional.OPTIONAL, "hydroknee_no_such_module",
                        ("no-such-distribution", "nothing"))
    with pytest.raises(ImportError) as info:
        optional.require("hydroknee_no_such_module", "the part that needs it")
    assert str(info.value) == ("the part that needs it needs the optional dependency "
                               "no-such-distribution: pip install 'hydroknee[nothing]'")
