"""`sweep(robot, grid, ...) -> SweepTable`: a design study, each design analysed in its own process.

    out/
      sweep.json               the robot, the grid, the options (rewritten by each run)
      designs/<id>/result.json each design's record (written last, atomically: it is done)
      designs/<id>/...         its saved analysis, summary.json, summary.txt, index.html
      table.csv, table.json    one row per design, in the grid's order
      figures/*.png            each quantity against the swept parameters
      report.html              the table, the figures, links to each design's page

A rerun skips the designs already done with the same robot (its fingerprint: the equations,
limits and geometry), the same options (their key, which holds the seeds) and the same analyser
(a hash of its sources: a design computed by older code is computed again), and the designs
that failed with the same robot file and budgets (``retry_failed`` tries those again). Ctrl-C stops the sweep
and leaves every finished design on disk.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

from ..model.errors import AnalyserError, InputError
from ..model.loader import load_robot, robot_file
from ..numerics.cache import atomic_write_json, atomic_write_text, source_version
from ..options import Options, with_options
from .engine import RESULT_FILE, DaskEngine, DesignTask, PoolEngine
from .grid import Design, make_grid
from .table import SweepTable, record_row

__all__ = ["sweep", "load_table", "SweepProgress"]

FORMAT = 1


class SweepProgress:
    """Designs done, running, failed and the time left, on stderr: one line rewritten on a
    terminal, a line per finished design elsewhere (a log); nothing if disabled."""

    def __init__(self, total: int, workers: int, enabled: bool | None = True, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled if enabled is not None else self.stream.isatty()
        self.tty = self.enabled and self.stream.isatty()
        self.total, self.workers = total, workers
        self.done = self.failed = self.skipped = 0
        self.start = time.monotonic()

    def line(self) -> str:
        finished = self.done + self.failed
        todo = self.total - self.skipped - finished
        running = min(self.workers, todo)
        text = f"sweep: {finished + self.skipped}/{self.total} designs finished ({self.done} done, " \
               f"{self.failed} failed, {self.skipped} already on disk), {running} running"
        if finished and todo:
            left = (time.monotonic() - self.start) / finished * todo
            text += f", about {_duration(left)} left"
        return text

    def update(self, record: dict | None = None) -> None:
        if not self.enabled:
            return
        if self.tty:
            print(f"\r\033[K{self.line()}", end="", file=self.stream, flush=True)
        else:
            what = "" if record is None else f"  [{record['id']}: {record['status']}" + \
                (f", {record['reason']}]" if record.get("reason") else "]")
            print(self.line() + what, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream, flush=True)


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def _read_record(folder: Path) -> dict | None:
    try:
        return json.loads((folder / RESULT_FILE).read_text())
    except (OSError, ValueError):
        return None


def _finished(old: dict | None, new: dict, retry_failed: bool) -> bool:
    """Whether a record on disk answers the design as it is asked now."""
    if old is None or old.get("format") != FORMAT:
        return False
    same = all(old.get(k) == new.get(k) for k in ("fingerprint", "options_key", "analyser_source"))
    if old.get("status") == "done":
        return same and old.get("summary") is not None
    # a failure is kept for the same file (make() may have raised: no fingerprint) and budgets
    return (same and old.get("source_sha") == new.get("source_sha") and old.get("budget") == new.get("budget")
            and not retry_failed)


def _engine(workers: int | None, scheduler: str | None):
    if scheduler:
        return DaskEngine(scheduler)
    return PoolEngine(workers)


def sweep(robot: str | Path, grid: dict[str, list] | list[str], out: str | Path, options: Options | str = "default",
          workers: int | None = None, scheduler: str | None = None, time_budget: float | None = None,
          memory_budget: float | None = None, retry_failed: bool = False, report: bool = True,
          progress: bool | None = None) -> SweepTable:
    """Analyse every design of a grid of geometries of one robot file; returns the table.

    Parameters
    ----------
    robot : a shipped robot's name or a robot file's path.
    grid : {geometry argument of make(): [values]}, or ``--param`` specs ("b1b2=15:20:11").
    out : the sweep's folder (see the module docstring); created if missing.
    options : an `Options` or a preset's name, the same for every design.
    workers : processes of the local pool (default: the machine's cores).
    scheduler : the address of a dask.distributed scheduler ("tcp://host:8786") to run on instead.
    time_budget, memory_budget : seconds and bytes for one design's analysis; over budget the
        design is recorded as failed with the reason.
    retry_failed : analyse again the designs that failed under the same budgets.
    report : write each design's page and the sweep's report.html (and figures).
    progress : progress on stderr (default: when stderr is a terminal).

    Raises
    ------
    InputError
        For a malformed grid or an argument that make() does not take.
    """
    out = Path(out).resolve()
    options = with_options(options) if isinstance(options, str) else options
    path = robot_file(robot)
    designs = make_grid(robot, grid)
    names = list(designs[0].params) if designs else []
    source = path.read_text()
    budget = {"time_s": time_budget, "memory_bytes": memory_budget}
    base = {"format": FORMAT, "robot_file": str(path), "source_sha": hashlib.sha256(source.encode()).hexdigest()[:16],
            "options_key": options.key(), "options": asdict(options), "budget": budget,
            "analyser_source": source_version()}
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {out}: {exc.strerror}") from None
    atomic_write_json(out / "sweep.json", {"format": FORMAT, "robot": str(robot), "robot_file": str(path),
                                           "params": {n: sorted({d.params[n] for d in designs}, key=_order)
                                                      for n in names},
                                           "designs": [d.id for d in designs], "options": asdict(options)})
    records: dict[str, dict] = {}
    tasks: list[DesignTask] = []
    log = SweepProgress(len(designs), workers or os.cpu_count() or 1, progress)
    for design in designs:
        record, task = _prepare(design, path, source, options, out, base, time_budget, memory_budget, report)
        old = _read_record(out / "designs" / design.id)
        if _finished(old, record, retry_failed):
            records[design.id] = old
            log.skipped += 1
        elif task is None:  # make() failed: nothing to analyse
            atomic_write_json(out / "designs" / design.id / RESULT_FILE, record)
            records[design.id] = record
            log.failed += 1
        else:
            tasks.append(task)
    log.update()
    if tasks:
        engine = _engine(workers, scheduler)
        log.workers = engine.workers
        try:
            _run(engine, tasks, records, log)
        except KeyboardInterrupt:
            engine.close(cancel=True)
            log.close()
            _write_table(_table(names, designs, records), out, report=False)
            raise
        engine.close()
    log.close()
    table = _table(names, designs, records)
    _write_table(table, out, report)
    return table


def _table(names: list[str], designs: list[Design], records: dict[str, dict]) -> SweepTable:
    """The rows of the designs that have a record, in the grid's order."""
    return SweepTable(names, [record_row(records[d.id]) for d in designs if d.id in records])


def _order(value):
    return (0, value, "") if isinstance(value, (int, float)) else (1, 0, str(value))


def _prepare(design: Design, path: Path, source: str, options: Options, out: Path, base: dict,
             time_budget, memory_budget, report) -> tuple[dict, DesignTask | None]:
    """The design's record so far and its task; no task when its make() raises."""
    record = {**base, "id": design.id, "params": design.params, "fingerprint": None, "robot": None,
              "status": "pending", "reason": None, "elapsed_s": None, "summary": None}
    try:
        robot = load_robot(path, **design.params)
    except AnalyserError as exc:
        record.update(status="failed", reason=str(exc), elapsed_s=0.0)
        return record, None
    record.update(fingerprint=robot.fingerprint(), robot=robot.name)
    task = DesignTask(str(path), source, design.params, options, str(out / "designs" / design.id), record,
                      time_budget, memory_budget, report)
    return record, task


def _run(engine, tasks: list[DesignTask], records: dict, log: SweepProgress) -> None:
    """Run the tasks, record each as it finishes; a task whose worker died is tried once more."""
    attempts = {t.record["id"]: 0 for t in tasks}
    queue = list(tasks)
    while queue:
        futures = {engine.submit(t): t for t in queue}
        queue = []
        broken = False
        for fut in engine.as_completed(list(futures)):
            task = futures[fut]
            try:
                record = fut.result()
            except Exception as exc:  # the worker died (a crash, or killed for memory)
                attempts[task.record["id"]] += 1
                broken = broken or engine.broken(exc)
                if attempts[task.record["id"]] < 2 and engine.broken(exc):
                    queue.append(task)
                    continue
                record = {**task.record, "status": "failed", "elapsed_s": None,
                          "reason": _died(exc, engine.broken(exc))}
                atomic_write_json(Path(task.folder) / RESULT_FILE, record)
            records[record["id"]] = record
            if record["status"] == "done":
                log.done += 1
            else:
                log.failed += 1
            log.update(record)
        if broken:
            engine.restart()


def _died(exc: BaseException, broken: bool) -> str:
    if broken:
        return ("its worker process died twice (killed, e.g. for memory, or crashed; or a script calls sweep() "
                "outside an `if __name__ == \"__main__\":` block)")
    return f"its task failed on the worker ({type(exc).__name__}: {exc})"


def _write_table(table: SweepTable, out: Path, report: bool) -> None:
    atomic_write_text(out / "table.csv", table.to_csv())
    atomic_write_json(out / "table.json", table.to_json())
    if report and len(table):
        from ..io.report_sweep import write_sweep_report
        write_sweep_report(out)


def load_table(folder: str | Path) -> SweepTable:
    """The table of a finished (or interrupted, then rerun) sweep from its folder."""
    try:
        return SweepTable.from_json(json.loads((Path(folder) / "table.json").read_text()))
    except (OSError, ValueError) as exc:
        raise InputError(f"{folder}: no sweep table there ({exc})") from None
