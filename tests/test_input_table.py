"""A recorded open-loop command (``input.kind = "table"``): replayed held per row, read
and checked as a table reference is.

Oracles: the built-in signals themselves. A table holding, at each sample time, the
value the built-in constant, step or chirp has there drives the same commands into the
same kernel, so the runs are equal bit for bit; the zero-order hold is checked at hand
times between rows; the bad tables are refused naming the column, the row and its line.
"""

from __future__ import annotations

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.control.open_loop import input_command
from hydroknee.presets import get
from hydroknee.scenario import ScenarioError, apply_overrides
from hydroknee import layout as L
from hydroknee.sim.packing import pack
from hydroknee.sim.results import write_csv

T = 1e-3  # the sample period of the replays [s]


def _table(path, t, u, header="time,u"):
    lines = [header] + [f"{float(ti)!r},{float(ui)!r}" for ti, ui in zip(t, u)]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _open_loop(**over):
    base = {"controller.open_loop": True, "controller.sample_period": T,
            "simulation.duration": 0.2, "simulation.log_every": 10,
            "initial.rod_position": -0.03, "disturbance.scale": 0.0}
    return apply_overrides(get("paper"), {**base, **over})


@pytest.mark.parametrize("kind, over", [
    ("constant", {"input.offset": 2.5}),
    ("step", {"input.offset": -0.5, "input.amplitude": 3.0, "input.start_time": 0.05}),
    ("chirp", {"input.amplitude": 4.0, "input.frequency": 5.0, "input.frequency_end": 60.0}),
])
def test_a_recorded_builtin_signal_replays_it_bit_for_bit(tmp_path, kind, over):
    """The built-in signal evaluated at the sample times k T (as the sampler does, from
    the same kernel's arithmetic ``step * dt``) and written with every digit is the
    recorded command; its replay gives the same run, every logged channel equal."""
    builtin = _open_loop(**{"input.kind": kind, **over})
    n = int(round(0.2 / T))
    dt = builtin.simulation.dt
    steps = int(round(T / dt))
    t = np.array([k * steps * dt for k in range(n)])
    inp = builtin.input
    u = [input_command(tk, L.INPUT_KINDS[kind], inp.offset, inp.amplitude, inp.frequency,
                       inp.frequency_end, inp.start_time, 0.2) for tk in t]
    path = _table(tmp_path / "u.csv", t, u)
    replay = _open_loop(**{"input.kind": "table", "input.file": path})
    a, b = simulate(builtin), simulate(replay)
    assert not a.stopped_early
    for name in a.series:
        np.testing.assert_array_equal(a.series[name], b.series[name], err_msg=name)


def test_each_row_is_held_until_the_next(tmp_path):
    """Rows at 0, 3, 7 ms with 1, -2, 4 V, sampled every 1 ms: the command is 1 V at 0-2
    ms, -2 V at 3-6 ms and 4 V from 7 ms on (hand-written), also with the times written
    with rounding (3 ms as 0.0029999999)."""
    path = _table(tmp_path / "u.csv", [0.0, 0.0029999999, 0.007], [1.0, -2.0, 4.0])
    cfg = _open_loop(**{"input.kind": "table", "input.file": path,
                        "simulation.duration": 0.01, "simulation.log_every": 100})
    s = simulate(cfg).series
    expected = [1.0, 1.0, 1.0, -2.0, -2.0, -2.0, -2.0, 4.0, 4.0, 4.0, 4.0]
    np.testing.assert_array_equal(s["u"], expected)


def test_table_start_replays_a_part_of_the_record(tmp_path):
    """input.table_start = 3 ms starts the replay at the row of 3 ms (the last row logged
    is the final state, at 7 ms, under the command of the last sample, 6 ms)."""
    path = _table(tmp_path / "u.csv", [10.0, 10.003, 10.007, 10.01], [1.0, -2.0, 4.0, 0.5])
    cfg = _open_loop(**{"input.kind": "table", "input.file": path, "input.table_start": 0.003,
                        "simulation.duration": 0.007, "simulation.log_every": 100})
    np.testing.assert_array_equal(simulate(cfg).series["u"],
                                  [-2.0, -2.0, -2.0, -2.0, 4.0, 4.0, 4.0, 4.0])


