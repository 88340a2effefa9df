"""Write robot_in.csv, the conformance input table of the virtual robot FMU (run once; committed):

    python -m tests.conformance.robot.make_inputs

A staircase (one value per 0.01 s communication step, the held-input layout of tables.py) of a
small scripted walk with smooth joint trajectories, the soles flat in the waist frame unless said:
- 0-1 s, double support (support_leg 1): a breathing crouch, the waist swaying over the left foot
  (hip roll = ankle roll, both legs);
- 1-1.8 s, left support: the right foot lifts, swings forward and rolls by 0.03 rad;
- 1.8 s, touch-down of the right foot off the ground plane and tilted: support_leg 2 re-levels;
- 1.8-2.4 s, double support: the sway moves towards the right foot, but not far enough;
- 2.4-3 s, right support: the left foot lifts and swings, the ZMP left of the right sole (outside
  the polygon: the sensors reproduce its nearest point). The gait targets vary slowly (they only shift zmp_ctrl)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.conformance.tables import write_csv
from tests.reference.dh_numpy import JOINTS

HERE = Path(__file__).resolve().parent
STEP, STOP = 0.01, 3.0


def smoothstep(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2)


def bump(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return 64 * u**3 * (1 - u) ** 3


def leg_angles(crouch: float, roll: float, lift: float, swing: float, ankle_tilt: float) -> list[float]:
    """hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll: the knee bent by crouch + lift, the leg
    swung forward by `swing` with the sole kept parallel (hip + knee + ankle pitch = 0)."""
    knee = crouch - lift
    return [roll, -knee / 2 + swing, knee, -knee / 2 - swing, roll + ankle_tilt]


def sample(t: float) -> dict[str, float]:
    crouch = -0.5 + 0.1 * np.sin(2 * np.pi * 0.5 * t) * smoothstep(t / 0.4)  # starts at rest
    roll = -0.18 * smoothstep((t - 0.2) / 0.8) + 0.23 * smoothstep((t - 1.8) / 0.6)
    u_right, u_left = (t - 1.0) / 0.8, (t - 2.4) / 0.6
    right = leg_angles(crouch, roll, 0.5 * bump(u_right), 0.15 * smoothstep(u_right), 0.03 * smoothstep(u_right))
    left = leg_angles(crouch, roll, 0.4 * bump(u_left), 0.1 * smoothstep(u_left), 0.0)
    phase = 0 if t < 1.0 else 1 if t < 1.8 else 0 if t < 2.4 else 2
    row = {"support_leg": 1.0 if t < 1.8 else 2.0, "phase": float(phase)}
    for leg, q in (("left", left), ("right", right)):
        for joint, value in zip(JOINTS, q, strict=True):
            row[f"pos.{leg}.{joint}"] = float(value)
    for leg, y in (("left", 0.06), ("right", -0.06)):
        row[f"target.{leg}.x"] = 0.01 * np.sin(t)
        row[f"target.{leg}.y"] = y
        row[f"target.{leg}.z"] = -0.3
    return row


def main() -> None:
    n = round(STOP / STEP)
    columns: dict[str, list[float]] = {"time": []}
    for k in range(n):
        row = sample(k * STEP + 1e-9)  # the value at the grid time (a segment starts there)
        for t in (k * STEP, (k + 1) * STEP):  # held over [t_k, t_k+1]: a step at every grid time
            columns["time"].append(round(t, 10))
            for name, value in row.items():
                columns.setdefault(name, []).append(value)
    write_csv(HERE / "robot_in.csv", {name: np.array(values) for name, values in columns.items()})


if __name__ == "__main__":
    main()
