"""Every command shown in README.md and docs/*.md runs as written.

Which forms count as commands
-----------------------------
- **Fenced blocks tagged ``bash``, ``sh`` or ``shell``**: every line, joined across
  trailing backslashes, with ``#`` comments dropped, is a command.
- **Fenced blocks tagged ``console`` or untagged**: the lines starting with ``$ `` are
  commands; the lines after one are its shown output.
- **Fenced ``toml`` blocks**: comment lines indented as code, ``#`` then at least two
  spaces then ``hydroknee ...`` (the header of ``scenarios/paper.toml``).
- **Inline code spans** that start with ``hydroknee``, ``.venv/bin/hydroknee`` or
  ``python`` and give a command at least one value (``hydroknee simulate --preset
  retuned-pid``, ``python benchmarks/sampled.py``). A span of command words and flags
  only (``hydroknee reproduce``, ``hydroknee kinematics --from-mounts``) names a command
  in prose; a span with a placeholder (an upper-case word such as ``NAME``, ``FILE``,
  ``DIR.zarr``, or ``...``) shows syntax. Neither is run. A fenced command may not have
  a placeholder (:func:`test_fenced_commands_have_no_placeholders`).
- Any other fenced block (``python``, ``text``, ...) holds no command, and a line of an
  untagged block that starts with ``hydroknee`` or ``python`` without ``$ `` is an error
  (:func:`test_no_command_hides_in_an_output_block`).

Where and how they run
----------------------
Each command is one test, named ``page:line``. The commands of one fenced block share a
directory and run in their order, as a reader types them; the commands before a test's
own run first if they have not run yet. That directory is a fresh copy of the
repository's non-code files (``README.md``, ``docs/``, ``scenarios/``, ``benchmarks/``,
``.ci/``, ``examples/``, ``tools/``, ``pyproject.toml``), so the relative paths of the docs (``scenarios/...``,
``docs/figures/...``) find what they find in a checkout, including outputs that exist
there already; no ``--out`` is rewritten (every output path in the docs is relative, or
under ``/tmp``; :func:`split_steps` refuses any other, and ``..``), and nothing is written
into the repository (:func:`test_the_repository_is_untouched`). A file that a page shows
and names with ``<!-- hydroknee:file NAME -->`` right before its block is written into
every directory of that page. A few inputs that the docs take from an earlier run are
made by :data:`SETUP` (a ladder's ``rungs/3-orifice.toml``, a result directory's
``scenario.toml``).

``hydroknee ...`` runs in this process through click's test runner on
:func:`hydroknee.cli.main`, the function of the ``hydroknee`` entry point
(:func:`test_the_entry_point_is_the_command_line_tested_here`); ``> FILE`` writes its
standard output to ``FILE``; a trailing ``&`` and ``wait`` are run in sequence.

Run, or checked
---------------
Commands that take more than about 20 s on this 2-core machine are **checked**: the
commands ``reproduce``, ``ladder``, ``compare`` and ``sweep run`` (studies, ladders,
comparisons and sweeps), ``sweep export`` / ``sweep report`` (their store would come from
a checked ``sweep run``), and the few others :data:`LONG` lists with their measured cost.
A checked command runs through the real command up to the point where its work starts:
click parses every argument, the scenario (or sweep spec, every point of it) is
validated for the controllers that would run, the output is checked (it must not exist
without ``--force``); only the functions that do the work (:data:`WORK`) are replaced by
one that stops the command (:func:`test_checks_refuse_what_the_command_refuses` shows
that such a check still fails where the command would). A checked command with
``--scenario FILE`` is also passed to ``hydroknee scenario check``. A sweep spec named
by several commands is expanded and checked once (:func:`_each_spec_checked_once`).
``python -m MODULE ...`` and ``python SCRIPT.py ...`` (searches, benchmarks and doc
generators) are checked the same way: the module or script must exist and compile, and
its ``argparse`` parser must accept the arguments; it stops there (a script without a
parser must be shown without arguments; a combination that a module refuses only after
parsing, such as ``search.fair`` without ``--plant``, is not caught). Everything else is **run** to its end. Test
ids say which: ``[run]``, ``[checked]``. The first two commands of the README and the
test-suite command create virtual environments or are the suite itself, ``[not run]``:
:func:`test_readme_starts_with_the_two_commands` checks them against ``.ci/run``, and
the ``hydroknee`` part of the first is checked.

Recipes meant to fail
---------------------
A recipe that is meant to fail says so in the doc: ``<!-- hydroknee:expect-fail exit=N
-->`` on the line before a block marks each command of the block, and a trailing
comment ``# exits N: why`` marks one command. The test then asserts that exit code, no
traceback, and a clear message: ``error: ...`` for bad input (exit 2), ``stopped early:
EVENT at t = ...`` naming the event of that exit code for a run stopped by an event
(3-8), and the first line of the output the doc shows, if it shows one.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import io
import os
import re
import runpy
import shlex
import shutil
import sys
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from hydroknee.cli import EVENT_EXIT_CODES, main as hydroknee_main

REPO = Path(__file__).resolve().parents[1]
PAGES = ["README.md", *sorted(p.relative_to(REPO).as_posix()
                               for p in (REPO / "docs").glob("*.md"))]
#: What each test directory holds: the repository's files, except its code and tests.
COPIED = ["README.md", "pyproject.toml", "LICENSE", "docs", "scenarios", "benchmarks", ".ci",
          "examples", "tools"]

COMMAND_TAGS = {"bash", "sh", "shell"}
PROMPT_TAGS = {"console", ""}
PROGRAMS = ("hydroknee", ".venv/bin/hydroknee", "python", "python3", ".venv/bin/python")
#: A placeholder token: ``...``, or an upper-case word (``NAME``, ``DIR.zarr``, ``KEY=V``)
#: that is not a file of the repository (``README.md`` is one).
PLACEHOLDER = re.compile(r"\.\.\.|[A-Z][A-Z0-9_]*[A-Z](?:\.[\w.]+)?/?(?:=\S*)?")
EXPECT_BLOCK = re.compile(r"^<!-- hydroknee:expect-fail exit=(\d+) -->$")
EXPECT_LINE = re.compile(r"#\s*exits (\d+)\b")
FILE_MARKER = re.compile(r"^<!-- hydroknee:file (\S+) -->$")
FENCE = re.compile(r"^(\s*)(`{3,})\s*([\w-]*)\s*$")
#: Options whose value is a path the command writes.
OUTPUT_OPTIONS = {"--out", "--to", "--json", "--log", "--traces", ">"}

#: Commands checked rather than run (more than ~20 s here), by their command words.
CHECKED = {("reproduce",), ("ladder",), ("compare",), ("sweep", "run"), ("sweep", "export"),
           ("sweep", "report"), ("tune",)}
#: Further commands checked rather than run, by a piece of their text, with their cost.
LONG = {
    "hydroknee batch --controller sf --preset retuned --seeds 0-99":
        "200 runs of 1 s, about 50 s on this machine",
}
#: The functions that do a checked command's work, each replaced by one that stops the
#: command; each is called after the command's own validation and output checks
#: (``sweep export`` and ``report`` check their output, then open the store; ``sweep run``
#: validates the spec and checks its store, then creates it or runs its chunks).
WORK = {
    ("reproduce",): [("hydroknee.paper.reproduce", "reproduce")],
    ("ladder",): [("hydroknee.experiments.ladder", "run_ladder")],
    ("compare",): [("hydroknee.experiments.compare", "run_compare")],
    ("batch",): [("hydroknee.sim.batch", "run_batch")],
    ("sweep", "run"): [("hydroknee.sweep.store", "create"),
                       ("hydroknee.sweep.execute", "run_chunk"),
                       ("hydroknee.sweep.execute", "_run_dask")],
    ("sweep", "export"): [("hydroknee.sweep.export", "open_dataset")],
    ("sweep", "report"): [("hydroknee.sweep.report", "open_dataset")],
    ("tune",): [("hydroknee.experiments.tuning.tune", "tune")],
}


# ---------------------------------------------------------------------------------------
# extraction
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DocCommand:
    """One command shown in a page.

    Attributes
    ----------
    page, line : str, int
        Where it is shown (``line`` of its first line, 1-based).
    text : str
        The command as shown, continuation lines joined.
    block : int or None
        Line of the opening fence of its block; ``None`` for an inline span.
    expect : int or None
        The exit code it is marked to end with; ``None``: 0.
    output : tuple of str
        The output shown after it (console blocks).
    """

    page: str
    line: int
    text: str
    block: int | None
    expect: int | None = None
    output: tuple[str, ...] = ()

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"


@dataclass
class Page:
    """A page's commands, blocks and the files it names."""

    name: str
    commands: list[DocCommand] = field(default_factory=list)
    files: dict[str, str] = field(default_factory=dict)
    blocks: list[tuple[int, str, list[str]]] = field(default_factory=list)  # line, tag, body


