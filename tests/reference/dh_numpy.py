"""Independent reference: a plain numpy standard-DH chain written from the thesis's eq. 3.8
(L = Rz(theta) Tz(d) Tx(a) Rx(alpha)) and the project's base/tool conventions. It shares no
code with the C++ kinematics core; tests compare the core and the FMUs against it."""

import numpy as np
from numpy.typing import NDArray

JOINTS = ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
LINKS = ("hip_bracket", "thigh", "shank", "ankle_bracket", "foot")

Mat = NDArray[np.float64]


def rot_x(a: float) -> Mat:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]], dtype=float)


def rot_y(a: float) -> Mat:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]], dtype=float)


def rot_z(a: float) -> Mat:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)


def trans(x: float, y: float, z: float) -> Mat:
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def dh(theta: float, d: float, a: float, alpha: float) -> Mat:
    """Eq. 3.8 as a product of the four elementary transforms (not the expanded eq. 3.9)."""
    return rot_z(theta) @ trans(0, 0, d) @ trans(a, 0, 0) @ rot_x(alpha)


def hip_y(params: dict[str, float], leg: str) -> float:
    return params["robot.hip_offset"] * (1.0 if leg == "left" else -1.0)


def leg_frames(params: dict[str, float], leg: str, q: NDArray) -> list[Mat]:
    """[base, frame 1, ..., frame 5] of one leg in the waist frame."""
    frames = [trans(0, hip_y(params, leg), 0) @ rot_y(np.pi / 2)]
    for i in range(5):
        p = f"robot.{leg}.dh[{i + 1}]."
        link = dh(q[i] + params[p + "theta_offset"], params[p + "d"], params[p + "a"], params[p + "alpha"])
        frames.append(frames[-1] @ link)
    return frames


TOOL = rot_y(-np.pi / 2) @ rot_z(np.pi)


def foot_pose(params: dict[str, float], leg: str, q: NDArray) -> Mat:
    return leg_frames(params, leg, q)[5] @ TOOL


def leg_points(params: dict[str, float], leg: str, q: NDArray) -> dict[str, NDArray]:
    f = leg_frames(params, leg, q)
    return {"hip": f[1][:3, 3], "knee": f[2][:3, 3], "ankle": f[3][:3, 3], "foot": foot_pose(params, leg, q)[:3, 3]}


def center_of_mass(params: dict[str, float], q_left: NDArray, q_right: NDArray) -> NDArray:
    def com(prefix: str) -> NDArray:
        return np.array([params[f"{prefix}com.{a}"] for a in "xyz"])

    total = params["robot.waist.mass"]
    moment = total * com("robot.waist.")
    for leg, q in (("left", q_left), ("right", q_right)):
        frames = leg_frames(params, leg, q)
        frames = frames[1:5] + [frames[5] @ TOOL]  # link i's body frame; the foot's is the tool frame
        for link, frame in zip(LINKS, frames, strict=True):
            m = params[f"robot.{leg}.{link}.mass"]
            moment = moment + m * (frame @ np.append(com(f"robot.{leg}.{link}."), 1.0))[:3]
            total += m
    return moment / total
