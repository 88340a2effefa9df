"""The robot's own launch file against `dany emulate`: the 10-step balance walk through the real
byte protocols (SSC-32 and Maestro) on pseudo-terminals, the ZMP from the sensor node's frames,
compared with the lockstep walk_balance. Also: the emulator as a device on its own (queries
answered as the protocols say), and the launcher's e-stop when a node dies."""

from __future__ import annotations

import csv
import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import ROOT
from tests.hardware_helpers import gait_state, joint_command
from tests.lcm_helpers import HostCpu, Recorder, dany_process, private_url, realtime_checks

pytestmark = pytest.mark.usefixtures("lcm_multicast")

WALK = 23.0  # s: the 10 steps of 2 s, the start and the end


@pytest.fixture(scope="module")
def lockstep_inside(tmp_path_factory: pytest.TempPathFactory) -> float:
    out = tmp_path_factory.mktemp("walk_balance")
    subprocess.run([sys.executable, "-m", "orchestrator", "run", "scenarios/walk_balance.toml", "-o", str(out)],
                   cwd=ROOT, check=True, capture_output=True)
    with (out / "walk_balance.csv").open() as f:
        rows = list(csv.DictReader(f))
    return sum(float(r["robot.zmp_inside"]) for r in rows) / len(rows)


@pytest.mark.parametrize("protocol", ["ssc32", "maestro"])
def test_emulated_robot_walks_with_the_zmp_inside(protocol: str, lockstep_inside: float) -> None:
    """Where the host steals more than 5 % of the CPU time meanwhile (tests/lcm_helpers.HostCpu: here
    27 % stolen made the gait miss 40 % of its 1 ms ticks) the loop runs late: there it is only held
    to closing the loop (at least 75 % inside; open loop: 64 %) and the real-time checks skip."""
    url = private_url()
    recorder = Recorder(url)
    try:
        with HostCpu() as host:
            done = subprocess.run([sys.executable, "-m", "orchestrator", "launch", "launch/robot.toml", "--emulate",
                                   "--url", url, "--duration", str(WALK), "--set", f"servo_io.protocol={protocol}"],
                                  cwd=ROOT, capture_output=True, text=True, timeout=WALK + 60)
    finally:
        recorder.stop()
    assert done.returncode == 0, done.stderr[-2000:]
    assert "action=stop-all" not in done.stdout  # no node died
    truth = [m for m in recorder.decoded("EMULATED_ZMP") if m.valid]
    sensed = [m for m in recorder.decoded("ZMP") if m.valid]
    gait = recorder.decoded("GAIT_STATE")
    assert gait[-1].done and gait[-1].step_index >= 9  # all ten steps
    assert len(truth) > 0.9 * 20 / 0.02  # 50 Hz over the walk (the emulator catches up a stall)
    assert len(sensed) > 0.5 * 20 / 0.02
    inside = sum(m.inside for m in truth) / len(truth)
    inside_sensed = sum(m.inside for m in sensed) / len(sensed)
    print(f"{protocol}: ZMP inside {inside:.2%} (the virtual robot), {inside_sensed:.2%} (from the sensor frames); "
          f"lockstep walk_balance {lockstep_inside:.2%}; {host}")
    assert inside >= 0.75, host
    # the sensor node's ZMP is the virtual robot's, through counts, frames and the estimate
    # (the forces cannot put it outside the polygon: there it is the polygon's nearest point)
    errors = sorted(abs(a.ctrl_y - b.ctrl_y) for a, b in zip(sensed[50:], truth[50:], strict=False))
    assert errors[len(errors) // 2] < 0.01  # m: the two streams are sampled up to 20 ms apart
    realtime_checks(host, "the loop's quality in real time")
    assert len(sensed) > 0.9 * 20 / 0.02
    assert inside >= 0.99
    assert abs(inside - lockstep_inside) <= 0.01
    pulses = recorder.decoded("SERVO_PULSE")
    assert len(pulses) > 0.9 * 20 * 50  # a write per 20-ms slot


def _read(fd: int, n: int, timeout: float = 5.0) -> bytes:
    out = b""
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        if select.select([fd], [], [], 0.05)[0]:
            out += os.read(fd, n - len(out))
    return out


def test_emulated_ssc32_answers_queries_and_moves_in_time(tmp_path: Path) -> None:
    url = private_url()
    link = tmp_path / "servo"
    proc = dany_process("emulate", "--protocol", "ssc32", "--servo-link", link, "--board-link", tmp_path / "board",
                        "--url", url)
    try:
        deadline = time.monotonic() + 20
        while not link.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        fd = os.open(link, os.O_RDWR | os.O_NOCTTY)
        import tty

        tty.setraw(fd)
        os.write(fd, b"VER\r")
        assert _read(fd, 15) == b"SSC32-V2.50USB\r"
        os.write(fd, b"#2P1838T1000\r")  # the first move: from no pulse straight to 1838
        os.write(fd, b"QP2\r")
        assert _read(fd, 1) == bytes([183])
        os.write(fd, b"#2P1238T1000\r")  # 600 us over 1 s
        time.sleep(0.5)
        os.write(fd, b"Q\r")
        assert _read(fd, 1) == b"+"  # still moving
        os.write(fd, b"QP2\r")
        assert 150 <= _read(fd, 1)[0] <= 157  # half way: 1538 us +- 30 ms of timing
        time.sleep(0.7)
        os.write(fd, b"Q\rQP2\r")
        assert _read(fd, 2) == b"." + bytes([123])
        os.write(fd, b"#2P0\rQP2\r")  # relaxed: no pulse
        assert _read(fd, 1) == bytes([0])
        os.close(fd)
    finally:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert "servo-controller /dev/pts/" in out and "foot-board /dev/pts/" in out
    assert not link.exists()  # removed at exit


def test_a_dying_node_engages_the_estop_and_the_servos_go_safe(tmp_path: Path) -> None:
    url = private_url()
    recorder = Recorder(url)
    launch = tmp_path / "robot_min.toml"
    hardware = ROOT / "launch" / "hardware"
    launch.write_text(f"""
[launch]
status_interval = 0
[[node]]
name = "servo_io"
kind = "servo-io"
map = "{hardware / 'servo_io.toml'}"
set = ["report_positions=false"]
[[node]]
name = "zmp_sensor"
kind = "zmp-sensor"
map = "{hardware / 'zmp_sensor.toml'}"
on_exit = "restart"
""")
    proc = dany_process("launch", launch, "--emulate", "--url", url)
    try:
        recorder.wait_for("HEARTBEAT_zmp_sensor", lambda m: m.state == 1, timeout=30)
        recorder.publish("GAIT_STATE", gait_state((0, 0.06, -0.3), (0, -0.06, -0.3)))
        pose = [0.0, 0.3, -0.5, 0.0, 0.0, 0.0, 0.3, -0.5, 0.0, 0.0]
        for i in range(20):  # servo-io writes, the emulated robot powers on
            recorder.publish("JOINT_COMMAND", joint_command(pose, i))
            time.sleep(0.02)
        sensor_pid = int(next(line.split("pid=")[1].split()[0] for line in _lines(proc)
                              if line.startswith("start zmp_sensor")))
        os.kill(sensor_pid, signal.SIGKILL)
        stop = recorder.wait_for("ESTOP", lambda m: m.engaged, timeout=5)
        assert "zmp_sensor" in stop.reason and "SIGKILL" in stop.reason
        beat = recorder.wait_for("HEARTBEAT_servo_io", lambda m: "e-stop" in m.last_error, timeout=5)
        assert beat.state == 2
    finally:
        recorder.stop()
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=20)


