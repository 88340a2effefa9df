"""PNG plots of a result CSV: every plot whose signals the result recorded. Figures are drawn
from recorded FMU outputs only, never from a second implementation of a model."""

from __future__ import annotations

import fnmatch
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.errors import DanyError
from orchestrator.report import CHATTER_WINDOW, centred_mean
from orchestrator.result_table import ResultTable
from orchestrator.stick_figure import COLOURS, LEGS, StickData, StickFigure, waist_position

MEAN_LABEL = f"{CHATTER_WINDOW * 1e3:.0f} ms centred mean"  # the raw rows' moving mean, as drawn

JOINTS = ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


def _pyplot():  # noqa: ANN202 (matplotlib has no stable type for the module)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out: Path, rect: tuple[float, float, float, float] = (0, 0, 1, 1)) -> None:
    """Lay out, write and release a figure (every plot of this module ends so)."""
    fig.tight_layout(rect=rect)
    fig.savefig(out, dpi=110)
    _pyplot().close(fig)


def plot_result(csv_path: Path, out_dir: Path, signals: list[str] | None = None) -> list[Path]:
    """Write every plot the result's columns allow; returns the PNG paths. A result none of the
    robot plots fits gets one of all its signals; `signals` (glob patterns) plots just those."""
    table = ResultTable(Path(csv_path))
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = Path(csv_path).stem
    if signals:
        return [plot_signals(table, out_dir / f"{stem}_signals.png", signals)]
    plots: list[tuple[str, Callable[[ResultTable, Path], bool]]] = [
        ("stick", plot_stick_figure),
        ("joints", plot_joint_angles),
        ("feet", plot_foot_trajectories),
        ("ankle_torque", plot_ankle_torque),
        ("zmp", plot_zmp),
    ]
    written = [out for name, plot in plots if plot(table, out := out_dir / f"{stem}_{name}.png")]
    return written or [plot_signals(table, out_dir / f"{stem}_signals.png", ["*"])]


MAX_LINES = 12  # per panel: more lines than this are unreadable in one legend


def plot_signals(table: ResultTable, out: Path, patterns: list[str]) -> Path:
    """The signals matching the patterns over time, one panel per FMU (the name's first part)."""
    names = [n for n in table.names[1:] if any(fnmatch.fnmatchcase(n, p) for p in patterns)]
    if not names:
        raise DanyError(f"{table.path}: no signal matches {', '.join(patterns)} "
                        f"(it has {', '.join(table.names[1:6])}{', ...' if len(table.names) > 6 else ''})")
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(name.split(".", 1)[0], []).append(name)
    panels = [(fmu, chunk) for fmu, group in groups.items()
              for chunk in (group[i:i + MAX_LINES] for i in range(0, len(group), MAX_LINES))]
    plt = _pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 1.0 + 2.2 * len(panels)), sharex=True, squeeze=False)
    for ax, (fmu, chunk) in zip(axes[:, 0], panels, strict=True):
        for name in chunk:
            ax.plot(table.time, table.columns[name], lw=1.1, label=name[len(fmu) + 1:])
        ax.set_ylabel(fmu)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=min(4, len(chunk)))
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{table.path.name}: {len(names)} signal{'s' * (len(names) != 1)}")
    _save(fig, out)
    return out


