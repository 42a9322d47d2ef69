"""Progress of long runs: step timings always, progress lines on a terminal (stderr) only."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Step timings, and progress lines on a terminal (stderr), nothing elsewhere."""

    def __init__(self, enabled: bool | None = None):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.timings: dict[str, float] = {}

    def step(self, name: str):
        progress = self

        class _Step:
            def __enter__(self):
                self.t = time.perf_counter()
                progress.say(f"{name} ...")
                return self

            def __exit__(self, *exc):
                dt = time.perf_counter() - self.t
                progress.timings[name] = round(dt, 3)
                progress.say(f"{name}: {dt:.1f} s", end="\n")
                return False

        return _Step()

    def say(self, text: str, end: str = "") -> None:
        if self.enabled:
            print(f"\r\033[K{text}", end=end, file=sys.stderr, flush=True)

    def levels(self, name: str):
        return lambda level, cells, leaves: self.say(f"{name}: level {level}, {cells:,} cells, {leaves:,} leaves")

    def pieces(self, name: str):
        return lambda what, split, pending, done: self.say(
            f"{name}: pieces of {what}, split {split}, {pending:,} boxes to cut, {done:,} pieces")
