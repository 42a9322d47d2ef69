"""Where the designs of a sweep run: one task per design, on a local process pool or a Dask cluster.

A task (`DesignTask`) carries everything a worker needs, the robot file's source included,
so that a Dask worker on another machine can run it; it writes the design's files into its
folder (atomically, ``result.json`` last: a design is finished when that file exists) and
returns the same record. Its time and memory budgets are watched from a thread of the worker:
over budget, an exception is raised in the analysing thread and the design is recorded as
failed with the reason; the worker goes on with the next design.

The engines measured here (DESIGN.md section 3): the stdlib process pool starts at once
(39 MiB), a Dask LocalCluster in 0.6-0.9 s (213 MiB); so the pool is the default and Dask
is for clusters (``scheduler`` = the address of a running scheduler).
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import hashlib
import multiprocessing
import os
import signal
import socket
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path

from ..analysis import analyse
from ..model.errors import AnalyserError, InputError
from ..model.loader import load_robot
from ..numerics.cache import atomic_write_json, atomic_write_text, cache_dir
from ..options import Options
from ..result import ROBOT_FILE

__all__ = ["DesignTask", "run_design", "BudgetExceeded", "PoolEngine", "DaskEngine", "RESULT_FILE"]

RESULT_FILE = "result.json"


class BudgetExceeded(Exception):
    """Raised in the analysing thread when a design runs over its time or memory budget."""


@dataclass(frozen=True)
class DesignTask:
    """One design to analyse: the robot file (path and source), its geometry, the options,
    the folder to write to, the budgets (seconds, bytes; None: none) and the record so far."""
    robot_file: str
    robot_source: str
    params: dict
    options: Options
    folder: str
    record: dict
    time_budget: float | None = None
    memory_budget: float | None = None
    report: bool = True
    threads: int | None = None   # OpenMP threads of the compiled kernels (None: as the worker has them)


def _rss() -> int | None:
    """This process's resident memory in bytes (Linux), or None where it cannot be read."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return None


def _set_async_exc(thread_id: int, exc) -> int:
    """PyThreadState_SetAsyncExc: ``exc`` (None: clear) raised in the thread ``thread_id`` at its
    next Python instruction; returns the number of thread states it was set on."""
    return ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(thread_id),
                                                      None if exc is None else ctypes.py_object(exc))


class _Budget:
    """Watch the time and resident memory of the current thread's work; over budget, raise
    `BudgetExceeded` in it and keep the reason.

    In a process's main thread (a pool's worker runs each design so) the exception comes from a
    signal handler (SIGUSR1, sent by the watching thread), which Python runs in the main thread
    only. An asynchronous exception set on the thread (PyThreadState_SetAsyncExc) had hung sweeps:
    a thread the work starts has its state made with the starter's id until it runs, the
    exception was set on it too and killed it before it said it had started, and the starter
    waited for it forever (reproduced: a loop starting thread pools under short budgets hangs
    within 300 budgets). Elsewhere (a dask worker's thread) the asynchronous exception remains,
    undone and tried again when set on two thread states, as Python's documentation says; the
    new thread may take its id in between, so there the hang is rarer, not impossible.
    """

    SIGNAL = signal.SIGUSR1
    POLL = 0.1   # seconds between the watcher's checks

    def __init__(self, seconds: float | None, memory: float | None):
        self.seconds, self.memory, self.reason = seconds, memory, None
        self._stop = threading.Event()
        self._thread_id = threading.get_ident()
        self._by_signal = threading.current_thread() is threading.main_thread()
        self._armed = False

    def _raise(self, reason: str) -> bool:
        """Raise BudgetExceeded in the work's thread; False where it could not be done now."""
        self.reason = reason   # before the exception: the work reads it when it catches it
        if self._by_signal:
            signal.pthread_kill(self._thread_id, self.SIGNAL)
            return True
        if _set_async_exc(self._thread_id, BudgetExceeded) > 1:
            _set_async_exc(self._thread_id, None)
            self.reason = None
            return False
        return True

    def _on_signal(self, signum, frame):
        if self._armed and self.reason is not None:
            self._armed = False
            raise BudgetExceeded(self.reason)

    def _watch(self) -> None:
        start = time.monotonic()
        while not self._stop.wait(self.POLL):
            reason = None
            if self.seconds is not None and time.monotonic() - start > self.seconds:
                reason = f"over its time budget of {self.seconds:g} s"
            rss = _rss() if self.memory is not None and reason is None else None
            if rss is not None and rss > self.memory:
                reason = f"over its memory budget of {self.memory / 2**30:.3g} GiB (resident {rss / 2**30:.3g} GiB)"
            if reason is not None and self._raise(reason):
                return

    def __enter__(self):
        if self.seconds is not None or self.memory is not None:
            if self._by_signal:
                self._previous = signal.signal(self.SIGNAL, self._on_signal)
                self._armed = True
            self._watcher = threading.Thread(target=self._watch, daemon=True)
            self._watcher.start()
        return self

    def __exit__(self, exc_type, exc, tb):
        self._stop.set()
        try:
            if hasattr(self, "_watcher"):
                self._watcher.join()   # no signal is sent after this (one sent before may raise here)
        finally:
            if hasattr(self, "_previous"):   # the handler there before, whatever was raised
                self._armed = False
                signal.signal(self.SIGNAL, self._previous)
        if self.reason is not None and exc_type is None:
            # fired after the work ended but before the watcher stopped: clear it, report it
            if not self._by_signal:
                _set_async_exc(self._thread_id, None)
            raise BudgetExceeded(self.reason)
        return False


