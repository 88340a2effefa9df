"""Write fuzzy_in.csv, the conformance input table of the fuzzy FMU (run once; committed):

    python -m tests.conformance.fuzzy.make_inputs

A staircase (one value per 0.02 s controller step, the held-input layout of tables.py) of the
lateral ZMP reference and ZMP: at rest (0-0.2 s); a reference step to the left foot with the ZMP
left behind, which saturates e and drives M into its lower clamp (0.2-1.5 s); a step to the right
foot, which leaves the clamp at once (anti-windup) and saturates the other way (1.5-2.5 s); a
sampled sway with small errors and error changes of both signs (2.5-3.5 s); seeded random values
that cover the scaled (e, de) square, its saturated edges included (3.5-4 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.conformance.tables import write_csv

HERE = Path(__file__).resolve().parent
STEP, STOP = 0.02, 4.0


def main() -> None:
    n = round(STOP / STEP)
    rng = np.random.default_rng(4)
    times, refs, zmps = [], [], []
    for k in range(n):
        t = k * STEP
        if t < 0.2 - 1e-9:
            ref, zmp = 0.0, 0.0
        elif t < 1.5 - 1e-9:
            ref, zmp = 0.06, 0.0
        elif t < 2.5 - 1e-9:
            ref, zmp = -0.06, 0.02
        elif t < 3.5 - 1e-9:
            ref, zmp = 0.01, 0.03 * np.sin(2 * np.pi * 1.3 * t)
        else:
            ref, zmp = 0.0, float(rng.uniform(-0.07, 0.07))
        for time in (t, (k + 1) * STEP):  # held over [t_k, t_k+1]: a step at every grid time
            times.append(round(time, 10))
            refs.append(ref)
            zmps.append(zmp)
    write_csv(HERE / "fuzzy_in.csv", {"time": np.array(times), "zmp_ref": np.array(refs), "zmp": np.array(zmps)})


if __name__ == "__main__":
    main()