def _logical_lines(lines: list[str], first: int):
    """``(line number, text)`` of each line joined across trailing backslashes."""
    i = 0
    while i < len(lines):
        start, text = first + i, lines[i]
        while text.rstrip().endswith("\\") and i + 1 < len(lines):
            i += 1
            text = text.rstrip()[:-1].rstrip() + " " + lines[i].strip()
        yield start, text
        i += 1


def _expect_of(text: str, block_expect: int | None) -> int | None:
    """The exit code a command is marked with: its ``# exits N`` comment, else its block's."""
    m = EXPECT_LINE.search(text)
    return int(m.group(1)) if m else block_expect


def _is_command(text: str) -> bool:
    words = text.split()
    return bool(words) and words[0] in PROGRAMS


def _names_only(text: str) -> bool:
    """True for an inline span of command words and flags only (a name in prose)."""
    words = shlex.split(text)
    if words[0] not in ("hydroknee", ".venv/bin/hydroknee"):
        return len(words) == 1
    cmd: click.Command = hydroknee_main
    rest = words[1:]
    while rest and isinstance(cmd, click.Group) and rest[0] in cmd.commands:
        cmd = cmd.commands[rest.pop(0)]
    return all(w.startswith("-") for w in rest)


def has_placeholder(text: str) -> bool:
    """True if a token of ``text`` (before a comment) is a placeholder."""
    lex = shlex.shlex(text, posix=True, punctuation_chars=True)
    lex.whitespace_split = True
    return any(PLACEHOLDER.fullmatch(t) and not (REPO / t).exists() for t in lex)


