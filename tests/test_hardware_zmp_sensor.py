"""`dany zmp-sensor` on a pseudo-terminal: the test plays the foot-sensor board (frames built by
hand to docs/hardware.md's datasheet) and checks the newtons (robots/dany.toml's calibration),
the centre of pressure, the ZMP and the support polygon against hand computation; one test per
bad-frame class, recovery after garbage, the board's timeout and the fuzzy controller holding M
meanwhile; the tare and gain calibrations."""

from __future__ import annotations

import binascii
import json
import random
import shutil
import signal
import struct
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from orchestrator.robot import load_robot
from tests.conftest import DEFAULT_ROBOT, ROOT
from tests.hardware_helpers import Device, gait_state
from tests.lcm_helpers import Recorder, dany_process, private_url

pytestmark = pytest.mark.usefixtures("lcm_multicast")

CONFIG = ROOT / "launch/hardware/zmp_sensor.toml"
RUNNING, FAULT = 1, 2
# robots/dany.toml [foot_sensors]: counts at no load and N per count, left then right sole,
# each front_left, front_right, rear_left, rear_right
OFFSET = [212, 198, 205, 190, 201, 207, 195, 210]
GAIN = [0.0074, 0.0071, 0.0073, 0.0072, 0.0072, 0.0073, 0.0071, 0.0074]
TOE, HEEL, HALF_WIDTH = 0.05, 0.03, 0.04  # [foot]
LEFT, RIGHT = (0.0, 0.06, -0.3), (0.0, -0.06, -0.3)  # gait foot targets (the control frame)


def frame(seq: int, counts: list[int], length: int = 17) -> bytes:
    """A frame by the datasheet: A5 5A, length, seq, 8 x uint16 LE, CRC-16/CCITT-FALSE (LE) over
    length..counts; built here without the code under test (counts may be out of range)."""
    body = bytes([length, seq % 256]) + struct.pack("<8H", *counts)
    return b"\xa5\x5a" + body + binascii.crc_hqx(body, 0xFFFF).to_bytes(2, "little")


class Board:
    """Streams frames of `counts` at 100 Hz into the device end while `running`."""

    def __init__(self, device: Device) -> None:
        self.device, self.counts = device, list(OFFSET)
        self.running = threading.Event()
        self.stop = threading.Event()
        self.seq = 0
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self.stop.is_set():
            if self.running.is_set():
                self.device.write(frame(self.seq, self.counts))
                self.seq += 1
            next_t += 0.01
            time.sleep(max(0.0, next_t - time.monotonic()))

    def close(self) -> None:
        self.stop.set()
        self.thread.join()


class Sensor:
    def __init__(self, tmp: Path, config: Path = CONFIG, *extra: str) -> None:
        self.device = Device()
        self.url = private_url()
        self.recorder = Recorder(self.url)
        self.stats = tmp / "zmp_sensor.json"
        self.proc = dany_process("zmp-sensor", config, "--url", self.url, "--set", f"port={self.device.path}",
                                 "--stats", self.stats, *extra)
        # running once its port is open (bytes written before that are flushed by the open)
        self.recorder.wait_for("HEARTBEAT_zmp_sensor", lambda m: m.state == RUNNING, timeout=20)

    def stop(self) -> dict:
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.recorder.stop()
        self.device.close()
        return json.loads(self.stats.read_text()) if self.stats.exists() else {}


@pytest.fixture
def sensor(tmp_path: Path) -> Iterator[Sensor]:
    s = Sensor(tmp_path)
    try:
        yield s
    finally:
        if s.proc.poll() is None:
            s.stop()


