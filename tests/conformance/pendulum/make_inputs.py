"""Write pendulum_in.csv, the conformance input table of the pendulum FMU (run once; committed):

    python -m tests.conformance.pendulum.make_inputs

A staircase (one value per 0.01 s communication step, the held-input layout of tables.py) of the
support ankle-to-hip vector: standing with a slight forward lean (0-0.5 s); a sampled sway forward and
backward with a breathing leg length (0.5-1.5 s, the torque leaves the toe limit; the support leg
switches from 1 to 2 at 1 s, which restarts the differences); a fast forward swing that lifts off
(1.5-1.8 s); a hip within the sole's reach of the ankle, singular (1.8-2 s). Double support
(phase 0) over 0.7-1.2 s, the other ankle moving from 6 cm behind to 4 cm ahead of the pivot, so that
the support's rear and then its front edge are the other sole's; single support otherwise."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.conformance.tables import write_csv

HERE = Path(__file__).resolve().parent
STEP, STOP = 0.01, 2.0


def ankle_to_hip(t: float) -> tuple[float, float]:
    if t < 0.5 - 1e-9:
        theta, length = 0.04, 0.28
    elif t < 1.5 - 1e-9:
        s = t - 0.5
        theta, length = 0.04 + 0.12 * np.sin(2 * np.pi * s), 0.28 + 0.01 * np.sin(4 * np.pi * s)
    elif t < 1.8 - 1e-9:
        theta, length = 0.04 + 0.1 * min(round((t - 1.5) / STEP) + 1, 5), 0.28
    else:
        return 0.036, 0.0175
    return float(length * np.sin(theta)), float(length * np.cos(theta))


def main() -> None:
    n = round(STOP / STEP)
    times, xs, zs, legs, phases, others = [], [], [], [], [], []
    for k in range(n):
        x, z = ankle_to_hip(k * STEP)
        double = 0.7 - 1e-9 < k * STEP < 1.2 - 1e-9
        for t in (k * STEP, (k + 1) * STEP):  # held over [t_k, t_k+1]: a step at every grid time
            times.append(round(t, 10))
            xs.append(x)
            zs.append(z)
            legs.append(1.0 if k * STEP < 1.0 - 1e-9 else 2.0)
            phases.append(0.0 if double else legs[-1])
            others.append(round(-0.06 + 0.2 * (k * STEP - 0.7), 10) if double else 0.0)
    write_csv(HERE / "pendulum_in.csv", {"time": np.array(times), "ankle_to_hip.x": np.array(xs),
                                         "ankle_to_hip.z": np.array(zs), "support_leg": np.array(legs),
                                         "phase": np.array(phases), "ankle_to_other_ankle.x": np.array(others)})


if __name__ == "__main__":
    main()
