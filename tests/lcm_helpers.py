"""Helpers for the LCM tests: a recorder of every message on a URL (in a thread of the test
process), decoding by fingerprint, and `dany node` processes."""

from __future__ import annotations

import contextlib
import os
import select
import subprocess
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tests.conftest import ROOT

URL = "udpm://239.255.76.67:7667?ttl=0"


def private_url() -> str:
    """The loopback multicast group on a UDP port of its own: LCM traffic of other tests (or of
    a robot on this machine) stays apart. On a machine without a multicast route (an isolated
    network namespace) LCM needs `ip route add 239.0.0.0/8 dev lo` first."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        port = s.getsockname()[1]
    return f"udpm://239.255.76.67:{port}?ttl=0"


@dataclass
class Recorder:
    """Records (receive time, raw bytes) per channel until stopped."""

    url: str = URL
    messages: dict[str, list[tuple[float, bytes]]] = field(default_factory=lambda: defaultdict(list))

    def __post_init__(self) -> None:
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        self._ready.wait(10)

    def _on(self, channel: str, data: bytes) -> None:
        with self._lock:
            self.messages[channel].append((time.time(), data))

    def _run(self) -> None:
        import lcm

        # As real-time as the nodes (where permitted), so that the recorder keeps up with them:
        # LCM's receive thread, created with the LCM instance, inherits this thread's policy.
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(40))
        from orchestrator.lcm.receive_buffer import with_receive_buffer

        # Seconds of traffic in the socket's buffer, as every process of ours asks for.
        self._lc = lcm.LCM(with_receive_buffer(self.url))
        # LCM keeps 30 messages per subscription by default and drops the rest unseen: the
        # recorder's Python thread may fall that far behind at thousands of messages per second.
        self._lc.subscribe(".*", self._on).set_queue_capacity(100_000)
        self._ready.set()
        fd = self._lc.fileno()
        while not self._stop.is_set():
            if select.select([fd], [], [], 0.05)[0]:
                self._lc.handle()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def decoded(self, channel: str) -> list[Any]:
        from orchestrator.lcm.types import by_fingerprint

        with self._lock:
            items = list(self.messages.get(channel, []))
        return [by_fingerprint()[data[:8]].cls.decode(data) for _, data in items]

    def times(self, channel: str) -> list[float]:
        with self._lock:
            return [t for t, _ in self.messages.get(channel, [])]

    def wait_for(self, channel: str, predicate: Any = None, timeout: float = 10.0) -> Any:
        """The first decoded message on channel for which predicate holds (polling)."""
        deadline = time.time() + timeout
        seen = 0
        while time.time() < deadline:
            msgs = self.decoded(channel)
            for msg in msgs[seen:]:
                if predicate is None or predicate(msg):
                    return msg
            seen = len(msgs)
            time.sleep(0.02)
        raise AssertionError(f"no matching message on {channel} within {timeout} s")

    def publish(self, channel: str, data: bytes) -> None:
        self._lc.publish(channel, data)


def dany_process(*args: str | Path, **kwargs: Any) -> subprocess.Popen[str]:
    env = dict(os.environ, **kwargs.pop("env", {}))
    return subprocess.Popen([sys.executable, "-m", "orchestrator", *map(str, args)], cwd=kwargs.pop("cwd", ROOT),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **kwargs)


@contextmanager
def recording(url: str = URL) -> Iterator[Recorder]:
    recorder = Recorder(url)
    try:
        yield recorder
    finally:
        recorder.stop()


def ensure_multicast() -> None:
    """LCM's UDP multicast must loop back on this machine. Where it does not (an isolated network
    namespace without a multicast route) and we are root, add the route LCM needs:
    `ip route add 239.0.0.0/8 dev lo`; otherwise fail with what to do."""
    if _loops_back():
        return
    if os.geteuid() == 0:
        for command in (["ip", "link", "set", "lo", "up"], ["ip", "route", "add", "239.0.0.0/8", "dev", "lo"]):
            subprocess.run(command, capture_output=True, check=False)
        if _loops_back():
            return
    raise AssertionError("LCM multicast does not loop back here: run `ip route add 239.0.0.0/8 dev lo` as root")


def _loops_back() -> bool:
    import lcm

    url = private_url()
    try:
        lc = lcm.LCM(url)
    except Exception:
        return False
    got: list[bytes] = []
    lc.subscribe("DANY_SELF_TEST", lambda _, data: got.append(data))
    lc.publish("DANY_SELF_TEST", b"ping")
    deadline = time.time() + 1.0
    while not got and time.time() < deadline:
        if select.select([lc.fileno()], [], [], 0.05)[0]:
            lc.handle()
    return bool(got)


# A run during which the hypervisor took more than this share of the CPU time did not get the
# machine it needs for real time: with 26 % stolen, launch/sim_lcm.toml's gait missed a quarter of
# its 1 ms ticks here (the VM's vCPUs were not running when the timers fired), at 39 % processes
# stalled for half a second. What such a run shows of the real-time quality (rates, misses, the
# loop's ZMP) says more of the host than of the code: the tests check the behaviour that holds
# whatever the timing, and `realtime_checks` skips the rest with the measured steal as the reason.
# The real-time figures are `make bench`'s (bench/bench_lcm.py).
STARVED_STEAL = 0.05


def _cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs so far, from /proc/stat (the kernel's accounting); (0, 0)
    where it cannot be read."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9]]
    except (OSError, ValueError):
        return 0, 0
    return fields[7], sum(fields)


class HostCpu:
    """The share of CPU time the host stole from this virtual machine while a block ran (/proc/stat's
    steal over all CPU time): measured by the kernel, independent of the code under test.

        with HostCpu() as host:
            ...run...
        realtime_checks(host)  # skips the rest of the test where the host starved the run"""

    def __init__(self) -> None:
        self.steal = 0.0

    def __enter__(self) -> HostCpu:
        self._start = _cpu_times()
        return self

    def __exit__(self, *exc: object) -> None:
        steal, total = (b - a for a, b in zip(self._start, _cpu_times(), strict=True))
        self.steal = steal / total if total > 0 else 0.0

    @property
    def starved(self) -> bool:
        return self.steal > STARVED_STEAL

    def __str__(self) -> str:
        return f"the host stole {self.steal:.1%} of the CPU time" + (" (starved)" if self.starved else "")

    __repr__ = __str__


def realtime_checks(host: HostCpu, what: str = "real-time checks") -> None:
    """Skip the rest of a test, its real-time checks, when the host starved the run (HostCpu)."""
    if host.starved:
        import pytest

        pytest.skip(f"{what}: skipped, the host stole {host.steal:.1%} of the CPU time during the run (over "
                    f"{STARVED_STEAL:.0%}: real time needs the machine's CPUs; the timing figures are make bench's)")
