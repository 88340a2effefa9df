"""Helpers for the tests of dany log, replay and export: a known sequence of messages of several
dany types (and one of an unknown type), logs written from it, decoding for comparisons."""

from __future__ import annotations

import math
import os
import select
import signal
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tests.lcm_helpers import dany_process

UNKNOWN = "UNKNOWN_TYPE"
UNKNOWN_DATA = bytes.fromhex("0123456789abcdef") + b"not a dany message"
T0 = 1_750_000_000_000_000  # us: the synthetic logs' first timestamp


@dataclass(frozen=True)
class Sample:
    channel: str
    data: bytes
    gap: float  # s to wait before publishing it


def _message(kind: str, i: int) -> Any:
    from orchestrator.lcm.types import message_type

    m = message_type(kind).cls()
    m.utime, m.seq, m.source_utime = T0 + 1000 * i, i, T0 + 1000 * i - 250
    if kind == "joint_command_t":
        m.position = [0.01 * i + 0.1 * k for k in range(10)]
        m.velocity = [math.nan if k == 3 else -0.5 * k for k in range(10)]
    elif kind == "zmp_t":
        m.world_x, m.world_y, m.ctrl_x, m.ctrl_y = 0.001 * i, -0.002 * i, 1 / 3, math.nan
        m.margin, m.inside, m.valid, m.source = 0.01, i % 2 == 0, True, 1
    elif kind == "foot_force_t":
        m.left, m.right = [1.5 * k + i for k in range(4)], [-1.0 * k for k in range(4)]
        m.total, m.left_valid, m.right_valid = sum(m.left) + sum(m.right), True, i % 3 != 0
    elif kind == "heartbeat_t":
        m.node, m.state, m.steps, m.fmu_time = "gait", 1 + (i % 3 == 0), 10 * i, 0.001 * i
        m.last_error = "" if i % 2 else f"stale input ZMP (é {i})"
    elif kind == "estop_t":
        m.engaged, m.reason = True, "operator"
    return m


SCHEDULE = (("JOINT_COMMAND", "joint_command_t", 1), ("ZMP", "zmp_t", 5), ("FOOT_FORCE", "foot_force_t", 2),
            ("HEARTBEAT_gait", "heartbeat_t", 25), ("ESTOP", "estop_t", 150))


def known_messages(n: int = 300, gaps: Sequence[float] = (0.002, 0.006)) -> list[Sample]:
    """n messages: JOINT_COMMAND every step, ZMP every 5th, FOOT_FORCE every 2nd, a heartbeat every
    25th, an e-stop and one message of an unknown type, with the gaps cycling."""
    out: list[Sample] = []
    i = 0
    while len(out) < n:
        for channel, kind, every in SCHEDULE:
            if i % every == 0 and len(out) < n:
                out.append(Sample(channel, _message(kind, i).encode(), gaps[len(out) % len(gaps)]))
        if i == 7 and len(out) < n:
            out.append(Sample(UNKNOWN, UNKNOWN_DATA, gaps[len(out) % len(gaps)]))
        i += 1
    return out


def write_log(path: Path, samples: Sequence[Sample]) -> list[int]:
    """The samples as a log of our writer, timestamps T0 + the gaps; returns the timestamps."""
    from orchestrator.monitor.eventlog import EventLogWriter

    stamps, t = [], T0
    with EventLogWriter(path) as w:
        for s in samples:
            t += round(s.gap * 1e6)
            w.write(s.channel, s.data, t)
            stamps.append(t)
    return stamps


def publish(url: str, samples: Sequence[Sample]) -> list[float]:
    """Publish the samples on url, each after its gap (absolute deadlines: no drift); returns the
    times [s, perf_counter] each was handed to LCM (the spacing actually sent, whatever the
    scheduler made of the sleeps)."""
    import lcm

    lc = lcm.LCM(url)
    due = time.perf_counter()
    sent = []
    for s in samples:
        due += s.gap
        while (left := due - time.perf_counter()) > 0:
            time.sleep(left)
        sent.append(time.perf_counter())
        lc.publish(s.channel, s.data)
    return sent


def decoded(data: bytes) -> Any:
    from orchestrator.lcm.types import by_fingerprint

    t = by_fingerprint().get(data[:8])
    return None if t is None else t.decode(data)


def same(a: Any, b: Any) -> bool:
    """Equal, NaN equal to NaN (floats and lists of floats)."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


class Logger:
    """`dany log` in a subprocess, started and waited for (its 'logging ...' line). Logger.kill_all()
    ends those a failed test left running."""

    started: list[Logger] = []

    def __init__(self, path: Path, url: str, *args: str, timeout: float = 20) -> None:
        self.path = path
        self.proc = dany_process("log", "-o", path, "--url", url, *args)
        Logger.started.append(self)
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        line = self.proc.stdout.readline() if ready else ""
        if not line.startswith("logging "):
            self.proc.kill()
            out, err = self.proc.communicate()
            raise AssertionError(f"dany log did not start: {line}{out}{err}")

    @classmethod
    def kill_all(cls) -> None:
        for logger in cls.started:
            if logger.proc.poll() is None:
                logger.proc.kill()
                logger.proc.communicate()
        cls.started.clear()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20) -> subprocess.CompletedProcess[str]:
        os.kill(self.proc.pid, sig)
        out, err = self.proc.communicate(timeout=timeout)
        return subprocess.CompletedProcess(self.proc.args, self.proc.returncode, out, err)
