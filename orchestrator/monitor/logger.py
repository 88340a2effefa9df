"""Recording LCM traffic into event logs (`dany log`): the file names of a recording (one file,
auto-incremented names, or a rotation) and the subscriber that writes every message it receives.

The options follow lcm-logger's: `--increment` writes FILE.00, FILE.01, ... (the first name that
does not exist, then the next ones), `--rotate K` always writes FILE.0 and shifts the older files
to FILE.1 .. FILE.(K-1), deleting the oldest, `--split-mb N` starts the next file once the current
one exceeds N MiB (it needs one of the two). Unlike lcm-logger, `--rotate` also shifts the files
of an earlier recording out of the way when it starts (lcm-logger appends to FILE.0)."""

from __future__ import annotations

import math
import re
import select
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

from orchestrator.errors import DanyError
from orchestrator.monitor.eventlog import EventLogWriter

FLUSH_INTERVAL = 0.1  # s: buffered events go to the OS at least this often (lcm-logger's default)
BATCH = 1000  # messages handled per wake-up before the flush and the signals are looked at
DRAIN_LIMIT = 1.0  # s: at the stop, what LCM still holds is written for at most this long


class LogFiles:
    """The names one recording writes, in order."""

    def __init__(self, path: Path, increment: bool = False, rotate: int | None = None, force: bool = False) -> None:
        if increment and rotate is not None:
            raise DanyError("--increment and --rotate: one naming scheme at a time")
        if rotate is not None and rotate < 1:
            raise DanyError(f"--rotate: must keep at least one file, got {rotate}")
        self.path, self.increment, self.rotate, self.force = path, increment, rotate, force
        self._next = 0  # --increment: the next number to try
        self.opened: list[Path] = []
        self.moved: dict[Path, Path | None] = {}  # the last rotation: old name -> new name (None: deleted)

    @property
    def can_split(self) -> bool:
        return self.increment or self.rotate is not None

    def next(self) -> Path:
        """The next file's name, with the rotation done; the folder exists."""
        if self.increment:
            while True:
                name = self.path.with_name(f"{self.path.name}.{self._next:02d}")
                self._next += 1
                if not name.exists():
                    break
        elif self.rotate is not None:
            self._shift()
            name = self.path.with_name(f"{self.path.name}.0")
        else:
            name = self.path
            if self.opened:
                raise DanyError("a single-file recording cannot take a second file")
            if name.exists() and not self.force:
                raise DanyError(f"{name}: the file exists (--force overwrites it, --increment picks a new name)")
        try:
            name.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise DanyError(f"{name.parent}: cannot create the folder: {e.strerror or e}") from None
        self.opened.append(name)
        return name

    def _shift(self) -> None:
        assert self.rotate is not None
        numbered = [self.path.with_name(f"{self.path.name}.{i}") for i in range(self.rotate)]
        self.moved = {}
        try:
            if numbered[-1].exists():
                numbered[-1].unlink()
                self.moved[numbered[-1]] = None
            for older, newer in zip(reversed(numbered[1:]), reversed(numbered[:-1]), strict=True):
                if newer.exists():
                    newer.rename(older)
                    self.moved[newer] = older
        except OSError as e:
            raise DanyError(f"{self.path}: cannot rotate the log files: {e.strerror or e}") from None


@dataclass
class FileStats:
    path: Path
    events: int
    size: int  # bytes


@dataclass
class Recording:
    """What a recording wrote: the files still on disk (a rotation deletes the oldest) and the totals."""

    files: list[FileStats] = field(default_factory=list)
    events: int = 0
    size: int = 0  # bytes
    seconds: float = 0.0


class Logger:
    """Writes each message it is handed into the current file, opening the next one when the current
    one exceeds split_bytes (or when split() is called). Timestamps: the wall-clock time at which the
    message is handed over, in us (LCM's Python binding does not pass its receive time on)."""

    def __init__(self, files: LogFiles, split_bytes: int | None = None) -> None:
        if split_bytes is not None and not files.can_split:
            raise DanyError("--split-mb needs --increment or --rotate (the names of the next files)")
        self.files = files
        self.split_bytes = split_bytes if split_bytes is not None else math.inf
        self.recording = Recording()
        self.writer = EventLogWriter(files.next())
        self._now = time.time_ns

    def handle(self, channel: str, data: bytes) -> None:
        writer = self.writer
        if writer.size > self.split_bytes:
            self.split()
            writer = self.writer
        writer.write(channel, data, self._now() // 1000)

    def split(self) -> None:
        """Close the current file and go on in the next one."""
        self._close_current()
        path = self.files.next()
        moved = self.files.moved
        kept = []
        for f in self.recording.files:
            if f.path not in moved:
                kept.append(f)
            elif (new := moved[f.path]) is not None:
                kept.append(FileStats(new, f.events, f.size))
        self.recording.files = kept
        self.writer = EventLogWriter(path)

    def _close_current(self) -> None:
        w = self.writer
        if not w.closed:
            w.close()
            self.recording.files.append(FileStats(w.path, w.events, w.size))
            self.recording.events += w.events
            self.recording.size += w.size

    def flush(self) -> None:
        self.writer.flush()

    def close(self) -> Recording:
        self._close_current()
        return self.recording

    def abandon(self) -> None:
        """Close and delete the file before anything was written to it (LCM could not be opened)."""
        w = self.writer
        w.close()
        if w.events == 0:
            w.path.unlink(missing_ok=True)


class _Stop:
    """SIGINT and SIGTERM end the recording; SIGHUP starts the next file (as lcm-logger)."""

    def __init__(self) -> None:
        self.stop = False
        self.hup = False
        self._saved: dict[int, Any] = {}

    def _on(self, signum: int, frame: FrameType | None) -> None:
        if signum == getattr(signal, "SIGHUP", None):
            self.hup = True
        else:
            self.stop = True

    def __enter__(self) -> _Stop:
        for sig in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)):
            if sig is not None:
                self._saved[sig] = signal.signal(sig, self._on)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._saved.items():
            signal.signal(sig, handler)