def plot_stick_figure(table: ResultTable, out: Path, instants: int = 5) -> bool:
    """Side and front views of both legs at a few instants of the run."""
    if table.find_prefix("left.hip.x") is None:
        return False
    data = StickData.from_table(table)
    plt = _pyplot()
    rows = np.unique(np.linspace(0, len(table.time) - 1, instants).round().astype(int))
    fig, axes = plt.subplots(2, len(rows), figsize=(2.6 * len(rows), 6.4), sharey=True, squeeze=False)
    for col, row in enumerate(rows):
        for ax, view in zip(axes[:, col], ("side", "front"), strict=True):
            figure = StickFigure(ax, data, view)
            figure.update(row)
            centre = float(np.mean([data.legs[leg][row, :, figure.h].mean() for leg in LEGS]))
            ax.set_xlim(centre - 0.2, centre + 0.2)
            if col:
                ax.set_ylabel("")
        axes[0, col].set_title(f"t = {table.time[row]:.2f} s")
    axes[0, 0].set_ylabel("side view: height [m]")
    axes[1, 0].set_ylabel("front view: height [m]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, frameon=False)
    fig.suptitle(f"{table.path.name}: stick figure")
    _save(fig, out, rect=(0, 0.04, 1, 0.97))
    return True


def _joint_columns(table: ResultTable) -> tuple[str | None, str | None]:
    """(actual, commanded) column prefixes: servo positions and gait commands when recorded,
    else the kinematics FMU's joint inputs as the actual angles."""
    actual = table.find_prefix("pos.left.hip_roll")
    actual = f"{actual}pos." if actual is not None else None
    commanded = table.find_prefix("cmd.left.hip_roll")
    commanded = f"{commanded}cmd." if commanded is not None else None
    if actual is None:
        kin = table.find_prefix("left.hip.x")
        if kin is not None and table.has(f"{kin}left.hip_roll"):
            actual = kin
    return actual, commanded


def plot_joint_angles(table: ResultTable, out: Path) -> bool:
    """All ten joint angles over time (degrees for display), actual and commanded."""
    actual, commanded = _joint_columns(table)
    if actual is None and commanded is None:
        return False
    plt = _pyplot()
    fig, axes = plt.subplots(len(JOINTS), 1, figsize=(10, 9), sharex=True)
    for ax, joint in zip(axes, JOINTS, strict=True):
        for leg in LEGS:
            for prefix, style, what in ((actual, "-", "actual"), (commanded, "--", "commanded")):
                name = f"{prefix}{leg}.{joint}"
                if prefix is not None and name in table.columns:
                    ax.plot(table.time, np.degrees(table.columns[name]), style, color=COLOURS[leg], lw=1.2,
                            label=f"{leg} {what}")
        ax.set_ylabel(f"{joint} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", ncol=4, fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{table.path.name}: joint angles")
    _save(fig, out)
    return True


def plot_foot_trajectories(table: ResultTable, out: Path) -> bool:
    """Side view (x-z) of both feet over the ground: the actual feet from the kinematics FMU and,
    when recorded, the gait's foot targets. Only the waist's forward travel enters: the lateral
    `waist.y` (the preview mode's sway) is not a coordinate of this view; the stick figure's front
    view draws it."""
    kin = table.find_prefix("left.foot.x")
    waist = waist_position(table)
    if kin is None or waist is None:
        return False
    travel = waist[:, 0]
    target = table.find_prefix("target.left.x")
    ground = min(table.columns[f"{kin}{leg}.foot.z"].min() for leg in LEGS)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(11, 3.8))
    for leg in LEGS:
        ax.plot(travel + table.columns[f"{kin}{leg}.foot.x"], table.columns[f"{kin}{leg}.foot.z"] - ground, "-",
                color=COLOURS[leg], lw=1.5, label=f"{leg} foot (actual)")
        if target is not None:
            tx, tz = (table.columns[f"{target}target.{leg}.{axis}"] for axis in "xz")
            ax.plot(travel + tx, tz - ground, ":", color=COLOURS[leg], lw=1.2, label=f"{leg} foot target")
    ax.set_xlabel("x over the ground [m]")
    ax.set_ylabel("height above the ground [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", ncol=4, fontsize=8)
    ax.set_title(f"{table.path.name}: foot trajectories, side view")
    _save(fig, out)
    return True


def plot_ankle_torque(table: ResultTable, out: Path) -> bool:
    """The pendulum's required ankle torque against its toe and heel limits (eq. 3.23; in double
    support the leading toe and the trailing heel of both soles), every row and its centred mean."""
    pend = table.find_prefix("tau_required")
    if pend is None or not table.has(f"{pend}tau_toe_max", f"{pend}tau_heel_min"):
        return False
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(11, 4))
    t = table.time
    toe, heel, need = (table.columns[f"{pend}{n}"] for n in ("tau_toe_max", "tau_heel_min", "tau_required"))
    ax.fill_between(t, heel, toe, color="tab:green", alpha=0.15, label="feasible (heel min .. toe max)")
    ax.plot(t, toe, color="tab:green", lw=1, label="tau_toe_max")
    ax.plot(t, heel, color="tab:olive", lw=1, label="tau_heel_min")
    mean = _moving_mean(t, need)
    if mean is not None:
        # Raw, tau_required carries the servos' pulse quanta (docs/pendulum.md): every row light,
        # the moving mean over it; the limits are judged on every row.
        ax.plot(t, need, color="k", lw=0.5, alpha=0.35, label="tau_required, every row")
        ax.plot(t, mean[:, 0], color="k", lw=1.2, label=f"tau_required, {MEAN_LABEL}")
    else:
        ax.plot(t, need, color="k", lw=1.2, label="tau_required")
    outside = (need > toe) | (need < heel)
    if outside.any():
        ax.plot(t[outside], need[outside], "r.", ms=2, label=f"outside the limits ({outside.mean():.1%} of the time)")
    finite = np.concatenate([toe, heel, need])
    finite = finite[np.isfinite(finite)]
    if finite.size:
        span = max(float(np.percentile(np.abs(finite), 99.5)), 1e-3)
        ax.set_ylim(-1.3 * span, 1.3 * span)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("ankle torque [N·m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", ncol=3, fontsize=8)
    ax.set_title(f"{table.path.name}: sagittal ankle torque (inverted pendulum)")
    _save(fig, out)
    return True


