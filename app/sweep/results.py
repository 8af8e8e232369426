"""``results.csv``: one row per finished run, appended and flushed as runs finish.

A sweep killed while writing can leave a last line without its newline: reading drops it (and
cuts it from the file before anything is appended), so that run is simply done again.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from app.sweep.rows import COLUMNS, Key, format_row, key_of, parse_row


class ResultsError(ValueError):
    """A results file this version cannot extend (another header)."""


def _complete_text(path: Path) -> str:
    """The file's text up to its last newline; a trailing partial line is cut from the file."""
    if not path.exists():
        return ""
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data):
        with path.open("r+b") as f:
            f.truncate(end)
    return data[:end].decode("utf-8")


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The complete rows of ``path`` in file order (first row of a key wins; [] if absent)."""
    lines = list(csv.reader(io.StringIO(_complete_text(path))))
    if not lines:
        return []
    if tuple(lines[0]) != COLUMNS:
        raise ResultsError(
            f"{path}: its columns are not this version's ({', '.join(COLUMNS)}); "
            "use another --out folder"
        )
    rows, seen = [], set()
    for cells in lines[1:]:
        try:
            row = parse_row(cells)
        except ValueError:
            continue  # a damaged line: its run is done again
        if key_of(row) not in seen:
            seen.add(key_of(row))
            rows.append(row)
    return rows


def sort_rows(path: Path) -> None:
    """Rewrite ``path`` with its rows in key order (field, seed, speed, mode).

    Rows are appended as runs finish, in an order that depends on the workers; sorted, the
    file of a finished sweep is the same whatever ran it. The new file replaces the old one
    only once it is complete.
    """
    rows = sorted(read_rows(path), key=key_of)
    partial = path.with_suffix(".csv.partial")
    with partial.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        writer.writerows(format_row(row) for row in rows)
        f.flush()
        os.fsync(f.fileno())
    os.replace(partial, path)


def done_keys(path: Path) -> set[Key]:
    return {key_of(row) for row in read_rows(path)}


class ResultsWriter:
    """Appends rows to ``results.csv`` (header once), flushed to disk after every row."""

    def __init__(self, path: Path) -> None:
        _complete_text(path)
        new = not path.exists() or path.stat().st_size == 0
        self._file = path.open("a", newline="", encoding="utf-8")
        self._csv = csv.writer(self._file)
        if new:
            self._write(COLUMNS)

    def _write(self, cells: Iterable[str]) -> None:
        self._csv.writerow(cells)
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: Mapping[str, Any]) -> None:
        self._write(format_row(row))

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
