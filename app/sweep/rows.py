"""One row of ``results.csv`` per run: its columns, their types, and text conversion."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple


def _optional_float(text: str) -> float | None:
    return None if text == "" else float(text)


def _bool(text: str) -> bool:
    if text not in ("true", "false"):
        raise ValueError(f"not a boolean: {text!r}")
    return text == "true"


# name -> parser of its CSV text; the order is the file's column order.
COLUMN_TYPES: dict[str, Callable[[str], Any]] = {
    "field": int,
    "seed": int,
    "speed": float,
    "mode": str,
    "outcome": str,
    "time_to_goal_s": _optional_float,
    "straight_time_s": float,
    "time_ratio": _optional_float,
    "sim_time_s": float,
    "wall_time_s": float,
    "min_clearance_m": _optional_float,
    "min_rear_fz_n": _optional_float,
    "min_fz_n": _optional_float,
    "max_speed_mps": _optional_float,
    "lift_off": _bool,
    "fallbacks": int,
    "replans": int,
    "solve_time_p50_s": _optional_float,
    "solve_time_p95_s": _optional_float,
    "solve_time_max_s": _optional_float,
    "obstacles": int,
    "scenario": str,
    "worker": str,
}
COLUMNS = tuple(COLUMN_TYPES)
# Columns that depend on the machine's speed and load, not on the run's result.
WALL_COLUMNS = ("wall_time_s", "solve_time_p50_s", "solve_time_p95_s", "solve_time_max_s")


class Key(NamedTuple):
    """What identifies a run: the field, its seed, the start speed and the mode."""

    field: int
    seed: int
    speed: float
    mode: str


def key_of(row: Mapping[str, Any]) -> Key:
    return Key(int(row["field"]), int(row["seed"]), float(row["speed"]), str(row["mode"]))


def format_value(value: Any) -> str:
    """CSV text of one value: '' for None (and NaN), true/false, floats in full precision."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def format_row(row: Mapping[str, Any]) -> list[str]:
    missing = [c for c in COLUMNS if c not in row]
    if missing:
        raise ValueError(f"row misses columns {missing}")
    return [format_value(row[c]) for c in COLUMNS]


def parse_row(cells: list[str]) -> dict[str, Any]:
    """A row from its CSV cells; raises ValueError for a wrong count or a bad value."""
    if len(cells) != len(COLUMNS):
        raise ValueError(f"expected {len(COLUMNS)} cells, got {len(cells)}")
    return {
        name: parse(cell) for (name, parse), cell in zip(COLUMN_TYPES.items(), cells, strict=True)
    }
