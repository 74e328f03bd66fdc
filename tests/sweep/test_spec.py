"""The sweep spec: table-driven bad specs (exit 2, one message naming every key, value
and point, nothing written), seeds, and what a good spec expands to."""

from __future__ import annotations

import textwrap

import pytest
from click.testing import CliRunner

from hydroknee.cli import main
from hydroknee.sweep import SweepError, load, parse_seeds

from sweeps_common import SMALL, write_spec

HEAD = 'preset = "retuned"\ncontrollers = ["sf"]\nduration = 0.02\n'

# (id, spec text, substrings the message must contain)
BAD_SPECS = [
    ("unknown-top-level-key", HEAD + "sedes = \"0-3\"\n", ["sedes", "unknown key", "seeds"]),
    ("unknown-grid-key", HEAD + '[grid]\n"plant.mas" = [9.0, 10.0]\n',
     ["plant.mas", "unknown key", "plant.mass", "[grid]"]),
    ("unknown-random-key", HEAD + '[random]\nsamples = 2\n"controller.kx" = '
     '{ dist = "uniform", low = 1.0, high = 2.0 }\n', ["controller.kx", "unknown key"]),
    ("unknown-section-key", HEAD + "[plant]\nmasss = 3.0\n", ["plant.masss", "unknown key"]),
    ("negative-std", HEAD + '[random]\nsamples = 2\n"plant.mass" = '
     '{ dist = "normal", mean = 10.0, std = -1.0 }\n',
     ["random.plant.mass.std = -1.0", "standard deviation must be positive", "> 0"]),
    ("low-above-high", HEAD + '[random]\nsamples = 2\n"plant.mass" = '
     '{ dist = "uniform", low = 12.0, high = 8.0 }\n',
     ["random.plant.mass.low = 12.0", "low must be below high"]),
    ("unknown-distribution", HEAD + '[random]\nsamples = 2\n"plant.mass" = '
     '{ dist = "gamma", k = 2.0 }\n', ["random.plant.mass.dist = 'gamma'", "unknown distribution"]),
    ("empty-grid", HEAD + "[grid]\n", ["grid", "the grid is empty"]),
    ("empty-grid-values", HEAD + '[grid]\n"plant.mass" = []\n',
     ["plant.mass", "at least one value"]),
    ("grid-value-out-of-range", HEAD + '[grid]\n"plant.mass" = [10.0, -1.0]\n',
     ["plant.mass = -1.0", "> 0 and <= 10000 kg", "grid value 2 of plant.mass"]),
    ("grid-value-wrong-type", HEAD + '[grid]\n"controller.backstepping.k1" = [1.0, "fast"]\n',
     ["controller.backstepping.k1 = 'fast'", "grid value 2 of controller.backstepping.k1"]),
    ("grid-point-cross-field", HEAD + '[grid]\n"controller.kb" = [0.05, 0.01]\n',
     ["controller.kb = 0.01", "grid point controller.kb=0.01", "z1(0)"]),
    ("duplicate-grid-and-random", HEAD + '[grid]\n"plant.mass" = [9.0, 10.0]\n[random]\n'
     'samples = 2\n"plant.mass" = { dist = "uniform", relative = 0.1 }\n',
     ["plant.mass", "duplicate key", "[grid]"]),
    ("duplicate-by-alias", HEAD + '[grid]\n"sim.dt" = [1e-5]\n"simulation.dt" = [2e-5]\n',
     ["simulation.dt", "given twice"]),
    ("sample-out-of-range", HEAD + '[random]\nsamples = 50\nseed = 3\n"plant.mass" = '
     '{ dist = "normal", mean = 0.5, std = 1.0 }\n',
     ["plant.mass = -", "> 0 and <= 10000 kg", "sample "]),
    ("controller-switch-in-grid", HEAD + '[grid]\n"controller.backstepping.barrier" = [true, false]\n',
     ["controller.backstepping.barrier", "`controllers`"]),
    ("seed-in-section", HEAD + "[simulation]\nseed = 3\n", ["simulation.seed", "`seeds`"]),
    ("unknown-controller", 'preset = "retuned"\ncontrollers = ["sf", "lqr"]\n',
     ["controllers = 'lqr'", "unknown controller"]),
    ("no-controllers", 'preset = "retuned"\n', ["controllers", "names no controller"]),
    ("bad-seeds", HEAD + 'seeds = "5-1"\n', ["seeds = '5-1'", "A <= B"]),
    ("no-samples", HEAD + '[random]\n"plant.mass" = { dist = "uniform", relative = 0.1 }\n',
     ["random.samples", "an integer >= 1"]),
    ("unknown-preset", 'preset = "fast"\ncontrollers = ["sf"]\n', ["preset = 'fast'",
                                                                   "unknown preset"]),
    ("output-section", HEAD + "[output]\ndirectory = \"x\"\n", ["output", "does not apply"]),
    ("not-toml", "preset = retuned\n[grid\n", ["not valid TOML"]),
    ("grid-not-a-table", HEAD + "grid = 5\n[random]\nsamples = 2\n\"plant.mass\" = "
     "{ dist = \"uniform\", relative = 0.1 }\n", ["grid = 5", "expected a table"]),
    ("missing-scenario-file", 'scenario = "nowhere.toml"\ncontrollers = ["sf"]\n',
     ["nowhere.toml", "not found"]),
    ("unknown-sub-table-grid-key", HEAD + '[grid]\n"controller.pid.kpp" = [10.0, 20.0]\n',
     ["controller.pid.kpp", "unknown key", "did you mean controller.pid.kp?", "[grid]"]),
    ("flat-baseline-grid-key", HEAD + '[grid]\n"controller.pid_kp" = [10.0, 20.0]\n',
     ["controller.pid_kp", "did you mean controller.pid.kp?"]),
    ("sub-table-grid-value-out-of-range", HEAD + '[grid]\n"controller.pid.kp" = [10.0, -1.0]\n',
     ["controller.pid.kp = -1.0", "> 0 1/s", "grid value 2 of controller.pid.kp"]),
    ("sub-table-key-out-of-range", HEAD + "[controller.pid]\nkp = -1.0\n",
     ["controller.pid.kp = -1.0", "> 0 1/s"]),
    ("sub-table-as-a-value", HEAD + "[controller]\npid = 3\n",
     ["controller.pid = 3", "a table [controller.pid]"]),
    ("a-law-no-controller-runs", HEAD + '[grid]\n"controller.pid.kp" = [10.0, 20.0]\n',
     ["controller.pid.kp", "pid law", "no controller of the sweep runs the pid law"]),
    ("a-table-of-a-law-no-controller-runs", HEAD + '[controller.smc]\nswitching_gain = 0.1\n',
     ["controller.smc.switching_gain", "no controller of the sweep runs the smc law"]),
]