def test_newtons_cop_and_zmp_are_the_hand_computed_values(sensor: Sensor) -> None:
    # the control frame in the world: moved by the gait's (waist_x, waist_y), a preview-mode sway
    waist_x, waist_y = 0.25, -0.03
    sensor.recorder.publish("GAIT_STATE", gait_state(LEFT, RIGHT, waist_x=waist_x, waist_y=waist_y))
    time.sleep(0.1)
    counts = [o + 300 for o in OFFSET[:4]] + OFFSET[4:]  # the left sole carries, the right is unloaded
    for seq in range(4):
        sensor.device.write(frame(seq, counts))
        time.sleep(0.01)
    force = sensor.recorder.wait_for("FOOT_FORCE")
    expected = [g * 300 for g in GAIN[:4]]  # 2.22, 2.13, 2.19, 2.16 N
    assert list(force.left) == pytest.approx(expected, abs=1e-12)
    assert list(force.right) == pytest.approx([0.0] * 4, abs=1e-12)
    assert force.total == pytest.approx(sum(expected), abs=1e-12)
    zmp = sensor.recorder.wait_for("ZMP", lambda m: m.valid)
    # the left sole: x in [-heel, toe] = [-0.03, 0.05], y in 0.06 -+ 0.04; corners FL, FR, RL, RR
    corners = [(TOE, 0.10), (TOE, 0.02), (-HEEL, 0.10), (-HEEL, 0.02)]
    f = sum(expected)
    x = sum(fi * c[0] for fi, c in zip(expected, corners, strict=True)) / f
    y = sum(fi * c[1] for fi, c in zip(expected, corners, strict=True)) / f
    assert x == pytest.approx(0.01, abs=1e-12)  # (2.22 + 2.13) * 0.05 - (2.19 + 2.16) * 0.03 = 0.087 N m
    assert (zmp.ctrl_x, zmp.ctrl_y) == pytest.approx((x, y), abs=1e-12)
    # y = (4.41 N * 0.10 m + 4.29 N * 0.02 m) / 8.70 N = 0.0605517...
    assert y == pytest.approx(0.5268 / 8.70, abs=1e-12)
    # world = ctrl + (waist_x, waist_y): x 0.01 + 0.25 = 0.26, y 0.0605517 - 0.03 = 0.0305517
    assert (zmp.world_x, zmp.world_y) == pytest.approx((0.26, 0.5268 / 8.70 - 0.03), abs=1e-12)
    assert (zmp.world_x, zmp.world_y) == pytest.approx((x + waist_x, y + waist_y), abs=1e-12)
    # only the left sole is in contact: the polygon is that sole, moved by (waist_x, waist_y) in the world:
    # x in [-0.03, 0.05] + 0.25, y in [0.02, 0.10] - 0.03
    assert (zmp.support_x_min, zmp.support_x_max) == pytest.approx((0.22, 0.30), abs=1e-12)
    assert (zmp.support_y_min, zmp.support_y_max) == pytest.approx((-0.01, 0.07), abs=1e-12)
    assert zmp.margin == pytest.approx(min(x + HEEL, TOE - x, 0.10 - y, y - 0.02), abs=1e-12)
    assert zmp.inside and zmp.valid and zmp.source == 3  # SOURCE_FOOT_SENSORS


def test_both_soles_in_contact_weight_their_centres(sensor: Sensor) -> None:
    sensor.recorder.publish("GAIT_STATE", gait_state(LEFT, RIGHT))
    time.sleep(0.1)
    # equal counts above offset on every sensor: each sole's CoP is its centre (0.01, +-0.06)
    rise = 200
    counts = [o + rise for o in OFFSET]
    for seq in range(4):
        sensor.device.write(frame(seq, counts))
        time.sleep(0.01)
    zmp = sensor.recorder.wait_for("ZMP", lambda m: m.valid)
    fl, fr = sum(GAIN[:4]) * rise, sum(GAIN[4:]) * rise
    assert zmp.ctrl_y == pytest.approx((fl * 0.06 - fr * 0.06) / (fl + fr), abs=1e-12)
    assert zmp.ctrl_x == pytest.approx(0.01, abs=1e-12)
    assert (zmp.support_y_min, zmp.support_y_max) == pytest.approx((-0.10, 0.10), abs=1e-12)  # the hull of both


BAD = {
    "garbage_bytes": b"\x00\x13hello",  # 7 bytes before a sync
    "bad_length": frame(1, OFFSET, length=16),
    "bad_crc": frame(1, OFFSET)[:-1] + bytes([frame(1, OFFSET)[-1] ^ 0x01]),
    "out_of_range": frame(1, [*OFFSET[:7], 5000]),  # a 12-bit ADC cannot read 5000
}


@pytest.mark.parametrize("kind", list(BAD))
def test_each_bad_frame_class_is_counted_and_dropped(tmp_path: Path, kind: str) -> None:
    s = Sensor(tmp_path)
    try:
        s.device.write(frame(0, OFFSET))
        s.recorder.wait_for("FOOT_FORCE")
        s.device.write(BAD[kind] + frame(2, OFFSET))
        s.recorder.wait_for("FOOT_FORCE", lambda m: m.seq == 1)  # the good frame after it still counts
        beat = s.recorder.wait_for("HEARTBEAT_zmp_sensor", lambda m: m.decode_errors >= 1)
        assert beat.decode_errors >= 1
    finally:
        stats = s.stop()
    assert stats["frames"] == 2
    assert stats[kind] == (7 if kind == "garbage_bytes" else 1)
    # after a wrong length the frame's end is unknown: its other 19 bytes are skipped hunting the sync
    garbage = {"garbage_bytes": 7, "bad_length": 19}.get(kind, 0)
    assert stats["garbage_bytes"] == garbage
    assert all(stats[k] == 0 for k in BAD if k not in (kind, "garbage_bytes"))


def test_recovers_every_frame_after_a_burst_of_garbage(sensor: Sensor) -> None:
    rng = random.Random(7)
    garbage = bytes(rng.randrange(256) for _ in range(3000)) + b"\xa5\x5a\x11"  # even a false sync at its end
    sensor.device.write(garbage)
    for seq in range(5):
        sensor.device.write(frame(seq, OFFSET))
        time.sleep(0.01)
    sensor.recorder.wait_for("FOOT_FORCE", lambda m: m.seq == 4)
    assert len(sensor.recorder.decoded("FOOT_FORCE")) == 5


