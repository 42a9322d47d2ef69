"""Drawing in a forked process: the command line's figures on two cores.

`fork_drawing(draw)` runs ``draw`` (-> list of paths) in a child forked from this process and
returns a `Forked` whose `wait` gives the child's paths, or None if the child failed, hung or
could not be forked, so that the caller draws them itself. Only for drawing (numpy,
matplotlib): nothing the child inherits is written back.
"""

from __future__ import annotations

import json
import os
import select
import sys
import traceback
import warnings
from pathlib import Path

__all__ = ["fork_drawing", "Forked", "FORKED_TIMEOUT"]

FORKED_TIMEOUT = 600.0   # seconds: a child drawing longer than this is taken to hang, killed, redrawn here


class Forked:
    """A forked process drawing figures: `wait` gives its paths, or None if it failed, hung or
    was killed (its traceback on stderr); `cancel` ends it (this process failed meanwhile)."""

    def __init__(self, pid: int, read: int):
        self.pid, self.read = pid, read

    def wait(self, timeout: float | None = None):
        try:
            ready, _, _ = select.select([self.read], [], [], FORKED_TIMEOUT if timeout is None else timeout)
            if not ready:
                self.cancel()
                return None
            with os.fdopen(self.read) as pipe:
                text = pipe.read()
            _, status = os.waitpid(self.pid, 0)
        except (OSError, ValueError):
            self.cancel()
            return None
        if os.waitstatus_to_exitcode(status) != 0 or not text:
            return None
        return [Path(p) for p in json.loads(text)]

    def cancel(self) -> None:
        for end in (lambda: os.kill(self.pid, 9), lambda: os.waitpid(self.pid, 0), lambda: os.close(self.read)):
            try:
                end()
            except OSError:
                pass


def fork_drawing(draw) -> Forked | None:
    """Run ``draw`` (-> list of paths) in a forked process; None where the system cannot fork.
    The process only draws (numpy, matplotlib): nothing it inherits is written back."""
    if not hasattr(os, "fork"):
        return None
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        read, write = os.pipe()
    except OSError:
        return None
    try:
        with warnings.catch_warnings():   # Python 3.12 warns of forking with threads (the cache's saver, OpenMP's)
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
    except OSError:   # no memory or processes left for a child: drawn here
        os.close(read)
        os.close(write)
        return None
    if pid == 0:   # the child: draw, report the paths, exit without running the parent's exit handlers
        code = 1
        try:
            os.close(read)
            paths = [str(p) for p in draw()]
            with os.fdopen(write, "w") as pipe:
                json.dump(paths, pipe)
            code = 0
        except BaseException:
            traceback.print_exc(file=sys.stderr)
        finally:
            os._exit(code)
    os.close(write)
    return Forked(pid, read)
