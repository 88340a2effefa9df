"""Regenerate the conformance references <fmu>/<fmu>_ref.csv from the independent numpy models.

    python -m tests.conformance.make_reference [FMU ...]    (default: every FMU with a generator)

The files follow the fmi-cross-check layout: <fmu>_in.csv (input time table), <fmu>_ref.csv
(reference outputs) and <fmu>_ref.opt (StartTime, StopTime, StepSize, RelTol); CSV headers are
quoted variable names, time first. The reference values never come from the FMU or the C++ core.

Input semantics: a Co-Simulation master such as fmpy sets the inputs at the start of each
communication step and reads the outputs at its end, so an output sampled at t reflects the
inputs held over the step that ends at t (the left limit u(t-)). The input tables are therefore
piecewise constant with steps (a repeated time row), and the reference is evaluated at u(t-).
"""

from __future__ import annotations

import csv
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tests.reference import dh_numpy

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent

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


def kinematics_reference(params: dict[str, float], inputs: Table, times: NDArray[np.float64]) -> Table:
    q_in = held_inputs(inputs, times)
    out: Table = {"time": times}
    columns: dict[str, list[float]] = {}

    def put(name: str, value: float) -> None:
        columns.setdefault(name, []).append(float(value))

    for k in range(len(times)):
        q = {leg: np.array([q_in[f"{leg}.{j}"][k] for j in dh_numpy.JOINTS]) for leg in ("left", "right")}
        for leg in ("left", "right"):
            pose = dh_numpy.foot_pose(params, leg, q[leg])
            points = dh_numpy.leg_points(params, leg, q[leg])
            for i, axis in enumerate("xyz"):
                put(f"{leg}.foot.{axis}", pose[i, 3])
            for r in range(3):
                for c in range(3):
                    put(f"{leg}.foot.R[{r + 1},{c + 1}]", pose[r, c])
            for point in ("hip", "knee", "ankle"):
                for i, axis in enumerate("xyz"):
                    put(f"{leg}.{point}.{axis}", points[point][i])
        com = dh_numpy.center_of_mass(params, q["left"], q["right"])
        for i, axis in enumerate("xyz"):
            put(f"com.{axis}", com[i])
    out.update({name: snap_noise(np.array(values)) for name, values in columns.items()})
    return out


# The numpy model of each FMU that has one (an FMU folder without one is only simulated and
# compared with its committed reference).
REFERENCES: dict[str, Reference] = {"kinematics": kinematics_reference}


def case_files(fmu: str) -> tuple[Path, Path, Path]:
    d = HERE / fmu
    return d / f"{fmu}_in.csv", d / f"{fmu}_ref.csv", d / f"{fmu}_ref.opt"


def compute_reference(fmu: str, params: dict[str, float]) -> Table:
    in_csv, _, opt = case_files(fmu)
    return REFERENCES[fmu](params, read_csv(in_csv), output_times(read_opt(opt)))


def main(argv: list[str] | None = None) -> int:
    from orchestrator.robot import load_robot

    params = load_robot(ROOT / "robots" / "dany.toml").parameters
    for fmu in argv if argv else sorted(REFERENCES):
        path = case_files(fmu)[1]
        write_csv(path, compute_reference(fmu, params))
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