def test_a_silent_board_invalidates_the_zmp_and_the_fuzzy_node_holds_m(tmp_path: Path) -> None:
    s = Sensor(tmp_path)
    fuzzy = dany_process("node", "launch/nodes/fuzzy.toml", "--url", s.url)
    board = Board(s.device)
    try:
        deadline = time.monotonic() + 20
        while not any(m.state == RUNNING for m in s.recorder.decoded("HEARTBEAT_fuzzy")):
            assert time.monotonic() < deadline, "the fuzzy node did not start"
            s.recorder.publish("GAIT_STATE", gait_state(LEFT, RIGHT, zmp_ref_y=0.0))  # its init input
            time.sleep(0.05)
        board.counts = [o + 300 for o in OFFSET[:4]] + OFFSET[4:]  # ZMP on the left sole: an error
        board.running.set()
        for _ in range(10):  # keep the gait's reference fresh (max_age 0.1 s)
            s.recorder.publish("GAIT_STATE", gait_state(LEFT, RIGHT, zmp_ref_y=0.0))
            time.sleep(0.05)
        moving = [m.M for m in s.recorder.decoded("BALANCE_COMMAND")]
        assert len(set(moving)) > 5  # the controller acts on the error
        board.running.clear()  # the board goes silent
        stopped = time.time_ns() // 1000
        invalid = s.recorder.wait_for("ZMP", lambda m: not m.valid and m.utime > stopped, timeout=2)
        assert not invalid.inside and invalid.source == 3
        beat = s.recorder.wait_for("HEARTBEAT_zmp_sensor", lambda m: m.state == FAULT and m.utime > stopped)
        assert "silent" in beat.last_error
        delay = (invalid.utime - stopped) / 1e6
        print(f"board timeout: zmp_t invalid {delay:.3f} s after the last frame (timeout 0.05 s)")
        assert 0.03 < delay < 0.2
        n = len(s.recorder.decoded("BALANCE_COMMAND"))
        for _ in range(6):
            s.recorder.publish("GAIT_STATE", gait_state(LEFT, RIGHT, zmp_ref_y=0.0))
            time.sleep(0.05)
        held = [m.M for m in s.recorder.decoded("BALANCE_COMMAND")[n:]]
        assert len(held) >= 10 and len(set(held)) == 1  # published on, M unchanged
        board.running.set()  # back
        s.recorder.wait_for("HEARTBEAT_zmp_sensor", lambda m: m.state == RUNNING and m.utime > beat.utime)
        time.sleep(0.2)
        assert len({m.M for m in s.recorder.decoded("BALANCE_COMMAND")[n + len(held):]}) > 3
    finally:
        board.close()
        fuzzy.send_signal(signal.SIGTERM)
        fuzzy.communicate(timeout=10)
        s.stop()


def _calibration_config(tmp_path: Path) -> Path:
    robot = tmp_path / "robot.toml"
    shutil.copy(DEFAULT_ROBOT, robot)
    config = tmp_path / "zmp_sensor.toml"
    config.write_text(f'robot = "{robot}"\nport = "/dev/null"\n')
    return config


def _run_calibration(tmp_path: Path, counts: list[int], *args: str) -> subprocess.CompletedProcess[str]:
    config = _calibration_config(tmp_path)
    device = Device()
    board = Board(device)
    board.counts = counts
    board.running.set()
    try:
        proc = dany_process("zmp-sensor", config, "--set", f"port={device.path}", "--seconds", "0.5", *args)
        out, err = proc.communicate(timeout=30)
    finally:
        board.close()
        device.close()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def test_tare_writes_the_mean_counts_as_offsets(tmp_path: Path) -> None:
    counts = [300, 310, 320, 330, 340, 350, 360, 370]
    done = _run_calibration(tmp_path, counts, "--tare", "--write")
    assert done.returncode == 0, done.stderr
    sensors = load_robot(tmp_path / "robot.toml").foot_sensors
    assert sensors is not None and list(sensors.offset) == counts
    assert list(sensors.gain) == GAIN  # untouched
    text = (tmp_path / "robot.toml").read_text()
    assert "# The foot-sensor board" in text  # the comments stay


def test_gain_from_a_known_weight(tmp_path: Path) -> None:
    counts = list(OFFSET)
    counts[5] += 400  # 200 g on the right front_right sensor
    done = _run_calibration(tmp_path, counts, "--gain", "right.front_right=200g", "--write")
    assert done.returncode == 0, done.stderr
    sensors = load_robot(tmp_path / "robot.toml").foot_sensors
    assert sensors is not None
    assert sensors.gain[5] == pytest.approx(0.2 * 9.80665 / 400, rel=1e-5)  # m g / counts
    assert [g for i, g in enumerate(sensors.gain) if i != 5] == [g for i, g in enumerate(GAIN) if i != 5]


def test_calibration_errors_are_one_line(tmp_path: Path) -> None:
    done = _run_calibration(tmp_path, list(OFFSET), "--gain", "left.front_middle=200g")
    assert done.returncode == 2
    assert done.stderr.strip().startswith("error: --gain left.front_middle: expected a sensor as LEG.CORNER")
    done = _run_calibration(tmp_path, list(OFFSET), "--gain", "left.front_left=200g")  # nothing on it
    assert done.returncode == 2 and "is the weight on it" in done.stderr