def parse_page(name: str, text: str | None = None) -> Page:
    """Every command of a page (``text``, default the file ``name``), its blocks and the
    files it names."""
    page = Page(name)
    lines = ((REPO / name).read_text() if text is None else text).split("\n")
    prose: list[str] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            prose.append(lines[i])
            i += 1
            continue
        indent, fence, tag = m.groups()
        start = i + 1  # 1-based line of the fence
        j = i + 1
        while j < len(lines) and lines[j].strip() != fence:
            j += 1
        body = [line[len(indent):] if line.startswith(indent) else line
                for line in lines[i + 1:j]]
        prose.extend([""] * (j - i + 1))
        before = next((lines[k].strip() for k in range(i - 1, -1, -1) if lines[k].strip()),
                      "")
        if FILE_MARKER.match(before):
            page.files[FILE_MARKER.match(before).group(1)] = "\n".join(body) + "\n"
        em = EXPECT_BLOCK.match(before)
        block_expect = int(em.group(1)) if em else None
        page.blocks.append((start, tag, body))
        tag = tag.lower()
        if tag in COMMAND_TAGS:
            for ln, text in _logical_lines(body, start + 1):
                if text.strip() and not text.lstrip().startswith("#") \
                        and text.strip() != "wait":  # a shell builtin: run in sequence
                    page.commands.append(DocCommand(name, ln, text.strip(), start,
                                                    _expect_of(text, block_expect)))
        elif tag in PROMPT_TAGS:
            logical = list(_logical_lines(body, start + 1))
            for k, (ln, text) in enumerate(logical):
                if text.startswith("$ "):
                    out = []
                    for _, after in logical[k + 1:]:
                        if after.startswith("$ "):
                            break
                        out.append(after)
                    page.commands.append(DocCommand(name, ln, text[2:].strip(), start,
                                                    _expect_of(text, block_expect),
                                                    tuple(out)))
        elif tag == "toml":
            for ln, text in _logical_lines(body, start + 1):
                cm = re.match(r"^#\s{2,}((?:hydroknee|python)\s.*)$", text)
                if cm:
                    page.commands.append(DocCommand(name, ln, cm.group(1).strip(), start,
                                                    _expect_of(cm.group(1), block_expect)))
        i = j + 1
    text = "\n".join(prose)
    for m in re.finditer(r"(?<!`)`([^`]+)`(?!`)", text):
        span = " ".join(m.group(1).split())
        if not _is_command(span) or has_placeholder(span) or _names_only(span):
            continue
        line = text.count("\n", 0, m.start()) + 1
        page.commands.append(DocCommand(name, line, span, None))
    page.commands.sort(key=lambda c: c.line)
    return page


PAGE_DATA = {name: parse_page(name) for name in PAGES}
COMMANDS = [c for p in PAGE_DATA.values() for c in p.commands]


# ---------------------------------------------------------------------------------------
# from a command to the steps that run it
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Step:
    """One program call of a command: ``argv`` with its ``stdout`` file, if any."""

    argv: tuple[str, ...]
    stdout: str | None = None


def split_steps(text: str) -> list[Step]:
    """The program calls of a shell line (``&&``, ``;``, a trailing ``&``, ``> FILE``);
    refuses an output path that could leave the test's directory."""
    lex = shlex.shlex(text, posix=True, punctuation_chars=True)
    lex.whitespace_split = True
    steps, argv, stdout, tokens = [], [], None, list(lex)
    k = 0
    while k < len(tokens):
        t = tokens[k]
        if t in ("&&", ";", "&"):
            if argv:
                steps.append(Step(tuple(argv), stdout))
            argv, stdout = [], None
        elif t == ">":
            k += 1
            stdout = tokens[k]
        elif t == "|":
            raise AssertionError(f"{text!r}: pipes are not supported by this test")
        else:
            argv.append(t)
        k += 1
    if argv:
        steps.append(Step(tuple(argv), stdout))
    for step in steps:
        outs = [step.stdout] + [step.argv[i + 1] for i, a in enumerate(step.argv[:-1])
                                if a in OUTPUT_OPTIONS]
        for out in filter(None, outs):
            assert not os.path.isabs(out) or out.startswith("/tmp/"), \
                f"{text!r}: output {out!r} is absolute"
            assert ".." not in Path(out).parts, f"{text!r}: output {out!r} leaves its directory"
    return steps


def command_words(argv) -> tuple[str, ...]:
    """The subcommand words of a ``hydroknee`` call, e.g. ``("sweep", "run")``."""
    cmd: click.Command = hydroknee_main
    words = []
    for a in argv[1:]:
        if isinstance(cmd, click.Group) and a in cmd.commands:
            cmd = cmd.commands[a]
            words.append(a)
        else:
            break
    return tuple(words)


