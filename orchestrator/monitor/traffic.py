"""The statistics engine of `dany spy`, without a UI: every message on an LCM URL, counted per
channel in a thread of its own; statistics and the latest decoded message on demand.

Per message the thread does only this: take the arrival time (time.monotonic() when LCM hands the
message to Python) and append it and the raw bytes to the channel's two deques, under a lock.
Everything else (rates, bandwidth, jitter, the type, decoding) is computed when a snapshot is
taken, a few times a second, from what the deques hold; only the latest message of a channel is
ever decoded, when it is shown. This keeps up with well over 10,000 messages/s (bench/bench_spy.py).

Definitions, over the window (the last `window` seconds, or everything since the start when
`window` is None, as `dany spy --once` does; never longer than the time since the start):
- rate: messages arrived in the window / the window's length, Hz;
- bandwidth: their bytes / the window's length, bytes/s (the LCM payload: the encoded message,
  without LCM's UDP header);
- jitter: the standard deviation of the intervals between consecutive arrivals in the window, s
  (with the interval's p50, p99 and max);
- age: the time since the last arrival, s."""

from __future__ import annotations

import contextlib
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import islice
from typing import Any

from orchestrator.errors import DanyError
from orchestrator.lcm.receive_buffer import with_receive_buffer

QUEUE_CAPACITY = 1_000_000  # messages LCM may hold for us before it drops (its default is 30)
HISTORY = 500_000  # messages kept per channel at most (the window's; a guard against a runaway channel)


class _Channel:
    __slots__ = ("name", "count", "nbytes", "times", "datas", "last_time", "last_data")

    def __init__(self, name: str) -> None:
        self.name = name
        self.count = 0  # since the start
        self.nbytes = 0
        self.last_time = 0.0  # the last message, once it has left the window (else times[-1], datas[-1])
        self.last_data = b""
        self.times: deque[float] = deque(maxlen=HISTORY)
        self.datas: deque[bytes] = deque(maxlen=HISTORY)


@dataclass(frozen=True)
class ChannelStats:
    """One channel at a snapshot. Times in s, rate in Hz, bandwidth in bytes/s."""

    channel: str
    count: int  # messages since the start
    bytes_total: int
    in_window: int  # messages in the window
    rate: float
    bandwidth: float
    age: float
    jitter: float | None  # std dev of the intervals; None with fewer than 3 messages in the window
    interval_mean: float | None
    interval_p50: float | None
    interval_p99: float | None
    interval_max: float | None
    data: bytes  # the latest message, raw

    @property
    def size(self) -> int:
        return len(self.data)


@dataclass(frozen=True)
class Snapshot:
    time: float  # monotonic
    elapsed: float  # s since the start
    window: float  # s the rates are over
    channels: dict[str, ChannelStats] = field(default_factory=dict)

    @property
    def rate(self) -> float:
        return sum(c.rate for c in self.channels.values())

    @property
    def bandwidth(self) -> float:
        return sum(c.bandwidth for c in self.channels.values())

    @property
    def count(self) -> int:
        return sum(c.count for c in self.channels.values())


