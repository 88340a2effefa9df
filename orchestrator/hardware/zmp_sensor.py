"""`dany zmp-sensor CONFIG.toml`: the foot-sensor board on a serial port to foot_force_t and
zmp_t on LCM (docs/hardware.md), the same quantities and frames as the virtual robot's outputs.

Each good frame: counts -> newtons by the robot file's calibration (F = gain * (count - offset)),
published as foot_force_t; every `zmp_every`-th frame the centre of pressure of each sole, the
combined ZMP and `inside` against the support polygon of the soles in contact (the robot core's
C++ estimate_pressure), published as zmp_t (source: foot sensors). The soles lie where the gait
put them (gait_state_t's foot targets, the gait's planned waist frame = zmp_t.ctrl_*); world_*
is that frame moved by the gait's (waist_x, waist_y), as the gait plans it (waist_y is 0 but in
the gait's preview mode; the robot has no world sensor).

Bad frames are counted and dropped (FrameReader resynchronises); a board silent past `timeout`
publishes zmp_t with valid = false at the ZMP rate, so the fuzzy controller holds its M."""

from __future__ import annotations

import argparse
import math
import re
import time
from pathlib import Path
from typing import Any

from orchestrator.errors import DanyError
from orchestrator.hardware import foot_board
from orchestrator.hardware.config import ZmpSensorConfig
from orchestrator.hardware.native import estimate_pressure
from orchestrator.hardware.process import FAULT, RUNNING, STOPPING, Process, percentiles, utime_now, write_stats
from orchestrator.hardware.serial_link import SerialLink
from orchestrator.robot import LEGS, SENSOR_CORNERS, FootSensors

G = 9.80665  # m/s^2, standard gravity (a known mass's weight)


def newtons(sensors: FootSensors, counts: tuple[int, ...] | list[int]) -> list[float]:
    return [g * (c - o) for c, o, g in zip(counts, sensors.offset, sensors.gain, strict=True)]


def sensor_index(name: str) -> int:
    """'left.front_left' -> 0 .. 'right.rear_right' -> 7; DanyError otherwise."""
    leg, _, corner = name.partition(".")
    if leg not in LEGS or corner not in SENSOR_CORNERS:
        names = [f"{leg}.{c}" for leg in LEGS for c in SENSOR_CORNERS]
        raise DanyError(f"--gain {name}: expected a sensor as LEG.CORNER, one of: {', '.join(names)}")
    return LEGS.index(leg) * 4 + SENSOR_CORNERS.index(corner)


