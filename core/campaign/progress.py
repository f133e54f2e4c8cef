"""A one-line progress bar on stderr: runs done, successes so far, and the time left.

On a terminal the line is redrawn in place; otherwise (a log file, a pipe) a line is printed every
twentieth of the campaign. The time left extrapolates this session's pace (finished runs per second).
"""

from __future__ import annotations

import sys
import time


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class Progress:
    def __init__(self, total: int, done: int, successes: int, stream=None, width: int = 24):
        self.total, self.done, self.successes = total, done, successes
        self.start_done = done
        self.stream = stream or sys.stderr
        self.width = width
        self.t0 = time.perf_counter()
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self._every = max(1, total // 20)

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(round(frac * self.width))
        ok = f"{self.successes} ok ({100 * self.successes / self.done:.1f}%)" if self.done else "0 ok"
        new = self.done - self.start_done
        elapsed = time.perf_counter() - self.t0
        left = "?" if new == 0 else _clock(elapsed / new * (self.total - self.done))
        return f"[{bar:<{self.width}}] {self.done}/{self.total} runs, {ok}, {_clock(elapsed)} elapsed, {left} left"

    def update(self, success: bool) -> None:
        self.done += 1
        self.successes += int(success)
        if self.tty:
            print("\r" + self.line(), end="", file=self.stream, flush=True)
        elif self.done % self._every == 0 or self.done == self.total:
            print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)
