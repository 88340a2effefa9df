"""Result files in the FMI cross-check CSV format: a header of quoted names starting with "time",
comma separated, no units, numbers at full (round-trip) precision, Booleans as 0/1.

Rows are collected in a preallocated block and written a block at a time; close() writes what is
left, so whatever happens to the run, the file holds every row recorded until then."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

import numpy as np


class ResultBuffer:
    """Rows of (time, signal values) in a preallocated block; flush() hands them on.
    The base class keeps nothing (the benchmark uses it to measure without file output)."""

    def __init__(self, names: Sequence[str], whole: Sequence[bool], block_rows: int = 1024) -> None:
        self.names = list(names)
        self.whole = [False, *whole]  # per column (time first): print as a whole number
        self.rows = 0  # rows recorded so far
        self._block = np.zeros((block_rows, len(self.names) + 1))
        self._n = 0
        self._flushed_time: float | None = None

    def next_row(self) -> np.ndarray:
        """The next row to fill: column 0 is the time, then one column per name."""
        if self._n == len(self._block):
            self.flush()
        row = self._block[self._n]
        self._n += 1
        self.rows += 1
        return row

    @property
    def last_time(self) -> float | None:
        """Time of the last recorded row (None before the first)."""
        return float(self._block[self._n - 1, 0]) if self._n else self._flushed_time

    def flush(self) -> None:
        if self._n:
            self._write(self._block[: self._n])
            self._flushed_time = float(self._block[self._n - 1, 0])
        self._n = 0

    def _write(self, rows: np.ndarray) -> None:
        pass

    def close(self) -> None:
        self.flush()

    def __enter__(self) -> ResultBuffer:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        self.close()


class CsvWriter(ResultBuffer):
    """Writes the rows to a CSV file as they are flushed."""

    def __init__(self, path: Path, names: Sequence[str], whole: Sequence[bool], block_rows: int = 1024) -> None:
        super().__init__(names, whole, block_rows)
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = path.open("w", encoding="utf-8", newline="")
        self._file.write(",".join(_quote(n) for n in ["time", *self.names]) + "\n")
        # %r gives the shortest text that reads back to the same double; %d for whole numbers.
        self._format = ",".join("%d" if whole else "%r" for whole in self.whole) + "\n"

    def _write(self, rows: np.ndarray) -> None:
        fmt = self._format
        self._file.write("".join([fmt % tuple(row) for row in rows.tolist()]))
        self._file.flush()

    def close(self) -> None:
        if self._file.closed:
            return
        try:
            self.flush()
        finally:
            self._file.close()


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'
