"""Conformance reference of the kinematics FMU: the independent numpy DH chain. The support outputs
are the sagittal vector from the support leg's ankle (DH frame 3 origin) to the waist origin, and
the other leg's ankle ahead of the support leg's."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tests.conformance.tables import Table, held_inputs, snap_noise
from tests.reference import dh_numpy

SUPPORT_LEGS = {1: "left", 2: "right"}  # the kinematics input support_leg


def reference(params: dict[str, float], inputs: Table, times: NDArray[np.float64]) -> Table:
    q_in = held_inputs(inputs, times)
    out: Table = {"time": times}
    columns: dict[str, list[float]] = {}

    def put(name: str, value: float) -> None:
        columns.setdefault(name, []).append(float(value))

    for k in range(len(times)):
        q = {leg: np.array([q_in[f"{leg}.{j}"][k] for j in dh_numpy.JOINTS]) for leg in ("left", "right")}
        for leg in ("left", "right"):
            pose = dh_numpy.foot_pose(params, leg, q[leg])
            points = dh_numpy.leg_points(params, leg, q[leg])
            for i, axis in enumerate("xyz"):
                put(f"{leg}.foot.{axis}", pose[i, 3])
            for r in range(3):
                for c in range(3):
                    put(f"{leg}.foot.R[{r + 1},{c + 1}]", pose[r, c])
            for point in ("hip", "knee", "ankle"):
                for i, axis in enumerate("xyz"):
                    put(f"{leg}.{point}.{axis}", points[point][i])
        com = dh_numpy.center_of_mass(params, q["left"], q["right"])
        for i, axis in enumerate("xyz"):
            put(f"com.{axis}", com[i])
        support = SUPPORT_LEGS[int(q_in["support_leg"][k])]
        ankle = dh_numpy.leg_frames(params, support, q[support])[3][:3, 3]
        put("support.ankle_to_hip.x", 0.0 - ankle[0])
        put("support.ankle_to_hip.z", 0.0 - ankle[2])
        other = "right" if support == "left" else "left"
        put("support.ankle_to_other_ankle.x", dh_numpy.leg_frames(params, other, q[other])[3][0, 3] - ankle[0])
    out.update({name: snap_noise(np.array(values)) for name, values in columns.items()})
    return out
