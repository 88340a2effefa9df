"""Conformance reference of the servo FMU: the discrete servo model of docs/servo.md, written
again in numpy from its equations (never from the FMU or the C++ core). test_servo.py uses the
same model for its step responses.

Per joint, with command q over a step of h seconds (numbers as in docs/servo.md):
  (1) clamp      c = clip(q, q_min, q_max); a hit when q < q_min or q > q_max
  (2) pulse      p = clip(n + clip(round(d*u*c), ceil(lo), floor(hi)), p_min, p_max), with round
                 half away from zero and [lo, hi] = the offsets d*u*q_min, d*u*q_max in order
  (3) dead band  target = p when |p - target| >= deadband, else target is kept
  (4) goal       g = d*(target - n)/u
  (5) lag        alpha = 1 - exp(-h/tau) (1 when tau = 0)
  (6) rate limit pos += clip(alpha*(g - pos), -w*h, w*h)
At initialisation: (1), (2), target = p, pos = d*(p - n)/u.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numpy.typing import NDArray

from tests.conformance.tables import Table, held_inputs
from tests.conftest import DEFAULT_ROBOT

LEGS = ("left", "right")
JOINTS = ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
NAMES = [f"{leg}.{joint}" for leg in LEGS for joint in JOINTS]


@cache
def default_servo_parameters() -> dict[str, float]:
    from orchestrator.robot import load_robot

    return load_robot(DEFAULT_ROBOT).servo_parameters


def round_half_away(x: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.abs(x)
    whole = np.floor(a)
    return np.sign(x) * (whole + (a - whole >= 0.5))


class ServoModel:
    """The ten servos, vectorised over the joints in NAMES order."""

    def __init__(self, params: dict[str, float]) -> None:
        p = {**default_servo_parameters(), **params}

        def column(field: str, prefix: str = "servo") -> NDArray[np.float64]:
            return np.array([float(p[f"{prefix}.{name}.{field}"]) for name in NAMES])

        self.n, self.u, self.d = column("neutral"), column("us_per_rad"), column("direction")
        self.p_min, self.p_max = column("pulse_min"), column("pulse_max")
        self.q_min, self.q_max = column("min", "robot"), column("max", "robot")
        self.speed, self.tau, self.deadband = p["servo.max_speed"], p["servo.tau"], p["servo.deadband"]
        ends = np.stack([self.d * self.u * self.q_min, self.d * self.u * self.q_max])
        self.lo, self.hi = np.ceil(ends.min(axis=0)), np.floor(ends.max(axis=0))
        self.hits = 0
        self.pos = self.pulse = self.target = np.zeros(len(NAMES))

    def emit(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        self.hits += int(np.count_nonzero((q < self.q_min) | (q > self.q_max)))
        c = np.clip(q, self.q_min, self.q_max)
        offset = np.clip(round_half_away(self.d * self.u * c), self.lo, self.hi)
        self.pulse = np.clip(self.n + offset, self.p_min, self.p_max)
        return self.pulse

    def angle(self, pulse: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.d * (pulse - self.n) / self.u

    def start(self, q: NDArray[np.float64]) -> None:
        self.target = self.emit(q).copy()
        self.pos = self.angle(self.target)

    def step(self, q: NDArray[np.float64], h: float) -> None:
        pulse = self.emit(q)
        self.target = np.where(np.abs(pulse - self.target) >= self.deadband, pulse, self.target)
        alpha = -np.expm1(-h / self.tau) if self.tau > 0 else 1.0
        limit = self.speed * h
        self.pos = self.pos + np.clip(alpha * (self.angle(self.target) - self.pos), -limit, limit)


def simulate(params: dict[str, float], commands: NDArray[np.float64], times: NDArray[np.float64]) -> dict[str, NDArray]:
    """Rows of commands (row 0 at initialisation at times[0], row k held over the step from
    times[k-1] to times[k]) -> pos, pulse and hits after each."""
    model = ServoModel(params)
    pos, pulse, hits = [], [], []
    for k, q in enumerate(commands):
        if k == 0:
            model.start(q)
        else:
            model.step(q, float(times[k] - times[k - 1]))
        pos.append(model.pos)
        pulse.append(model.pulse)
        hits.append(model.hits)
    return {"pos": np.array(pos), "pulse": np.array(pulse), "hits": np.array(hits, dtype=float)}


def reference(params: dict[str, float], inputs: Table, times: NDArray[np.float64]) -> Table:
    held = held_inputs(inputs, times)
    commands = np.column_stack([held[f"cmd.{name}"] for name in NAMES])
    run = simulate(params, commands, times)
    out: Table = {"time": times}
    for i, name in enumerate(NAMES):
        out[f"pos.{name}"] = run["pos"][:, i]
    for i, name in enumerate(NAMES):
        out[f"pulse.{name}"] = run["pulse"][:, i]
    out["limit_hits"] = run["hits"]
    return out
