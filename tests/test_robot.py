"""Robot description files: the default file's values (from the thesis and the issue), and one
clear error per kind of bad field, through the command line as a user meets it."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.errors import DanyError
from orchestrator.robot import load_robot
from tests.conftest import DEFAULT_ROBOT, ROOT

DEFAULT_TEXT = DEFAULT_ROBOT.read_text()


def test_default_robot_has_the_thesis_geometry_in_si() -> None:
    p = load_robot(DEFAULT_ROBOT).parameters
    assert p["robot.hip_offset"] == 0.06
    for leg in ("left", "right"):
        # Tables 3.3/3.4 in cm: a = 7, 11, 11, 7, 0; alpha = 90, 0, 0, 90, 0 degrees; d = 0.
        assert [p[f"robot.{leg}.dh[{i}].a"] for i in range(1, 6)] == [0.07, 0.11, 0.11, 0.07, 0.0]
        alphas = [p[f"robot.{leg}.dh[{i}].alpha"] for i in range(1, 6)]
        assert alphas == pytest.approx([math.pi / 2, 0, 0, math.pi / 2, 0], abs=1e-15)
        assert all(p[f"robot.{leg}.dh[{i}].d"] == 0.0 for i in range(1, 6))
        assert p[f"robot.{leg}.knee.min"] == pytest.approx(-130 * math.pi / 180)


def test_default_robot_weighs_about_one_and_a_half_kilograms() -> None:
    assert load_robot(DEFAULT_ROBOT).total_mass() == pytest.approx(1.5, abs=0.05)


def test_unit_strings_convert_to_si(tmp_path: Path) -> None:
    text = DEFAULT_TEXT.replace("hip_offset = 0.06 ", 'hip_offset = "60 mm" ').replace(
        "mass = 0.580 ", 'mass = "580 g" '
    )
    path = tmp_path / "r.toml"
    path.write_text(text)
    p = load_robot(path).parameters
    assert p["robot.hip_offset"] == pytest.approx(0.06)
    assert p["robot.waist.mass"] == pytest.approx(0.58)


BAD_CASES = [
    # (replace this, with that, expected error text)
    ("hip_offset = 0.06 ", 'hip_offset = "6 kg" ', "geometry.hip_offset: unit 'kg' is not a length unit"),
    ("hip_offset = 0.06 ", 'hip_offset = "six cm" ', "geometry.hip_offset: expected a length in m"),
    ("hip_offset = 0.06 ", "hip_offset = -0.06 ", "geometry.hip_offset: -0.06 is out of range (0, 0.5]"),
    ("hip_offset = 0.06 ", "hip_offset = true ", "geometry.hip_offset: expected a length in m"),
    ("hip_offset = 0.06 ", "hip_ofset = 0.06 ", "geometry.hip_ofset: unknown key (did you mean 'hip_offset'?)"),
    ("half_width = 0.04 ", "", "foot.half_width: missing"),
    ('joint = "knee",        a = 0.11', 'joint = "knee",        a = "11 deg"', "legs.left.dh[3].a: unit 'deg'"),
    ('joint = "knee",', 'joint = "kne",', "legs.left.dh[3].joint: expected 'knee'"),
    ('alpha = "90 deg", d = 0.0', 'alpha = "270 deg", d = 0.0', "legs.left.dh[1].alpha: 4.71239 is out of range"),
    ('knee =        ["-130 deg", "5 deg"]', 'knee = ["5 deg", "-130 deg"]', "legs.left.limits.knee: min 0.0872665"),
    ('knee =        ["-130 deg", "5 deg"]', 'knee = ["5 deg"]', "legs.left.limits.knee: expected an array of 2"),
    ("mass = 0.580 ", "mass = -1.0 ", "waist.mass: -1 is out of range [0, 50]"),
    ("com = [0.0, 0.0, 0.04]", "com = [0.0, 0.04]", "waist.com: expected an array of 3 items, got 2 items"),
    ('name = "Dany walker"', "name = 3", "name: expected a string, got int"),
    ('name = "Dany walker"', 'name = "Dany walker"\ncolour = "red"', "colour: unknown key"),
    ("[geometry]", "[geometry", "invalid TOML"),
]


@pytest.mark.parametrize(("old", "new", "message"), BAD_CASES)
def test_bad_field_is_a_one_line_error_naming_the_key(tmp_path: Path, old: str, new: str, message: str) -> None:
    assert old in DEFAULT_TEXT, old
    path = tmp_path / "bad.toml"
    path.write_text(DEFAULT_TEXT.replace(old, new, 1))
    with pytest.raises(DanyError) as err:
        load_robot(path)
    assert str(err.value).startswith(f"{path}: ")
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_command_line_check_exits_non_zero_without_traceback(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(DEFAULT_TEXT.replace("mass = 0.580 ", "mass = -1.0 "))
    run = subprocess.run(
        [sys.executable, "-m", "orchestrator.robot", str(path)], capture_output=True, text=True, cwd=ROOT
    )
    assert run.returncode == 2
    assert run.stderr == f"error: {path}: waist.mass: -1 is out of range [0, 50]\n"
    assert "Traceback" not in run.stderr


def test_missing_file_is_reported(tmp_path: Path) -> None:
    with pytest.raises(DanyError, match="cannot read robot file"):
        load_robot(tmp_path / "nope.toml")


def test_generated_cpp_lists_every_parameter_once() -> None:
    from orchestrator.robot import emit_cpp

    robot = load_robot(DEFAULT_ROBOT)
    text = emit_cpp(robot, "robots/dany.toml")
    for name in robot.parameters:
        assert text.count(f'{{"{name}", ') == 1