def is_long(step: Step) -> bool:
    """A ``hydroknee`` call that :data:`CHECKED` or :data:`LONG` names."""
    return command_words(step.argv) in CHECKED or any(
        piece in shlex.join(step.argv) for piece in LONG)


def kind_of(step: Step) -> str:
    """``hydroknee`` (run), ``checked`` (hydroknee, stopped at the work), ``python``
    (checked: argparse), ``builtin`` (``wait``), ``environment`` (venv, pip) or
    ``suite`` (the test suite)."""
    prog = step.argv[0]
    if prog in ("hydroknee", ".venv/bin/hydroknee"):
        return "checked" if is_long(step) else "hydroknee"
    if prog == "wait":
        return "builtin"
    if prog in ("python", "python3", ".venv/bin/python"):
        if step.argv[1:3] == ("-m", "pytest"):
            return "suite"
        if step.argv[1:3] == ("-m", "venv") or step.argv[1:3] == ("-m", "pip"):
            return "environment"
        return "python"
    if prog == ".venv/bin/pip":
        return "environment"
    raise AssertionError(f"{' '.join(step.argv)!r}: no rule for the program {prog!r}")


def mode_of(cmd: DocCommand) -> str:
    """``run`` if every step runs, else ``checked`` (or ``not run`` for the suite)."""
    kinds = {kind_of(s) for s in split_steps(cmd.text)}
    if kinds <= {"environment", "suite"}:
        return "not run"
    return "checked" if kinds & {"checked", "python"} else "run"


# ---------------------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------------------

class Stopped(Exception):
    """Raised in place of a checked command's work: everything before it passed."""


@dataclass
class Outcome:
    """What one step did: its exit code, output and whether it stopped at the work."""

    argv: tuple[str, ...]
    exit_code: int
    stdout: str
    stderr: str
    stopped: bool = False
    exception: BaseException | None = None
    seconds: float = 0.0

    def describe(self) -> str:
        tb = ""
        if self.exception is not None and not isinstance(self.exception, (SystemExit, Stopped)):
            import traceback

            tb = "".join(traceback.format_exception(self.exception))
        return (f"$ {shlex.join(self.argv)}\nexit {self.exit_code}\n--- stdout\n"
                f"{self.stdout[-3000:]}\n--- stderr\n{self.stderr[-3000:]}\n{tb}")


def _stop(*args, **kwargs):
    raise Stopped()


def _run_hydroknee(step: Step, check: bool) -> Outcome:
    runner = CliRunner()
    patches = []
    if check:
        for module, attr in WORK[command_words(step.argv)]:
            mod = importlib.import_module(module)
            patches.append((mod, attr, getattr(mod, attr)))
            setattr(mod, attr, _stop)
    t0 = time.perf_counter()
    try:
        res = runner.invoke(hydroknee_main, list(step.argv[1:]), catch_exceptions=True)
    finally:
        for mod, attr, old in patches:
            setattr(mod, attr, old)
    stopped = isinstance(res.exception, Stopped)
    return Outcome(step.argv, 0 if stopped else res.exit_code, res.stdout, res.stderr,
                   stopped, res.exception, time.perf_counter() - t0)


class Parsed(Exception):
    """Raised in place of a python module's or script's work, after its parser."""


def _run_python(step: Step) -> Outcome:
    """``python -m MODULE ARGS`` or ``python SCRIPT ARGS``, stopped after ``argparse``."""
    argv = list(step.argv[1:])
    if argv[0] == "-m":
        module, args = argv[1], argv[2:]
        spec = importlib.util.find_spec(module)
        assert spec is not None, f"python -m {module}: no such module"
        if spec.submodule_search_locations:  # a package: python -m runs its __main__
            spec = importlib.util.find_spec(module + ".__main__")
            assert spec is not None, f"python -m {module}: the package has no __main__"
        sources = [(spec.origin, Path(spec.origin).read_text())]
        if spec.name.endswith(".__main__"):  # its main is the package's
            package = importlib.util.find_spec(module)
            sources.append((package.origin, Path(package.origin).read_text()))
        target, run = module, lambda: runpy.run_module(module, run_name="__main__",
                                                       alter_sys=True)
    else:
        script, args = argv[0], argv[1:]
        assert Path(script).is_file(), f"python {script}: no such file"
        sources = [(script, Path(script).read_text())]
        target, run = script, lambda: runpy.run_path(script, run_name="__main__")
    for origin, source in sources:
        compile(source, origin, "exec")
    if not any("argparse" in src or "pages_main(" in src for _, src in sources):
        # without a parser (report.pages_main is one) it does its work at once: a script
        # of no arguments is checked to exist and compile, one with arguments cannot be
        assert not args, f"{target}: no argparse parser to check {args} with"
        return Outcome(step.argv, 0, "", "", True)
    original = argparse.ArgumentParser.parse_args

    def parse_args(self, args=None, namespace=None):
        ns = original(self, args, namespace)
        raise Parsed(ns)

    out, err = io.StringIO(), io.StringIO()
    old_argv, old_path = sys.argv, list(sys.path)
    sys.argv = [target, *args]
    if argv[0] != "-m":
        sys.path.insert(0, str(Path(argv[0]).resolve().parent))
    argparse.ArgumentParser.parse_args = parse_args
    code, exc, stopped = 0, None, False
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # runpy: module already imported
            run()
        raise AssertionError(f"{target} returned without parsing its arguments")
    except Parsed:
        stopped = True
    except SystemExit as e:
        code, exc = (e.code if isinstance(e.code, int) else 1), e
    finally:
        argparse.ArgumentParser.parse_args = original
        sys.argv, sys.path[:] = old_argv, old_path
    return Outcome(step.argv, code, out.getvalue(), err.getvalue(), stopped, exc,
                   time.perf_counter() - t0)


