"""The five identification trainers on 10,000 samples (issue 10): each trainer's wall time, epochs, stop
reason and peak memory (the resident set of a process of its own, so each figure is that trainer's, torch
included), and the total against the target of 60 s on this 2-core machine. The data: a nonlinear NARX
plant (tests/identify_problems.py) driven by held random levels, 70/15/15 blocks, a 4-10-1 network from
the same Nguyen-Widrow start. Timings are reported, never asserted."""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

ALGORITHMS = ("lm", "rp", "scg", "bfgs", "oss")
SAMPLES = 10_000
TARGET_TOTAL_S = 60.0


def train_one(name: str) -> dict[str, object]:
    import numpy as np

    from orchestrator.identify.network import Narx
    from orchestrator.identify.run import trainer
    from tests.identify_problems import Problem, held_levels, nonlinear

    m = held_levels(np.random.default_rng(1), SAMPLES, 0.2)
    problem = Problem(m, nonlinear(m) + np.random.default_rng(2).normal(0.0, 0.001, SAMPLES))
    net = Narx(10)
    train, options = trainer(name)
    start = time.perf_counter()
    result = train(net, net.initnw(0), problem.data, options())
    wall = time.perf_counter() - start
    return {"name": name, "wall_s": wall, "epochs": result.epochs, "stop": result.stop_reason,
            "train_mse": result.history.train[result.best_epoch],
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--role", default=None)
    args = parser.parse_args()
    if args.role:
        print(json.dumps(train_one(args.role)))
        return 0
    print(f"identification trainers, {SAMPLES} samples, 4-10-1 network, one process each:")
    total = 0.0
    for name in ALGORITHMS:
        run = subprocess.run([sys.executable, __file__, "--role", name], capture_output=True, text=True, cwd=ROOT)
        if run.returncode != 0:
            print(f"  {name}: failed: {run.stderr.strip().splitlines()[-1] if run.stderr.strip() else run.returncode}")
            return 1
        r = json.loads(run.stdout.strip().splitlines()[-1])
        total += r["wall_s"]
        print(f"  {name:5s} {r['wall_s']:7.2f} s, {r['epochs']:4d} epochs ({r['stop']}), "
              f"train MSE {r['train_mse']:.3g}, peak RSS {r['peak_rss_mb']:.0f} MB")
        print(f"BENCH name=identify_{name} wall_s={r['wall_s']:.3f} epochs={r['epochs']} "
              f"peak_rss_mb={r['peak_rss_mb']:.0f} train_mse={r['train_mse']:.4g}")
    met = "met" if total <= TARGET_TOTAL_S else "NOT met"
    print(f"  all five: {total:.1f} s (target <= {TARGET_TOTAL_S:g} s: {met})")
    print(f"BENCH name=identify_total wall_s={total:.2f} target_s={TARGET_TOTAL_S:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
