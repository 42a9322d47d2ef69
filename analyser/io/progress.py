"""Progress of long runs: step timings always; progress on a terminal (stderr), or as plain lines
for a log where asked ("lines": each step's start and end, and a line every ``LINES_EVERY``
seconds within a long step)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


LINES_EVERY = 30.0   # seconds between two progress lines within a step, in "lines" mode


class Progress:
    """Step timings, and progress on stderr: rewritten in place (``enabled`` True; by default
    where stderr is a terminal), as plain lines for a log (``enabled`` "lines"), or none (False)."""

    def __init__(self, enabled: bool | str | None = None):
        if enabled not in (None, True, False, "lines"):
            raise ValueError(f"progress must be True, False, None or 'lines', got {enabled!r}")
        self.lines = enabled == "lines"
        self.enabled = sys.stderr.isatty() if enabled is None else bool(enabled)
        self.timings: dict[str, float] = {}
        self._last = -float("inf")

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
        if not self.enabled:
            return
        if not self.lines:
            print(f"\r\033[K{text}", end=end, file=sys.stderr, flush=True)
            return
        now = time.monotonic()
        if end == "\n" or text.endswith(" ...") or now - self._last >= LINES_EVERY:
            print(f"analyser: {text}", file=sys.stderr, flush=True)
            self._last = now

    def levels(self, name: str):
        return lambda level, cells, leaves: self.say(f"{name}: level {level}, {cells:,} cells, {leaves:,} leaves")

    def pieces(self, name: str):
        return lambda what, split, pending, done: self.say(
            f"{name}: pieces of {what}, split {split}, {pending:,} boxes to cut, {done:,} pieces")