@pytest.mark.parametrize("case", BAD_SPECS, ids=[c[0] for c in BAD_SPECS])
def test_bad_spec_exit_2_names_the_problem(tmp_path, case):
    _, text, fragments = case
    spec = write_spec(tmp_path, text)
    runner = CliRunner()
    res = runner.invoke(main, ["sweep", "check", str(spec), "--no-estimate"])
    assert res.exit_code == 2, res.output
    # the error, after any warning line (a former key's spelling read, say)
    lines = res.output.splitlines()
    first = next(i for i, line in enumerate(lines) if not line.startswith("warning: "))
    assert lines[first].startswith("error: "), res.output
    assert "Traceback" not in res.output
    for f in fragments:
        assert f in res.output, (f, res.output)
    out = tmp_path / "out.zarr"
    res = runner.invoke(main, ["sweep", "run", str(spec), "--out", str(out), "--quiet"])
    assert res.exit_code == 2
    assert not out.exists() and list(tmp_path.iterdir()) == [spec]


def test_every_problem_is_reported_at_once(tmp_path):
    text = ('preset = "retuned"\ncontrollers = ["sf", "lqr"]\nsedes = 1\n[grid]\n'
            '"plant.mass" = [-1.0]\n[random]\nsamples = 2\n"plant.damping" = '
            '{ dist = "normal", mean = 1.0, std = -2.0 }\n')
    with pytest.raises(SweepError) as err:
        load(write_spec(tmp_path, text))
    msg = err.value.message()
    for f in ("controllers = 'lqr'", "sedes", "plant.mass = -1.0", "random.plant.damping.std"):
        assert f in msg
    assert "(4 problems)" in msg


