"""A publisher of known dany messages at known rates, for the tests of `dany spy` and
bench/bench_spy.py: `python -m tests.spy_publisher --url URL --duration S [--profile test|bench]`.

Every channel's k-th message is due at t0 + k / rate (absolute times: no drift); its fields are a
function of its seq only (`message(channel, seq)`), so that a test can compare the latest decoded
message with what was published. Profile `test`: several types at 10-200 Hz, a NaN, strings, two
heartbeats (one in fault) and a channel of an unknown type. Profile `bench`: the channels of
launch/sim_lcm.toml at their rates scaled to --total messages/s, pre-encoded.

At the end it prints one JSON line: the messages sent per channel."""

from __future__ import annotations

import argparse
import contextlib
import heapq
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

UNKNOWN_FINGERPRINT = bytes.fromhex("deadbeef00112233")
UNKNOWN_PAYLOAD = bytes(range(24))

TEST_RATES = {  # channel: (type, Hz)
    "ZMP": ("zmp_t", 50.0),
    "GAIT_STATE": ("gait_state_t", 200.0),
    "JOINT_STATE": ("joint_state_t", 100.0),
    "SERVO_PULSE": ("servo_pulse_t", 100.0),
    "BALANCE_COMMAND": ("balance_command_t", 50.0),
    "ESTOP": ("estop_t", 10.0),
    "HEARTBEAT_alpha": ("heartbeat_t", 10.0),
    "HEARTBEAT_beta": ("heartbeat_t", 10.0),
    "MYSTERY": (None, 20.0),
}

SIM_LCM_RATES = {  # the channels of launch/sim_lcm.toml (launch/nodes/*.toml)
    "JOINT_COMMAND": ("joint_command_t", 1000.0), "GAIT_STATE": ("gait_state_t", 1000.0),
    "JOINT_STATE": ("joint_state_t", 1000.0), "LEG_KINEMATICS": ("leg_kinematics_t", 1000.0),
    "SERVO_PULSE": ("servo_pulse_t", 100.0), "ANKLE_TORQUE": ("ankle_torque_t", 100.0),
    "FOOT_FORCE": ("foot_force_t", 100.0), "ZMP": ("zmp_t", 50.0), "BALANCE_COMMAND": ("balance_command_t", 50.0),
    **{f"HEARTBEAT_{n}": ("heartbeat_t", 10.0) for n in ("fuzzy", "robot", "kinematics", "pendulum", "servo", "gait")},
}