class Traffic:
    """Subscribes `channel` (an LCM regex, the whole name) on `url` and counts in a thread.
    `start()` returns once subscribed; DanyError if the URL cannot be opened."""

    def __init__(self, url: str, channel: str = ".*", window: float | None = 5.0) -> None:
        self.url = url
        self.channel = channel
        self.window = window
        self._channels: dict[str, _Channel] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._error: str | None = None
        self._thread = threading.Thread(target=self._run, name="dany-spy-lcm", daemon=True)
        self.start_time = time.monotonic()

    def start(self) -> Traffic:
        self._thread.start()
        self._ready.wait()
        if self._error:
            raise DanyError(self._error)
        self.start_time = time.monotonic()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)

    def __enter__(self) -> Traffic:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- the LCM thread ------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            import lcm

            lc = lcm.LCM(with_receive_buffer(self.url))
            lc.subscribe(self.channel, self._on_message).set_queue_capacity(QUEUE_CAPACITY)
        except Exception as e:  # the binding raises RuntimeError, OSError or ValueError
            self._error = f"cannot listen on LCM URL {self.url!r}: {e}"
            self._ready.set()
            return
        self._ready.set()
        handle = lc.handle_timeout
        stop = self._stop.is_set
        while not stop():
            handle(100)

    def _on_message(self, channel: str, data: bytes) -> None:
        t = time.monotonic()
        with self._lock:
            ch = self._channels.get(channel)
            if ch is None:
                ch = self._channels[channel] = _Channel(channel)
            ch.count += 1
            ch.nbytes += len(data)
            ch.times.append(t)
            ch.datas.append(data)

    # --- on demand -----------------------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        """Statistics of every channel now (see the module's definitions)."""
        import numpy as np

        now = time.monotonic()
        elapsed = now - self.start_time
        span = elapsed if self.window is None else min(self.window, elapsed)
        cutoff = now - span
        raw: list[tuple[_Channel, int, int, list[float], int, float, bytes]] = []
        with self._lock:
            for ch in self._channels.values():
                times, datas = ch.times, ch.datas
                while times and times[0] < cutoff:
                    if len(times) == 1:  # the channel's last message leaves the window: keep it aside
                        ch.last_time, ch.last_data = times[0], datas[0]
                    times.popleft()
                    datas.popleft()
                if times:
                    last_time, last_data = times[-1], datas[-1]
                else:
                    last_time, last_data = ch.last_time, ch.last_data
                raw.append((ch, ch.count, ch.nbytes, list(times), sum(map(len, datas)), last_time, last_data))
        channels = {}
        for ch, count, total, arrivals, nbytes, last_time, data in raw:
            jitter = mean = p50 = p99 = top = None
            if len(arrivals) >= 3:
                intervals = np.diff(np.asarray(arrivals))
                jitter = float(intervals.std())
                mean = float(intervals.mean())
                p50, p99 = (float(v) for v in np.percentile(intervals, [50, 99]))
                top = float(intervals.max())
            rate = len(arrivals) / span if span > 0 else 0.0
            bandwidth = nbytes / span if span > 0 else 0.0
            channels[ch.name] = ChannelStats(ch.name, count, total, len(arrivals), rate, bandwidth, now - last_time,
                                             jitter, mean, p50, p99, top, data)
        return Snapshot(now, elapsed, span, dict(sorted(channels.items())))

    def since(self, channel: str, seen: int, limit: int) -> tuple[list[tuple[float, bytes]], int]:
        """The messages of `channel` after the first `seen` (as far as the window still holds
        them), at most `limit` of them evenly spread, with their arrival times; and the count to
        pass as `seen` next time."""
        with self._lock:
            ch = self._channels.get(channel)
            if ch is None:
                return [], seen
            new = min(ch.count - seen, len(ch.times))
            if new <= 0:
                return [], ch.count
            first = len(ch.times) - new
            step = max(1, -(-new // limit))
            start = first + (new - 1) % step  # the newest message is always among them
            times = list(islice(ch.times, start, None, step))
            datas = list(islice(ch.datas, start, None, step))
            return list(zip(times, datas, strict=True)), ch.count


class TrafficProcess:
    """A Traffic in a child process of its own, with the same snapshot() and since(): the arrival
    times it takes are then not delayed by whatever the caller's thread does with the GIL (the
    terminal UI draws for tens of ms at a time, which would show as jitter), and it runs on another
    core. One request and one answer over a pipe per call."""

    def __init__(self, url: str, channel: str = ".*", window: float | None = 5.0) -> None:
        import multiprocessing

        self.url, self.channel, self.window = url, channel, window
        ctx = multiprocessing.get_context("fork")  # started before any thread of the caller
        self._conn, child = ctx.Pipe()
        self._process = ctx.Process(target=_serve, args=(child, url, channel, window), name="dany-spy-engine",
                                    daemon=True)

    def start(self) -> TrafficProcess:
        self._process.start()
        error = self._conn.recv()
        if error:
            self._process.join(2.0)
            raise DanyError(error)
        return self

    def _ask(self, *request: Any) -> Any:
        self._conn.send(request)
        return self._conn.recv()

    def snapshot(self) -> Snapshot:
        return self._ask("snapshot")

    def since(self, channel: str, seen: int, limit: int) -> tuple[list[tuple[float, bytes]], int]:
        return self._ask("since", channel, seen, limit)

    def stop(self) -> None:
        if self._process.is_alive():
            with contextlib.suppress(OSError):
                self._conn.send(("stop",))
            self._process.join(2.0)
            if self._process.is_alive():
                self._process.kill()
        self._conn.close()

    def __enter__(self) -> TrafficProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _serve(conn: Any, url: str, channel: str, window: float | None) -> None:
    """The child of TrafficProcess: answers requests until "stop" or the parent is gone."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the UI's to handle
    traffic = Traffic(url, channel, window)
    try:
        traffic.start()
    except DanyError as e:
        conn.send(str(e))
        return
    conn.send(None)
    try:
        while True:
            request = conn.recv()
            if request[0] == "snapshot":
                conn.send(traffic.snapshot())
            elif request[0] == "since":
                conn.send(traffic.since(*request[1:]))
            else:
                break
    except (EOFError, OSError):
        pass
    finally:
        traffic.stop()


def listen(url: str, channel: str, seconds: float, on_tick: Callable[[Traffic], Any] | None = None) -> Snapshot:
    """Listen `seconds` and return the snapshot over all of them (dany spy --once)."""
    with Traffic(url, channel, window=None) as traffic:
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            time.sleep(min(left, 0.1))
            if on_tick:
                on_tick(traffic)
        return traffic.snapshot()
