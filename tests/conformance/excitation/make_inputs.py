"""Write excitation_in.csv, the conformance input table of the excitation FMU (run once; committed):

    python -m tests.conformance.excitation.make_inputs

A staircase (one value per 0.01 s communication step, the held-input layout of tables.py) of the
signal passing through, u: a balance command swinging at 0.5 Hz with a 10 mrad amplitude, so that
y = u + e checks the feedthrough while e (the default PRBS, 6 s: more than its 5.08 s period)
checks the sequence, its wrap-around and the bit timing."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.conformance.tables import write_csv

HERE = Path(__file__).resolve().parent
STEP, STOP = 0.01, 6.0


def main() -> None:
    n = round(STOP / STEP)
    times, us = [], []
    for k in range(n):
        u = 0.01 * float(np.sin(2 * np.pi * 0.5 * k * STEP))
        for t in (k * STEP, (k + 1) * STEP):  # held over [t_k, t_k+1]: a step at every grid time
            times.append(round(t, 10))
            us.append(u)
    write_csv(HERE / "excitation_in.csv", {"time": np.array(times), "u": np.array(us)})


if __name__ == "__main__":
    main()