def _moving_mean(t: np.ndarray, values: np.ndarray) -> np.ndarray | None:
    """The centred moving mean of `values`' columns over the chatter_rms report's window (the content
    that report counts as chatter is what it leaves out), or None where there is none to draw (one
    row, or a non-finite value, which the running sums would spread)."""
    if len(t) < 2 or not np.isfinite(values).all():
        return None
    return centred_mean(t, values, CHATTER_WINDOW)[0]


def _robust_limits(frame: np.ndarray, signal: np.ndarray, margin: float = 0.02) -> tuple[float, float]:
    """Axis limits covering `frame` and the bulk of `signal` (1st..99th percentile), so that a few
    wild samples (a ZMP near lift-off) do not flatten the plot; they stay marked, off the axes."""
    finite = signal[np.isfinite(signal)]
    lo, hi = float(np.min(frame)), float(np.max(frame))
    if finite.size:
        lo, hi = min(lo, float(np.percentile(finite, 1))), max(hi, float(np.percentile(finite, 99)))
    return lo - margin, hi + margin


def plot_zmp(table: ResultTable, out: Path) -> bool:
    """The ZMP inside the support polygon: lateral (y) over time with the polygon's bounds, the
    controller's view (reference, ZMP in the gait's frame, the ZMP as the controller read it, the
    balance command M), and the top view (x-y) of the ZMP path over the soles that supported it
    (every row drawn light, its centred moving mean of the chatter_rms window over it)."""
    robot = table.find_prefix("zmp_inside")
    bounds = [f"{robot}support.{b}" for b in ("x_min", "x_max", "y_min", "y_max")] if robot is not None else []
    if robot is None or not table.has(f"{robot}zmp.x", f"{robot}zmp.y", *bounds):
        return False
    t = table.time
    x, y = table.columns[f"{robot}zmp.x"], table.columns[f"{robot}zmp.y"]
    x0, x1, y0, y1 = (table.columns[b] for b in bounds)
    inside = table.columns[f"{robot}zmp_inside"] != 0
    plt = _pyplot()
    fig = plt.figure(figsize=(11, 9))
    grid = fig.add_gridspec(3, 1, height_ratios=[1.2, 1, 1.3])
    lateral = fig.add_subplot(grid[0])
    lateral.fill_between(t, y0, y1, step="post", color="tab:green", alpha=0.2, label="support polygon (y)")
    lateral.plot(t, y, color="k", lw=1, label="ZMP y")
    if (~inside).any():
        lateral.plot(t[~inside], y[~inside], "r.", ms=2, label=f"outside ({(~inside).mean():.1%} of the time)")
    lateral.set_ylim(*_robust_limits(np.concatenate([y0, y1]), y))
    lateral.set_ylabel("lateral, world y [m]")
    lateral.legend(loc="upper right", ncol=3, fontsize=8)
    lateral.grid(alpha=0.3)
    lateral.set_title(f"{table.path.name}: ZMP and support polygon")

    control = fig.add_subplot(grid[1], sharex=lateral)
    ref = table.find_prefix("zmp_ref.y")
    if ref is not None:
        control.plot(t, table.columns[f"{ref}zmp_ref.y"], "--", color="tab:green", lw=1.2, label="zmp_ref.y (gait)")
    if table.has(f"{robot}zmp_ctrl.y"):
        control.plot(t, table.columns[f"{robot}zmp_ctrl.y"], color="k", lw=1, label="ZMP y, gait frame")
    filtered = table.find_prefix("zmp_filtered")
    if filtered is not None:  # the fuzzy controller's view: its input through zmp_filter, each sample held
        control.plot(t, table.columns[f"{filtered}zmp_filtered"], color="tab:orange", lw=1.2,
                     label="ZMP as the controller read it")
    if table.has(f"{robot}zmp_ctrl.y"):
        control.set_ylim(*_robust_limits(np.concatenate([y0 - y0.mean(), y1 - y1.mean()]),
                                         table.columns[f"{robot}zmp_ctrl.y"]))
    control.set_ylabel("controller frame y [m]")
    control.set_xlabel("time [s]")
    control.grid(alpha=0.3)
    fuzzy = table.find_prefix("M")
    if fuzzy is not None and fuzzy.endswith(".") and f"{fuzzy}M" in table.columns:
        twin = control.twinx()
        twin.plot(t, np.degrees(table.columns[f"{fuzzy}M"]), color="tab:purple", lw=1, label="balance M")
        twin.set_ylabel("M [deg]", color="tab:purple")
    control.legend(loc="upper left", fontsize=8)

    top = fig.add_subplot(grid[2])
    polygons = np.unique(np.stack([x0, x1, y0, y1], axis=1).round(6), axis=0)
    for a, b, c, d in polygons:
        top.add_patch(plt.Rectangle((a, c), b - a, d - c, fill=False, edgecolor="tab:green", alpha=0.6, lw=0.8))
    mean = _moving_mean(t, np.stack([x, y], axis=1))
    if mean is not None:
        # The raw path is mostly the servos' pulse quanta (docs/servo.md): drawn light, with the
        # moving mean drawn over it.
        top.plot(x, y, color="k", lw=0.4, alpha=0.25, label="ZMP, every row")
        top.plot(mean[:, 0], mean[:, 1], color="k", lw=1.2, label=f"ZMP, {MEAN_LABEL}")
        top.legend(loc="upper right", fontsize=7)
    else:
        top.plot(x, y, color="k", lw=0.8, label="ZMP")
    top.plot(x[~inside], y[~inside], "r.", ms=1.5)
    top.set_xlim(*_robust_limits(np.concatenate([x0, x1]), x))
    top.set_ylim(*_robust_limits(np.concatenate([y0, y1]), y))
    top.set_aspect("equal")
    top.set_xlabel("world x [m]")
    top.set_ylabel("world y [m]")
    top.set_title("top view: ZMP path and the support polygons' bounds")
    top.grid(alpha=0.3)
    _save(fig, out)
    return True
