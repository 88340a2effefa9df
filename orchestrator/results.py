"""Result files in the FMI cross-check CSV format: a header of quoted names starting with "time",
comma separated, no units, numbers at full (round-trip) precision, Booleans as 0/1.

Rows are collected in a preallocated block and written a block at a time; close() writes what is
left, so whatever happens to the run, the file holds every row recorded until then."""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from types import TracebackType

import numpy as np

from orchestrator.errors import DanyError

NATIVE = Path(__file__).resolve().parent.parent / "build" / "lib" / "libdany_csv.so"
MAX_CHARS = 26  # per value: sign, 17 digits, point, exponent, separator


class ResultBuffer:
    """Rows of (time, signal values) in a preallocated block; flush() hands them on.
    The base class keeps nothing (the benchmark uses it to measure without file output)."""

    def __init__(self, names: Sequence[str], whole: Sequence[bool], block_rows: int = 1024) -> None:
        self.names = list(names)
        self.observers: list[Callable[[np.ndarray], None]] = []  # each gets every flushed block
        self.whole = [False, *whole]  # per column (time first): print as a whole number
        self.rows = 0  # rows recorded so far
        self._block = np.zeros((block_rows, len(self.names) + 1))
        self._n = 0
        self._flushed_time: float | None = None

    def next_row(self) -> np.ndarray:
        """The next row to fill: column 0 is the time, then one column per name. Fill the time last:
        until it is set (it starts as NaN) the row counts as unfinished, and a flush leaves it out (a
        Ctrl-C that lands while the row is being filled loses that row only, never writes a half one)."""
        if self._n == len(self._block):
            self.flush()
        row = self._block[self._n]
        row[0] = np.nan
        self._n += 1
        self.rows += 1
        return row

    @property
    def last_time(self) -> float | None:
        """Time of the last recorded row (None before the first)."""
        if self._n and not np.isnan(self._block[self._n - 1, 0]):
            return float(self._block[self._n - 1, 0])
        return float(self._block[self._n - 2, 0]) if self._n > 1 else self._flushed_time

    def flush(self) -> None:
        if self._n and np.isnan(self._block[self._n - 1, 0]):  # an unfinished last row
            self._n -= 1
            self.rows -= 1
        if self._n:
            for observe in self.observers:
                observe(self._block[: self._n])
            self._write(self._block[: self._n])
            self._flushed_time = float(self._block[self._n - 1, 0])
        self._n = 0
        self._written()

    def _written(self) -> None:
        """The block handed to _write is counted as written (the rows are cleared)."""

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
        self._whole = np.array(self.whole, dtype=np.uint8)
        self._text = ctypes.create_string_buffer(block_rows * len(self.whole) * MAX_CHARS)
        self._file.flush()
        # A Ctrl-C (KeyboardInterrupt, raised between two bytecodes) can land after a block's bytes
        # went out but before the block is counted as written: then the file already ends where
        # the block was to end, and close() must not write it again.
        self._end = os.fstat(self._file.fileno()).st_size  # bytes on disk after the last block
        self._inflight: int | None = None  # where the file ends once the block being written is out

    def _write(self, rows: np.ndarray) -> None:
        # The shortest text that reads back to the same double (as Python's repr), whole-number
        # columns as integers; formatted natively, a block at a time.
        rows = np.ascontiguousarray(rows, dtype=np.float64)
        n = _format_rows()(rows.ctypes.data, rows.shape[0], rows.shape[1], self._whole.ctypes.data, self._text,
                           len(self._text))
        if n == 0 and rows.size:
            raise RuntimeError("result row formatting overflowed its buffer")
        self._inflight = self._end + n
        self._file.write(self._text.raw[:n].decode("ascii"))
        self._file.flush()

    def _written(self) -> None:
        if self._inflight is not None:
            self._end, self._inflight = self._inflight, None

    def close(self) -> None:
        if self._file.closed:
            return
        try:
            if self._inflight is not None:  # a write was interrupted: was the block written?
                self._file.flush()
                if os.fstat(self._file.fileno()).st_size == self._inflight:
                    self._n, self._end, self._inflight = 0, self._inflight, None
            self.flush()
        finally:
            self._file.close()


@cache
def _format_rows() -> ctypes._CFuncPtr:
    """dany_csv_rows from build/lib/libdany_csv.so (orchestrator/native/csv_rows.cpp)."""
    try:
        lib = ctypes.CDLL(str(NATIVE))
    except OSError:
        raise DanyError(f"{NATIVE} is missing: run `make build`") from None
    fn = lib.dany_csv_rows
    fn.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    fn.restype = ctypes.c_size_t
    return fn


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'