def run_step(step: Step) -> Outcome:
    kind = kind_of(step)
    if kind in ("hydroknee", "checked"):
        outcome = _run_hydroknee(step, kind == "checked")
    elif kind == "python":
        outcome = _run_python(step)
    elif kind == "builtin":
        outcome = Outcome(step.argv, 0, "", "")
    else:
        raise AssertionError(f"{kind} step {step.argv} is not run here")
    if step.stdout is not None:  # as a shell would: the file is written whatever the exit
        Path(step.stdout).write_text(outcome.stdout)
    return outcome


# ---------------------------------------------------------------------------------------
# inputs the docs take from earlier runs
# ---------------------------------------------------------------------------------------

def _ladder_rung(path: str) -> None:
    """``rungs/N-name.toml`` as ``hydroknee ladder --preset physical-2026a`` writes it
    (:func:`hydroknee.experiments.ladder.write_ladder`), without running the ladder."""
    from hydroknee import presets, provenance
    from hydroknee.experiments.ladder import RUNGS, rung_configs
    from hydroknee.scenario import Scenario

    base = presets.get("physical-2026a")  # the ladder runs the preset's own horizon
    for i, (rung, cfg) in enumerate(zip(RUNGS, rung_configs(base))):
        if f"{i + 1}-{rung.name}.toml" == Path(path).name:
            sc = Scenario(**dict(cfg), preset="physical-2026a",
                          description=f"fidelity ladder rung {i + 1}: {rung.name}")
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            Path(path).write_text(provenance.scenario_text(
                sc, f"rung {i + 1} ({rung.name}) of hydroknee ladder --preset physical-2026a"))
            return
    raise AssertionError(f"no rung {path}")


def _sweep_base(path: str) -> None:
    """A sweep report's ``scenario.toml``: the base scenario of the page's spec
    (``study.toml``), as the store records it and ``sweep report`` writes it."""
    from hydroknee import provenance, sweep

    spec, problems = sweep.parse("study.toml")
    assert spec is not None, problems
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(provenance.scenario_text(spec.base, "the base scenario of the sweep"))


def _simulate_output(path: str) -> None:
    """A result directory of a short ``simulate`` run (its ``scenario.toml`` is the input);
    the directory it is written into exists, as after the doc's earlier commands."""
    Path(path).parent.parent.mkdir(parents=True, exist_ok=True)
    out = run_step(Step(("hydroknee", "simulate", "--preset", "retuned", "--controller", "sf",
                         "--duration", "0.2", "--quiet", "--out", str(Path(path).parent))))
    assert out.exit_code == 0, out.describe()


def _study_scenario(path: str) -> None:
    """A study directory's ``scenario.toml``: the resolved scenario of the paper preset."""
    out = run_step(Step(("hydroknee", "scenario", "show", "--preset", "paper")))
    assert out.exit_code == 0, out.describe()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(out.stdout)


def _rig_record(run: str, seed: str):
    """A record made by ``python examples/rig_record.py RUN PATH --seed SEED`` (a checked
    command, docs/identify.md) from the run the page's previous command wrote."""
    def make(path: str) -> None:
        spec = importlib.util.spec_from_file_location(
            "rig_record", Path("examples") / "rig_record.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        assert mod.main([run, path, "--seed", seed]) == 0
    return make


#: Inputs a command reads that the docs take from an earlier run, and how they are made.
SETUP = {
    "rig.csv": _rig_record("truth.csv", "1"),
    "val.csv": _rig_record("truth-val.csv", "2"),
    "rungs/3-orifice.toml": _ladder_rung,
    "results/run/scenario.toml": _simulate_output,
    "results/study/scenario.toml": _study_scenario,
    "report/scenario.toml": _sweep_base,
}


# ---------------------------------------------------------------------------------------
# known broken recipes
# ---------------------------------------------------------------------------------------

#: Commands known to fail, by a piece of their text: strict xfails, so that each shows
#: up when its fix lands.
BROKEN: dict[str, str] = {}


def _xfail(cmd: DocCommand):
    for piece, reason in BROKEN.items():
        if piece in cmd.text:
            return pytest.mark.xfail(strict=True, reason=reason)
    return None


def _params():
    out = []
    for cmd in COMMANDS:
        mark = _xfail(cmd)
        marks = [mark] if mark else []
        out.append(pytest.param(cmd, id=f"{cmd.id} [{mode_of(cmd)}]", marks=marks))
    return out


# ---------------------------------------------------------------------------------------
# the directories the commands run in
# ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def image(tmp_path_factory):
    """The repository's non-code files, copied once; each block gets a copy of this."""
    root = tmp_path_factory.mktemp("repo")
    for name in COPIED:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, root / name, ignore=shutil.ignore_patterns("__pycache__"))
        elif src.exists():
            shutil.copy2(src, root / name)
    return root


