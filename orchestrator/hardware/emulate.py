"""`dany emulate`: the robot's hardware on pseudo-terminals (docs/hardware.md), so that the robot's
own launch file runs unchanged, end to end through the real byte protocols.

Two pty pairs: a servo controller (SSC-32, Maestro compact or Pololu form) and the foot-sensor
board. Inside, the servo and virtual robot FMUs step in lockstep at 1 ms, paced to wall-clock
time. The controller's outputs (an SSC-32 timed move interpolated in time) are sampled every
`--servo-frame` s into the servo FMU's commands: 1 ms by default, as the lockstep simulation feeds
the servo model; 0.02 s is a real pulse train's frame, whose steps the first-order servo model
turns into velocity jumps that a real servo's inertia would smooth (docs/hardware.md). A relaxed
output leaves its servo limp (where it is: the
body has no gravity model for a limp joint). Until the first move the servos have no pulses and
the robot hangs on its stand: the board reads no load. The virtual robot takes the gait's phase
and foot targets from gait_state_t (a real robot's feet need no such input). The truth, the
virtual robot's own ZMP, goes out as zmp_t on EMULATED_ZMP for comparison with the sensor node's."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import tty
from pathlib import Path

from orchestrator.errors import DanyError
from orchestrator.hardware import foot_board
from orchestrator.hardware.body import Body
from orchestrator.hardware.emulated_devices import FootBoard, ServoController
from orchestrator.hardware.native import Servos
from orchestrator.hardware.process import FAULT, RUNNING, STOPPING, Process, utime_now
from orchestrator.lcm.realtime import EMULATOR_PRIORITY
from orchestrator.robot import load_robot

STEP = 0.001  # s: the body's lockstep
BOARD_PERIOD = 1.0 / foot_board.RATE_HZ
TRUTH_PERIOD = 0.020  # s: EMULATED_ZMP, the controller's rate
MAX_CATCH_UP = 1000  # steps (1 s); further behind, the missed time is skipped (and counted)


def open_pty(link: Path | None) -> tuple[int, int, str]:
    """A pty pair in raw mode (no echo, no CR/NL translation): (master, slave, slave's path). The
    slave stays open here too, so a driver closing and reopening it never hangs the master up."""
    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    os.set_blocking(master, False)
    path = os.ttyname(slave)
    if link is not None:
        try:
            if link.is_symlink() or link.exists():
                link.unlink()
            link.parent.mkdir(parents=True, exist_ok=True)
            link.symlink_to(path)
        except OSError as e:
            raise DanyError(f"--link {link}: cannot create the symlink: {e.strerror or e}") from None
    return master, slave, path


class Emulator(Process):
    def __init__(self, args: argparse.Namespace) -> None:
        super().__init__(args.name, args.url, EMULATOR_PRIORITY if args.realtime else None)
        self.args = args
        robot = load_robot(args.robot)
        if robot.foot_sensors is None:
            raise DanyError(f"{robot.path}: foot_sensors: missing (the board's calibration; docs/hardware.md)")
        for flag, p in (("--drop", args.drop), ("--corrupt", args.corrupt)):
            if not 0 <= p <= 1:
                raise DanyError(f"{flag}: a probability in [0, 1], got {p:g}")
        if not (math.isfinite(args.noise) and args.noise >= 0):
            raise DanyError(f"--noise: a standard deviation >= 0 N, got {args.noise:g}")
        self.robot = robot
        self.channels = list(robot.servo_channels)
        self.servos = Servos.from_robot(robot)
        self.controller = ServoController(args.protocol, channels=32 if args.protocol == "ssc32" else 24,
                                          device=args.device)
        sensors = robot.foot_sensors
        self.board = FootBoard(sensors.offset, sensors.gain, args.drop, args.corrupt, args.seed)
        from orchestrator.lcm.types import build_dir

        params = {"acceleration_filter": args.acceleration_filter, "sensor_noise": args.noise,
                  "sensor_seed": args.seed}
        self.body = Body(build_dir() / "fmus", robot.path, params)
        self.servo_pty = open_pty(args.servo_link)
        self.board_pty = open_pty(args.board_link)
        self.gait_type = self.types.gait_state_t
        self.commands: list[float | None] = [None] * len(self.channels)
        self.zmp_seq = 0
        self.skipped = 0

    def _on_gait(self, channel: str, data: bytes) -> None:
        try:
            m = self.gait_type.decode(data)
            self.body.gait(int(m.phase), int(m.support_leg), [float(v) for v in m.left_target],
                           [float(v) for v in m.right_target])
        except Exception:
            self.errors += 1

    def _on_servo_bytes(self) -> None:
        master = self.servo_pty[0]
        try:
            data = os.read(master, 4096)
        except (BlockingIOError, OSError):
            return
        reply = self.controller.feed(data, time.monotonic())
        if reply:
            try:
                os.write(master, reply)
            except OSError:
                self.errors += 1

    def _sample_servos(self, t: float) -> None:
        """The pulse each servo sees in this frame, as the angle the servo FMU is commanded."""
        for i, ch in enumerate(self.channels):
            pulse = self.controller.pulse(ch, t)
            self.commands[i] = self.servos.angle_for(i, round(pulse)) if pulse > 0 else None
        if not self.body.started and all(c is not None for c in self.commands):
            self.body.start([c for c in self.commands if c is not None])
            self.set_state(RUNNING)

    def _board_frame(self) -> None:
        forces = self.body.sensors() if self.body.started else [0.0] * 8  # on its stand: no load
        try:
            os.write(self.board_pty[0], self.board.frame(forces))
        except BlockingIOError:  # nobody reads the board: its bytes are lost, as on a real UART
            pass
        except OSError:
            self.errors += 1

    def _truth(self) -> None:
        g = self.body.robot.get
        m = self.types.zmp_t()
        m.utime = m.source_utime = utime_now()
        m.seq = self.zmp_seq
        self.zmp_seq += 1
        m.world_x, m.world_y, m.ctrl_x, m.ctrl_y = g("zmp.x"), g("zmp.y"), g("zmp_ctrl.x"), g("zmp_ctrl.y")
        m.support_x_min, m.support_x_max = g("support.x_min"), g("support.x_max")
        m.support_y_min, m.support_y_max = g("support.y_min"), g("support.y_max")
        m.margin, m.inside, m.valid = g("zmp_margin"), bool(g("zmp_inside")), not bool(g("lift_off"))
        m.source = self.types.zmp_t.SOURCE_VIRTUAL_ROBOT
        self.publish(self.args.truth_channel, m)

    def run(self) -> int:
        self.install_signals()
        self.heartbeat()
        self.subscribe(self.args.gait_channel, self._on_gait)
        self.readers[self.servo_pty[0]] = self._on_servo_bytes
        print(f"servo-controller {self.servo_pty[2]} protocol={self.args.protocol}", flush=True)
        print(f"foot-board {self.board_pty[2]}", flush=True)
        self.say("waiting for the first move (until then the servos have no pulses)")
        t0 = time.monotonic()
        k = 0  # steps done
        frame_steps, board_steps, truth_steps = (max(1, round(p / STEP)) for p in (self.args.servo_frame, BOARD_PERIOD,
                                                                                TRUTH_PERIOD))
        try:
            while not self.stop_requested:
                self.wait(t0 + (k + 1) * STEP)
                now = time.monotonic()
                behind = int((now - t0) / STEP) - k
                if behind > MAX_CATCH_UP:  # far behind (a stall): skip the time, keep the clock
                    self.skipped += behind - 1
                    self.misses += behind - 1
                    k += behind - 1
                    behind = 1
                for _ in range(max(0, behind)):
                    t = t0 + k * STEP
                    if k % frame_steps == 0:
                        self._sample_servos(t)
                    if self.body.started:
                        self.body.step(self.commands, STEP)
                        self.time = self.body.robot.t
                        self.steps += 1
                        if k % truth_steps == 0:
                            self._truth()
                    if k % board_steps == 0:
                        self._board_frame()
                    k += 1
        except DanyError as e:
            self.set_state(FAULT, str(e))
            raise
        finally:
            self.body.close()
            for master, slave, _ in (self.servo_pty, self.board_pty):
                os.close(master)
                os.close(slave)
            for link in (self.args.servo_link, self.args.board_link):
                if link is not None and link.is_symlink():
                    link.unlink()
            self.state = STOPPING
            self.heartbeat()
            print(f"emulate: steps={self.steps} skipped={self.skipped} controller commands={self.controller.commands} "
                  f"invalid={self.controller.invalid} board frames={self.board.frames} dropped={self.board.dropped} "
                  f"corrupted={self.board.corrupted}", file=sys.stderr, flush=True)
        return 0
