"""External inputs from CSV time tables: linear interpolation (Real) or sample-and-hold
(Integer, Boolean) between the table points, and the end values held beyond its ends."""

from __future__ import annotations

import bisect
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.errors import DanyError


@dataclass
class CsvTable:
    path: Path
    names: list[str]  # the signal columns (after the time column)
    times: np.ndarray  # shape (n,)
    values: np.ndarray  # shape (n, len(names))
    lines: list[int]  # the file's line number of each row, for messages


def load_csv_table(path: Path, where: str) -> CsvTable:
    """Read a CSV time table: a header line, then rows of numbers; the first column is the time
    in seconds, non-decreasing (a repeated time makes a step). `where` prefixes every message."""
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = [(n, row) for n, row in enumerate(csv.reader(f), start=1) if any(c.strip() for c in row)]
    except FileNotFoundError:
        raise DanyError(f"{where}: CSV file not found: {path}") from None
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise DanyError(f"{where}: cannot read {path}: {e}") from None
    if not rows:
        raise DanyError(f"{where}: {path.name}: the file is empty")
    header_line, header = rows[0]
    header = [name.strip() for name in header]
    if len(header) < 2 or not all(header):
        raise DanyError(f"{where}: {path.name} line {header_line}: expected a header 'time,FMU.VARIABLE,...' "
                        f"with a time column and at least one named signal column")
    for i, name in enumerate(header[1:], start=1):
        if name in header[1:i]:
            raise DanyError(f"{where}: {path.name} line {header_line}: column '{name}' appears twice")
    if all(_is_number(name) for name in header):
        raise DanyError(f"{where}: {path.name} line {header_line}: expected a header line first, got numbers")
    if len(rows) < 2:
        raise DanyError(f"{where}: {path.name}: no data rows after the header")

    data = np.empty((len(rows) - 1, len(header)))
    for r, (line, row) in enumerate(rows[1:]):
        if len(row) != len(header):
            raise DanyError(f"{where}: {path.name} line {line}: expected {len(header)} values, got {len(row)}")
        for c, cell in enumerate(row):
            try:
                data[r, c] = float(cell)
            except ValueError:
                raise DanyError(f"{where}: {path.name} line {line}: '{cell.strip()}' is not a number") from None
        if not math.isfinite(data[r, 0]):
            raise DanyError(f"{where}: {path.name} line {line}: the time must be a finite number")
        if r and data[r, 0] < data[r - 1, 0]:
            raise DanyError(f"{where}: {path.name} line {line}: time {data[r, 0]:g} is before the previous "
                            f"time {data[r - 1, 0]:g}")
    return CsvTable(path, header[1:], data[:, 0].copy(), data[:, 1:].copy(), [line for line, _ in rows[1:]])


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


class Interpolator:
    """Values of a table's columns at any time. `hold` marks the columns that are sampled and held
    (Integer, Boolean) instead of interpolated linearly."""

    def __init__(self, times: np.ndarray, values: np.ndarray, hold: np.ndarray) -> None:
        self._times = times.tolist()
        self._values = values
        self._hold = hold
        self._last_t: float | None = None
        self._last: np.ndarray = values[0]

    def at(self, t: float) -> np.ndarray:
        if t == self._last_t:
            return self._last
        times, values = self._times, self._values
        i = bisect.bisect_right(times, t) - 1  # last point at or before t
        if i < 0:
            out = values[0]
        elif i >= len(times) - 1:
            out = values[-1]
        else:
            w = (t - times[i]) / (times[i + 1] - times[i])
            out = values[i] + w * (values[i + 1] - values[i])
            out[self._hold] = values[i][self._hold]
        self._last_t, self._last = t, out
        return out
