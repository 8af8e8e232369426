"""summary.md's statistics and the line saying where the two modes part, from given rows."""

import pytest

from app.sweep.report import parting_line, table
from app.sweep.stats import by_group, parting_speed


def rows_for(mode: str, speed: float, reached: int, n: int) -> list[dict]:
    out = []
    for i in range(n):
        ok = i < reached
        out.append(
            {
                "mode": mode, "speed": speed, "outcome": "reached" if ok else "collision",
                "time_ratio": 1.0 + i / 100 if ok else None, "fallbacks": 1,
                "min_clearance_m": 0.0 if not ok else 2.0 + i, "lift_off": False,
                "solve_time_p50_s": 0.01 * (i + 1), "solve_time_p95_s": 0.1,
                "solve_time_max_s": 0.2 + i / 100,
            }
        )  # fmt: skip
    return out


def sweep(rates: dict[tuple[str, float], int], n: int = 10) -> list:
    rows = [r for (mode, speed), k in rates.items() for r in rows_for(mode, speed, k, n)]
    return by_group(rows, ("variable", "constant"), sorted({s for _, s in rates}))


def test_group_statistics():
    groups = sweep({("variable", 10.0): 8, ("constant", 10.0): 10})
    variable = groups[0]
    assert (variable.mode, variable.speed, variable.runs, variable.reached) == (
        "variable", 10.0, 10, 8,
    )  # fmt: skip
    assert variable.count("collision") == 2 and variable.fallbacks == 10
    assert variable.median_time_ratio == pytest.approx(1.035) and variable.min_clearance == 0.0
    assert variable.solve_p50 == pytest.approx(0.055) and variable.solve_max == pytest.approx(0.29)
    assert "| variable | 10 | 10 | 8 | 0.80 | [0.490, 0.943] | 1.035 |" in table(groups)


def test_the_modes_part_at_the_lowest_speed_where_variable_is_higher():
    groups = sweep(
        {
            ("variable", 10.0): 10, ("constant", 10.0): 10,
            ("variable", 15.0): 10, ("constant", 15.0): 10,
            ("variable", 20.0): 9, ("constant", 20.0): 4,
            ("variable", 25.0): 8, ("constant", 25.0): 1,
        }
    )  # fmt: skip
    assert parting_speed(groups) == 20.0
    line = parting_line(groups)
    assert line.startswith("The modes part at 20 m/s: variable 0.90 [")
    assert "against constant 0.40" in line and "at least the constant-speed rate" in line


def test_no_parting_and_a_speed_where_constant_is_higher_are_said():
    groups = sweep({("variable", 10.0): 9, ("constant", 10.0): 10})
    line = parting_line(groups)
    assert line.startswith("The modes do not part")
    assert "constant-speed rate is higher at 10 m/s" in line