def check_options(channel: str, duration: float | None) -> re.Pattern[str]:
    """The channel pattern compiled; DanyError for a bad pattern or duration."""
    try:
        pattern = re.compile(channel)
    except re.error as e:
        raise DanyError(f"--channel: not a regular expression: {channel!r}: {e}") from None
    if duration is not None and not duration > 0:
        raise DanyError(f"--duration: must be > 0 s, got {duration}")
    return pattern


def record(url: str, logger: Logger, channel: str = ".*", invert: bool = False, duration: float | None = None,
           queue: int = 100_000, on_start: Callable[[], None] | None = None) -> Recording:
    """Subscribe to `channel` (a regular expression of whole channel names; with invert, every
    channel it does not match) on url and log until SIGINT/SIGTERM or `duration` seconds."""
    pattern = check_options(channel, duration)
    import lcm

    from orchestrator.lcm.launch import open_lcm

    handle = logger.handle
    if invert:
        excluded: dict[str, bool] = {}
        match = pattern.fullmatch

        def on_message(name: str, data: bytes) -> None:
            skip = excluded.get(name)
            if skip is None:
                skip = excluded[name] = match(name) is not None
            if not skip:
                handle(name, data)
    else:
        on_message = handle
    with _Stop() as signals:
        start = time.monotonic()
        try:
            lc = open_lcm(lcm, url)
        except DanyError:
            logger.abandon()
            raise
        try:
            subscription = lc.subscribe(".*" if invert else channel, on_message)
            # LCM holds 30 messages per subscription by default and drops the rest unseen.
            subscription.set_queue_capacity(queue)
            start = time.monotonic()
            if on_start is not None:
                on_start()
            _loop(lc, logger, signals, start + duration if duration is not None else math.inf)
            _drain(lc)
            lc.unsubscribe(subscription)
        finally:
            logger.recording.seconds = time.monotonic() - start
            recording = logger.close()
    return recording


def _loop(lc: Any, logger: Logger, signals: _Stop, deadline: float) -> None:
    """Handle messages until stopped. The wait is Python's select (a signal runs its handler and the
    wait goes on, PEP 475); LCM's own waits would fail with EINTR. Then a batch of what is queued."""
    fd = lc.fileno()
    next_flush = time.monotonic() + FLUSH_INTERVAL
    failures = 0
    while not signals.stop:
        now = time.monotonic()
        if now >= deadline:
            return
        if select.select([fd], [], [], min(FLUSH_INTERVAL, deadline - now))[0]:
            for _ in range(BATCH):
                try:
                    if lc.handle_timeout(0) <= 0:
                        break
                    failures = 0
                except OSError:  # a signal landed in LCM's own (zero) wait, or LCM failed
                    failures += 1
                    if failures > 100:
                        raise DanyError("LCM failed to hand over messages (lcm_handle_timeout returned -1)") from None
                    break
        now = time.monotonic()
        if now >= next_flush:
            logger.flush()
            next_flush = now + FLUSH_INTERVAL
        if signals.hup:
            signals.hup = False
            if logger.files.can_split:
                logger.split()


def _drain(lc: Any) -> None:
    """Handle what LCM already received (queued for us) before the stop."""
    end = time.monotonic() + DRAIN_LIMIT
    while time.monotonic() < end:
        try:
            if lc.handle_timeout(0) <= 0:
                return
        except OSError:
            return


def describe(recording: Recording) -> list[str]:
    lines = [f"{f.path}: {f.events} event{'s' * (f.events != 1)}, {f.size / 1e6:.3f} MB" for f in recording.files]
    rate = recording.events / recording.seconds if recording.seconds > 0 else 0.0
    lines.append(f"logged {recording.events} events ({recording.size / 1e6:.3f} MB) in {recording.seconds:.1f} s, "
                 f"{rate:.0f} msg/s")
    return lines


