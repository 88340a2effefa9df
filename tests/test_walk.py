"""The walk scenario end to end, as a user runs it: gait -> servo -> kinematics -> pendulum over
10 steps at 1 ms, the summary's reports, the plots and the animation, and CLI overrides of the
gait's parameters. The walking facts are checked against the gait's own parameters (the detailed
checks against the numpy DH chain live in test_gait.py, test_servo.py and test_pendulum.py). And
where the plots and the animation put the robot in the world: moved by the gait's waist.x and, in
the preview mode, waist.y (a result without waist.y still plots, unswayed)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from orchestrator.animate import animate_result
from orchestrator.plots import plot_result
from orchestrator.result_table import ResultTable
from orchestrator.stick_figure import LEGS, POINTS, StickData, StickFigure
from tests.cosim_helpers import dany


@pytest.fixture(scope="module")
def walk(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("walk")
    run = dany("run", "scenarios/walk.toml", "-o", out)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""  # every input is driven: no warnings
    return out / "walk.csv", run.stdout


def report(stdout: str, label: str) -> float:
    match = re.search(rf"  {re.escape(label)}: ([-0-9.e+]+)(%?) \(", stdout)
    assert match, stdout
    return float(match.group(1)) / (100 if match.group(2) else 1)


def test_the_walk_covers_ten_steps_of_the_default_length(walk: tuple[Path, str]) -> None:
    table = ResultTable(walk[0])
    assert table.time[-1] == pytest.approx(11.0)
    assert np.diff(table.time) == pytest.approx(0.001)
    # Over the ground: the first step puts one foot 0.04 m ahead, each later step lands 0.04 m ahead of
    # the other foot, and the 10th closes the feet, so both end side by side 9 x 0.04 m ahead.
    for leg in ("left", "right"):
        foot = table.columns[f"gait.target.{leg}.x"] + table.columns["gait.waist.x"]
        assert foot[-1] - foot[0] == pytest.approx(9 * 0.04, abs=1e-9)
    assert table.columns["gait.step_index"].max() >= 9
    assert table.columns["gait.done"][-1] == 1


def test_summary_reports_the_servo_tracking_bound(walk: tuple[Path, str]) -> None:
    table = ResultTable(walk[0])
    for leg in ("left", "right"):
        reported = report(walk[1], f"servo foot tracking, {leg}: largest distance from the gait's target [m]")
        actual = np.stack([table.columns[f"kinematics.{leg}.foot.{a}"] for a in "xyz"], axis=1)
        target = np.stack([table.columns[f"gait.target.{leg}.{a}"] for a in "xyz"], axis=1)
        assert reported == pytest.approx(np.linalg.norm(actual - target, axis=1).max(), rel=1e-5)
        assert 0 < reported < 0.02  # the servos follow within 2 cm
    tipping = report(walk[1], "time the required ankle torque leaves its toe/heel limits")
    assert tipping == pytest.approx(table.columns["pendulum.tipping"].mean(), abs=1e-4)


def test_pulses_stay_in_their_range_and_nothing_is_clamped(walk: tuple[Path, str]) -> None:
    table = ResultTable(walk[0])
    pulses = np.stack([v for k, v in table.columns.items() if k.startswith("servo.pulse.")])
    assert pulses.min() >= 553 and pulses.max() <= 2520  # HS-645MG range in robots/dany.toml
    assert report(walk[1], "commands clamped at a joint limit") == 0


def test_step_length_from_the_command_line(tmp_path: Path) -> None:
    run = dany("run", "scenarios/walk.toml", "-o", tmp_path, "--set", "gait.step_length=0.05", "--set", "gait.steps=4")
    assert run.returncode == 0, run.stderr
    table = ResultTable(tmp_path / "walk.csv")
    feet = {leg: table.columns[f"gait.target.{leg}.x"] + table.columns["gait.waist.x"] for leg in ("left", "right")}
    # 4 steps of 0.05 m: left 0 -> 0.05 -> 0.15, right 0 -> 0.10 -> 0.15 (the 4th step closes the feet)
    for foot in feet.values():
        assert foot[-1] - foot[0] == pytest.approx(3 * 0.05, abs=1e-9)
    assert table.time[-1] == pytest.approx(11.0)  # the scenario's stop time; the walk is over before it
    assert table.columns["gait.done"][-1] == 1


def test_plots_and_animation(walk: tuple[Path, str]) -> None:
    out = walk[0].parent
    plot = dany("plot", walk[0], "-o", out)
    assert plot.returncode == 0, plot.stderr
    for name in ("stick", "joints", "feet", "ankle_torque"):
        png = out / f"walk_{name}.png"
        assert f"{png}\n" in plot.stdout and png.read_bytes()[:4] == b"\x89PNG"
    gif = out / "walk.gif"
    anim = dany("animate", walk[0], "-o", gif, "--speed", "4")
    assert anim.returncode == 0, anim.stderr
    assert anim.stdout == f"{gif} (56 frames)\n"  # 11 s at 20 frames/s played 4x faster: t = 0, 0.2, ..., 11


def test_the_ankle_torque_plot_draws_every_row_and_its_centred_mean(walk: tuple[Path, str],
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    from orchestrator import plots

    table = ResultTable(walk[0])
    drawn: list = []
    monkeypatch.setattr(plots, "_save", lambda fig, out: drawn.append(fig))
    assert plots.plot_ankle_torque(table, walk[0].parent / "torque.png")
    lines = {line.get_label(): line for line in drawn[0].axes[0].get_lines()}
    need = table.columns["pendulum.tau_required"]
    np.testing.assert_array_equal(lines["tau_required, every row"].get_ydata(), need)
    # on the 1 ms rows the 51 ms centred mean is the mean of the 51 rows around each (away from the ends)
    expected = np.convolve(need, np.ones(51) / 51, mode="valid")
    np.testing.assert_allclose(np.asarray(lines["tau_required, 51 ms centred mean"].get_ydata())[25:-25], expected,
                               rtol=0, atol=1e-12)


# A hand-made result of three rows: the kinematics FMU's joint points (waist frame) of a robot
# standing on straight legs, the feet 0.36 m below the waist, and the gait's waist over the ground.
# The virtual robot's own waist.x / waist.y come first and are far off: the figure must take the
# gait's (the instance that records step_index).
WAIST_X = (0.0, 0.01, 0.02)
WAIST_Y = (0.0, 0.03, -0.05)
HEIGHTS = {"hip": 0.0, "knee": -0.18, "ankle": -0.29, "foot": -0.36}


def write_result(path: Path, waist_y: bool) -> Path:
    names = ["time", "robot.waist.x", "robot.waist.y", "gait.step_index", "gait.waist.x"]
    names += ["gait.waist.y"] * waist_y
    names += [f"kinematics.{leg}.{p}.{a}" for leg in LEGS for p in POINTS for a in "xyz"]
    rows = []
    for k in range(3):
        row = [0.001 * k, 5.0, 5.0, 0.0, WAIST_X[k]] + [WAIST_Y[k]] * waist_y
        for leg in LEGS:
            for p in POINTS:
                # the knee 1 cm ahead, the rest under the hip; the hips at y = +-0.06
                row += [0.01 if p == "knee" else 0.0, 0.06 if leg == "left" else -0.06, HEIGHTS[p]]
        rows.append(",".join(f"{v:.17g}" for v in row))
    path.write_text(",".join(f'"{n}"' for n in names) + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def drawn(table: ResultTable, view: str, row: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """What the stick figure's view draws at a row: each leg's line and the pelvis, as (h, v) data."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    figure = StickFigure(ax, StickData.from_table(table), view)
    figure.update(row)
    lines = {leg: figure.legs[leg].get_data() for leg in LEGS} | {"pelvis": figure.pelvis.get_data()}
    plt.close(fig)
    return {name: (np.asarray(h, float), np.asarray(v, float)) for name, (h, v) in lines.items()}


