"""results.csv: rows round-trip, a partial last line is dropped, keys are unique."""

import pytest

from app.sweep.results import ResultsError, ResultsWriter, read_rows
from app.sweep.rows import COLUMNS, key_of


def row(field: int, mode: str = "variable", outcome: str = "reached") -> dict:
    reached = outcome == "reached"
    return {
        "field": field, "seed": 7, "speed": 15.0, "mode": mode, "outcome": outcome,
        "time_to_goal_s": 12.34 if reached else None, "straight_time_s": 12.0,
        "time_ratio": 12.34 / 12.0 if reached else None, "sim_time_s": 12.34,
        "wall_time_s": 5.5, "min_clearance_m": 1.25, "min_rear_fz_n": 4000.0,
        "min_fz_n": 3900.0, "max_speed_mps": 16.5, "lift_off": False, "fallbacks": 2, "replans": 25,
        "solve_time_p50_s": 0.05, "solve_time_p95_s": 0.2, "solve_time_max_s": 0.3,
        "obstacles": 5, "scenario": f"field_s7_{field:04d}_v15", "worker": "host:1",
    }  # fmt: skip


def test_rows_round_trip_with_their_types(tmp_path):
    path = tmp_path / "results.csv"
    rows = [row(0), row(1, "constant", "collision")]
    with ResultsWriter(path) as writer:
        for r in rows:
            writer.append(r)
    assert read_rows(path) == rows
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)


def test_a_partial_last_line_is_dropped_and_cut_before_appending(tmp_path):
    path = tmp_path / "results.csv"
    with ResultsWriter(path) as writer:
        writer.append(row(0))
        writer.append(row(1))
    text = path.read_text()
    path.write_text(text + text.splitlines()[-1][:30])  # killed in the middle of a row
    assert [r["field"] for r in read_rows(path)] == [0, 1]
    with ResultsWriter(path) as writer:
        writer.append(row(2))
    lines = path.read_text().splitlines()
    assert len(lines) == 4 and [r["field"] for r in read_rows(path)] == [0, 1, 2]


def test_a_header_cut_short_is_written_again(tmp_path):
    path = tmp_path / "results.csv"
    path.write_text(",".join(COLUMNS)[:20])
    with ResultsWriter(path) as writer:
        writer.append(row(0))
    assert read_rows(path) == [row(0)]


def test_a_key_is_kept_once_and_other_columns_are_refused(tmp_path):
    path = tmp_path / "results.csv"
    with ResultsWriter(path) as writer:
        writer.append(row(0))
        writer.append({**row(0), "outcome": "timeout"})
    rows = read_rows(path)
    assert len(rows) == 1 and rows[0]["outcome"] == "reached"
    assert key_of(rows[0]) == (0, 7, 15.0, "variable")
    other = tmp_path / "old.csv"
    other.write_text("field,seed,outcome\n0,1,reached\n")
    with pytest.raises(ResultsError, match="columns"):
        read_rows(other)
