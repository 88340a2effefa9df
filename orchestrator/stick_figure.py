"""The robot's stick figure, side (x-z) and front (y-z) views, drawn from the kinematics FMU's
recorded joint positions (never from a second kinematics implementation), in a ground frame:
the waist frame moved by the gait's waist position over the ground (when recorded: `waist.x`
forward and, in the gait's preview mode, `waist.y` sideways; a result without `waist.y` is taken
as unswayed) and down so that the lower foot stands on the ground (z = 0). Used by the static
plots and by the animation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from orchestrator.errors import DanyError
from orchestrator.result_table import ResultTable

LEGS = ("left", "right")
POINTS = ("hip", "knee", "ankle", "foot")
COLOURS = {"left": "tab:blue", "right": "tab:red"}
VIEWS = {"side": (0, 2), "front": (1, 2)}  # (horizontal, vertical) axis of each view


def waist_position(table: ResultTable) -> np.ndarray | None:
    """(rows, 2): the gait's waist (x, y) over the ground, or None when no `waist.x` is recorded.
    The gait is the instance with a `waist.x` that also records `step_index` (the virtual robot
    has a `waist.x` of its own), else the first with a `waist.x`. y is that instance's `waist.y`,
    0 where the result has none (results older than the gait's preview mode, or a record list
    without it)."""
    prefixes = [name[: -len("waist.x")] for name in table.names if name.endswith("waist.x")]
    if not prefixes:
        return None
    gait = next((p for p in prefixes if table.has(f"{p}step_index")), prefixes[0])
    position = np.zeros((len(table.time), 2))
    position[:, 0] = table.columns[f"{gait}waist.x"]
    if table.has(f"{gait}waist.y"):
        position[:, 1] = table.columns[f"{gait}waist.y"]
    return position


@dataclass
class StickData:
    time: np.ndarray
    legs: dict[str, np.ndarray]  # leg -> (rows, 4 points, 3) in the ground frame
    com: np.ndarray | None  # (rows, 3)

    @classmethod
    def from_table(cls, table: ResultTable) -> StickData:
        prefix = table.find_prefix("left.hip.x")
        if prefix is None:
            raise DanyError(f"{table.path}: no kinematics joint positions (*.left.hip.x …) recorded")
        needed = [f"{prefix}{leg}.{p}.{a}" for leg in LEGS for p in POINTS for a in "xyz"]
        missing = [n for n in needed if n not in table.columns]
        if missing:
            raise DanyError(f"{table.path}: the stick figure needs column {missing[0]!r}")
        shift = np.zeros((len(table.time), 3))
        waist = waist_position(table)
        if waist is not None:
            shift[:, :2] = waist
        shift[:, 2] = -np.minimum(table.columns[f"{prefix}left.foot.z"], table.columns[f"{prefix}right.foot.z"])
        legs = {
            leg: np.stack([table.point(prefix, f"{leg}.{p}") + shift for p in POINTS], axis=1) for leg in LEGS
        }
        com = table.point(prefix, "com") + shift if table.has(f"{prefix}com.x") else None
        return cls(table.time, legs, com)


class StickFigure:
    """The artists of one view on one axis; update(row) moves them to that row."""

    def __init__(self, ax: Any, data: StickData, view: str, legend: bool = False) -> None:
        self.data, self.ax = data, ax
        self.h, self.v = VIEWS[view]
        # The left leg dashed and drawn last, so it stays visible behind the right in the side view.
        self.legs = {
            leg: ax.plot([], [], "o-" if leg == "right" else "o--", color=COLOURS[leg], lw=2.5, ms=4,
                         label=f"{leg} leg")[0]
            for leg in reversed(LEGS)
        }
        self.pelvis = ax.plot([], [], "-", color="0.3", lw=3)[0]
        self.com = ax.plot([], [], "kx", ms=8, mew=2, label="centre of mass")[0] if data.com is not None else None
        ax.axhline(0.0, color="0.6", lw=1.5, zorder=0)
        top = max(float(data.legs[leg][:, :, 2].max()) for leg in LEGS)
        ax.set_ylim(-0.02, top + 0.04)  # artists filled later by update() do not autoscale
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x forward [m]" if view == "side" else "y left [m]")
        ax.set_ylabel("height [m]")

    def update(self, row: int) -> list[Any]:
        h, v = self.h, self.v
        for leg, line in self.legs.items():
            chain = self.data.legs[leg][row]
            line.set_data(chain[:, h], chain[:, v])
        hips = np.array([self.data.legs[leg][row, 0] for leg in LEGS])
        self.pelvis.set_data(hips[:, h], hips[:, v])
        artists = [*self.legs.values(), self.pelvis]
        if self.com is not None and self.data.com is not None:
            self.com.set_data([self.data.com[row, h]], [self.data.com[row, v]])
            artists.append(self.com)
        return artists

    def extent(self, margin: float = 0.05) -> tuple[float, float]:
        """Horizontal range covering the whole run."""
        values = np.concatenate([self.data.legs[leg][:, :, self.h].ravel() for leg in LEGS])
        return float(values.min() - margin), float(values.max() + margin)