def test_the_stick_figure_stands_where_the_gaits_waist_is(tmp_path: Path) -> None:
    table = ResultTable(write_result(tmp_path / "swayed.csv", waist_y=True))
    data = StickData.from_table(table)
    # Row 1: waist at (0.01, 0.03) over the ground, the feet lifted by 0.36 onto z = 0.
    assert data.legs["left"][1] == pytest.approx(np.array(
        [[0.01, 0.09, 0.36], [0.02, 0.09, 0.18], [0.01, 0.09, 0.07], [0.01, 0.09, 0.0]]), abs=1e-12)
    assert data.legs["right"][2] == pytest.approx(np.array(
        [[0.02, -0.11, 0.36], [0.03, -0.11, 0.18], [0.02, -0.11, 0.07], [0.02, -0.11, 0.0]]), abs=1e-12)
    front, side = drawn(table, "front", 2), drawn(table, "side", 2)
    # Front view (y-z), row 2: waist.y = -0.05 moves every point sideways.
    assert front["left"][0] == pytest.approx([0.01] * 4, abs=1e-12)
    assert front["right"][0] == pytest.approx([-0.11] * 4, abs=1e-12)
    assert front["pelvis"][0] == pytest.approx([0.01, -0.11], abs=1e-12)
    assert front["left"][1] == pytest.approx([0.36, 0.18, 0.07, 0.0], abs=1e-12)
    # Side view (x-z), row 2: waist.x = 0.02 forward, no lateral coordinate.
    assert side["left"][0] == pytest.approx([0.02, 0.03, 0.02, 0.02], abs=1e-12)
    assert side["pelvis"][0] == pytest.approx([0.02, 0.02], abs=1e-12)
    out = tmp_path / "plots"
    assert {p.name for p in plot_result(table.path, out)} == {"swayed_stick.png", "swayed_feet.png"}
    assert animate_result(table.path, out / "swayed.gif", speed=0.02)[1] == 3  # t = 0, 1, 2 ms


