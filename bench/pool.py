"""Run a bench's cases in worker processes, one JSON line per result as it comes, then its table."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any


def run_cases(
    run: Callable[..., dict[str, Any]],
    cases: Sequence[tuple[Any, ...]],
    workers: int,
    table: Callable[[list[dict[str, Any]]], str],
    json_path: Path | None,
) -> list[dict[str, Any]]:
    """``run(*case)`` for every case in order (``workers`` processes), printed as it comes."""
    rows = []
    with ProcessPoolExecutor(workers) as pool:
        for r in pool.map(run, *zip(*cases, strict=True)):
            print(json.dumps(r), flush=True)
            rows.append(r)
    print(table(rows))
    if json_path:
        json_path.write_text(json.dumps(rows, indent=1))
    return rows