def test_hydroknee_s_own_csv_replays_its_run(tmp_path):
    """A simulate run's CSV (its u column, 12 digits) replayed gives back its rod
    position within what the 12-digit rounding of the command moves (far below a
    micrometre)."""
    run = simulate(_open_loop(**{"input.kind": "chirp", "input.amplitude": 4.0,
                                 "input.frequency": 5.0, "input.frequency_end": 60.0,
                                 "simulation.log_every": 100}))
    path = tmp_path / "run.csv"
    write_csv(path, run.series)
    replay = simulate(_open_loop(**{"input.kind": "table", "input.file": str(path),
                                    "input.time_column": "t", "simulation.log_every": 100}))
    np.testing.assert_allclose(replay.series["u"], run.series["u"], rtol=1e-11, atol=1e-11)
    assert np.max(np.abs(replay.series["x1"] - run.series["x1"])) < 1e-9


def test_the_rows_follow_the_parameters_and_a_reference_spline(tmp_path):
    path = _table(tmp_path / "u.csv", [0.0, 0.1, 0.2], [1.0, 2.0, 3.0])
    p = pack(_open_loop(**{"input.kind": "table", "input.file": path}))
    base = int(p[L.IN_BASE])
    assert base == L.N_PARAMS and int(p[L.IN_N]) == 3 and len(p) == L.N_PARAMS + 6
    np.testing.assert_array_equal(p[base:], [0.0, 0.1, 0.2, 1.0, 2.0, 3.0])
    assert p[L.IN_TOL] == pytest.approx(0.01 * 0.1)
    # a closed-loop run does not read the input at all
    closed = apply_overrides(_open_loop(**{"input.kind": "table", "input.file": "nowhere.csv"}),
                             {"controller.open_loop": False})
    assert len(pack(closed)) == L.N_PARAMS


@pytest.mark.parametrize("text, over, expected", [
    (None, {}, ["input.file", "input table not found"]),
    ("time,volts\n0,1\n0.1,2\n", {}, ["input.value_column = 'u'", "no column 'u'", "line 1"]),
    ("time,u\n0,1\n0.1,abc\n0.2,3\n", {}, ["column 'u', row 2 (line 3)",
                                            "'abc' is not a finite number"]),
    ("time,u\n0,1\n0.1,nan\n", {}, ["column 'u', row 2 (line 3)", "not a finite number"]),
    ("# rig\ntime,u\n0,1\n0.1,2\n0.1,3\n", {}, ["column 'time', row 3 (line 5)",
                                                "does not increase"]),
    ("time,u\n0,1\n", {}, ["at least 2 rows", "1 row(s) below the header"]),
    ("time,u\n0,1\n0.1,2\n", {"simulation.duration": 0.5},
     ["simulation.duration = 0.5", "<= 0.2 s", "ends before the run does"]),
    ("time,u\n0,1\n0.1,2\n", {"input.table_start": 0.3, "simulation.duration": 0.01},
     ["input.table_start = 0.3", "after the table's end"]),
])
def test_bad_tables_are_refused_naming_column_and_row(tmp_path, text, over, expected):
    path = tmp_path / "u.csv"
    if text is not None:
        path.write_text(text)
    cfg = _open_loop(**{"input.kind": "table", "input.file": str(path),
                        "simulation.duration": 0.1, **over})
    with pytest.raises(ScenarioError) as exc:
        simulate(cfg)
    message = exc.value.message()
    for part in expected:
        assert part in message, (part, message)


def test_rows_closer_than_the_sample_period_are_a_warning(tmp_path):
    from hydroknee.validation import ScenarioWarning

    t = np.arange(0, 0.1001, 1e-4)
    path = _table(tmp_path / "u.csv", t, np.zeros_like(t))
    with pytest.warns(ScenarioWarning, match="skips the rows between"):
        simulate(_open_loop(**{"input.kind": "table", "input.file": path,
                               "simulation.duration": 0.05}))


def test_a_scenario_file_reads_its_table_beside_it(tmp_path):
    from hydroknee.scenario import load

    _table(tmp_path / "rig.csv", [0.0, 0.1, 0.2], [1.0, 2.0, 3.0])
    (tmp_path / "replay.toml").write_text(
        'preset = "paper"\n[input]\nkind = "table"\nfile = "rig.csv"\n'
        '[controller]\nopen_loop = true\nsample_period = 1e-3\n'
        '[simulation]\nduration = 0.2\n')
    sc = load(str(tmp_path / "replay.toml"))
    assert sc.input.file == str(tmp_path / "rig.csv")
