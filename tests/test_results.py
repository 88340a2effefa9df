"""The result CSV writer: FMI cross-check format, written in blocks, complete after a failure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrator.results import CsvWriter, ResultBuffer


def test_cross_check_format(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "r.csv"
    with CsvWriter(path, ["a.x", 'b."q"', "c.n", "c.flag"], [False, False, True, True]) as writer:
        row = writer.next_row()
        row[:] = [0.0, 0.1 + 0.2, -1e-300, 42, 1]
        row = writer.next_row()
        row[:] = [0.5, 1 / 3, 2.5, -7, 0]
    assert path.read_text().splitlines() == [
        '"time","a.x","b.""q""","c.n","c.flag"',
        "0,0.30000000000000004,-1e-300,42,1",  # shortest round-trip text: full precision
        "0.5,0.3333333333333333,2.5,-7,0",
    ]
    assert float("0.30000000000000004") == 0.1 + 0.2


def test_every_double_reads_back_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    values = np.concatenate(
        [
            rng.standard_normal(500) * 10.0 ** rng.integers(-300, 300, 500),
            [0.0, -0.0, 5e-324, 1.7976931348623157e308, 1e16, 123.0, -1 / 3],
        ]
    )
    path = tmp_path / "r.csv"
    with CsvWriter(path, ["x"], [False], block_rows=64) as writer:
        for k, v in enumerate(values):
            writer.next_row()[:] = [k, v]
    lines = path.read_text().splitlines()[1:]
    assert [float(line.split(",")[1]) for line in lines] == values.tolist()
    assert all(len(line.split(",")[1]) <= len(repr(float(v))) for line, v in zip(lines, values, strict=True))


def test_rows_are_written_block_by_block(tmp_path: Path) -> None:
    path = tmp_path / "r.csv"
    writer = CsvWriter(path, ["x"], [False], block_rows=4)
    for k in range(10):
        writer.next_row()[:] = [k * 0.5, k]
    assert len(path.read_text().splitlines()) == 1 + 8  # two full blocks are on disk already
    assert writer.last_time == 4.5 and writer.rows == 10
    writer.close()
    writer.close()  # idempotent
    assert len(path.read_text().splitlines()) == 1 + 10


def test_close_after_a_failure_keeps_every_row(tmp_path: Path) -> None:
    path = tmp_path / "r.csv"
    with pytest.raises(RuntimeError), CsvWriter(path, ["x"], [False], block_rows=3) as writer:
        for k in range(5):
            writer.next_row()[:] = [k, k]
        raise RuntimeError("an FMU failed")
    assert path.read_text().splitlines()[-1] == "4,4"


def test_buffer_without_file() -> None:
    buffer = ResultBuffer(["x"], [False], block_rows=2)
    assert buffer.last_time is None
    for k in range(5):
        buffer.next_row()[:] = [k, 0]
    assert buffer.rows == 5 and buffer.last_time == 4.0


def test_ctrl_c_during_a_block_write_neither_loses_nor_repeats_rows(tmp_path: Path) -> None:
    """A Ctrl-C that lands right after a block's bytes went out, before the block counts as written:
    the close() that follows does not write it again (before, the block could be written twice)."""
    import os
    import signal

    from orchestrator.results import CsvWriter

    path = tmp_path / "r.csv"
    writer = CsvWriter(path, ["a.x"], [False], block_rows=4)
    write = writer._write

    def write_then_interrupt(rows: np.ndarray) -> None:
        write(rows)
        os.kill(os.getpid(), signal.SIGINT)  # the Ctrl-C, right after the bytes went out

    writer._write = write_then_interrupt  # type: ignore[method-assign]
    with pytest.raises(KeyboardInterrupt):
        for k in range(10):
            row = writer.next_row()
            row[1], row[0] = 2.0 * k, k  # the time last, as the master fills rows
    writer._write = write  # type: ignore[method-assign]
    writer.close()
    times = [float(line.split(",")[0]) for line in path.read_text().splitlines()[1:]]
    assert times == [0.0, 1.0, 2.0, 3.0]  # the first block, once; the row being begun when interrupted is left out
