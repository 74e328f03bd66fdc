"""The package's import layering, read from the source (an AST walk over every import,
function-level ones included): the simulator does not depend on validation, and the
rate analysis sits below both.

Oracle: the import statements themselves, resolved to absolute module names by the
rules of Python's relative imports; the walker is checked on imports known to be in
the source, a module-level and a function-level one.
"""

from __future__ import annotations

import ast
import functools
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
    nodes = [node for node in ast.walk(ast.parse(path.read_text(), str(path)))
             if isinstance(node, (ast.Import, ast.ImportFrom))]
    return _targets(path, nodes)


def _targets(path: Path, nodes) -> set[str]:
    """The absolute names the import statements ``nodes`` of ``path`` name: for
    ``from X import y`` both ``X`` and ``X.y``, relative imports resolved by Python's
    rules."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
            continue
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


@pytest.mark.parametrize("low", ["hydroknee.control", "hydroknee.plant",
                                 "hydroknee.observers", "hydroknee.layout",
                                 "hydroknee.fields"])
def test_the_laws_and_the_plant_sit_below_the_simulator(low):
    """The kernels' array layout is a module of its own below both the control laws
    and the simulator (hydroknee.layout): the laws, the plant's equations and the
    observers import nothing of hydroknee.sim."""
    assert _offending(low, ("hydroknee.sim",)) == []


@functools.cache
def _package_modules() -> frozenset[str]:
    return frozenset(_module_name(p) for p in PACKAGE.rglob("*.py"))


def _package_targets(path: Path, nodes) -> set[str]:
    """The hydroknee modules the import statements ``nodes`` of ``path`` name, without
    ``path`` itself and its parent packages (Python initialises a package before its
    modules, so importing a name from a parent is no cycle)."""
    name = _module_name(path)
    return {m for m in _targets(path, nodes)
            if m in _package_modules() and m != name and not name.startswith(m + ".")}


def _module_level_imports(path: Path) -> set[str]:
    """The hydroknee modules ``path`` imports when it is itself imported: its top-level
    imports (inside top-level ``if``/``try`` too, but not under ``TYPE_CHECKING``),
    without those of its own parent packages (Python initialises a package before its
    modules, so importing a name from a parent is no cycle)."""
    nodes = []

    def visit(body):
        for node in body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                nodes.append(node)
            elif isinstance(node, ast.If):
                if not (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"):
                    visit(node.body)
                    visit(node.orelse)
            elif isinstance(node, ast.Try):
                for part in (node.body, node.orelse, node.finalbody,
                             *(h.body for h in node.handlers)):
                    visit(part)

    visit(ast.parse(path.read_text(), str(path)).body)
    return _package_targets(path, nodes)


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` as a list of modules, or ``None`` (depth-first search)."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_a_cycle_and_none_in_a_chain():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_no_module_imports_itself_back_at_import_time():
    """The package's import-time graph has no cycle: no module needs, while it is being
    imported, a module that needs it (function-level imports, which run later, are not
    in this graph)."""
    graph = {_module_name(p): _module_level_imports(p) for p in sorted(PACKAGE.rglob("*.py"))}
    assert "hydroknee.scenario.records" in graph["hydroknee.sim.step"] or \
        "hydroknee.scenario.problems" in graph["hydroknee.sim.step"]  # the walk sees edges
    assert _cycle(graph) is None, _cycle(graph)


def _runtime_imports(path: Path) -> set[str]:
    """The hydroknee modules ``path`` may import while the program runs: every import
    statement, function-level ones included, but not those under ``if TYPE_CHECKING:``
    (which only a type checker executes), without its own parent packages."""
    tree = ast.parse(path.read_text(), str(path))
    skipped = set()
    for node in ast.walk(tree):
        if (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
                and node.test.id == "TYPE_CHECKING"):
            skipped.update(id(n) for part in node.body for n in ast.walk(part))
    nodes = [node for node in ast.walk(tree) if isinstance(node, (ast.Import, ast.ImportFrom))
             and id(node) not in skipped]
    return _package_targets(path, nodes)


def test_no_import_cycle_even_through_function_level_imports():
    """No module needs, at any time, a module that needs it: the graph of every import
    statement (function-level ones included; not the annotations-only imports under
    ``TYPE_CHECKING``) has no cycle."""
    graph = {_module_name(p): _runtime_imports(p) for p in sorted(PACKAGE.rglob("*.py"))}
    # the walk sees function-level edges: the CLI loads its scenarios on demand
    assert "hydroknee.scenario.loading" in graph["hydroknee.cli.common"]
    # and leaves out the annotations-only ones: sensors names params' record for a type
    assert "hydroknee.params" not in graph["hydroknee.sensors"]
    assert _cycle(graph) is None, _cycle(graph)


def test_the_scenario_reads_the_presets_data_and_not_the_presets():
    """presets.get applies a preset's data with the scenario's override applier, and the
    scenario reads only that data (hydroknee.preset_data): no import either way round
    closes a circle, at import time or later."""
    assert _offending("hydroknee.scenario", ("hydroknee.presets",)) == []
    assert _offending("hydroknee.preset_data", ("hydroknee.scenario", "hydroknee.presets")) == []


def test_the_reports_do_not_import_the_ladder():
    """The study's report knows nothing of the ladder (the documentation tool picks
    either's tables)."""
    assert _offending("hydroknee.paper.report", (
        "hydroknee.experiments.ladder", "hydroknee.experiments.ladder_report",
        "hydroknee.experiments.ladder_rungs")) == []


