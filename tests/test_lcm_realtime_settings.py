"""What the processes of hardware mode ask of the machine for real time: with `--realtime`,
SCHED_FIFO at the priorities docs/lcm.md gives (the emulator 46, the hardware drivers 44, a
periodic FMU node 42, a triggered one 40), read back from the running processes; and
the udpm receive buffer every process asks for (its effect: test_lcm_node.py's stalled node)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from orchestrator.lcm.launch import node_command
from orchestrator.lcm.launch_file import NodeSpec
from orchestrator.lcm.receive_buffer import with_receive_buffer
from tests.conftest import ROOT
from tests.hardware_helpers import Device
from tests.lcm_helpers import Recorder, dany_process, private_url

pytestmark = pytest.mark.usefixtures("lcm_multicast")

RMEM_MAX = int(Path("/proc/sys/net/core/rmem_max").read_text())
BUFFER = min(RMEM_MAX, 16 << 20)


def test_receive_buffer_goes_into_udpm_urls_only() -> None:
    assert with_receive_buffer("udpm://239.255.76.67:7667?ttl=0") == f"udpm://239.255.76.67:7667?ttl=0&recv_buf_size={BUFFER}"
    assert with_receive_buffer("udpm://239.255.76.67:7667") == f"udpm://239.255.76.67:7667?recv_buf_size={BUFFER}"
    given = "udpm://239.255.76.67:7667?recv_buf_size=100000&ttl=0"
    assert with_receive_buffer(given) == given  # the URL's own choice stands
    assert with_receive_buffer("memq://") == "memq://"
    assert with_receive_buffer("file:///tmp/x.lcmlog?mode=w") == "file:///tmp/x.lcmlog?mode=w"


def test_the_launcher_gives_the_emulator_realtime() -> None:
    spec = NodeSpec("emulate", ROOT / "launch" / "robot.toml", "stop", 0, ("--protocol", "ssc32"), "--emulate",
                    "emulate")
    assert "--realtime" in node_command(spec, "udpm://239.255.76.67:7667?ttl=0", None, realtime=True)
    assert "--realtime" not in node_command(spec, "udpm://239.255.76.67:7667?ttl=0", None, realtime=False)


def fifo_permitted() -> bool:
    probe = subprocess.run([sys.executable, "-c", "import os; os.sched_setscheduler(0, os.SCHED_FIFO, "
                            "os.sched_param(1))"], capture_output=True)
    return probe.returncode == 0


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[dict[str, subprocess.Popen[str]]]:
    """servo-io and zmp-sensor on ptys, two emulators and two FMU nodes, with --realtime but for `plain`."""
    url = private_url()
    servo, board = Device(), Device()
    recorder = Recorder(url)
    procs = {
        "servo_io": dany_process("servo-io", "launch/hardware/servo_io.toml", "--url", url, "--realtime",
                                 "--set", f"port={servo.path}"),
        "zmp_sensor": dany_process("zmp-sensor", "launch/hardware/zmp_sensor.toml", "--url", url, "--realtime",
                                   "--set", f"port={board.path}"),
        "emulate": dany_process("emulate", "--url", url, "--realtime", "--servo-link", tmp_path / "servo",
                                "--board-link", tmp_path / "board"),
        "gait": dany_process("node", "launch/nodes/gait.toml", "--url", url, "--realtime"),  # periodic
        "fuzzy": dany_process("node", "launch/nodes/fuzzy.toml", "--url", url, "--realtime"),  # ZMP-triggered
        "plain": dany_process("emulate", "--url", url, "--name", "plain", "--servo-link", tmp_path / "servo2",
                              "--board-link", tmp_path / "board2"),
    }
    try:
        for name in procs:  # each heartbeats once it runs its loop
            recorder.wait_for(f"HEARTBEAT_{name}", timeout=30)
        yield procs
    finally:
        recorder.stop()
        for p in procs.values():
            p.send_signal(signal.SIGTERM)
        for p in procs.values():
            try:
                p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.communicate()
        servo.close()
        board.close()


def test_hardware_processes_run_at_their_priorities(processes: dict[str, subprocess.Popen[str]]) -> None:
    if not fifo_permitted():
        pytest.skip("SCHED_FIFO needs root or CAP_SYS_NICE here")
    for name, priority in {"servo_io": 44, "zmp_sensor": 44, "emulate": 46, "gait": 42, "fuzzy": 40}.items():
        pid = processes[name].pid
        assert os.sched_getscheduler(pid) == os.SCHED_FIFO, name
        assert os.sched_getparam(pid).sched_priority == priority, name
    assert os.sched_getscheduler(processes["plain"].pid) == os.SCHED_OTHER  # without --realtime