def _robot_path(task: DesignTask) -> Path:
    """The robot file: the given path when it holds the same source, else a copy in the cache
    (a worker on another machine)."""
    path = Path(task.robot_file)
    try:
        if path.read_text() == task.robot_source:
            return path
    except OSError:
        pass
    sha = hashlib.sha256(task.robot_source.encode()).hexdigest()[:16]
    copy = cache_dir() / "robot-files" / sha / path.name
    if not copy.exists():
        atomic_write_text(copy, task.robot_source)
    return copy


def run_design(task: DesignTask) -> dict:
    """Analyse one design in this process, write its files, return its record.

    Writes into ``task.folder``: analysis.npz/json, summary.json, summary.txt, robot.json (the
    robot file and geometry), report.html (the design's page, if asked) and, last, result.json (the record: status "done" with the
    summary, or "failed" with the reason). Never raises for a failing design.
    """
    folder = Path(task.folder)
    record = dict(task.record)
    if task.threads is not None and "ANALYSER_THREADS" not in os.environ:
        os.environ["ANALYSER_THREADS"] = str(task.threads)  # read at each batch call
    start = time.perf_counter()
    budget = _Budget(task.time_budget, task.memory_budget)
    try:
        with budget:
            path = _robot_path(task)
            robot = load_robot(path, **task.params)
            result = analyse(robot, task.options, progress=False)
        record["elapsed_s"] = time.perf_counter() - start
        result.save(folder)
        summary = result.summary()
        atomic_write_json(folder / "summary.json", summary)
        atomic_write_text(folder / "summary.txt", result.summary_text() + "\n")
        atomic_write_json(folder / ROBOT_FILE, {"robot_file": str(path), "params": task.params})
        if task.report:
            from ..io.report import write_report
            write_report(result, folder / "report.html", folder, links=[("the sweep", "../../report.html")])
        record.update(status="done", reason=None, summary=summary)
    except BudgetExceeded as exc:
        record.update(status="failed", reason=budget.reason or str(exc), summary=None)
    except AnalyserError as exc:
        record.update(status="failed", reason=str(exc), summary=None)
    except MemoryError:
        record.update(status="failed", reason="out of memory (MemoryError)", summary=None)
    except Exception as exc:  # a failing design is recorded, the sweep goes on
        record.update(status="failed", reason=f"{type(exc).__name__}: {exc}", summary=None)
    record.setdefault("elapsed_s", time.perf_counter() - start)
    record["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    atomic_write_json(folder / RESULT_FILE, record)
    return record


class PoolEngine:
    """A local process pool (concurrent.futures): each design in a fresh worker process.

    Workers are forked from a server process that has imported analyser once
    (multiprocessing's forkserver), so a design starts in milliseconds with no state left
    by the previous one. Not forked from the caller: its OpenMP threads (any analysis run
    in it before) would deadlock the child's first parallel loop. So, as for any
    multiprocessing pool, a script that calls `sweep` puts the call under
    ``if __name__ == "__main__":`` (the workers import the script's module).
    """
    name = "process pool"

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        if ctx.get_start_method() == "forkserver":
            ctx.set_forkserver_preload(["analyser.study.engine"])
        self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=ctx, max_tasks_per_child=1)

    def submit(self, task: DesignTask):
        # W workers on C cores: C // W threads each, not C each (oversubscribed OpenMP spins)
        threads = max(1, (os.cpu_count() or 1) // self.workers)
        return self._pool.submit(run_design, replace(task, threads=threads))

    def as_completed(self, futures):
        return cf.as_completed(futures)

    def broken(self, exc: BaseException) -> bool:
        """Whether a future failed because its worker process died (the pool must be rebuilt)."""
        return isinstance(exc, cf.process.BrokenProcessPool)

    def restart(self) -> None:
        self.close(cancel=True)
        self.__init__(self.workers)

    def close(self, cancel: bool = False) -> None:
        if cancel:
            # Ctrl-C: stop the running designs too (their finished files stay). Killing a worker
            # breaks the pool: its manager fails the pending futures and kills the other workers
            # (a worker replaced after its task, even while shutting down, is killed with them).
            for proc in list((getattr(self._pool, "_processes", None) or {}).values()):
                proc.terminate()
        self._pool.shutdown(wait=True, cancel_futures=cancel)


class DaskEngine:
    """The same tasks on a dask.distributed cluster (the address of its scheduler).

    The folder of the sweep must be reachable from the workers (a shared file system).
    """
    name = "dask"

    def __init__(self, address: str):
        import distributed  # only for clusters: the pool needs no dask

        try:
            self._client = distributed.Client(address, timeout="10s")
        except (OSError, ValueError, TypeError) as exc:
            raise InputError(f"--scheduler {address}: cannot connect ({exc})") from None
        self._distributed = distributed
        info = self._client.scheduler_info()
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))

    def submit(self, task: DesignTask):
        # one kernel thread per worker thread: a cluster runs a worker thread per core
        return self._client.submit(run_design, replace(task, threads=1), pure=False, key=f"design-{task.record['id']}-{time.time_ns()}")

    def as_completed(self, futures):
        return self._distributed.as_completed(futures)

    def broken(self, exc: BaseException) -> bool:
        return False  # dask reschedules a dead worker's tasks itself, then raises KilledWorker

    def restart(self) -> None:
        pass

    def close(self, cancel: bool = False) -> None:
        self._client.close()
