"""`make bench`: run every benchmark and print its figures next to its target.

Benchmarks print lines `BENCH name=… key=value …`; this collects them into one summary.
Timings are shown, never asserted: these machines are shared and noisy."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BENCHES: list[list[str]] = [
    [str(ROOT / "build" / "bench" / "bench_kinematics")],
    [str(ROOT / "build" / "bench" / "bench_robot")],
    [str(ROOT / "build" / "bench" / "bench_gait")],  # a gait step; the 1 ms walk in the default and the preview mode
    [sys.executable, str(ROOT / "bench" / "bench_orchestrator.py")],
    [sys.executable, str(ROOT / "bench" / "bench_walk.py")],
    [sys.executable, str(ROOT / "bench" / "bench_fidelity.py")],  # issue 12's chatter and inside fractions
    [str(ROOT / "build" / "bench" / "bench_preview")],  # the preview gains and a step
    [sys.executable, str(ROOT / "bench" / "bench_fuzzy.py")],  # runs build/bench/bench_fuzzy, then scikit-fuzzy
    [sys.executable, str(ROOT / "bench" / "bench_identify.py")],
    [sys.executable, str(ROOT / "bench" / "bench_lcm.py")],  # the LCM loop at 500 Hz for 60 s, then its floors
    [sys.executable, str(ROOT / "bench" / "bench_hardware.py")],  # a million commands; command/frame latencies
    [sys.executable, str(ROOT / "bench" / "bench_spy.py")],  # the spy's CPU share at 10,000 messages/s
    [sys.executable, str(ROOT / "bench" / "bench_log.py")],  # dany log next to lcm-logger on the same traffic
]


def parse(line: str) -> dict[str, str]:
    return dict(field.split("=", 1) for field in line.split()[1:] if "=" in field)


def main() -> int:
    results: list[dict[str, str]] = []
    failed = 0
    for cmd in BENCHES:
        print(f"$ {' '.join(Path(c).name if i == 0 else c for i, c in enumerate(cmd))}", flush=True)
        run = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        sys.stdout.write(run.stdout)
        sys.stderr.write(run.stderr)
        if run.returncode != 0:
            failed += 1
            print(f"  -> exit code {run.returncode}")
        results += [parse(line) for line in run.stdout.splitlines() if line.startswith("BENCH ")]
    print("\nsummary:")
    for r in results:
        figures = ", ".join(f"{k}={v}" for k, v in r.items() if k != "name")
        print(f"  {r.get('name', '?'):<36} {figures}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