_seen: dict[int, list[str]] = {}


def _lines(proc: subprocess.Popen[str]) -> list[str]:
    """The launcher's stdout lines so far (non-blocking)."""
    assert proc.stdout is not None
    lines = _seen.setdefault(proc.pid, [])
    fd = proc.stdout.fileno()
    os.set_blocking(fd, False)
    deadline = time.monotonic() + 5
    while not any(line.startswith("start zmp_sensor") for line in lines) and time.monotonic() < deadline:
        try:
            chunk = os.read(fd, 65536)
        except BlockingIOError:
            time.sleep(0.05)
            continue
        lines.extend(chunk.decode().splitlines())
    return lines


def test_emulated_board_faults_are_counted_by_the_reader(tmp_path: Path) -> None:
    """--drop and --corrupt (seeded): the sensor node drops exactly the damaged frames and keeps
    publishing the good ones."""
    url = private_url()
    board = tmp_path / "board"
    emulator = dany_process("emulate", "--servo-link", tmp_path / "servo", "--board-link", board, "--drop", "0.05",
                            "--corrupt", "0.05", "--seed", "3", "--url", url)
    recorder = Recorder(url)
    sensor = None
    try:
        deadline = time.monotonic() + 20
        while not board.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        stats = tmp_path / "zmp_sensor.json"
        sensor = dany_process("zmp-sensor", "launch/hardware/zmp_sensor.toml", "--url", url, "--set", f"port={board}",
                              "--stats", stats)
        recorder.wait_for("HEARTBEAT_zmp_sensor", lambda m: m.state == 1, timeout=20)
        time.sleep(3.0)
        sensor.send_signal(signal.SIGTERM)
        sensor.communicate(timeout=10)
    finally:
        recorder.stop()
        emulator.send_signal(signal.SIGTERM)
        _, err = emulator.communicate(timeout=10)
        if sensor is not None and sensor.poll() is None:
            sensor.kill()
    counts = json.loads(stats.read_text())
    bad = counts["bad_crc"] + counts["bad_length"] + counts["out_of_range"]
    print(f"board faults: {counts}")
    # about 300 frames in 3 s, 1 - 0.95^2 = 9.75 % of them damaged: each a frame lost (a gap in the
    # sequence numbers), and mostly a CRC or length error (a flipped sync bit is garbage only)
    lost = counts["seq_gaps"]
    assert counts["frames"] > 200
    assert 0.05 < lost / (counts["frames"] + lost) < 0.2
    assert 0.7 * lost <= bad <= lost + 2
    assert len(recorder.decoded("FOOT_FORCE")) >= counts["frames"] - 5
    assert "corrupted=" in err
