"""The package's import layering, read from the source (an AST walk over every import,
function-level ones included): the simulator does not depend on validation, and the
rate analysis sits below both.

Oracle: the import statements themselves, resolved to absolute module names by the
rules of Python's relative imports; the walker is checked on imports known to be in
the source, a module-level and a function-level one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import hydroknee

PACKAGE = Path(hydroknee.__file__).resolve().parent


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports anywhere in its source, as absolute names: for
    ``from X import y`` both ``X`` and ``X.y`` (``y`` may be a submodule)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return found


def _graph() -> dict[str, set[str]]:
    return {_module_name(p): _imports(p) for p in sorted(PACKAGE.rglob("*.py"))}


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def _offending(importer: str, forbidden: tuple[str, ...]) -> list[str]:
    return sorted(f"{m} imports {t}" for m, targets in _graph().items()
                  if _within(m, importer) for t in targets
                  if any(_within(t, f) for f in forbidden))


def test_the_walker_sees_module_level_and_function_level_imports():
    graph = _graph()
    # module level, relative: validation's sampling checks use the step chooser's candidates
    assert "hydroknee.sim.step" in graph["hydroknee.validation.sampling"]
    # function level, inside a function: the CLI loads its scenarios on demand
    assert "hydroknee.scenario.loading" in graph["hydroknee.cli.common"]
    # a relative import of the package itself: ``from .. import reference_table``
    assert "hydroknee.reference_table" in graph["hydroknee.analysis.rates"]


def test_the_rule_finds_an_import_that_breaks_it():
    # validation imports the simulator's step module: the same rule, turned round, finds it
    assert _offending("hydroknee.validation", ("hydroknee.sim.step",))


def test_sim_does_not_import_validation():
    assert _offending("hydroknee.sim", ("hydroknee.validation", "hydroknee.scenario.loading",
                                        "hydroknee.api")) == []


@pytest.mark.parametrize("forbidden", ["hydroknee.sim", "hydroknee.validation",
                                       "hydroknee.scenario.resolve",
                                       "hydroknee.scenario.loading", "hydroknee.experiments",
                                       "hydroknee.api", "hydroknee.runner", "hydroknee.cli"])
def test_analysis_sits_below_sim_and_validation(forbidden):
    assert _offending("hydroknee.analysis", (forbidden,)) == []
