"""`dany servo-io` on a pseudo-terminal: the bytes a servo controller receives, checked against
the SSC-32 and Maestro protocol documents with pulses computed by hand from robots/dany.toml's
[servos] calibration; limits, NaN, the rate limit, the watchdog, the e-stop, SIGTERM, a vanished
port. Real LCM traffic on loopback multicast (a UDP port per test)."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.hardware_helpers import Device, estop, heartbeats, joint_command
from tests.lcm_helpers import Recorder, dany_process, private_url

pytestmark = pytest.mark.usefixtures("lcm_multicast")

CONFIG = "launch/hardware/servo_io.toml"
RUNNING, FAULT = 1, 2

# A pose in joint_command_t's order (left hip_roll .. ankle_roll, then right): hip pitch 0.3 rad,
# knee -0.5 rad on both legs. By hand from [servos] (572.09 us/rad, right leg mirrored, rounding
# half away from zero): hip pitch 1500 +- 171.627 -> 1672 / 1328; knee 2124 - 286.045 -> 1838
# (left), 876 + 286.045 -> 1162 (right); every other joint at its 1500 us neutral.
POSE = [0.0, 0.3, -0.5, 0.0, 0.0, 0.0, 0.3, -0.5, 0.0, 0.0]
SSC32_POSE = b"#0P1500#1P1672#2P1838#3P1500#4P1500#6P1500#7P1328#8P1162#9P1500#10P1500T20\r"
SSC32_RELAX = b"#0P0#1P0#2P0#3P0#4P0#6P0#7P0#8P0#9P0#10P0\r"
# Maestro targets in quarter-us, as 7-bit low and high bytes: 1500 us = 6000 = 0x70 0x2E,
# 1672 us = 6688 = 0x20 0x34, 1838 us = 7352 = 0x38 0x39, 1328 us = 5312 = 0x40 0x29,
# 1162 us = 4648 = 0x28 0x24. Channels 0-4 and 6-10: two Set Multiple Targets (0x9F, count, first).
LEFT = bytes([0x70, 0x2E, 0x20, 0x34, 0x38, 0x39, 0x70, 0x2E, 0x70, 0x2E])
RIGHT = bytes([0x70, 0x2E, 0x40, 0x29, 0x28, 0x24, 0x70, 0x2E, 0x70, 0x2E])
MAESTRO_POSE = bytes([0x9F, 5, 0]) + LEFT + bytes([0x9F, 5, 6]) + RIGHT
# The Pololu form: 0xAA, device number 12, the command with its high bit cleared (0x9F -> 0x1F).
POLOLU_POSE = bytes([0xAA, 12, 0x1F, 5, 0]) + LEFT + bytes([0xAA, 12, 0x1F, 5, 6]) + RIGHT
# One Set Target (0x84, channel, low, high) per joint.
PAIRS = [LEFT[i:i + 2] for i in range(0, 10, 2)] + [RIGHT[i:i + 2] for i in range(0, 10, 2)]
MAESTRO_SINGLE = b"".join(bytes([0x84, ch]) + pair for ch, pair in zip((0, 1, 2, 3, 4, 6, 7, 8, 9, 10), PAIRS,
                                                                        strict=True))


class Driver:
    """A servo-io process on a fresh pty and LCM port, with a recorder of its traffic."""

    def __init__(self, tmp: Path, *settings: str, port: str | None = None) -> None:
        self.device = Device()
        self.url = private_url()
        self.recorder = Recorder(self.url)
        self.stats = tmp / "servo_io.json"
        args = ["--set", f"port={port or self.device.path}", "--set", "max_speed=1000",
                "--set", "report_positions=false"]
        for s in settings:
            args += ["--set", s]
        self.proc = dany_process("servo-io", CONFIG, "--url", self.url, "--stats", self.stats, *args)
        self.seq = 0

    def wait_running(self) -> None:
        self.recorder.wait_for("HEARTBEAT_servo_io", lambda m: m.state == RUNNING, timeout=20)

    def command(self, position: list[float]) -> float:
        """Publish a joint command; its publication time (monotonic)."""
        self.seq += 1
        t = time.monotonic()
        self.recorder.publish("JOINT_COMMAND", joint_command(position, self.seq))
        return t

    def stop(self) -> tuple[int, str]:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            _, err = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        self.recorder.stop()
        self.device.close()
        return self.proc.returncode, err


@pytest.fixture
def driver(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Driver]:
    d = Driver(tmp_path, *getattr(request, "param", ()))
    try:
        d.wait_running()
        yield d
    finally:
        d.stop()


def test_ssc32_group_move_is_the_hand_computed_bytes(driver: Driver) -> None:
    driver.command(POSE)
    assert driver.device.read_until(b"\r")[0] == SSC32_POSE
    pulses = driver.recorder.wait_for("SERVO_PULSE").pulse  # exactly what was written
    assert list(pulses) == [1500, 1672, 1838, 1500, 1500, 1500, 1328, 1162, 1500, 1500]


def test_limits_and_non_finite_commands_never_leave_the_safe_range(driver: Driver) -> None:
    driver.command(POSE)
    driver.device.read_until(b"\r")
    time.sleep(0.05)  # the next write slot
    # knees beyond their +5 deg limit: 5 deg = 0.0873 rad = 49.92 us, kept inside the limit: 49 us
    # -> 2124 + 49 = 2173 (left), 876 - 49 = 827 (right). NaN and +inf on the hip pitches are
    # rejected: those joints keep their last safe angle (1672 / 1328).
    cmd = list(POSE)
    cmd[2] = cmd[7] = 1.0
    cmd[1], cmd[6] = math.nan, math.inf
    driver.command(cmd)
    assert driver.device.read_until(b"\r")[0] == (
        b"#0P1500#1P1672#2P2173#3P1500#4P1500#6P1500#7P1328#8P827#9P1500#10P1500T20\r")


@pytest.mark.parametrize(("settings", "expected"), [
    (("protocol=maestro",), MAESTRO_POSE),
    (("protocol=pololu",), POLOLU_POSE),
    (("protocol=maestro", "multiple_targets=false"), MAESTRO_SINGLE),
], ids=["compact-multiple", "pololu-form", "compact-single"])
def test_maestro_bytes_are_the_hand_computed_bytes(tmp_path: Path, settings: tuple[str, ...], expected: bytes) -> None:
    d = Driver(tmp_path, *settings)
    try:
        d.wait_running()
        d.command(POSE)
        assert d.device.read_count(len(expected))[0] == expected
    finally:
        d.stop()


def test_ssc32_position_report_becomes_joint_state(tmp_path: Path) -> None:
    d = Driver(tmp_path, "report_positions=true")
    try:
        d.wait_running()
        d.command(POSE)
        assert d.device.read_until(b"\r")[0] == SSC32_POSE
        assert d.device.read_until(b"\r")[0] == b"QP0QP1QP2QP3QP4QP6QP7QP8QP9QP10\r"
        d.device.write(bytes([150, 167, 183, 150, 150, 150, 132, 116, 150, 150]))  # pulse / 10 per channel
        state = d.recorder.wait_for("JOINT_STATE")
        # angle = direction * (pulse - neutral) / 572.09: 1670 -> 0.29716, 1830 -> -0.51391 (left);
        # 1320 -> +0.31464, 1160 -> -0.49643 (right, mirrored)
        assert state.position_valid
        assert state.position[1] == pytest.approx(170 / 572.09, abs=1e-12)
        assert state.position[2] == pytest.approx(-294 / 572.09, abs=1e-12)
        assert state.position[6] == pytest.approx(180 / 572.09, abs=1e-12)
        assert state.position[7] == pytest.approx(-284 / 572.09, abs=1e-12)
        assert state.position[0] == 0.0
    finally:
        d.stop()


def test_maestro_position_report_becomes_joint_state(tmp_path: Path) -> None:
    d = Driver(tmp_path, "report_positions=true", "protocol=maestro")
    try:
        d.wait_running()
        d.command(POSE)
        d.device.read_count(len(MAESTRO_POSE))
        queries = d.device.read_count(20)[0]
        assert queries == b"".join(bytes([0x90, ch]) for ch in (0, 1, 2, 3, 4, 6, 7, 8, 9, 10))
        # Get Position answers a little-endian quarter-us count: 6700 = 1675 us on left hip pitch
        replies = [6000, 6700, 7352, 6000, 6000, 6000, 5312, 4648, 6000, 0]  # right ankle roll relaxed: 0
        d.device.write(b"".join(q.to_bytes(2, "little") for q in replies))
        state = d.recorder.wait_for("JOINT_STATE")
        assert state.position[1] == pytest.approx(175 / 572.09, abs=1e-12)
        assert math.isnan(state.position[9]) and not state.position_valid
    finally:
        d.stop()


def test_watchdog_holds_the_pose_within_100_ms_of_the_last_command(driver: Driver) -> None:
    last = driver.command(POSE)
    driver.device.read_until(b"\r")
    data, at = driver.device.read_until(b"\r", timeout=2)
    assert data == SSC32_POSE  # hold: the last safe pose once more
    delay = at - last
    print(f"watchdog: safe action on the wire {delay * 1000:.1f} ms after the last command (watchdog 100 ms)")
    assert 0.09 <= delay < 0.25
    beat = driver.recorder.wait_for("HEARTBEAT_servo_io", lambda m: m.state == FAULT)
    assert "watchdog" in beat.last_error
    assert driver.device.quiet(0.3) == b""  # and nothing more until a command comes
    driver.command(POSE)
    assert driver.device.read_until(b"\r")[0] == SSC32_POSE
    driver.recorder.wait_for("HEARTBEAT_servo_io", lambda m: m.state == RUNNING and m.utime > beat.utime)


@pytest.mark.parametrize("driver", [("safe_action=relax",)], indirect=True)
def test_watchdog_relaxes_when_so_configured(driver: Driver) -> None:
    driver.command(POSE)
    driver.device.read_until(b"\r")
    assert driver.device.read_until(b"\r", timeout=2)[0] == SSC32_RELAX


def test_estop_takes_the_safe_action_and_drops_commands_until_released(driver: Driver) -> None:
    driver.command(POSE)
    driver.device.read_until(b"\r")
    t = time.monotonic()
    driver.recorder.publish("ESTOP", estop(True, "test"))
    data, at = driver.device.read_until(b"\r", timeout=2)
    print(f"e-stop: safe action on the wire {(at - t) * 1000:.1f} ms after the e-stop")
    assert data == SSC32_POSE and at - t < 0.1
    for _ in range(15):
        driver.command(POSE)
        time.sleep(0.02)
    assert driver.device.quiet(0.1) == b""  # dropped while engaged
    beat = driver.recorder.wait_for("HEARTBEAT_servo_io", lambda m: "e-stop" in m.last_error)
    assert beat.state == FAULT
    driver.recorder.publish("ESTOP", estop(False))
    time.sleep(0.05)
    driver.command(POSE)
    assert driver.device.read_until(b"\r")[0] == SSC32_POSE


@pytest.mark.parametrize("driver", [("safe_action=relax",)], indirect=True)
def test_sigterm_relaxes_then_exits_cleanly(driver: Driver) -> None:
    driver.command(POSE)
    driver.device.read_until(b"\r")
    driver.proc.send_signal(signal.SIGTERM)
    assert driver.device.read_until(b"\r", timeout=2)[0] == SSC32_RELAX
    assert driver.proc.wait(timeout=5) == 0


def test_rate_limit_bounds_every_write(tmp_path: Path) -> None:
    d = Driver(tmp_path, "max_speed=0.5")
    try:
        d.wait_running()
        d.command(POSE)  # the first pose is taken as it is
        d.device.read_until(b"\r")
        far = list(POSE)
        far[2] = -1.5  # 1 rad further: 572 us
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            d.command(far)
            d.device.buffer += d.device.quiet(0.02)
        d.device.buffer += d.device.quiet(0.05)
        writes = [int(line.split(b"#2P")[1].split(b"#")[0]) for line in bytes(d.device.buffer).split(b"\r")[:-1]]
        pulses = [1838, *writes]
        assert len(writes) >= 10
        steps = [a - b for a, b in zip(pulses, pulses[1:], strict=False)]
        # 0.5 rad/s at 572.09 us/rad over each 20-ms slot: about 5.7 us per write, never a jump
        assert all(0 <= s <= 0.5 * 572.09 * 0.06 + 1 for s in steps), steps
        assert 0.5 * 572.09 * 0.3 < pulses[0] - pulses[-1] < 0.5 * 572.09 * 0.8
    finally:
        d.stop()


def test_vanished_port_faults_and_reopens(tmp_path: Path) -> None:
    link = tmp_path / "ttyDANY"
    first = Device()
    link.symlink_to(first.path)
    d = Driver(tmp_path, port=str(link))
    try:
        d.wait_running()
        d.command(POSE)
        assert first.read_until(b"\r")[0] == SSC32_POSE
        first.close()  # unplugged: the pty is gone, and so is its name
        link.unlink()
        for _ in range(5):
            d.command(POSE)
            time.sleep(0.02)
        beat = d.recorder.wait_for("HEARTBEAT_servo_io", lambda m: m.state == FAULT and "serial error" in m.last_error)
        assert beat.decode_errors >= 1
        for _ in range(5):  # while the port is away: dropped and counted
            d.command(POSE)
            time.sleep(0.02)
        time.sleep(0.3)  # let the node take them while the port is still away, even on a loaded machine
        second = Device()  # plugged in again
        link.symlink_to(second.path)
        d.recorder.wait_for("HEARTBEAT_servo_io", lambda m: m.state == RUNNING and m.utime > beat.utime, timeout=10)
        time.sleep(0.05)
        d.command(POSE)
        assert second.read_until(b"\r")[0] == SSC32_POSE
        second.close()
    finally:
        code, err = d.stop()
    assert code == 0
    stats = json.loads(d.stats.read_text())
    assert stats["serial_errors"] >= 1 and stats["dropped"] >= 1


def test_undecodable_commands_are_counted_and_write_nothing(driver: Driver) -> None:
    driver.recorder.publish("JOINT_COMMAND", b"not a joint_command_t")
    driver.recorder.publish("JOINT_COMMAND", joint_command(POSE)[:-3])  # truncated
    assert driver.device.quiet(0.3) == b""
    driver.recorder.wait_for("HEARTBEAT_servo_io", lambda m: m.decode_errors >= 2)
    assert heartbeats(driver.recorder, "servo_io")[-1].steps == 0


def test_bad_config_is_one_line(tmp_path: Path) -> None:
    proc = dany_process("servo-io", CONFIG, "--set", "protocol=ssc33")
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 2
    assert err.strip() == (f"error: {CONFIG}: protocol: unknown protocol 'ssc33' (did you mean 'ssc32'?) "
                           "(expected one of: ssc32, maestro, pololu)")
