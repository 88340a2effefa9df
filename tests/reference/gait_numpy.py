"""Independent reference of the gait FMU, written from docs/gait.md: the walk as a list of swing
events (which foot, when, from where to where), the waist travel by integrating its velocity
profile with numpy polynomials, and the joint angles by a numerical Gauss-Newton inverse
kinematics on the numpy DH chain (tests/reference/dh_numpy.py). It shares no code and no
formulation with the C++ gait core (which is time-sliced and uses the analytic IK)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import NDArray

from tests.reference import dh_numpy

LEGS = ("left", "right")
# The documented defaults of the FMU's parameters (docs/gait.md).
DEFAULTS: dict[str, float] = {
    "step_length": 0.04,
    "step_height": 0.02,
    "step_period": 1.0,
    "double_support_ratio": 0.2,
    "steps": 10,
    "hip_height": 0.33,
    "start_delay": 0.5,
}
PHASE = {"double": 0, "left": 1, "right": 2}

SMOOTHSTEP = Polynomial([0, 0, 0, 10, -15, 6])
BUMP = Polynomial([0, 0, 0, 64]) * Polynomial([1, -1]) ** 3
RAMP = SMOOTHSTEP.integ()  # distance of a unit velocity ramp after u of its duration (u <= 1)


def smooth(u: float) -> float:
    return float(SMOOTHSTEP(min(max(u, 0.0), 1.0)))


def ramp_distance(u: float) -> float:
    """Integral of the clamped smoothstep from 0 to u."""
    if u <= 0:
        return 0.0
    return float(RAMP(u)) if u < 1 else float(RAMP(1.0)) + (u - 1.0)


@dataclass
class Swing:
    leg: str
    lift: float  # s
    land: float  # s
    x_from: float  # m, ground frame
    x_to: float


@dataclass
class Instant:
    phase: int
    support_leg: str
    step_index: int
    done: bool
    waist_x: float
    feet: dict[str, NDArray[np.float64]]  # waist frame
    zmp: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))  # waist frame (x, y)


class Walk:
    def __init__(self, robot: dict[str, float], gait: dict[str, float] | None = None) -> None:
        g = {**DEFAULTS, **(gait or {})}
        self.robot = robot
        self.L, self.h, self.T = g["step_length"], g["step_height"], g["step_period"]
        self.r, self.n, self.H, self.t0 = g["double_support_ratio"], int(g["steps"]), g["hip_height"], g["start_delay"]
        self.t_ds = self.r * self.T
        self.y = {leg: dh_numpy.hip_y(robot, leg) for leg in LEGS}
        self.sole_dx = 0.5 * (robot["robot.foot.toe"] - robot["robot.foot.heel"])
        # Step k: the right foot swings for even k, landing step_length ahead of the other foot;
        # the last step lands beside it.
        self.swings: list[Swing] = []
        where = {"left": 0.0, "right": 0.0}
        for k in range(self.n):
            leg = "right" if k % 2 == 0 else "left"
            start = self.t0 + k * self.T
            target = where["left" if leg == "right" else "right"] + (self.L if k < self.n - 1 else 0.0)
            self.swings.append(Swing(leg, start + self.t_ds, start + self.T, where[leg], target))
            where[leg] = target
        self.end = self.t0 + self.n * self.T  # the last touch-down
        self.done_at = self.end + self.t_ds

    def waist_x(self, t: float) -> float:
        """Velocity L/T, ramped up over (1 + r) T from the start of the walk and down over (1 + r) T
        from the start of the last step (docs/gait.md, "Waist")."""
        v, ramp = self.L / self.T, (1 + self.r) * self.T
        last = self.t0 + (self.n - 1) * self.T
        return v * ramp * (ramp_distance((t - self.t0) / ramp) - ramp_distance((t - last) / ramp))

    def ground_feet(self, t: float) -> dict[str, NDArray[np.float64]]:
        feet = {leg: np.array([0.0, self.y[leg], 0.0]) for leg in LEGS}
        for s in self.swings:
            if t >= s.land:
                feet[s.leg][0] = s.x_to
            elif t > s.lift:
                u = (t - s.lift) / (s.land - s.lift)
                feet[s.leg][0] = s.x_from + (s.x_to - s.x_from) * smooth(u)
                feet[s.leg][2] = self.h * float(BUMP(u))
        return feet

    def sole(self, feet: dict[str, NDArray[np.float64]], leg: str) -> NDArray[np.float64]:
        return np.array([feet[leg][0] + self.sole_dx, feet[leg][1]])

    def at(self, t: float) -> Instant:
        feet = self.ground_feet(t)
        swinging = [s for s in self.swings if s.lift <= t < s.land]
        landed = [s for s in self.swings if s.land <= t]
        started = sum(1 for k in range(self.n) if t >= self.t0 + k * self.T)
        step_index = self.n if t >= self.end else max(started - 1, 0)
        middle = 0.5 * (self.sole(feet, "left") + self.sole(feet, "right"))
        if swinging:
            support = "left" if swinging[0].leg == "right" else "right"
            phase, zmp = PHASE[support], self.sole(feet, support)
        else:
            phase = PHASE["double"]
            support = landed[-1].leg if landed else "left"
            # The double support in progress: the k-th one starts at t0 + k T (k = steps: final).
            # (k = steps from the last touch-down on, however long the robot then stands)
            k = min(int(np.floor((t - self.t0) / self.T)), self.n) if t >= self.t0 else -1
            u = smooth((t - self.t0 - k * self.T) / self.t_ds) if k >= 0 else 0.0
            if k < 0:
                zmp = middle
            elif k == 0:
                zmp = middle + u * (self.sole(feet, "left") - middle)
            elif k >= self.n:
                previous = "left" if support == "right" else "right"  # the last single support's foot
                zmp = self.sole(feet, previous) + u * (middle - self.sole(feet, previous))
            else:
                other = "left" if support == "right" else "right"
                zmp = self.sole(feet, other) + u * (self.sole(feet, support) - self.sole(feet, other))
        xw = self.waist_x(t)
        waist = np.array([xw, 0.0, self.H])
        return Instant(phase, support, step_index, t >= self.done_at, xw,
                       {leg: feet[leg] - waist for leg in LEGS}, zmp - waist[:2])


def residual(robot: dict[str, float], leg: str, q: NDArray, target: NDArray) -> NDArray:
    """Foot position error and the rotation's skew part (zero with the sole parallel to the ground)."""
    pose = dh_numpy.foot_pose(robot, leg, q)
    r = pose[:3, :3]
    return np.concatenate([pose[:3, 3] - target, 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0],
                                                                 r[1, 0] - r[0, 1]])])


