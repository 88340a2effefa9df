"""Real-time settings of a node process, as cyclictest makes them: SCHED_FIFO, and a PM QoS
request of zero wake-up latency (/dev/cpu_dma_latency) that keeps the CPUs out of the idle states
whose exit takes milliseconds (seen on virtual machines: a sleeping periodic loop wakes up to
several ms late without it). Each needs root or CAP_SYS_NICE; what cannot be had is reported and
the node runs on without it."""

from __future__ import annotations

import contextlib
import os
import struct

# Below the kernel's threaded interrupt handlers (50). A periodic node, the clock of the triggered
# chain behind it, runs above the triggered nodes, so that its tick preempts them (rate-monotonic).
# The hardware drivers (servo-io, zmp-sensor) do little per event but sit on the serial ports, so
# they preempt the FMU nodes, as interrupt-like I/O does. The emulator plays the physical robot,
# which never waits for the software: it runs above everything of ours.
EMULATOR_PRIORITY = 46
DRIVER_PRIORITY = 44
PERIODIC_PRIORITY = 42
TRIGGERED_PRIORITY = 40


class Realtime:
    def __init__(self) -> None:
        self._latency_fd: int | None = None
        self.warnings: list[str] = []

    def enter(self, priority: int = TRIGGERED_PRIORITY) -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError) as e:
            self.warnings.append(f"no SCHED_FIFO ({getattr(e, 'strerror', None) or e}): normal scheduling")
        try:
            fd = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
            os.write(fd, struct.pack("i", 0))  # held while the file stays open
            self._latency_fd = fd
        except OSError as e:
            self.warnings.append(f"no /dev/cpu_dma_latency ({e.strerror or e}): CPUs may idle deeply")

    def leave(self) -> None:
        if self._latency_fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._latency_fd)
            self._latency_fd = None


def enter_realtime(priority: int, prefix: str = "") -> Realtime:
    """Realtime entered at `priority`, what could not be had printed on stderr as
    '<prefix>warning: ...'. Call it before LCM is opened: its receive thread inherits the policy."""
    import sys

    realtime = Realtime()
    realtime.enter(priority)
    for warning in realtime.warnings:
        print(f"{prefix}warning: {warning}", file=sys.stderr, flush=True)
    return realtime


def precise_timers() -> None:
    """Linux rounds the timeouts of a normal process up by its timer slack (50 us by default); a 1 us
    slack makes the wake-ups land on the deadlines. Needs no privilege."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(29, 1000, 0, 0, 0)  # PR_SET_TIMERSLACK, in ns
    except (OSError, AttributeError):
        pass