class Session:
    """One directory per block (or inline span), the outcomes of the commands run in it."""

    def __init__(self, image: Path, base: Path):
        self.image, self.base = image, base
        self.dirs: dict[tuple, Path] = {}
        self.done: dict[str, list[Outcome]] = {}

    def directory(self, cmd: DocCommand) -> Path:
        key = (cmd.page, cmd.block if cmd.block is not None else f"inline-{cmd.line}")
        if key not in self.dirs:
            d = self.base / re.sub(r"\W", "_", f"{key[0]}_{key[1]}")
            shutil.copytree(self.image, d)
            for name, text in PAGE_DATA[cmd.page].files.items():
                (d / name).parent.mkdir(parents=True, exist_ok=True)
                (d / name).write_text(text)
            self.dirs[key] = d
        return self.dirs[key]

    def run(self, cmd: DocCommand) -> list[Outcome]:
        """Run ``cmd`` (after the commands before it in its block), once."""
        if cmd.id in self.done:
            return self.done[cmd.id]
        if cmd.block is not None:
            for before in PAGE_DATA[cmd.page].commands:
                if before.block == cmd.block and before.line < cmd.line \
                        and mode_of(before) != "not run":
                    self.run(before)
        here = os.getcwd()
        os.chdir(self.directory(cmd))
        try:
            outcomes = []
            for step in split_steps(cmd.text):
                if kind_of(step) in ("environment", "suite"):
                    continue
                for token in step.argv:
                    if token in SETUP and not Path(token).exists():
                        SETUP[token](token)
                outcomes.append(run_step(step))
                if outcomes[-1].exit_code != 0:
                    break
        finally:
            os.chdir(here)
        self.done[cmd.id] = outcomes
        return outcomes


@pytest.fixture(scope="module")
def repository_before():
    """The repository's files before the first command of this module runs."""
    return _tree()


@pytest.fixture(scope="module")
def session(repository_before, image, tmp_path_factory):
    return Session(image, tmp_path_factory.mktemp("blocks"))


@pytest.fixture(scope="module", autouse=True)
def _each_spec_checked_once():
    """A sweep spec is expanded and checked once (:func:`hydroknee.sweep.load`, several
    seconds for thousands of points) for all the commands that name it: ``sweep check
    S`` and each ``sweep run S ...`` of a page get the same plan, or the same error, as
    the first call did for the same file text (every test directory holds the same
    files)."""
    import hydroknee.sweep as sweep_package

    original, memo = sweep_package.load, {}

    def load(path=None, *, text=None, strict=None, overrides=None, progress=None):
        key = (str(path), Path(path).read_text() if path and Path(path).is_file() else None,
               text, strict, repr(overrides))
        if key not in memo:
            try:
                memo[key] = (original(path, text=text, strict=strict, overrides=overrides,
                                      progress=progress), None)
            except Exception as exc:  # noqa: BLE001 - replayed to the next caller
                memo[key] = (None, exc)
        plan, exc = memo[key]
        if exc is not None:
            raise exc
        return plan

    sweep_package.load = load
    yield
    sweep_package.load = original


def _scenario_check(cmd: DocCommand, step: Step, session: Session) -> Outcome | None:
    """``hydroknee scenario check FILE`` on the ``--scenario`` of a checked command
    (``--study`` for the study's commands), with its ``--set`` items."""
    argv = list(step.argv)
    if "--scenario" not in argv or command_words(argv) not in {("reproduce",), ("ladder",),
                                                                ("compare",)}:
        return None
    check = ["hydroknee", "scenario", "check", argv[argv.index("--scenario") + 1]]
    if command_words(argv) in {("reproduce",), ("ladder",)} and "--controllers" not in argv:
        check.append("--study")
    for i, a in enumerate(argv[:-1]):
        if a == "--set":
            check += ["--set", argv[i + 1]]
    here = os.getcwd()
    os.chdir(session.directory(cmd))
    try:
        return run_step(Step(tuple(check)))
    finally:
        os.chdir(here)


# ---------------------------------------------------------------------------------------
# the tests
# ---------------------------------------------------------------------------------------

def _tree() -> dict[str, int]:
    """Every file of the repository outside its code and tests, with its mtime."""
    skip = {".git", "src", "tests", ".venv", ".pytest_cache", ".hypothesis"}
    out = {}
    for p in REPO.rglob("*"):
        rel = p.relative_to(REPO)
        if rel.parts[0] in skip or "__pycache__" in rel.parts or not p.is_file():
            continue
        out[rel.as_posix()] = p.stat().st_mtime_ns
    return out



