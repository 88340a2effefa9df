"""`dany servo-io CONFIG.toml`: joint commands from LCM to a servo controller on a serial port
(docs/hardware.md).

Every pulse is computed by the servo core's C++ code (CommandGuard: the joint limits, the rate
limit, the calibration of the robot file; the same pulse_for as the servo FMU) before any byte is
encoded. A command is written at once when the write slot (1/rate) is free, else the latest one
goes out when it is. Published: servo_pulse_t with exactly the pulses written (0 = relaxed) and,
where the controller reports them, joint_state_t from its pulses.

Safety: no command for `watchdog` s, an engaged estop_t, SIGTERM: the safe action (hold the last
safe pose: its pulses sent once more; or relax: every channel's pulses stopped). A serial error:
fault, the port closed and reopened with back-off; commands meanwhile are dropped and counted."""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from orchestrator.hardware import maestro, ssc32
from orchestrator.hardware.config import ServoIoConfig
from orchestrator.hardware.native import CommandGuard, Servos
from orchestrator.hardware.process import FAULT, RUNNING, STOPPING, Process, percentiles, utime_now, write_stats
from orchestrator.hardware.serial_link import SerialLink

JOINTS = 10
REPLY_TIMEOUT = 0.05  # s: a position reply later than this is given up (and counted)


@dataclass
class _Query:
    """A position query on the wire, waiting for its reply bytes."""

    size: int
    sent: float  # monotonic
    source_utime: int


class Protocol:
    """The bytes of one controller protocol for the robot's channels."""

    def __init__(self, config: ServoIoConfig) -> None:
        self.name, self.channels = config.protocol, list(config.robot.servo_channels)
        self.device = config.device if config.protocol == "pololu" else None
        self.multiple = config.multiple_targets
        self.move_ms = max(0, round(1000.0 / config.rate))

    def move(self, pulses: list[int]) -> bytes:
        if self.name == "ssc32":
            return ssc32.group_move(list(zip(self.channels, pulses, strict=True)), self.move_ms)
        return self._maestro(pulses)

    def relax(self) -> bytes:
        if self.name == "ssc32":
            return ssc32.relax(self.channels)
        return self._maestro([0] * len(self.channels))

    def _maestro(self, pulses: list[int]) -> bytes:
        targets = sorted(zip(self.channels, pulses, strict=True))
        if not self.multiple:
            return b"".join(maestro.set_target(ch, p, self.device) for ch, p in targets)
        out, run = [], [targets[0]]
        for ch, p in targets[1:]:  # Set Multiple Targets takes consecutive channels: one per run
            if ch == run[-1][0] + 1:
                run.append((ch, p))
            else:
                out.append(maestro.set_multiple_targets(run[0][0], [q for _, q in run], self.device))
                run = [(ch, p)]
        out.append(maestro.set_multiple_targets(run[0][0], [q for _, q in run], self.device))
        return b"".join(out)

    def query(self) -> tuple[bytes, int]:
        """The position query of every channel and the size of its reply."""
        if self.name == "ssc32":
            return ssc32.query_pulses(self.channels), len(self.channels)
        return b"".join(maestro.get_position(ch, self.device) for ch in self.channels), 2 * len(self.channels)

    def pulses_of_reply(self, data: bytes) -> list[float]:
        """The pulses [µs] a query reply reports, in joint order (0: the channel sends no pulses)."""
        if self.name == "ssc32":
            return [float(p) for p in ssc32.parse_pulse_reply(data, len(self.channels))]
        return [maestro.quarter_us_to_us(maestro.parse_position_reply(data[2 * i:2 * i + 2]))
                for i in range(len(self.channels))]


