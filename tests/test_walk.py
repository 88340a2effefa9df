"""The walk scenario end to end, as a user runs it: gait -> servo -> kinematics -> pendulum over
10 steps at 1 ms, the summary's reports, the plots and the animation, and CLI overrides of the
gait's parameters. The walking facts are checked against the gait's own parameters (the detailed
checks against the numpy DH chain live in test_gait.py, test_servo.py and test_pendulum.py)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from orchestrator.result_table import ResultTable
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
