"""Cost of the orchestrator per FMU per communication step (set inputs, doStep, get outputs) on
the kinematics FMU, next to a raw ctypes loop making the same FMI calls with preallocated
arrays. Prints human lines and `BENCH name=... us_per_step=... raw_us=... ratio=... target_ratio=1.5`.
Timings are reported, never asserted."""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from ctypes import c_double, c_uint
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fmpy import extract  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from orchestrator.fmu import read_model  # noqa: E402
from orchestrator.master import Master  # noqa: E402
from orchestrator.results import CsvWriter, ResultBuffer  # noqa: E402
from orchestrator.scenario import load_scenario  # noqa: E402
from orchestrator.system import build_system  # noqa: E402

TARGET_RATIO = 1.5
STEP = 0.001


def raw_loop(fmu_path: Path, steps: int) -> float:
    """Seconds per step of a bare loop: fmi2SetReal(inputs), fmi2DoStep, fmi2GetReal(outputs)."""
    md = read_model(fmu_path)
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    unzipdir = extract(str(fmu_path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier)
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0, stopTime=steps * STEP)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        ivr, ival = (c_uint * len(inputs))(*inputs), (c_double * len(inputs))(*[0.1] * len(inputs))
        ovr, oval = (c_uint * len(outputs))(*outputs), (c_double * len(outputs))()
        ni, no = len(inputs), len(outputs)
        set_real, do_step, get_real = fmu.dll.fmi2SetReal, fmu.dll.fmi2DoStep, fmu.dll.fmi2GetReal
        c = fmu.component
        began = time.perf_counter()
        for k in range(steps):
            t = k * STEP
            if set_real(c, ivr, ni, ival):
                raise RuntimeError("fmi2SetReal failed")
            if do_step(c, t, STEP, 1):
                raise RuntimeError("fmi2DoStep failed")
            if get_real(c, ovr, no, oval):
                raise RuntimeError("fmi2GetReal failed")
        elapsed = time.perf_counter() - began
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    return elapsed / steps


def scenario_file(fmu_path: Path, steps: int, folder: Path) -> Path:
    md = read_model(fmu_path)
    inputs = [v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    text = f'[simulation]\nstop = {steps * STEP!r}\nstep = {STEP!r}\n\n[fmus.kinematics]\npath = "{fmu_path}"\n'
    text += "".join(f'\n[[inputs]]\nto = "kinematics.{name}"\nvalue = 0.1\n' for name in inputs)
    path = folder / "bench.toml"
    path.write_text(text)
    return path


def orchestrator_loop(scenario: Path, recording: str) -> float:
    """Seconds per step of the master's stepping loop; recording: none, memory or csv."""
    system = build_system(load_scenario(scenario))
    names, whole = [p.name for p in system.recorded], [p.kind != "Real" for p in system.recorded]
    results: ResultBuffer | None = None
    if recording == "memory":
        results = ResultBuffer(names, whole)
    elif recording == "csv":
        results = CsvWriter(scenario.with_suffix(".csv"), names, whole)
    result = Master(system, results).run()
    return result.loop_time / result.steps


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fmu", type=Path, default=ROOT / "build" / "fmus" / "kinematics.fmu")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    if not args.fmu.is_file():
        print(f"error: {args.fmu} not found (run `make build` first)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        scenario = scenario_file(args.fmu, args.steps, Path(tmp))
        # Interleaved repeats, best of each: the least disturbed by the rest of the machine.
        raw, orch, memory, csv = [], [], [], []
        for _ in range(args.repeats):
            raw.append(raw_loop(args.fmu, args.steps))
            orch.append(orchestrator_loop(scenario, "none"))
            memory.append(orchestrator_loop(scenario, "memory"))
            csv.append(orchestrator_loop(scenario, "csv"))
    raw_us, orch_us = min(raw) * 1e6, min(orch) * 1e6
    ratio = orch_us / raw_us
    print(f"kinematics FMU, {args.steps} steps, best of {args.repeats}:")
    print(f"  raw ctypes loop (set 10 inputs, doStep, get outputs): {raw_us:7.2f} us/step")
    print(f"  orchestrator, same calls:                             {orch_us:7.2f} us/step  ({ratio:.2f}x, "
          f"target <= {TARGET_RATIO}x)")
    print(f"  orchestrator + recording every output in memory:      {min(memory) * 1e6:7.2f} us/step")
    print(f"  orchestrator + recording every output to CSV:         {min(csv) * 1e6:7.2f} us/step")
    print(f"BENCH name=orchestrator_step_kinematics us_per_step={orch_us:.3f} raw_us={raw_us:.3f} "
          f"ratio={ratio:.3f} target_ratio={TARGET_RATIO}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