def test_a_result_without_waist_y_plots_unswayed(tmp_path: Path) -> None:
    table = ResultTable(write_result(tmp_path / "old.csv", waist_y=False))
    data = StickData.from_table(table)
    for row in range(3):
        assert data.legs["left"][row, :, 1] == pytest.approx([0.06] * 4, abs=1e-12)
        assert data.legs["right"][row, :, 1] == pytest.approx([-0.06] * 4, abs=1e-12)
        assert data.legs["left"][row, :, 0] == pytest.approx(
            [WAIST_X[row], WAIST_X[row] + 0.01, WAIST_X[row], WAIST_X[row]], abs=1e-12)
    assert drawn(table, "front", 1)["pelvis"][0] == pytest.approx([0.06, -0.06], abs=1e-12)
    out = tmp_path / "plots"
    assert {p.name for p in plot_result(table.path, out)} == {"old_stick.png", "old_feet.png"}
    assert animate_result(table.path, out / "old.gif", speed=0.02)[1] == 3


def test_the_preview_walks_sway_is_drawn(tmp_path: Path) -> None:
    csv = tmp_path / "walk_preview.csv"
    run = dany("run", "scenarios/walk_preview.toml", "--stop", "1.5", "-o", csv)
    assert run.returncode == 0, run.stderr
    table = ResultTable(csv)
    sway = table.columns["gait.waist.y"]
    assert np.abs(sway).max() > 0.02  # the plan has moved the waist over the first support foot
    data = StickData.from_table(table)
    for leg in LEGS:
        for i, point in enumerate(POINTS):
            for a, axis in enumerate("xy"):
                expected = table.columns[f"kinematics.{leg}.{point}.{axis}"] + table.columns[f"gait.waist.{axis}"]
                assert data.legs[leg][:, i, a] == pytest.approx(expected, abs=1e-12)
    row = int(np.argmax(np.abs(sway)))
    hips = [table.columns[f"kinematics.{leg}.hip.y"][row] + sway[row] for leg in LEGS]
    assert drawn(table, "front", row)["pelvis"][0] == pytest.approx(hips, abs=1e-12)
    plot = dany("plot", csv, "-o", tmp_path)
    assert plot.returncode == 0, plot.stderr
    assert (tmp_path / "walk_preview_stick.png").read_bytes()[:4] == b"\x89PNG"
    anim = dany("animate", csv, "-o", tmp_path / "walk_preview.gif", "--speed", "4")
    assert anim.returncode == 0, anim.stderr
