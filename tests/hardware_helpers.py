"""Helpers for the hardware tests: a pseudo-terminal the test plays the device on, and message
builders. The bytes read back from the pty are what a real controller would receive."""

from __future__ import annotations

import contextlib
import os
import select
import time
import tty
from typing import Any

# Imported here, not on the first call: that import takes ~0.1 s, which a test timing the e-stop
# against the 0.1 s watchdog would count (and the watchdog would fire first).
from orchestrator.hardware.estop import estop_message


class Device:
    """The device end of a pty pair: the process under test opens `path` as its serial port."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.master)
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self.buffer = bytearray()

    def read(self, timeout: float) -> bytes:
        """Whatever arrives within `timeout` s (returns as soon as something came)."""
        if select.select([self.master], [], [], timeout)[0]:
            try:
                return os.read(self.master, 65536)
            except OSError:
                return b""
        return b""

    def read_until(self, end: bytes, timeout: float = 5.0) -> tuple[bytes, float]:
        """The bytes up to and including the first `end`, and the time the last of them arrived."""
        deadline = time.monotonic() + timeout
        while end not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no {end!r} within {timeout} s; got {bytes(self.buffer)!r}")
            self.buffer += self.read(left)
        i = self.buffer.index(end) + len(end)
        out, self.buffer = bytes(self.buffer[:i]), self.buffer[i:]
        return out, time.monotonic()

    def read_count(self, n: int, timeout: float = 5.0) -> tuple[bytes, float]:
        deadline = time.monotonic() + timeout
        while len(self.buffer) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"{n} bytes not within {timeout} s; got {bytes(self.buffer)!r}")
            self.buffer += self.read(left)
        out, self.buffer = bytes(self.buffer[:n]), self.buffer[n:]
        return out, time.monotonic()

    def quiet(self, seconds: float) -> bytes:
        """Everything that arrives within `seconds` (to check that nothing does)."""
        end = time.monotonic() + seconds
        got = bytearray(self.buffer)
        self.buffer.clear()
        while (left := end - time.monotonic()) > 0:
            got += self.read(left)
        return bytes(got)

    def write(self, data: bytes) -> None:
        os.write(self.master, data)

    def close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


def joint_command(position: list[float], seq: int = 0) -> bytes:
    from orchestrator.lcm.types import package

    msg = package().joint_command_t()
    msg.utime = msg.source_utime = time.time_ns() // 1000
    msg.seq = seq
    msg.position = list(position)
    msg.velocity = [0.0] * 10
    return msg.encode()


def estop(engaged: bool, reason: str = "test") -> bytes:
    return estop_message(engaged, reason)


def gait_state(left: tuple[float, float, float], right: tuple[float, float, float], waist_x: float = 0.0,
               waist_y: float = 0.0, phase: int = 0, support_leg: int = 1, zmp_ref_y: float = 0.0) -> bytes:
    from orchestrator.lcm.types import package

    msg = package().gait_state_t()
    msg.utime = msg.source_utime = time.time_ns() // 1000
    msg.phase, msg.support_leg = phase, support_leg
    msg.left_target, msg.right_target = list(left), list(right)
    msg.waist_x, msg.waist_y, msg.zmp_ref_x, msg.zmp_ref_y = waist_x, waist_y, 0.0, zmp_ref_y
    return msg.encode()


def heartbeats(recorder: Any, name: str) -> list[Any]:
    return recorder.decoded(f"HEARTBEAT_{name}")
