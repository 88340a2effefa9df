"""Cross-check files: CSV time tables and .opt files, and the input semantics of a CS master."""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

# Column name -> values, "time" first (dicts keep their order).
Table = dict[str, NDArray[np.float64]]
Reference = Callable[[dict[str, float], Table, NDArray[np.float64]], Table]


def read_csv(path: Path) -> Table:
    """A cross-check CSV (quoted names may contain commas, e.g. "left.foot.R[1,2]")."""
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    names, values = rows[0], np.array([[float(x) for x in row] for row in rows[1:] if row], dtype=float)
    if names[0] != "time":
        raise ValueError(f"{path}: the first column must be 'time', not '{names[0]}'")
    return {name: values[:, i] for i, name in enumerate(names)}


def write_csv(path: Path, table: Table) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n")
        writer.writerow(list(table))
        for row in zip(*table.values(), strict=True):
            writer.writerow([float(x) for x in row])


def read_opt(path: Path) -> dict[str, float]:
    opts: dict[str, float] = {}
    for line in path.read_text().splitlines():
        if "," in line:
            key, value = line.split(",", 1)
            opts[key.strip()] = float(value)
    missing = {"StartTime", "StopTime", "StepSize", "RelTol"} - opts.keys()
    if missing:
        raise ValueError(f"{path}: missing {', '.join(sorted(missing))}")
    return opts


def output_times(opts: dict[str, float]) -> NDArray[np.float64]:
    """The communication points of fmpy's master: StartTime + k * StepSize."""
    start, stop, step = opts["StartTime"], opts["StopTime"], opts["StepSize"]
    n = round((stop - start) / step)
    return start + step * np.arange(n + 1)


def held_inputs(inputs: Table, times: NDArray[np.float64]) -> Table:
    """The inputs a master holds over the step ending at each of `times` (see the module doc)."""
    t = inputs["time"]
    names = [n for n in inputs if n != "time"]
    for i in range(len(t) - 1):
        if t[i + 1] < t[i]:
            raise ValueError("the input times must not decrease")
        if t[i + 1] > t[i] and any(inputs[n][i] != inputs[n][i + 1] for n in names):
            raise ValueError(f"input ramp between t = {t[i]} and {t[i + 1]}: only steps (repeated times) are allowed")
    held: Table = {"time": times}
    for n in names:
        held[n] = np.empty_like(times)
    for k, tk in enumerate(times):
        earlier = np.flatnonzero(t < tk - 1e-9 * max(1.0, abs(tk)))
        row = earlier[-1] if earlier.size else 0
        for n in names:
            held[n][k] = inputs[n][row]
    return held


def snap_noise(values: NDArray[np.float64], eps: float = 1e-14) -> NDArray[np.float64]:
    """Exact zeros for rounding noise such as 0.07 * cos(pi/2) = 4e-18: the cross-check band of a
    constant signal is 10 % of its value, which a result of exactly 0 would miss."""
    return np.where(np.abs(values) < eps, 0.0, values)