def test_a_non_utf8_file_is_refused(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_bytes(b"preset = \"\xff\"\n")
    res = CliRunner().invoke(main, ["sweep", "check", str(spec), "--no-estimate"])
    assert res.exit_code == 2 and "UTF-8" in res.output


def test_seeds():
    assert parse_seeds("0-3,10") == [0, 1, 2, 3, 10]
    assert parse_seeds(7) == [7]
    assert parse_seeds([3, 1]) == [3, 1]
    for bad in ("3-1", "", "a", [-1], [1, 1], True):
        with pytest.raises(ValueError):
            parse_seeds(bad)


def test_good_spec_expands_to_labelled_dimensions(small_spec):
    plan, warnings = load(small_spec)
    assert plan.dims == ("controller", "controller.kb", "sample", "seed")
    assert plan.shape == (2, 2, 3, 2) and plan.n_runs == 24
    coords = plan.coords()
    assert list(coords["controller"]) == ["sf", "of"]
    assert list(coords["controller.kb"]) == [0.04, 0.05]
    assert list(coords["seed"]) == [0, 1]
    assert set(plan.samples) == {"plant.mass", "plant.bulk_modulus"}
    assert plan.samples["plant.mass"].min() >= 0.8 * 10.0
    assert plan.samples["plant.bulk_modulus"].min() >= 7e8
    assert plan.spec.base.simulation.duration == 0.02


def test_spec_text_changes_that_change_nothing_keep_the_identity(tmp_path):
    a, _ = load(write_spec(tmp_path, SMALL, "a.toml"))
    b, _ = load(write_spec(tmp_path, "# a comment\n" + SMALL.replace("seeds = \"0-1\"",
                                                                       "seeds = [0, 1]"), "b.toml"))
    c, _ = load(write_spec(tmp_path, SMALL.replace("seed = 7", "seed = 8"), "c.toml"))
    assert a.spec.sha256() == b.spec.sha256()
    assert a.spec.sha256() != c.spec.sha256()


def test_scenario_file_base_with_section_overrides(tmp_path):
    (tmp_path / "base.toml").write_text('preset = "retuned"\n[plant]\nmass = 11.0\n'
                                        'damping = 900.0\n')
    text = textwrap.dedent("""\
        scenario = "base.toml"
        controllers = ["sf"]
        duration = 0.02
        [plant]
        mass = 12.0
        """)
    plan, _ = load(write_spec(tmp_path, text))
    base = plan.spec.base
    assert base.preset == "retuned"
    assert base.plant.mass == 12.0 and base.plant.damping == 900.0
    assert plan.dims == ("controller", "seed") and plan.n_runs == 1


def test_a_scenario_files_sub_table_and_the_specs_merge_key_by_key(tmp_path):
    (tmp_path / "base.toml").write_text('preset = "retuned-pid"\n[controller.pid]\nkp = 25.0\n'
                                        'ki = 300.0\n')
    text = ('scenario = "base.toml"\ncontrollers = ["pid"]\nduration = 0.02\n'
            "[controller.pid]\nki = 400.0\n")
    plan, problems = load(write_spec(tmp_path, text))
    pid = plan.spec.base.controller.pid
    assert (pid.kp, pid.ki) == (25.0, 400.0)


def test_check_prints_runs_time_and_size(small_spec):
    res = CliRunner().invoke(main, ["sweep", "check", str(small_spec)])
    assert res.exit_code == 0, res.output
    assert "2 controllers x 2 controller.kb x 3 samples x 2 seeds = 24 runs" in res.output
    assert "chunks: 8 of up to 5 runs" in res.output
    assert "compute: about" in res.output and "output:" in res.output
