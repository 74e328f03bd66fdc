"""The test tree never stands in for an optional dependency.

pytest puts ``tests/`` on ``sys.path`` (rootdir conftest, no ``__init__.py``), so a test
folder named like an importable package becomes a namespace package of that name: with
python-control absent, ``import control`` then found ``tests/control``,
``pytest.importorskip("control")`` did not skip, and the tests failed with an
AttributeError. The tests of :mod:`hydroknee.control` live in ``tests/control-laws``,
a name that is not a Python identifier and so can never be imported.
"""

import importlib.util
from pathlib import Path

import pytest

from hydroknee.optional import OPTIONAL as OPTIONAL_DEPENDENCIES

TESTS = Path(__file__).resolve().parents[1]

#: Import names of the optional dependencies (hydroknee.optional, and [test]'s pyadrc)
OPTIONAL = (*OPTIONAL_DEPENDENCIES, "pyadrc")


@pytest.mark.parametrize("name", OPTIONAL)
def test_no_test_folder_is_importable_as_an_optional_dependency(name):
    assert not (TESTS / name).exists()
    spec = importlib.util.find_spec(name)
    if spec is None:
        return  # not installed: importorskip skips cleanly
    places = list(spec.submodule_search_locations or []) + [spec.origin or ""]
    inside = [p for p in places if p and Path(p).resolve().is_relative_to(TESTS)]
    assert not inside, f"import {name!r} resolves into the test tree: {inside}"