class ZmpSensor(Process):
    def __init__(self, config: ZmpSensorConfig, url: str | None, stats: Path | None = None,
                 realtime: int | None = None) -> None:
        super().__init__(config.name, url, realtime)
        self.config, self.stats_path = config, stats
        assert config.robot.foot_sensors is not None
        self.sensors = config.robot.foot_sensors
        p = config.robot.parameters
        self.toe, self.heel, self.half_width = p["robot.foot.toe"], p["robot.foot.heel"], p["robot.foot.half_width"]
        h = p["robot.hip_offset"]
        self.origins = ((0.0, h), (0.0, -h))  # the feet of straight legs, until the gait says where they are
        self.waist = (0.0, 0.0)  # the gait's (waist_x, waist_y): the control frame in the world
        self.reader = foot_board.FrameReader()
        self.board = SerialLink(self, config.port, config.baud, self._on_readable)
        self.gait_type = self.types.gait_state_t
        self.frames = 0
        self.last_frame = time.monotonic()
        self.silent = False
        self.next_invalid = 0.0
        self.force_seq = self.zmp_seq = 0
        self.latency: list[float] = []  # s from a frame's bytes read to its zmp_t published
        self.counted = {"garbage_bytes": 0, "bad_length": 0, "bad_crc": 0, "out_of_range": 0}

    def _on_gait(self, channel: str, data: bytes) -> None:
        try:
            msg = self.gait_type.decode(data)
            left, right, waist = msg.left_target, msg.right_target, (float(msg.waist_x), float(msg.waist_y))
            origins = ((float(left[0]), float(left[1])), (float(right[0]), float(right[1])))
        except Exception:
            self.errors += 1
            return
        if all(math.isfinite(v) for o in (*origins, waist) for v in o):
            self.origins, self.waist = origins, waist
        else:
            self.errors += 1

    def _on_readable(self) -> None:
        arrival = time.monotonic()
        data = self.board.read()
        if not data:
            return
        for frame in self.reader.feed(data):
            self._on_frame(frame, arrival)
        bad = {k: getattr(self.reader, k) for k in self.counted}
        new = sum(bad.values()) - sum(self.counted.values())
        if new:
            self.errors += new
            self.counted = bad

    def _on_frame(self, frame: Any, arrival: float) -> None:
        self.frames += 1
        self.steps += 1
        self.last_frame = arrival
        if self.silent:
            self.silent = False
            self.set_state(RUNNING)
        forces = newtons(self.sensors, frame.counts)
        sample = utime_now()
        msg = self.types.foot_force_t()
        msg.utime, msg.seq, msg.source_utime = sample, self.force_seq, sample
        msg.left, msg.right = forces[:4], forces[4:]
        msg.total = sum(forces)
        msg.left_valid = msg.right_valid = True
        self.force_seq += 1
        self.publish(self.config.force_channel, msg)
        if self.frames % self.config.zmp_every == 0:
            self._publish_zmp(forces, sample)
            self.latency.append(time.monotonic() - arrival)

    def _publish_zmp(self, forces: list[float] | None, sample: int) -> None:
        msg = self.types.zmp_t()
        msg.utime, msg.seq, msg.source_utime = utime_now(), self.zmp_seq, sample
        self.zmp_seq += 1
        msg.source = self.types.zmp_t.SOURCE_FOOT_SENSORS
        nan = math.nan
        if forces is None:  # the board is silent: no ZMP
            msg.world_x = msg.world_y = msg.ctrl_x = msg.ctrl_y = msg.margin = nan
            msg.support_x_min = msg.support_x_max = msg.support_y_min = msg.support_y_max = nan
            msg.inside = msg.valid = False
        else:
            e = estimate_pressure(self.origins, self.toe, self.heel, self.half_width, forces,
                                  self.sensors.contact_threshold)
            dx, dy = self.waist  # world = ctrl + (waist_x, waist_y)
            msg.ctrl_x, msg.ctrl_y = e.zmp
            msg.world_x, msg.world_y = e.zmp[0] + dx, e.zmp[1] + dy
            x_min, x_max, y_min, y_max = e.bounds
            msg.support_x_min, msg.support_x_max, msg.support_y_min, msg.support_y_max = x_min + dx, x_max + dx, \
                y_min + dy, y_max + dy
            msg.margin, msg.inside, msg.valid = e.margin, e.inside, e.valid
        self.publish(self.config.zmp_channel, msg)

    def _check(self, now: float) -> None:
        if self.board.due(now) and self.board.open() and not self.silent:
            self.set_state(RUNNING)
        quiet = now - self.last_frame
        if quiet > self.config.timeout:
            if not self.silent:
                self.silent = True
                self.stale += 1
                self.set_state(FAULT, f"foot-sensor board silent for {quiet:.3f} s (timeout "
                                      f"{self.config.timeout:g} s): zmp_t not valid")
            if now >= self.next_invalid:  # at the ZMP rate, so the controller keeps its clock
                self.next_invalid = now + self.config.zmp_every / foot_board.RATE_HZ
                self._publish_zmp(None, utime_now())

    def run(self) -> int:
        self.install_signals()
        self.heartbeat()
        self.subscribe(self.config.gait_channel, self._on_gait)
        if self.board.open():
            self.set_state(RUNNING)
        self.last_frame = time.monotonic()
        try:
            while not self.stop_requested:
                self._check(time.monotonic())
                self.wait(time.monotonic() + 0.005)
        finally:
            self.board.close()
            self.state = STOPPING
            self.heartbeat()
            self._write_stats()
        return 0

    def _write_stats(self) -> None:
        write_stats(self.stats_path, {
            "node": self.name, "frames": self.frames, **self.counted, "seq_gaps": self.reader.seq_gaps,
            "serial_errors": self.board.errors, "timeouts": self.stale, "frame_to_zmp": percentiles(self.latency)})


