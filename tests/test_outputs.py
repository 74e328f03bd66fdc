"""Output safety, the same for every command: an existing output is refused without
--force (exit 2, the file named, nothing touched) and replaced with it; a set of files
is moved into place with its CSV last, so a CSV never stands beside stale sidecars."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest
from click.testing import CliRunner

from hydroknee.cli import main
from hydroknee.scenario import load
from hydroknee.sim.results import read_csv

SHORT = ["--duration", "0.02", "--quiet"]


def _run(args):
    return CliRunner().invoke(main, args)


def _snapshot(root):
    return {p: p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


# Each command that writes, with its output argument(s) and the paths it creates.
COMMANDS = {
    "simulate-dir": (["simulate", "--controller", "sf", *SHORT, "--out", "{o}/run"],
                     ["run/timeseries.csv", "run/metrics.json"]),
    "simulate-csv": (["simulate", "--controller", "sf", *SHORT, "--out", "{o}/run.csv"],
                     ["run.csv", "run.metrics.json", "run.scenario.toml",
                      "run.provenance.json"]),
    "batch-table": (["batch", "--controller", "sf", *SHORT, "--seeds", "0-1",
                     "--out", "{o}/t.csv"], ["t.csv", "t.scenario.toml", "t.provenance.json"]),
    "batch-traces": (["batch", "--controller", "sf", *SHORT, "--seeds", "0-1",
                      "--traces", "{o}/traces"], ["traces/run_00000.csv",
                                                   "traces/run_00001.csv"]),
    "reproduce": (["reproduce", "--set", "simulation.duration=0.02", "--no-compare",
                   "--quiet", "--out", "{o}/study"], ["study/metrics.json",
                                                      "study/provenance.json"]),
    "ladder": (["ladder", "--quiet", "--duration", "0.01", "--controllers", "sf",
                "--out", "{o}/ladder"], ["ladder/report.md", "ladder/metrics.json",
                                         "ladder/rungs/11-sampled.toml"]),
    "compare": (["compare", "--quiet", "--duration", "0.01", "--controllers", "sf",
                 "--out", "{o}/cmp"], ["cmp/report.md", "cmp/table.csv",
                                       "cmp/scenarios/sf.toml"]),
    "bode": (["bode", "--quiet", "--preset", "physical-2026a", "--duration", "0.3", "--f0", "10",
              "--f1", "100", "--out", "{o}/bode"], ["bode/response.csv", "bode/bode.png"]),
    "margins": (["margins", "--quiet", "--controllers", "pid", "--points", "1",
                 "--out", "{o}/mg"], ["mg/report.md", "mg/table.csv", "mg/metrics.json",
                                      "mg/sensitivity.png"]),
    "reference-show": (["reference", "show", "--out", "{o}/ref"],
                       ["ref/margins.json", "ref/reference.csv", "ref/provenance.json"]),
    "kinematics": (["kinematics", "--out", "{o}/kin"],
                   ["kin/kinematics.png", "kin/scenario.toml"]),
    "sweep-report": (["sweep", "report", "{store}", "--out", "{o}/report"],
                     ["report/summary.json", "report/report.md"]),
    "experiment": (["experiment", "--preset", "physical-2026a", "--duration", "0.5", "--band", "2:40",
                    "--out", "{o}/exp"], ["exp/input.csv", "exp/report.md",
                                                      "exp/provenance.json"]),
    "identify": (["identify", "--data", "{record}", "--preset", "physical-2026a", "--fit",
                  "plant.bulk_modulus", "--quiet", "--out", "{o}/fit"],
                 ["fit/fit.json", "fit/fitted.toml", "fit/residuals.png"]),
    "tune": (["tune", "--controller", "pid", "--budget", "1", "--duration", "1.1", "--quiet",
              "--out", "{o}/tuned"], ["tuned/record.json", "tuned/scenario.toml",
                                       "tuned/report.md"]),
}

#: Commands that write something other than an experiment's result: a sweep's store,
#: its export and a rewritten scenario file (each with its own tests of --force).
NOT_RESULTS = {"sweep run", "sweep export", "scenario upgrade"}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """A complete sweep store, outside the directories the tests snapshot."""
    folder = tmp_path_factory.mktemp("store")
    spec = folder / "spec.toml"
    spec.write_text(_SPEC)
    res = _run(["sweep", "run", str(spec), "--quiet", "--out", str(folder / "s.zarr")])
    assert res.exit_code == 0, res.output
    return folder / "s.zarr"


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    """A recorded open-loop run (hydroknee's own simulate CSV, which identify reads
    without options), outside the directories the tests snapshot."""
    folder = tmp_path_factory.mktemp("record")
    res = _run(["simulate", "--preset", "physical-2026a", "--controller", "open-loop", "--set",
                "input.kind=sine", "--set", "input.amplitude=1.0", "--set",
                "input.frequency=5", "--duration", "0.3", "--quiet",
                "--out", str(folder / "rec.csv")])
    assert res.exit_code == 0, res.output
    return folder / "rec.csv"


def _args(name, out, store, record=None):
    return [a.format(o=out, store=store, record=record) for a in COMMANDS[name][0]]


def test_every_command_that_writes_a_result_is_in_the_table():
    names = {" ".join(a for a in args[:2] if not a.startswith("-") and "{" not in a)
             if args[0] in ("sweep", "reference") else args[0]
             for args, _ in COMMANDS.values()}
    assert set(_writing_commands()) - NOT_RESULTS <= names, \
        set(_writing_commands()) - NOT_RESULTS - names


@pytest.mark.parametrize("name", list(COMMANDS))
def test_existing_output_is_refused_without_force_and_replaced_with_it(name, tmp_path,
                                                                      store, record):
    args, created = COMMANDS[name]
    args = _args(name, tmp_path, store, record)
    first = _run(args)
    assert first.exit_code == 0, first.output
    for rel in created:
        assert (tmp_path / rel).is_file(), rel
    before = _snapshot(tmp_path)
    again = _run(args)
    assert again.exit_code == 2, again.output
    assert "exists" in again.stderr and "--force" in again.stderr
    assert _snapshot(tmp_path) == before  # nothing touched
    forced = _run(args + ["--force"])
    assert forced.exit_code == 0, forced.output
    for rel in created:
        assert (tmp_path / rel).is_file(), rel
    assert not [p for p in tmp_path.rglob(".*") if "partial" in p.name]


class _Crash(Exception):
    """Raised by the writer in the middle of writing a result."""


def _crash_before_provenance(monkeypatch):
    """hydroknee.result writes every file through ``_put``; make it fail when it comes to
    the provenance (the last file; a batch's traces have none: their second run), after
    the tables, the summary, the report and the figures are staged."""
    from hydroknee import result

    put, seen = result._put, []

    def failing(path, content):
        seen.append(path)
        if path.name.endswith("provenance.json") or path.name == "run_00001.csv":
            raise _Crash(f"failed while writing {path.name}")
        put(path, content)

    monkeypatch.setattr(result, "_put", failing)
    return seen


@pytest.mark.parametrize("name", list(COMMANDS))
def test_an_exception_while_writing_leaves_no_result_and_keeps_the_old_one(
        name, tmp_path, store, record, monkeypatch):
    """A failure half-way through writing (files staged, the provenance not yet): no
    directory or file under the final name, no staging left behind; over an existing
    result with --force, the old one is untouched."""
    args = _args(name, tmp_path, store, record)
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    with monkeypatch.context() as m:
        seen = _crash_before_provenance(m)
        res = _run(_args(name, fresh, store, record))
        assert res.exit_code != 0 and isinstance(res.exception, _Crash), res.output
        assert len(seen) > 1  # something was staged before the failure
    assert list(fresh.iterdir()) == []
    first = _run(args)
    assert first.exit_code == 0, first.output
    before = _snapshot(tmp_path)
    with monkeypatch.context() as m:
        _crash_before_provenance(m)
        res = _run(args + ["--force"])
        assert isinstance(res.exception, _Crash), res.output
    assert _snapshot(tmp_path) == before
    assert not [p for p in tmp_path.rglob(".*") if "partial" in p.name or ".old" in p.name]


def test_batch_refuses_before_running_when_a_sidecar_exists(tmp_path):
    (tmp_path / "t.provenance.json").write_text("{}")
    res = _run(["batch", "--controller", "sf", *SHORT, "--out", str(tmp_path / "t.csv")])
    assert res.exit_code == 2 and "t.provenance.json exists" in res.stderr
    assert not (tmp_path / "t.csv").exists()
    assert (tmp_path / "t.provenance.json").read_text() == "{}"


# The writer runs in a child process whose os.replace / os.unlink SIGKILL it right after
# their k-th call: every intermediate state of the move is produced once.
_WRITER = textwrap.dedent("""
    import os, signal, sys
    from hydroknee import outputs, runner, scenario
    k = int(sys.argv[2])
    calls = [0]
    def deadly(f):
        def wrapped(*a, **kw):
            out = f(*a, **kw)
            calls[0] += 1
            if calls[0] == k:
                os.kill(os.getpid(), signal.SIGKILL)
            return out
        return wrapped
    outputs.os.replace = deadly(os.replace)
    outputs.os.unlink = deadly(os.unlink)
    sc = scenario.load(preset="retuned", overrides={"simulation.duration": float(sys.argv[3]),
                                                    "simulation.log_every": 1000})
    runner.simulate(sc, "sf", out=sys.argv[1], force=True)
""")


def _consistent(csv_path):
    """The CSV's sidecars were written with it: the metrics' horizon is the CSV's last
    time, and the provenance's hash is that of the scenario file beside it."""
    stem = str(csv_path)[:-4]
    series = read_csv(csv_path)
    metrics = json.loads(open(f"{stem}.metrics.json").read())
    prov = json.loads(open(f"{stem}.provenance.json").read())
    scen = load(f"{stem}.scenario.toml")
    assert series["t"][-1] == pytest.approx(metrics["simulated_time"], abs=1e-9)
    assert prov["scenario_sha256"] == scen.sha256()
    assert scen.simulation.duration == pytest.approx(metrics["simulated_time"], abs=1e-9)


@pytest.mark.parametrize("k", range(1, 8))
def test_sigkill_at_any_step_of_a_forced_replacement_never_pairs_a_csv_with_stale_files(
        tmp_path, k):
    out = tmp_path / "run.csv"
    script = tmp_path / "writer.py"
    script.write_text(_WRITER)
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    done = subprocess.run([sys.executable, str(script), str(out), "0", "0.05"], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    _consistent(out)
    killed = subprocess.run([sys.executable, str(script), str(out), str(k), "0.08"], env=env,
                            capture_output=True, text=True, timeout=300)
    if killed.returncode == 0:  # fewer calls than k: the replacement completed
        _consistent(out)
        assert load(str(out)[:-4] + ".scenario.toml").simulation.duration == 0.08
        return
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    if out.exists():
        _consistent(out)
    # the horizon of a CSV on disk is one of the two runs', never a mixture
    if out.exists():
        assert read_csv(out)["t"][-1] in (pytest.approx(0.05), pytest.approx(0.08))


# ---------------------------------------------------------------------------------
# Only the output itself is created: a missing parent directory is an error naming it.
# ---------------------------------------------------------------------------------

_SPEC = textwrap.dedent("""\
    preset = "retuned"
    controllers = ["sf"]
    seeds = "0"
    duration = 0.01
    """)

# Every command that writes, with its output option; {m} is a missing directory.
MISSING_PARENT = {
    "simulate-dir": ["simulate", "--controller", "sf", *SHORT, "--out", "{m}/run"],
    "simulate-csv": ["simulate", "--controller", "sf", *SHORT, "--out", "{m}/run.csv"],
    "batch-table": ["batch", "--controller", "sf", *SHORT, "--out", "{m}/t.csv"],
    "batch-traces": ["batch", "--controller", "sf", *SHORT, "--traces", "{m}/traces"],
    "reproduce": ["reproduce", "--set", "simulation.duration=0.02", "--no-compare", "--quiet",
                  "--out", "{m}/study"],
    "ladder": ["ladder", "--quiet", "--duration", "0.01", "--controllers", "sf",
               "--out", "{m}/ladder"],
    "compare": ["compare", "--quiet", "--duration", "0.01", "--controllers", "sf",
                "--out", "{m}/cmp"],
    "bode": ["bode", "--quiet", "--preset", "physical-2026a", "--duration", "0.05",
             "--out", "{m}/bode"],
    "tune": ["tune", "--controller", "pid", "--budget", "1", "--quiet", "--out", "{m}/tuned"],
    "margins": ["margins", "--quiet", "--controllers", "pid", "--points", "1",
                "--out", "{m}/mg"],
    "reference-show": ["reference", "show", "--out", "{m}/ref"],
    "kinematics": ["kinematics", "--out", "{m}/kin"],
    "sweep-run": ["sweep", "run", "{spec}", "--quiet", "--out", "{m}/s.zarr"],
    "sweep-export": ["sweep", "export", "{store}", "--to", "{m}/s.nc"],
    "sweep-report": ["sweep", "report", "{store}", "--out", "{m}/report"],
    "scenario-upgrade": ["scenario", "upgrade", "{spec}", "--out", "{m}/new.toml"],
    "experiment": ["experiment", "--preset", "physical-2026a", "--duration", "1", "--band", "2:40",
                   "--out", "{m}/exp"],
    # the output is checked before the record is read (here any file)
    "identify": ["identify", "--data", "{spec}", "--preset", "physical-2026a", "--fit",
                 "plant.mass", "--quiet", "--out", "{m}/fit"],
}

#: The options through which a command writes.
_OUTPUT_OPTIONS = {"out_dir", "out_csv", "out", "traces_dir", "target"}


def _writing_commands(group=None, prefix=()):
    import click

    group = main if group is None else group
    for name, cmd in group.commands.items():
        if isinstance(cmd, click.Group):
            yield from _writing_commands(cmd, prefix + (name,))
        elif any(p.name in _OUTPUT_OPTIONS for p in cmd.params):
            yield " ".join(prefix + (name,))


def test_every_writing_command_is_in_the_missing_parent_table():
    covered = {" ".join(a for a in args[:2] if not a.startswith("-") and "{" not in a)
               if args[0] in ("sweep", "reference", "scenario") else args[0]
               for args in MISSING_PARENT.values()}
    assert set(_writing_commands()) <= covered, set(_writing_commands()) - covered


@pytest.mark.parametrize("name", list(MISSING_PARENT))
def test_output_into_a_missing_directory_is_refused_naming_it(name, tmp_path):
    """A typo in --out (a directory that does not exist) exits 2 naming that directory,
    and creates nothing: not the directory, not the output, no staging directory."""
    spec = tmp_path / "spec.toml"
    spec.write_text(_SPEC)
    store = tmp_path / "store.zarr"  # never opened: the output is checked first
    missing = tmp_path / "typo" / "deeper"
    args = [a.format(m=missing, spec=spec, store=store) for a in MISSING_PARENT[name]]
    before = sorted(tmp_path.rglob("*"))
    res = _run(args)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    assert f"the directory {missing} does not exist" in res.stderr, res.stderr
    assert f"{tmp_path / 'typo'} does not exist" in res.stderr  # the first missing one
    assert any(line.startswith("error: ") for line in res.stderr.splitlines()), res.stderr
    assert sorted(tmp_path.rglob("*")) == before


def test_result_directory_below_a_new_out_is_created_and_only_that(tmp_path):
    """--out NEW with output.directory = "a/b": NEW is what the user named (its parent
    exists), so NEW/a/b is created; the same below a missing parent is refused."""
    res = _run(["simulate", "--controller", "sf", *SHORT, "--set", "output.directory=a/b",
                "--out", str(tmp_path / "new")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "new" / "a" / "b" / "timeseries.csv").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new"]
    res = _run(["simulate", "--controller", "sf", *SHORT, "--set", "output.directory=a/b",
                "--out", str(tmp_path / "typo" / "new")])
    assert res.exit_code == 2 and f"the directory {tmp_path / 'typo'} does not" in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new"]


def test_a_failed_write_removes_the_directories_it_created(tmp_path):
    from hydroknee.outputs import staged_directory

    with pytest.raises(RuntimeError):
        with staged_directory(tmp_path / "new" / "a" / "b", root=tmp_path / "new") as stage:
            (stage / "x").write_text("1")
            raise RuntimeError("the run failed")
    assert list(tmp_path.iterdir()) == []
