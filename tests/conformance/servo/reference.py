"""Conformance reference of the servo FMU: the discrete servo model of docs/servo.md, written
again in numpy from its equations (never from the FMU or the C++ core). test_servo.py uses the
same model for its step responses.

Per joint, with command q over a step of h seconds (numbers as in docs/servo.md):
  (1) clamp      c = clip(q, q_min, q_max); a hit when q < q_min or q > q_max
  (2) pulse      p = clip(n + clip(round(d*u*c), ceil(lo), floor(hi)), p_min, p_max), with round
                 half away from zero and [lo, hi] = the offsets d*u*q_min, d*u*q_max in order
then the response, servo.response = 2 (second order, the default):
  (3) goal       g = d*(p - n)/u; the dead zone's half width e_d = deadband/(2u)
  (4) substeps   m = ceil(h/h_max) (at least 1) of hs = h/m, h_max = min(1 ms, 1/(8 zeta wn), zeta/(2 wn))
  (5) each       T = 1/(2 zeta wn), e = g - pos, excess = |e| - e_d,
                 demand = sign(e) wn/(2 zeta) excess when excess > 0 (or e_d = 0), else 0:
                 excess > 0 and |demand| <= w: exact linear step of
                                pos'' + 2 zeta wn pos' + wn^2 pos = wn^2 (g - sign(e) e_d),
                                [pos - g', vel] <- Phi(hs) [pos - g', vel], g' = g - sign(e) e_d;
                 else, u = sign(demand) w (0 in the dead zone): vel <- u + (vel - u) exp(-hs/T),
                                pos <- pos + u hs + (vel_old - u) T (1 - exp(-hs/T));
                 then vel clipped to [-w, w], the move to [-w hs, w hs], and pos to the joint limits
                 (vel = 0 where it was clipped there);
or servo.response = 1 (first order, the model before issue 12):
  (3) dead band  target = p when |p - target| >= deadband, else target is kept
  (4) goal       g = d*(target - n)/u
  (5) lag        alpha = 1 - exp(-h/tau) (1 when tau = 0)
  (6) rate limit pos += clip(alpha*(g - pos), -w*h, w*h)
At initialisation: (1), (2), target = p, pos = d*(p - n)/u, vel = 0.

Phi(t) = exp(sigma t) [[C + zeta wn S, S], [-wn^2 S, C - zeta wn S]], sigma = -zeta wn, with
kappa = wn^2 (zeta^2 - 1): C = cosh(sqrt(kappa) t), S = sinh(sqrt(kappa) t)/sqrt(kappa) (cos and
sin for kappa < 0, 1 and t for kappa = 0) — computed here with scipy's matrix exponential, not
from these formulas, so the two agree only if the formulas are right.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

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
        self.order, self.wn, self.zeta = int(p["servo.response"]), p["servo.wn"], p["servo.zeta"]
        ends = np.stack([self.d * self.u * self.q_min, self.d * self.u * self.q_max])
        self.lo, self.hi = np.ceil(ends.min(axis=0)), np.floor(ends.max(axis=0))
        self.hits = 0
        self.pos = self.pulse = self.target = self.vel = np.zeros(len(NAMES))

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
        self.vel = np.zeros(len(NAMES))

    def step(self, q: NDArray[np.float64], h: float) -> None:
        pulse = self.emit(q)
        if self.order == 1:
            self.target = np.where(np.abs(pulse - self.target) >= self.deadband, pulse, self.target)
            alpha = -np.expm1(-h / self.tau) if self.tau > 0 else 1.0
            limit = self.speed * h
            self.pos = self.pos + np.clip(alpha * (self.angle(self.target) - self.pos), -limit, limit)
            return
        self.target = pulse
        goal = self.angle(pulse)
        dead = 0.5 * self.deadband / self.u
        wn, zeta, w = self.wn, self.zeta, self.speed
        h_max = min(1e-3, 1 / (8 * zeta * wn), zeta / (2 * wn))
        m = max(1, math.ceil(h / h_max - 1e-9))
        hs = h / m
        phi = expm(np.array([[0.0, 1.0], [-wn * wn, -2 * zeta * wn]]) * hs)
        T = 1 / (2 * zeta * wn)
        decay = math.exp(-hs / T)
        for _ in range(m):
            pos, vel = self.pos, self.vel
            error = goal - pos
            excess = np.abs(error) - dead
            driven = (excess > 0) | (dead == 0)  # without a dead zone the loop is always driven
            demand = np.where(driven, np.sign(error) * wn / (2 * zeta) * excess, 0.0)
            edge = goal - np.sign(error) * dead
            x = pos - edge
            lin_pos = edge + (phi[0, 0] * x + phi[0, 1] * vel)
            lin_vel = phi[1, 0] * x + phi[1, 1] * vel
            u = np.where(driven, np.copysign(w, demand), 0.0)
            sat_vel = u + (vel - u) * decay
            sat_pos = pos + (u * hs + (vel - u) * (T * -math.expm1(-hs / T)))
            linear = driven & (np.abs(demand) <= w)
            new_pos = np.where(linear, lin_pos, sat_pos)
            new_vel = np.clip(np.where(linear, lin_vel, sat_vel), -w, w)
            new_pos = pos + np.clip(new_pos - pos, -w * hs, w * hs)
            stopped = (new_pos < self.q_min) | (new_pos > self.q_max)
            self.pos = np.clip(new_pos, self.q_min, self.q_max)
            self.vel = np.where(stopped, 0.0, new_vel)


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
