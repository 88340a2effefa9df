"""The walk scenario (gait -> servo -> kinematics -> pendulum, 1 ms step, 10 steps): steps per
second and real-time factor of the whole run as a user runs it (CSV recording included), and the
orchestrator's share of the stepping time against the FMUs' own (the same FMI calls on the same
FMUs in a bare ctypes loop). Target: >= 20x real time. Timings are reported, never asserted."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from orchestrator.master import Master  # noqa: E402
from orchestrator.results import CsvWriter, ResultBuffer  # noqa: E402
from orchestrator.scenario import load_scenario  # noqa: E402
from orchestrator.system import build_system  # noqa: E402

TARGET_RTF = 20.0


def full_run(scenario: Path, out: Path | None) -> tuple[float, float, int, float]:
    """(wall s, loop s, steps, simulated s) of Master.run(), recording to CSV or not at all."""
    system = build_system(load_scenario(scenario))
    names, whole = [p.name for p in system.recorded], [p.kind != "Real" for p in system.recorded]
    results = CsvWriter(out, names, whole) if out is not None else None
    r = Master(system, results).run()
    return r.wall_time, r.loop_time, r.steps, r.end_time - system.scenario.simulation.start


def bare_fmus(scenario: Path, steps: int) -> float:
    """Seconds per step of the same FMUs making the same FMI calls (set inputs, doStep, get
    outputs) in a bare loop: no routing, no recording, no master."""
    system = build_system(load_scenario(scenario))
    master = Master(system, ResultBuffer([p.name for p in system.recorded], [False] * len(system.recorded)))
    master.setup()
    try:
        calls = []
        for fmu in master.order:
            s = fmu.slave
            sets = [(getattr(s._dll, f"fmi2Set{k}"), b.vr, b.n, b.value) for k, b in s.inputs.items() if b.n]
            gets = [(getattr(s._dll, f"fmi2Get{k}"), b.vr, b.n, b.value) for k, b in s.outputs.items() if b.n]
            calls.append((s.component, s.fmi2DoStep, sets, gets))
        h = system.scenario.simulation.step
        began = time.perf_counter()
        for k in range(steps):
            t = k * h
            for c, do_step, sets, gets in calls:
                for f, vr, n, value in sets:
                    f(c, vr, n, value)
                if do_step(c, t, h, 1) > 1:
                    raise RuntimeError("fmi2DoStep failed in the bare loop")
                for f, vr, n, value in gets:
                    f(c, vr, n, value)
        return (time.perf_counter() - began) / steps
    finally:
        master.free()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "walk.toml")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        runs = [full_run(args.scenario, Path(tmp) / "walk.csv") for _ in range(args.repeats)]
        loops = [full_run(args.scenario, None) for _ in range(args.repeats)]
        wall, loop, steps, simulated = min(runs)
        bare = min(bare_fmus(args.scenario, steps) for _ in range(args.repeats))
    rtf = simulated / wall
    loop_us, nocsv_us, bare_us = loop / steps * 1e6, min(x[1] for x in loops) / steps * 1e6, bare * 1e6
    share = 1.0 - bare_us / nocsv_us
    print(f"walk scenario ({args.scenario.name}), {steps} steps of 1 ms, best of {args.repeats}:")
    print(f"  whole run with CSV recording: {wall:.3f} s wall for {simulated:g} s simulated, "
          f"{steps / wall:,.0f} steps/s, real-time factor {rtf:.1f}x (target >= {TARGET_RTF:g}x)")
    print(f"  stepping loop: {loop_us:.2f} us/step with CSV, {nocsv_us:.2f} us/step without recording")
    print(f"  the four FMUs alone (bare FMI call loop): {bare_us:.2f} us/step; orchestrator share of the "
          f"loop without recording: {share:.0%}")
    print(f"BENCH name=walk_scenario steps_per_s={steps / wall:.0f} rtf={rtf:.1f} target_rtf={TARGET_RTF:g} "
          f"loop_us={loop_us:.2f} fmus_us={bare_us:.2f} orchestrator_share={share:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
