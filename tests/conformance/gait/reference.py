"""Conformance reference of the gait FMU: the event-based numpy walk and its numerical inverse
kinematics (tests/reference/gait_numpy.py), with the FMU's default gait parameters and the
balance input M of gait_in.csv."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tests.conformance.tables import Table, held_inputs, snap_noise
from tests.reference import dh_numpy, gait_numpy

LEGS = gait_numpy.LEGS


def reference(params: dict[str, float], inputs: Table, times: NDArray[np.float64]) -> Table:
    walk = gait_numpy.Walk(params)
    m_held = held_inputs(inputs, times)["balance.M"]
    columns: dict[str, list[float]] = {}

    def put(name: str, value: float) -> None:
        columns.setdefault(name, []).append(float(value))

    guess: dict[str, NDArray | None] = {leg: None for leg in LEGS}
    rows: list[tuple[gait_numpy.Instant, dict[str, tuple[NDArray, NDArray]]]] = []
    for k, t in enumerate(times):
        instant = walk.at(float(t))
        commands = {}
        for leg in LEGS:
            q = gait_numpy.numeric_ik(params, leg, instant.feet[leg], guess[leg])
            guess[leg] = q
            commands[leg] = gait_numpy.balanced(params, leg, q, instant.feet[leg], m_held[k])
        rows.append((instant, commands))
    for instant, commands in rows:
        for leg in LEGS:
            for j, joint in enumerate(dh_numpy.JOINTS):
                put(f"cmd.{leg}.{joint}", commands[leg][0][j])
        for leg in LEGS:
            for i, axis in enumerate("xyz"):
                put(f"target.{leg}.{axis}", instant.feet[leg][i])  # the pre-balance target
        put("zmp_ref.x", instant.zmp[0])
        put("zmp_ref.y", instant.zmp[1])
        put("waist.x", instant.waist_x)
        put("phase", instant.phase)
        put("support_leg", LEGS.index(instant.support_leg) + 1)
        put("step_index", instant.step_index)
        put("done", instant.done)
    out: Table = {"time": times}
    out.update({name: snap_noise(np.array(values)) for name, values in columns.items()})
    return out