def message(channel: str, seq: int, utime: int = 0) -> Any:
    """The seq-th message of `channel` in the test profile (None for the unknown type)."""
    from orchestrator.lcm.types import message_type

    type_name = (TEST_RATES.get(channel) or SIM_LCM_RATES[channel])[0]
    if type_name is None:
        return None
    m = message_type(type_name).cls()
    m.utime, m.seq, m.source_utime = utime, seq, utime
    phase = 2 * math.pi * seq
    if type_name == "zmp_t":
        m.world_x = math.nan
        m.world_y = 0.001 * (seq % 100)
        m.ctrl_y = 0.05 * math.sin(phase / 50)  # 1 Hz at 50 Hz
        m.ctrl_x = 0.0
        m.support_x_min, m.support_x_max, m.support_y_min, m.support_y_max = -0.05, 0.1, -0.04, 0.04
        m.margin = 0.0123
        m.inside = m.valid = True
        m.source = 1
    elif type_name == "gait_state_t":
        m.phase = 1
        m.support_leg = 1
        m.step_index = 7
        m.zmp_ref_x = 0.02
        m.zmp_ref_y = 0.04 * math.cos(phase / 400)  # 0.5 Hz at 200 Hz
        m.left_target = [0.01, 0.02, -0.25]
        m.right_target = [0.01, -0.02, -0.25]
        m.waist_x = 0.125
        m.waist_y = -0.0125
        m.done = False
    elif type_name in ("joint_state_t", "joint_command_t"):
        m.position = [round(0.1 * i - 0.4, 3) for i in range(10)]
        m.velocity = [math.nan] * 10
        if type_name == "joint_state_t":
            m.position_valid = True
    elif type_name == "servo_pulse_t":
        m.pulse = [1500 + 10 * i for i in range(10)]
    elif type_name == "balance_command_t":
        m.M = 0.2 * math.sin(phase / 100)
        m.e, m.de, m.dU = 0.001, -0.002, 0.0005
    elif type_name == "estop_t":
        m.engaged = False
        m.reason = "spy test"
    elif type_name == "heartbeat_t":
        node = channel.removeprefix("HEARTBEAT_")
        m.node = node
        m.steps = 100 * seq
        m.fmu_time = 0.1 * seq
        m.step_time_max = 0.0002
        if node == "beta":
            m.state, m.deadline_misses, m.decode_errors, m.stale_inputs = 2, 5, 1, 3
            m.last_error = "input ZMP stale: 0.31 s old"
        else:
            m.state, m.deadline_misses, m.decode_errors, m.stale_inputs = 1, 2, 0, 0
            m.last_error = ""
    elif type_name == "leg_kinematics_t":
        m.left_foot, m.right_foot, m.com = [0.0, 0.04, -0.3], [0.0, -0.04, -0.3], [0.0, 0.0, 0.1]
        m.support_leg = 1
        m.ankle_to_hip_x, m.ankle_to_hip_z = 0.01, 0.28
    elif type_name == "ankle_torque_t":
        m.theta = 0.01
        m.tau_required = 0.5
    elif type_name == "foot_force_t":
        m.left, m.right = [1.0, 1.1, 1.2, 1.3], [0.5, 0.6, 0.7, 0.8]
        m.total = sum(m.left) + sum(m.right)
        m.left_valid = m.right_valid = True
    return m


def encoded(channel: str, seq: int, utime: int) -> bytes:
    m = message(channel, seq, utime)
    return UNKNOWN_FINGERPRINT + UNKNOWN_PAYLOAD if m is None else m.encode()


def publish(url: str, duration: float, rates: dict[str, float], ring: int = 0) -> dict[str, int]:
    """Publish every channel at its rate for `duration` s. With `ring` > 0, cycle through that
    many pre-encoded messages per channel (cheap enough for 10,000 messages/s)."""
    import lcm

    lc = lcm.LCM(url)
    cache = {ch: [encoded(ch, k, 0) for k in range(ring)] for ch in rates} if ring else {}
    sent = dict.fromkeys(rates, 0)
    t0 = time.monotonic() + 0.05
    end = t0 + duration
    queue = [(t0, ch) for ch in rates]
    heapq.heapify(queue)
    pub = lc.publish
    while queue:
        due, ch = queue[0]
        if due >= end:
            break
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
            continue
        k = sent[ch]
        pub(ch, cache[ch][k % ring] if ring else encoded(ch, k, int(time.time() * 1e6)))
        sent[ch] = k + 1
        heapq.heapreplace(queue, (t0 + (k + 1) / rates[ch], ch))
    return sent


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--url", required=True)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--profile", choices=("test", "bench"), default="test")
    parser.add_argument("--total", type=float, default=10_000.0, help="bench: messages/s in total")
    args = parser.parse_args()
    if args.profile == "test":
        # As real-time as the nodes it stands for (where permitted): the tests' stimulus on time.
        # (Not for the benchmark: 10,000 messages/s above the spy under test would measure us.)
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(40))
        sent = publish(args.url, args.duration, {ch: hz for ch, (_, hz) in TEST_RATES.items()})
    else:
        scale = args.total / sum(hz for _, hz in SIM_LCM_RATES.values())
        sent = publish(args.url, args.duration, {ch: hz * scale for ch, (_, hz) in SIM_LCM_RATES.items()}, ring=64)
    print(json.dumps({"sent": sent}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
