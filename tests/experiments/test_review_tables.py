"""The reviewer's columns of the comparison's and the ladder's tables: shown for rows
that carry them, absent for a record written before they existed."""

from __future__ import annotations

import re

from hydroknee.experiments import compare, ladder
from hydroknee.experiments import review_tables as rt

OLD_ROW = {"controller": "sf", "preset": "physical-2026a-sf", "runs": 2, "events": 0,
           "rms_z1_settled_mean": 6e-4, "rms_z1_settled_lo": 5e-4, "rms_z1_settled_hi": 7e-4,
           "ratio_to_first": 1.0, "ratio_lo": 1.0, "ratio_hi": 1.0,
           "max_abs_z1_settled": 2e-3, "p_violation": 0.0, "p_violation_lo": 0.0,
           "p_violation_hi": 0.5, "rms_u": 2.0, "max_abs_u": 10.0, "saturation_time": 0.1,
           "effort": 40.0}


def _bars(line: str) -> int:
    return len(re.findall(r"(?<!\\)\|", line))  # cell borders, not escaped pipes


def test_the_comparison_table_of_an_old_record_is_unchanged_and_a_new_one_adds_columns():
    old = compare.rows_table([OLD_ROW])
    assert _bars(old.splitlines()[0]) == 12 and "chatter" not in old
    new_row = {**OLD_ROW, "chatter_velocity_rms": 0.0845, "limit_cycle_runs": 2,
               "cavitation_episodes_b": 297.0, "cavitation_episodes_s": 15.0,
               "command_variation": 0.398, "supply_energy": 10733.0, "efficiency": 0.0471}
    new = compare.rows_table([new_row]).splitlines()
    assert _bars(new[0]) == 18 and _bars(new[1]) == 18
    assert new[0].startswith(old.splitlines()[0][:-1])  # the old columns first, unchanged
    assert new[2].endswith(" 84.5 | **2** | 297 / 15.0 | 0.398 | 10733 | 0.0471 |")


def test_the_ladders_row_and_tables():
    m = {"rms_z1_settled": 1e-3, "rms_z1": 2e-3, "max_abs_z1": 3e-3, "kb": 0.05,
         "stopped_early": False, "rms_u": 1.0, "max_abs_u": 2.0, "max_abs_u_settled": 2.0,
         "saturation_time": 0.0, "cavitation_time": {"b": 0.7, "s": 0.0},
         "first_cavitation_time": 1.0, "min_pressure": 0.0, "max_pressure": 1e7,
         "event": None, "chatter_velocity_rms": 0.0947, "chatter_peak_frequency": 168.0,
         "limit_cycle": True, "cavitation_episodes": {"b": 322, "s": 0},
         "command_variation": 0.49, "supply_energy": 1.07e4,
         "mechanical_work_positive": 555.0, "mechanical_work_negative": -429.0,
         "efficiency": 0.0518}
    row = ladder.run_row("sampled", "sf", m)
    assert set(ladder.TABLE_COLUMNS) == set(row)
    assert row["cavitation_episodes_b"] == 322 and row["limit_cycle"] is True
    summary = {"rows": [row], "rungs": [{"name": "sampled"}], "claims": {}}
    assert "limit cycle" not in ladder.settled_table(summary)  # the pages' table
    assert "**limit cycle**" in ladder.settled_table(summary, review=True)
    assert "chatter" not in ladder.effort_table(summary)
    effort = ladder.effort_table(summary, review=True).splitlines()
    assert effort[0].endswith(" | chatter RMS [mm/s] | cavitation episodes b | cavitation "
                              "episodes s | command variation [V] | supply energy [J] | "
                              "work on the load [J] | work back [J] | efficiency |")
    assert _bars(effort[0]) == _bars(effort[1]) == _bars(effort[2]) == 17
    assert effort[2].endswith("| 94.7 | 322 | 0 | 0.490 | 10700 | 555 | -429 | 0.0518 |")
    margin = {d: {"peak_speed": 0.27, "peak_need": 1e-5, "available_at_peak": 2e-5,
                  "margin_at_peak": 2.0, "min_margin": 2.0} for d in ("extend", "retract")}
    tables = ladder.doc_tables({**summary, "preset": "physical", "flow_margin": margin,
                                "rungs": [{"name": "sampled", "title": "+ 1 kHz", "keys": []}]})
    assert set(tables) == {"ladder:physical", "ladder-effort:physical", "ladder-review:physical",
                           "ladder-effort-review:physical", "ladder-rungs:physical", "ladder-margin:physical"}
    assert tables["ladder-rungs:physical"].endswith("| 1. `sampled` | (defaults) | 1 kHz |")
    assert tables["ladder-margin:physical"].endswith("| retract | 0.270 | 0.600 | 1.20 | 2.00 | 2.00 |")
    assert "chatter" not in tables["ladder-effort:physical"]
    assert tables["ladder-effort-review:physical"] == "\n".join(effort)
    assert "**limit cycle**" in tables["ladder-review:physical"]
    old = {k: v for k, v in row.items() if k not in rt.LADDER_COLUMNS}
    assert "chatter" not in ladder.effort_table({**summary, "rows": [old]}, review=True)