@pytest.mark.parametrize("low", ["hydroknee.experiments", "hydroknee.sim", "hydroknee.analysis",
                                 "hydroknee.validation", "hydroknee.scenario",
                                 "hydroknee.control", "hydroknee.plant", "hydroknee.sweep",
                                 "hydroknee.report_html", "hydroknee.api",
                                 "hydroknee.result", "hydroknee.presets"])
def test_the_reusable_analyses_know_nothing_of_the_papers_record(low):
    """The paper's record (hydroknee.paper: the study, its figures, claims, report and
    searches) builds on the reusable analyses; they, and everything below them, import
    nothing of it, at import time or later. The ladder decides the paper's claims only
    when its caller passes them (hydroknee.paper.fidelity.LADDER_VERDICT)."""
    assert _offending(low, ("hydroknee.paper",)) == []


def test_the_paper_builds_on_the_reusable_analyses():
    """The rule above is not empty: the paper's figures and its ladder verdict do import
    the reusable analyses."""
    graph = _graph()
    assert "hydroknee.experiments.plotting" in graph["hydroknee.paper.fig10_sample_rate"]
    assert "hydroknee.experiments.ladder_rungs" in graph["hydroknee.paper.fidelity"]


def test_no_source_file_is_over_500_lines():
    """Small modules whose layout shows the architecture: a file that grows past 500
    lines is split by job (CONTRIBUTING.md)."""
    long = {str(p.relative_to(PACKAGE)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500}
    assert long == {}


@pytest.mark.parametrize("report", ["hydroknee.experiments.ladder_report",
                                    "hydroknee.paper.report", "hydroknee.tracking",
                                    "hydroknee.experiments.review_tables",
                                    "hydroknee.result"])
def test_the_reports_and_the_writer_import_no_physics(report):
    """The reports format what an analysis stored and the writer writes it
    (hydroknee.result): neither imports the plant, the flow margin, the reference, the
    simulator, the rates or validation (tests/experiments/test_result_writer.py checks
    that writing calls none of them)."""
    assert _offending(report, ("hydroknee.plant", "hydroknee.flow", "hydroknee.sim",
                               "hydroknee.analysis", "hydroknee.reference_table",
                               "hydroknee.validation", "hydroknee.observers",
                               "hydroknee.control", "hydroknee.api")) == []
