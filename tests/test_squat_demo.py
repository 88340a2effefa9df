"""The demo scenario end to end: the CLI runs the real kinematics FMU over the squat table and
writes the CSV and the stick-figure PNG. Foot heights are checked against hand-derived values."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT


@pytest.fixture(scope="module")
def squat_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("squat")
    run = subprocess.run(
        [sys.executable, "-m", "orchestrator", "run", "scenarios/squat.toml", "-o", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr
    assert str(out / "squat.csv") in run.stdout
    return out


def read_rows(path: Path) -> tuple[list[str], list[list[float]]]:
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        return header, [[float(v) for v in row] for row in reader]


def test_squat_csv_follows_the_hand_derived_foot_heights(squat_run: Path) -> None:
    header, rows = read_rows(squat_run / "squat.csv")
    assert header[0] == "time"
    col = {name: i for i, name in enumerate(header)}
    times = [r[0] for r in rows]
    assert times[0] == 0.0 and times[-1] == pytest.approx(4.0)
    # Deepest point, t = 2 s: hip_pitch = 0.6, knee = -1.2, ankle_pitch = 0.6 rad. The pitch chain
    # then reaches a1 + a4 + a2 cos(0.6) + a3 cos(-0.6) straight down and nothing forward.
    deep = rows[times.index(2.0)]
    depth = 0.07 + 0.07 + 0.22 * math.cos(0.6)
    for leg, y in (("left", 0.06), ("right", -0.06)):
        assert deep[col[f"kinematics.{leg}.knee"]] == pytest.approx(-1.2, abs=1e-9)
        assert deep[col[f"kinematics.{leg}.foot.z"]] == pytest.approx(-depth, abs=1e-9)
        assert deep[col[f"kinematics.{leg}.foot.x"]] == pytest.approx(0.0, abs=1e-9)
        assert deep[col[f"kinematics.{leg}.foot.y"]] == pytest.approx(y, abs=1e-9)
        # The knee points forward: a2 sin(0.6) ahead of the hip.
        assert deep[col[f"kinematics.{leg}.knee.x"]] == pytest.approx(0.11 * math.sin(0.6), abs=1e-9)
        # Standing straight at the start and at the end.
        for row in (rows[0], rows[-1]):
            assert row[col[f"kinematics.{leg}.foot.z"]] == pytest.approx(-0.36, abs=1e-9)


def test_squat_stick_figure_is_written(squat_run: Path) -> None:
    plot = subprocess.run(
        [sys.executable, "-m", "orchestrator", "plot", str(squat_run / "squat.csv"), "-o", str(squat_run)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert plot.returncode == 0, plot.stderr
    png = squat_run / "squat_stick.png"
    assert str(png) in plot.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000


def test_squat_animation_has_one_frame_per_twentieth_of_a_second(squat_run: Path) -> None:
    from PIL import Image

    gif = squat_run / "squat.gif"
    run = subprocess.run(
        [sys.executable, "-m", "orchestrator", "animate", str(squat_run / "squat.csv"), "-o", str(gif)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout == f"{gif} (81 frames)\n"  # t = 0, 0.05, ..., 4 s
    with Image.open(gif) as image:
        assert image.n_frames == 81
        first = image.convert("RGB").getcolors(1 << 16)
        image.seek(40)
        middle = image.convert("RGB").getcolors(1 << 16)
    assert first != middle  # the figure moves


def test_animation_refuses_a_non_gif_output(squat_run: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "orchestrator", "animate", str(squat_run / "squat.csv"), "-o", str(squat_run / "x.mp4")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert run.returncode == 2
    assert run.stderr.startswith("error: ") and "GIF" in run.stderr and "Traceback" not in run.stderr
