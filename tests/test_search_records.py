"""The search records' JSON Lines format (hydroknee.search_records): a record written by
hand line for line, the real records of data/search/ (written again byte for byte, and
what each says of itself), and the files the reader refuses, naming file and line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hydroknee.search_records import read_record, write_record

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "data" / "search"
NAMES = ("calibration", "retune", "retune_physical", "retune_physical_settled",
         "fair-retuned", "fair-physical-2026a")
HEADER = '{"format":"hydroknee-search-record","version":1,"record":'


def test_a_record_is_written_line_for_line_as_documented(tmp_path):
    """Rows under "rows" at any depth (a dict's key, a list's item) leave the header in
    order, one line each; a "rows" that is not a list, and lists under other keys,
    stay; numpy numbers become Python numbers, non-finite ones null."""
    record = {"b": 1, "rows": [{"x": 1.5}, {"x": np.float64(math.nan)}],
              "s": {"rows": None, "sub": [{"rows": [[1, 2]]}], "keep": [3]},
              "t": {"rows": ["é"], "n": np.int64(4)}}
    path = write_record(record, tmp_path / "new" / "r.jsonl")
    assert path.read_text(encoding="utf-8").splitlines() == [
        HEADER + '{"b":1,"rows":[],"s":{"rows":null,"sub":[{"rows":[]}],"keep":[3]},'
                 '"t":{"rows":[],"n":4}}}',
        '{"at":["rows"],"row":{"x":1.5}}',
        '{"at":["rows"],"row":{"x":null}}',
        '{"at":["s","sub",0,"rows"],"row":[1,2]}',
        '{"at":["t","rows"],"row":"é"}']
    assert read_record(path) == {**record, "rows": [{"x": 1.5}, {"x": None}],
                                 "t": {"rows": ["é"], "n": 4}}


@pytest.mark.parametrize("name", NAMES)
def test_each_record_is_what_the_writer_writes(name, tmp_path):
    """Read and written again: the same bytes; one line per row after the header."""
    path = RECORDS / f"{name}.jsonl"
    record = read_record(path)
    again = write_record(record, tmp_path / path.name)
    assert again.read_bytes() == path.read_bytes()
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith(HEADER)
    if name == "calibration":
        n_rows = len(record["table"]["rows"])
    elif name.startswith("fair-"):
        n_rows = sum(len(s["rows"]) for s in record["searches"].values())
    else:
        n_rows = len(record["rows"])
    assert len(lines) == 1 + n_rows


@pytest.mark.parametrize("plant", ["retuned", "physical-2026a"])
def test_each_fair_search_holds_every_evaluation(plant):
    """Each controller's search: 798 rows numbered 1..798, as many feasible as it says,
    its best the cheapest feasible row and the row of the best's evaluation."""
    record = read_record(RECORDS / f"fair-{plant}.jsonl")
    assert record["plant"] == plant and len(record["searches"]) == 7
    for name, search in record["searches"].items():
        rows = search["rows"]
        assert search["budget"] == search["evaluations"] == len(rows) == 798, name
        assert [r["evaluation"] for r in rows] == list(range(1, 799)), name
        feasible = [r for r in rows if r["feasible"]]
        assert len(feasible) == search["n_feasible"], name
        best = search["best"]
        assert best["cost"] == min(r["cost"] for r in feasible) == \
            min(r["cost"] for r in rows), name
        assert rows[best["evaluation"] - 1] == best, name


@pytest.mark.parametrize("name", ["retune", "retune_physical", "retune_physical_settled"])
def test_each_retune_keeps_its_best_evaluations_in_order(name):
    """The 30 cheapest of the n_evaluations, ranked 1..30 by cost, the first the cost
    differential evolution reported, each a distinct evaluation of the search."""
    record = read_record(RECORDS / f"{name}.jsonl")
    rows = record["rows"]
    assert len(rows) == 30 and [r["rank"] for r in rows] == list(range(1, 31))
    costs = [r["cost"] for r in rows]
    assert costs == sorted(costs) and costs[0] == record["de_best_cost"]
    evaluations = [r["evaluation"] for r in rows]
    assert len(set(evaluations)) == 30
    assert all(1 <= e <= record["n_evaluations"] for e in evaluations)
    assert sum(r["feasible"] for r in rows) <= record["n_feasible"]


def test_the_calibration_table_holds_every_grid_point():
    record = read_record(RECORDS / "calibration.jsonl")
    table = record["table"]
    assert record["settings"]["grid_size"] == record["settings"]["screened"] == 2160
    assert [row[0] for row in table["rows"]] == list(range(1, 2161))
    assert all(len(row) == len(table["columns"]) for row in table["rows"])


def _write(tmp_path, *lines: str) -> Path:
    path = tmp_path / "bad.jsonl"
    path.write_text("".join(line + "\n" for line in lines), encoding="utf-8")
    return path


def test_the_reader_names_the_file_and_line_of_a_broken_record(tmp_path):
    header = HEADER + '{"rows":[],"s":{"keep":[1]}}}'
    row = '{"at":["rows"],"row":1}'
    cases = [
        ((header, row, '{"at":["rows"],"row":'), r"bad\.jsonl, line 3: not JSON"),
        ((header, row, ""), r"bad\.jsonl, line 3: not JSON"),
        (("{", ' "search": "retune"', "}"), r"bad\.jsonl, line 1: not JSON"),
        (('{"search":"retune"}',), r"bad\.jsonl, line 1: not a search record"),
        ((header.replace('"version":1', '"version":2'),), r"line 1: version 2; .* version 1"),
        ((header, '{"at":["nowhere","rows"],"row":1}'), r"bad\.jsonl, line 2: not a row"),
        ((header, '{"at":["s","keep"],"row":1}'), r"bad\.jsonl, line 2: not a row"),
        ((header, '{"at":["rows"],"row":1,"more":2}'), r"bad\.jsonl, line 2: not a row"),
        ((header, "[1]"), r"bad\.jsonl, line 2: not a row"),
        ((), r"bad\.jsonl: empty"),
    ]
    for lines, message in cases:
        with pytest.raises(ValueError, match=message):
            read_record(_write(tmp_path, *lines))
    assert read_record(_write(tmp_path, header, row, row)) == {"rows": [1, 1],
                                                               "s": {"keep": [1]}}


def test_the_fair_tool_refuses_a_broken_record_without_a_traceback(tmp_path, capsys):
    from tools.fair_search import main

    path = _write(tmp_path, HEADER + '{"plant":"retuned"}}', "{oops")
    with pytest.raises(SystemExit) as exit_:
        main(["--presets", str(path)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert f"{path}, line 2: not JSON" in err and "Traceback" not in err