class ServoIo(Process):
    def __init__(self, config: ServoIoConfig, url: str | None, stats: Path | None = None,
                 realtime: int | None = None) -> None:
        super().__init__(config.name, url, realtime)
        self.config, self.stats_path = config, stats
        self.servos = Servos.from_robot(config.robot)
        self.guard = CommandGuard(self.servos, config.max_speed)
        self.protocol = Protocol(config)
        self.command_type = self.types.joint_command_t
        self.estop_type = self.types.estop_t
        self.link = SerialLink(self, config.port, config.baud, self._on_readable, config.write_timeout, counted=True)
        self.command: list[float] | None = None  # the latest command not yet written
        self.command_source = 0
        self.last_command = -math.inf  # monotonic arrival of the latest command
        self.last_write = -math.inf
        self.safe = True  # in the safe state (before the first command, after the watchdog, e-stop)
        self.estop = False
        self.estop_reason = ""
        self.written_pulses: list[int] = []
        self.pulse_seq = self.state_seq = 0
        self.dropped = self.watchdog_trips = self.reply_errors = self.bad_messages = 0
        self.safe_actions = 0
        self.replies = bytearray()
        self.queries: deque[_Query] = deque()
        self.latency: list[float] = []  # s from a command's arrival to its bytes written

    # --- the serial port ----------------------------------------------------------------------

    def _open(self) -> bool:
        if not self.link.open():
            return False
        self.replies.clear()
        self.queries.clear()
        self.set_state(RUNNING)
        return True

    def _on_readable(self) -> None:
        data = self.link.read()
        if not data:
            return
        if not self.queries:  # bytes nobody asked for
            self.reply_errors += 1
            self.errors += 1
            return
        self.replies += data
        while self.queries and len(self.replies) >= self.queries[0].size:
            q = self.queries.popleft()
            reply, self.replies = bytes(self.replies[:q.size]), self.replies[q.size:]
            self._publish_state(self.protocol.pulses_of_reply(reply), q.source_utime)

    # --- LCM ----------------------------------------------------------------------------------

    def _on_command(self, channel: str, data: bytes) -> None:
        try:
            msg = self.command_type.decode(data)
            position = [float(x) for x in msg.position]
        except Exception:
            self.bad_messages += 1
            self.errors += 1
            return
        # Non-finite values are the guard's to reject (joint by joint), not a decode error.
        if self.estop or not self.link.is_open:
            self.dropped += 1
            return
        self.command, self.command_source = position, int(msg.source_utime)
        self.last_command = time.monotonic()
        if self.last_command >= self.last_write + 1.0 / self.config.rate:
            self._write_command()

    def _on_estop(self, channel: str, data: bytes) -> None:
        try:
            msg = self.estop_type.decode(data)
        except Exception:
            self.bad_messages += 1
            self.errors += 1
            return
        if msg.engaged and not self.estop:
            self.estop, self.estop_reason = True, msg.reason or "e-stop"
            self.command = None
            self._safe_action(f"e-stop engaged: {self.estop_reason}")
        elif not msg.engaged and self.estop:
            self.estop = False
            self.say("e-stop released")
            if self.state == FAULT and self.link.is_open:
                self.set_state(RUNNING)

    # --- writing ------------------------------------------------------------------------------

    def _write_command(self) -> None:
        assert self.command is not None
        now = time.monotonic()
        dt = now - self.last_write if self.last_write > -math.inf else 0.0
        if self.safe and self.written_pulses and self.written_pulses[0] == 0:
            self.guard.reset()  # relaxed: the servos are wherever they fell; the next pose is taken as it is
        pulses, _ = self.guard.step(self.command, dt)
        self.command = None
        self.last_write = now
        if not self.link.write(self.protocol.move(pulses)):
            self.dropped += 1
            return
        self.latency.append(time.monotonic() - self.last_command)
        self.steps += 1
        if self.safe:
            self.safe = False
            if self.state == FAULT and not self.estop:
                self.set_state(RUNNING)
        self._published(pulses, self.command_source)
        self._query(self.command_source)

    def _safe_action(self, why: str, fault: bool = True) -> None:
        """Hold: the last safe pulses once more (no new pose); relax: no pulses on any channel."""
        self.safe = True
        self.safe_actions += 1
        if self.config.safe_action == "relax" or not self.written_pulses:
            data, pulses = self.protocol.relax(), [0] * JOINTS
        else:
            pulses, _ = self.guard.hold()
            data = self.protocol.move(pulses)
        if self.link.write(data):
            self._published(pulses, 0)
        if fault:
            self.set_state(FAULT, why)
        else:
            self.say(f"safe action ({self.config.safe_action}): {why}")

    def _published(self, pulses: list[int], source_utime: int) -> None:
        self.written_pulses = list(pulses)
        msg = self.types.servo_pulse_t()
        msg.utime, msg.seq, msg.source_utime = utime_now(), self.pulse_seq, source_utime
        msg.pulse = list(pulses)
        self.pulse_seq += 1
        self.publish(self.config.pulse_channel, msg)

    def _query(self, source_utime: int) -> None:
        if not self.config.report_positions or not self.link.is_open:
            return
        data, size = self.protocol.query()
        if self.link.write(data):
            self.queries.append(_Query(size, time.monotonic(), source_utime))

    def _publish_state(self, pulses: list[float], source_utime: int) -> None:
        msg = self.types.joint_state_t()
        msg.utime, msg.seq, msg.source_utime = utime_now(), self.state_seq, source_utime
        self.state_seq += 1
        valid = all(p > 0 for p in pulses)
        msg.position = [self.servos.angle_for(i, round(p)) if p > 0 else math.nan for i, p in enumerate(pulses)]
        msg.velocity = [math.nan] * JOINTS
        msg.position_valid = valid
        self.publish(self.config.state_channel, msg)

    # --- the loop -----------------------------------------------------------------------------

    def _check(self, now: float) -> None:
        if self.link.due(now):
            self._open()
        if self.command is not None and now >= self.last_write + 1.0 / self.config.rate and self.link.is_open:
            self._write_command()
        if not self.safe and now - self.last_command > self.config.watchdog:
            self.watchdog_trips += 1
            self.stale += 1
            self._safe_action(f"watchdog: no command for {now - self.last_command:.3f} s "
                              f"(watchdog {self.config.watchdog:g} s)")
        while self.queries and now - self.queries[0].sent > REPLY_TIMEOUT:
            self.queries.popleft()
            self.replies.clear()
            self.reply_errors += 1
            self.errors += 1

    def run(self) -> int:
        self.install_signals()
        self.heartbeat()
        self.subscribe(self.config.command_channel, self._on_command)
        self.subscribe(self.config.estop_channel, self._on_estop)
        if self._open():
            self.set_state(RUNNING)
        tick = min(0.005, self.config.watchdog / 10, 0.5 / self.config.rate)
        try:
            while not self.stop_requested:
                now = time.monotonic()
                self._check(now)
                due = [now + tick]
                if self.command is not None:
                    due.append(self.last_write + 1.0 / self.config.rate)
                self.wait(min(due))
        finally:
            if self.link.is_open:
                self._safe_action("stopping", fault=False)
                self.link.close(flush=True)
            self.state = STOPPING
            self.heartbeat()
            self._write_stats()
        return 0

    def _write_stats(self) -> None:
        write_stats(self.stats_path, {
            "node": self.name, "writes": self.steps, "dropped": self.dropped, "bad_messages": self.bad_messages,
            "watchdog_trips": self.watchdog_trips, "safe_actions": self.safe_actions,
            "serial_errors": self.link.errors, "reply_errors": self.reply_errors,
            "clamped": self.guard.clamped, "rejected": self.guard.rejected, "rate_limited": self.guard.rate_limited,
            "write_latency": percentiles(self.latency)})