def numeric_ik(robot: dict[str, float], leg: str, target: NDArray, guess: NDArray | None = None) -> NDArray:
    """Gauss-Newton with a central-difference Jacobian, from a knee-forward guess."""
    q = np.array([0.0, 0.5, -1.0, 0.5, 0.0]) if guess is None else np.array(guess, dtype=float)
    for _ in range(50):
        e = residual(robot, leg, q, target)
        jac = np.empty((6, 5))
        for i in range(5):
            dq = np.zeros(5)
            dq[i] = 1e-6
            jac[:, i] = (residual(robot, leg, q + dq, target) - residual(robot, leg, q - dq, target)) / 2e-6
        step = np.linalg.lstsq(jac, -e, rcond=None)[0]
        q = q + step
        if np.max(np.abs(step)) < 1e-14:
            break
    final = residual(robot, leg, q, target)
    if np.max(np.abs(final)) > 1e-12:
        raise ValueError(f"numeric IK of the {leg} foot did not converge: residual {np.max(np.abs(final)):.3g}")
    return q


def balanced(robot: dict[str, float], leg: str, q: NDArray, foot: NDArray, m: float) -> tuple[NDArray, NDArray]:
    """The balance input M: +M on both roll joints, and where that puts the foot: turned by M
    about the hip-roll axis (the waist-x line through the leg base)."""
    q = q.copy()
    q[0] += m
    q[4] += m
    base = np.array([0.0, dh_numpy.hip_y(robot, leg), 0.0])
    c, s = np.cos(m), np.sin(m)
    return q, base + np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ (foot - base)
