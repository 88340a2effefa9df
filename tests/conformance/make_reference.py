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

import importlib
import sys
from pathlib import Path

from tests.conformance.tables import Reference, Table, output_times, read_csv, read_opt, write_csv

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent

def _discover() -> dict[str, Reference]:
    """The numpy model of each FMU that has one: tests/conformance/<fmu>/reference.py defining
    reference(params, inputs, times) -> Table (an FMU folder without one is only simulated and
    compared with its committed reference)."""
    found: dict[str, Reference] = {}
    for folder in sorted(HERE.iterdir()):
        if (folder / "reference.py").exists():
            module = importlib.import_module(f"tests.conformance.{folder.name}.reference")
            found[folder.name] = module.reference
    return found


REFERENCES: dict[str, Reference] = _discover()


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
