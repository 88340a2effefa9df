"""`dany estop [--release]`: engage or release the e-stop by hand (estop_t on ESTOP). The servo
driver goes to its safe state at once and stays there until a release; `dany launch` engages it
itself when a node dies."""

from __future__ import annotations

import time

from orchestrator.hardware.process import utime_now
from orchestrator.lcm.url import resolve_url

REPEATS = 3  # the message is sent three times, 10 ms apart: one lost UDP datagram does not lose it


def estop_message(engaged: bool, reason: str, seq: int = 0) -> bytes:
    from orchestrator.lcm.types import package

    msg = package().estop_t()
    msg.utime = msg.source_utime = utime_now()
    msg.seq, msg.engaged, msg.reason = seq, engaged, reason
    return msg.encode()


def send_estop(url: str | None, channel: str, engaged: bool, reason: str) -> int:
    import lcm

    from orchestrator.lcm.launch import open_lcm

    lc = open_lcm(lcm, resolve_url(url))
    for i in range(REPEATS):
        lc.publish(channel, estop_message(engaged, reason, i))
        time.sleep(0.01)
    print(f"e-stop {'engaged' if engaged else 'released'} on {channel}: {reason}")
    return 0
