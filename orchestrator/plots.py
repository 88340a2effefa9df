"""PNG plots of a result CSV. Figures are drawn from the recorded FMU outputs only (the
kinematics FMU's joint positions), never from a second kinematics implementation."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from orchestrator.errors import DanyError

LEGS = ("left", "right")
POINTS = ("hip", "knee", "ankle", "foot")
COLOURS = {"left": "tab:blue", "right": "tab:red"}


class ResultTable:
    """A result CSV in the FMI cross-check layout: a time column, then one column per signal."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            with path.open(newline="") as f:
                header = next(csv.reader(f), None)
                if not header or header[0] != "time":
                    raise DanyError(f'{path}: line 1: expected a header starting with "time"')
                data = np.loadtxt(f, delimiter=",", ndmin=2)
        except OSError as err:
            raise DanyError(f"{path}: cannot read result file: {err.strerror}") from None
        except ValueError as err:
            raise DanyError(f"{path}: not a numeric result table: {err}") from None
        if data.shape[0] == 0:
            raise DanyError(f"{path}: the result has no rows")
        if data.shape[1] != len(header):
            raise DanyError(f"{path}: rows have {data.shape[1]} columns, the header names {len(header)}")
        self.names = header
        self.columns = {name: data[:, i] for i, name in enumerate(header)}
        self.time = self.columns["time"]

    def find_prefix(self, suffix: str) -> str | None:
        """The FMU instance prefix of the first column ending in `suffix` ('kinematics.')."""
        for name in self.names:
            if name.endswith(suffix):
                return name[: -len(suffix)]
        return None

    def point(self, prefix: str, name: str) -> np.ndarray:
        """(rows, 3) array of the columns prefix+name+.x/.y/.z."""
        return np.stack([self.columns[f"{prefix}{name}.{axis}"] for axis in "xyz"], axis=1)


def plot_result(csv_path: Path, out_dir: Path) -> list[Path]:
    """Write every plot the result's columns allow; returns the PNG paths."""
    table = ResultTable(Path(csv_path))
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    prefix = table.find_prefix("left.hip.x")
    if prefix is not None:
        written.append(plot_stick_figure(table, prefix, out_dir / f"{Path(csv_path).stem}_stick.png"))
    if not written:
        raise DanyError(f"{csv_path}: nothing to plot: no kinematics joint positions (*.left.hip.x …) recorded")
    return written


def plot_stick_figure(table: ResultTable, prefix: str, out: Path, instants: int = 5) -> Path:
    """Side (x-z) and front (y-z) views of both legs at a few instants of the run, drawn in a
    ground frame: the waist frame shifted down so that the lower foot stands at z = 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    needed = [f"{prefix}{leg}.{p}.{a}" for leg in LEGS for p in POINTS for a in "xyz"]
    missing = [n for n in needed if n not in table.columns]
    if missing:
        raise DanyError(f"{table.path}: the stick figure needs column {missing[0]!r}")
    rows = np.unique(np.linspace(0, len(table.time) - 1, instants).round().astype(int))
    fig, axes = plt.subplots(2, len(rows), figsize=(2.6 * len(rows), 6.4), sharex="row", sharey=True, squeeze=False)
    com_name = f"{prefix}com.x"
    ground = np.minimum(table.columns[f"{prefix}left.foot.z"], table.columns[f"{prefix}right.foot.z"])
    lift = np.array([0.0, 0.0, 1.0])
    for col, row in enumerate(rows):
        shift = -ground[row] * lift
        for view, (ax, (h, v)) in enumerate(zip(axes[:, col], ((0, 2), (1, 2)), strict=True)):
            for leg in reversed(LEGS):  # the dashed left leg on top stays visible in the side view
                chain = np.array([table.point(prefix, f"{leg}.{p}")[row] for p in POINTS]) + shift
                style = "o-" if leg == "right" else "o--"
                ax.plot(chain[:, h], chain[:, v], style, color=COLOURS[leg], lw=2.5, ms=4, label=f"{leg} leg")
            hips = np.array([table.point(prefix, f"{leg}.hip")[row] for leg in LEGS]) + shift
            ax.plot(hips[:, h], hips[:, v], "-", color="0.3", lw=3)  # pelvis
            if com_name in table.columns:
                com = table.point(prefix, "com")[row] + shift
                ax.plot(com[h], com[v], "kx", ms=8, mew=2, label="centre of mass")
            ax.axhline(0.0, color="0.6", lw=1.5, zorder=0)  # the ground
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            if view == 0:
                ax.set_title(f"t = {table.time[row]:.2f} s")
            ax.set_xlabel("x forward [m]" if view == 0 else "y left [m]")
        axes[0, col].set_xlim(-0.15, 0.25)
        axes[1, col].set_xlim(-0.2, 0.2)
    axes[0, 0].set_ylabel("side view: height [m]")
    axes[1, 0].set_ylabel("front view: height [m]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, frameon=False)
    fig.suptitle(f"{table.path.name}: leg stick figure")
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