@pytest.mark.parametrize("cmd", _params())
def test_doc_command(cmd: DocCommand, session: Session):
    """The command runs as written and ends with exit code 0, or with the exit code it
    is marked to fail with and a clear message; a checked command passes everything up
    to its work (and ``scenario check`` on its ``--scenario``)."""
    if mode_of(cmd) == "not run":  # creates a virtual environment, or is the suite
        suite = [s for s in split_steps(cmd.text) if kind_of(s) == "suite"]
        assert suite and suite[-1].argv == ci_test_command(), cmd.text
        return
    outcomes = session.run(cmd)
    steps = [s for s in split_steps(cmd.text) if kind_of(s) not in ("environment", "suite")]
    assert outcomes, f"{cmd.id}: nothing to run in {cmd.text!r}"
    last = outcomes[-1]
    report = f"{cmd.id}: {cmd.text}\n" + "\n".join(o.describe() for o in outcomes)
    if cmd.expect is None:
        assert len(outcomes) == len(steps) and last.exit_code == 0, report
        for step, outcome in zip(steps, outcomes):
            if kind_of(step) in ("checked", "python"):
                assert outcome.stopped, f"{report}\nthe check did not reach the work"
                check = _scenario_check(cmd, step, session)
                if check is not None:
                    assert check.exit_code == 0, check.describe()
    else:
        assert last.exit_code == cmd.expect, report
        assert last.exception is None or isinstance(last.exception, SystemExit), report
        assert "Traceback" not in last.stderr + last.stdout, report
        message = last.stderr.strip()
        events = {code: name for name, code in EVENT_EXIT_CODES.items()}
        if cmd.expect in events and last.argv[1:2] == ("batch",):
            # every run of a batch stopped: the count, and the event among those named
            assert "runs stopped early (" in message and events[cmd.expect] in message, \
                report
        elif cmd.expect in events:  # stopped at an event: the event named, with its time
            assert f"stopped early: {events[cmd.expect]} at t = " in message, report
        else:
            assert message.startswith("error: "), report
        if cmd.output:
            assert cmd.output[0].strip() in message, \
                f"{report}\nthe doc shows {cmd.output[0]!r} first"


def ci_steps() -> list[Step]:
    """The program calls of ``.ci/run`` (after its ``set`` and ``cd``)."""
    lines = [line.strip() for line in (REPO / ".ci" / "run").read_text().split("\n")]
    return [s for line in lines if line and not line.startswith(("#", "set ", "cd "))
            for s in split_steps(line)]


def ci_test_command() -> tuple[str, ...]:
    """The test command that ``.ci/run`` runs."""
    suites = [s.argv for s in ci_steps() if s.argv[1:3] == ("-m", "pytest")]
    assert len(suites) == 1, suites
    return suites[0]


def test_readme_starts_with_the_two_commands():
    """The README opens with exactly two commands, reproduce and the test suite, and the
    test suite's is what ``.ci/run`` runs (its venv, its install, its pytest)."""
    readme = PAGE_DATA["README.md"]
    first_block = readme.blocks[0]
    body = [line for line in first_block[2] if line.strip()]
    assert len(body) == 2, body
    assert first_block[0] < next(i for i, line in enumerate(
        (REPO / "README.md").read_text().split("\n"), 1) if line.startswith("## ")), \
        "the two commands come before the first section"
    reproduce, tests = (split_steps(line) for line in body)
    assert reproduce[0].argv == ("python3", "-m", "venv", ".venv")
    assert reproduce[1].argv[:2] == (".venv/bin/pip", "install")
    assert command_words(reproduce[2].argv) == ("reproduce",)
    ci = ci_steps()
    venv = [s.argv for s in ci if s.argv[1:3] == ("-m", "venv")]
    installs = [s.argv for s in ci if "install" in s.argv and "--upgrade" not in s.argv
                and "pip" in s.argv]  # the package's install (apt-get: the browser)
    suites = [ci_test_command()]
    assert [tests[0].argv] == venv, (tests[0], venv)
    assert len(installs) == 1
    assert tests[1].argv[tests[1].argv.index("install"):] == \
        installs[0][installs[0].index("install"):], (tests[1], installs)
    assert [tests[2].argv] == suites, (tests[2], suites)
    # and the test command the README gives later is the same
    others = [c for c in readme.commands if c.block != first_block[0]
              and any(kind_of(s) == "suite" for s in split_steps(c.text))]
    assert others and all(split_steps(c.text)[-1].argv == suites[0] for c in others), others


def test_the_entry_point_is_the_command_line_tested_here():
    """``hydroknee`` is ``hydroknee.cli:main``, the function the tests above invoke."""
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"hydroknee": "hydroknee.cli:main"}


