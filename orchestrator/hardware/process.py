"""The runtime every hardware process shares (`dany servo-io`, `dany zmp-sensor`, `dany emulate`):
one LCM instance, heartbeats at 10 Hz on HEARTBEAT_<name> with the same heartbeat_t as the FMU
nodes (so `dany launch` supervises them alike), SIGINT/SIGTERM as a clean stop, and one
single-threaded select loop over the LCM socket, the serial ports and a signal wake-up pipe,
with timers on CLOCK_MONOTONIC."""

from __future__ import annotations

import json
import math
import os
import select
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from orchestrator.errors import DanyError
from orchestrator.lcm.realtime import enter_realtime, precise_timers

HEARTBEAT_PERIOD = 0.1  # s
STARTING, RUNNING, FAULT, STOPPING = range(4)
STATE_NAMES = ("starting", "running", "fault", "stopping")
QUEUE_CAPACITY = 1000  # messages per subscription


def utime_now() -> int:
    return time.time_ns() // 1000


class Process:
    """Heartbeats, state, signals and the event loop of one hardware process.

    Counters shown in the heartbeat: `steps` (what the process did: writes, frames, ticks),
    `misses` (late ticks), `errors` (undecodable LCM messages and bad serial data), `stale`
    (watchdog trips, board timeouts)."""

    def __init__(self, name: str, url: str | None, realtime: int | None = None) -> None:
        """realtime: the SCHED_FIFO priority to run at (None: normal scheduling); taken before
        LCM starts its receive thread, which inherits the policy."""
        self.realtime = enter_realtime(realtime, f"{name}: ") if realtime is not None else None
        precise_timers()
        import lcm

        from orchestrator.lcm.launch import open_lcm
        from orchestrator.lcm.types import package

        self.name = name
        from orchestrator.lcm.url import resolve_url

        self.lc = open_lcm(lcm, resolve_url(url))
        self.types = package()
        self.heartbeat_channel = f"HEARTBEAT_{name}"
        self.state = STARTING
        self.last_error = ""
        self.steps = self.misses = self.errors = self.stale = 0
        self.time = 0.0  # s: what the heartbeat shows as fmu_time (the emulator's simulated time)
        self.step_time_max = 0.0
        self.beats = 0
        self.next_heartbeat = 0.0
        self.stop_requested = False
        self.readers: dict[int, Callable[[], None]] = {}  # fd -> called when readable
        self.wakeup, self.wakeup_write = os.pipe()
        os.set_blocking(self.wakeup, False)
        os.set_blocking(self.wakeup_write, False)

    # --- LCM ----------------------------------------------------------------------------------

    def subscribe(self, channel: str, handler: Callable[[str, bytes], None]) -> None:
        self.lc.subscribe(channel, handler).set_queue_capacity(QUEUE_CAPACITY)

    def publish(self, channel: str, msg: Any) -> None:
        self.lc.publish(channel, msg.encode())

    def heartbeat(self) -> None:
        msg = self.types.heartbeat_t()
        msg.utime = msg.source_utime = utime_now()
        msg.seq, msg.node, msg.state = self.beats, self.name, self.state
        msg.steps, msg.fmu_time, msg.deadline_misses = self.steps, self.time, self.misses
        msg.decode_errors, msg.stale_inputs = self.errors, self.stale
        msg.step_time_max, msg.last_error = self.step_time_max, self.last_error[:500]
        self.publish(self.heartbeat_channel, msg)
        self.beats += 1
        self.step_time_max = 0.0
        self.next_heartbeat = time.monotonic() + HEARTBEAT_PERIOD

    def set_state(self, state: int, why: str = "") -> None:
        """A new state (fault with its reason, running again): said on stderr and in a heartbeat at once."""
        if state != self.state or (why and why != self.last_error):
            self.state = state
            if why or state == RUNNING:
                self.last_error = why
            self.say(f"{STATE_NAMES[state]}{': ' + why if why else ''}")
            self.heartbeat()

    def say(self, text: str) -> None:
        print(f"{self.name}: {text}", file=sys.stderr, flush=True)

    # --- the loop -----------------------------------------------------------------------------

    def install_signals(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._request_stop)
        signal.set_wakeup_fd(self.wakeup_write)

    def _request_stop(self, signum: int, frame: Any) -> None:
        self.stop_requested = True

    def wait(self, until: float) -> None:
        """Handle LCM messages, readable ports and heartbeats until the monotonic time `until` (or a stop)."""
        lcm_fd = self.lc.fileno()
        while not self.stop_requested:
            now = time.monotonic()
            if now >= self.next_heartbeat:
                self.heartbeat()
            timeout = min(until, self.next_heartbeat) - now
            if timeout <= 0 and now >= until:
                return
            try:
                readable, _, _ = select.select([lcm_fd, self.wakeup, *self.readers], [], [], max(0.0, timeout))
            except InterruptedError:
                continue
            for fd in readable:
                if fd == lcm_fd:
                    self.drain()
                elif fd == self.wakeup:
                    os.read(self.wakeup, 64)
                elif fd in self.readers:
                    self.readers[fd]()

    def drain(self) -> None:
        """Every LCM message already waiting, without blocking (bounded: a flood cannot starve the loop)."""
        from orchestrator.lcm.launch import drain_lcm

        drain_lcm(self.lc, QUEUE_CAPACITY)


def percentiles(values: list[float]) -> dict[str, float]:
    """p50, p99 (nearest rank, from below) and max of a list of durations; NaN when it is empty."""
    ordered = sorted(values)

    def rank(q: float) -> float:
        return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else math.nan

    return {"p50": rank(0.5), "p99": rank(0.99), "max": ordered[-1] if ordered else math.nan}


def write_stats(path: Path | None, stats: dict[str, Any]) -> None:
    """`--stats FILE.json` at exit (nothing without --stats)."""
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(stats, indent=1) + "\n", encoding="utf-8")


def parse_overrides(items: list[str], where: str) -> dict[str, str]:
    """'KEY=VALUE' settings from --set; DanyError naming the bad one."""
    out: dict[str, str] = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise DanyError(f"{where} {item}: expected KEY=VALUE")
        out[key.strip()] = value.strip()
    return out