# --- calibration: --tare and --gain ----------------------------------------------------------------

def average_counts(config: ZmpSensorConfig, seconds: float) -> list[float]:
    """The mean count of each sensor over `seconds` of good frames; DanyError without any."""
    import serial

    try:
        port = serial.Serial(config.port, config.baud, timeout=0.05, exclusive=True)
    except (serial.SerialException, OSError, ValueError) as e:
        raise DanyError(f"{config.path}: port: cannot open {config.port}: {e}") from None
    reader = foot_board.FrameReader()
    sums, n = [0.0] * 8, 0
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            for frame in reader.feed(port.read(4096)):
                sums = [s + c for s, c in zip(sums, frame.counts, strict=True)]
                n += 1
    finally:
        port.close()
    if n == 0:
        raise DanyError(f"{config.port}: no good frame from the foot-sensor board in {seconds:g} s")
    return [s / n for s in sums]


def rewrite_sensors(robot_path: Path, offset: list[float], gain: list[float], write: bool) -> str:
    """The robot file's [foot_sensors] left/right lines with these values; written in place when
    `write` (the rest of the file, comments included, unchanged)."""
    text = robot_path.read_text(encoding="utf-8")
    lines = []
    for i, leg in enumerate(LEGS):
        o = ", ".join(f"{v:.1f}".rstrip("0").rstrip(".") for v in offset[4 * i:4 * i + 4])
        g = ", ".join(f"{v:.6g}" for v in gain[4 * i:4 * i + 4])
        lines.append(f"{leg + ' =':<7} {{ offset = [{o}], gain = [{g}] }}")
    if write:
        section = re.search(r"^\[foot_sensors\][^\n]*\n(?:(?!\[)[^\n]*(?:\n|$))*", text, re.M)
        if section is None:
            raise DanyError(f"{robot_path}: foot_sensors: no [foot_sensors] section to update")
        body = section.group(0)
        for leg, line in zip(LEGS, lines, strict=True):
            body, n = re.subn(rf"^{leg}\s*=\s*\{{.*\}}[ \t]*$", line, body, count=1, flags=re.M)
            if n != 1:
                raise DanyError(f"{robot_path}: foot_sensors.{leg}: expected one line '{leg} = {{ offset = [...], "
                                "gain = [...] }' to update")
        robot_path.write_text(text[:section.start()] + body + text[section.end():], encoding="utf-8")
    return "\n".join(lines)


def calibrate(config: ZmpSensorConfig, args: argparse.Namespace) -> int:
    sensors = config.robot.foot_sensors
    assert sensors is not None
    offset, gain = list(sensors.offset), list(sensors.gain)
    counts = average_counts(config, args.seconds)
    if args.tare:
        offset = counts
        what = "tare (robot lifted): the offsets are the mean counts"
    else:
        name, eq, mass_text = args.gain.partition("=")
        i = sensor_index(name.strip())
        from orchestrator.quantities import QuantityError, to_si

        try:
            mass = to_si(mass_text.strip(), "mass") if eq else math.nan
        except QuantityError as e:
            raise DanyError(f"--gain {args.gain}: {e}") from None
        if not mass > 0:
            raise DanyError(f"--gain {args.gain}: expected SENSOR=MASS with a mass > 0, like left.front_left=200g")
        rise = counts[i] - offset[i]
        if rise < 10:
            raise DanyError(f"--gain {args.gain}: the sensor reads only {rise:.1f} counts above its offset: "
                            "is the weight on it (and the offsets tared)?")
        gain[i] = mass * G / rise
        what = f"gain of {name.strip()}: {mass:g} kg = {mass * G:.4g} N over {rise:.1f} counts"
    lines = rewrite_sensors(config.robot.path, offset, gain, args.write)
    print(f"# {what}\n[foot_sensors]\n{lines}")
    print(f"written to {config.robot.path}" if args.write else "(not written: --write updates the robot file)")
    return 0