def test_fenced_commands_have_no_placeholders():
    """A command in a fenced block runs as written: no ``NAME``, ``FILE``, ``...``."""
    bad = [c.id + ": " + c.text for c in COMMANDS
           if c.block is not None and has_placeholder(c.text)]
    assert not bad, "\n".join(bad)


def test_no_command_hides_in_an_output_block():
    """A command in an untagged or console block has its ``$ `` prompt (else it would be
    taken for output and not tested); other blocks (python, toml, text) hold none."""
    bad = []
    for page in PAGE_DATA.values():
        for start, tag, body in page.blocks:
            if tag.lower() in PROMPT_TAGS | {"text"}:
                bad += [f"{page.name}:{start + 1 + k}: {line}" for k, line in enumerate(body)
                        if _is_command(line.strip()) and not line.startswith("$ ")]
    assert not bad, "\n".join(bad)


SAMPLE = """\
# A page

Run `hydroknee simulate --preset retuned --duration 0.1`, not `hydroknee reproduce`,
`hydroknee kinematics --from-mounts` or `hydroknee scenario show --preset NAME`.

```bash
hydroknee batch --controller sf \\
    --seeds 0-1   # two runs
# a comment
wait
hydroknee scenario show > a.toml && hydroknee scenario check a.toml  # exits 2: why
```

<!-- hydroknee:expect-fail exit=2 -->
```
$ hydroknee scenario check missing.toml
error: shown output
hydroknee in the output is not a command
```

<!-- hydroknee:file mine.toml -->
```toml
preset = "retuned"
#   hydroknee scenario check mine.toml
# hydroknee scenario: a title, not a command
```

```python
from hydroknee import simulate
```
"""


def test_the_extraction_finds_each_form():
    """Each form of the module docstring, on a page written for it: an inline span with
    a value, a bash line continued across a backslash (its comment dropped), a line
    marked ``# exits N``, a console command with its output under a block marker, a
    command in a TOML comment, a named file; names, placeholders, comments, ``wait``,
    output and Python are not commands."""
    page = parse_page("sample.md", SAMPLE)
    got = [(c.line, c.text, c.block, c.expect, c.output) for c in page.commands]
    assert got == [
        (3, "hydroknee simulate --preset retuned --duration 0.1", None, None, ()),
        (7, "hydroknee batch --controller sf --seeds 0-1   # two runs", 6, None, ()),
        (11, "hydroknee scenario show > a.toml && hydroknee scenario check a.toml  "
             "# exits 2: why", 6, 2, ()),
        (16, "hydroknee scenario check missing.toml", 15, 2,
         ("error: shown output", "hydroknee in the output is not a command")),
        (24, "hydroknee scenario check mine.toml", 22, None, ()),
    ]
    assert page.files == {"mine.toml": 'preset = "retuned"\n#   hydroknee scenario check '
                                       'mine.toml\n# hydroknee scenario: a title, not a '
                                       'command\n'}
    assert [s.argv for s in split_steps(got[2][1])] == [
        ("hydroknee", "scenario", "show"), ("hydroknee", "scenario", "check", "a.toml")]
    assert split_steps(got[2][1])[0].stdout == "a.toml"
    assert has_placeholder("hydroknee sweep report DIR.zarr --out report/")
    assert not has_placeholder("python tools/comparison_docs.py README.md")


def test_checks_refuse_what_the_command_refuses(tmp_path, monkeypatch):
    """A checked command is not a rubber stamp: a bad value, an unknown controller, an
    existing output without ``--force`` and a bad option of a python module each fail
    the check as they would fail the command (exit 2, nothing run); the good command
    reaches its work."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "exists").mkdir()
    bad = [("hydroknee", "reproduce", "--preset", "retuned", "--set", "plant.mass=-1",
            "--out", "new"),
           ("hydroknee", "compare", "--controllers", "sf,nope", "--out", "new"),
           ("hydroknee", "ladder", "--preset", "physical-2026a", "--out", "exists"),
           ("hydroknee", "sweep", "export", "missing.zarr", "--to", "results.xlsx"),
           ("python", str(REPO / "tools" / "fair_search.py"), "--plant", "nowhere")]
    for argv in bad:
        out = run_step(Step(argv))
        assert out.exit_code == 2 and not out.stopped, out.describe()
    for argv in [("hydroknee", "ladder", "--preset", "physical-2026a", "--out", "exists", "--force"),
                 ("python", str(REPO / "tools" / "fair_search.py"), "--plant", "retuned",
                  "--out", "x.json")]:
        out = run_step(Step(argv))
        assert out.exit_code == 0 and out.stopped, out.describe()
    assert not (tmp_path / "x.json").exists() and list((tmp_path / "exists").iterdir()) == []


def test_the_work_functions_exist():
    """Each function a check stops at is where :data:`WORK` says (else a renamed one
    would let a checked command run its whole study)."""
    for words, targets in WORK.items():
        for module, attr in targets:
            assert callable(getattr(importlib.import_module(module), attr)), (words, module)
    assert set(WORK) >= CHECKED


def test_the_repository_is_untouched(repository_before):
    """No command wrote into the repository (runs after the commands above)."""
    assert _tree() == repository_before
