"""A one-line progress bar on stderr, redrawn at most ten times a second."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    def __init__(self, start: float, stop: float, stream: TextIO | None = None, width: int = 30) -> None:
        self.start, self.stop, self.width = start, stop, width
        self.stream = stream or sys.stderr
        self._began = time.perf_counter()
        self._drawn_at = -1.0
        self.visible = False

    def __call__(self, t: float) -> None:
        now = time.perf_counter()
        if now - self._drawn_at < 0.1:
            return
        self._drawn_at = now
        self.draw(t, now)

    def draw(self, t: float, now: float | None = None) -> None:
        now = time.perf_counter() if now is None else now
        fraction = min(1.0, max(0.0, (t - self.start) / (self.stop - self.start)))
        filled = int(round(fraction * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        elapsed = now - self._began
        self.stream.write(f"\r[{bar}] {fraction * 100:5.1f}%  t={t:.3f} s  {elapsed:.1f} s wall")
        self.stream.flush()
        self.visible = True

    def clear(self) -> None:
        """Erase the bar (before other output on the same stream, and at the end)."""
        if self.visible:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self.visible = False
