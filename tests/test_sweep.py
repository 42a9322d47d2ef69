"""Design studies (analyser.study): the grid, the table, the two engines giving one table,
resuming after an interruption, failing designs recorded with their reasons."""

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from analyser import InputError, Options
from analyser.io.cli import main
from analyser.io.sweep_figures import sweep_figures
from analyser.study import SweepTable, design_row, load_table, make_grid, parse_param, sweep

QUICK = Options(depth=5, check_samples=100)


def test_parse_param_ranges_and_lists():
    assert parse_param("b1b2=15:20:11") == ("b1b2", [15.0, 15.5, 16.0, 16.5, 17.0, 17.5, 18.0, 18.5, 19.0, 19.5, 20.0])
    assert parse_param("rho_max=30,32") == ("rho_max", [30, 32])
    assert parse_param("mirrored=True,False") == ("mirrored", [True, False])
    assert parse_param("mirrored=true,FALSE") == ("mirrored", [True, False])   # as dkm --param reads them
    assert parse_param("b1b2=17:17:1") == ("b1b2", [17.0])


@pytest.mark.parametrize("spec, words", [("b1b2", "NAME=LO:HI:COUNT"), ("b1b2=15:20", "LO:HI:COUNT"),
                                         ("b1b2=15:20:x", "'x' is not an integer"), ("b1b2=a:20:3", "not a number"),
                                         ("b1b2=15:20:0", "at least 1"), ("b1b2=", "no values"),
                                         ("1x=3", "NAME=")])
def test_parse_param_names_the_argument(spec, words):
    with pytest.raises(InputError, match=words):
        parse_param(spec)


def test_grid_is_the_product_checked_against_make():
    designs = make_grid("rpr3", ["b1b2=15:16:2", "rho_max=30,32"])
    assert [d.params for d in designs] == [{"b1b2": 15.0, "rho_max": 30}, {"b1b2": 15.0, "rho_max": 32},
                                           {"b1b2": 16.0, "rho_max": 30}, {"b1b2": 16.0, "rho_max": 32}]
    assert designs[0].id == "b1b2=15.0,rho_max=30"
    with pytest.raises(InputError, match="has no argument 'l2'.*b1b2"):
        make_grid("rpr3", ["l2=15,16"])
    with pytest.raises(InputError, match="given twice"):
        make_grid("rpr3", ["b1b2=15", "b1b2=16"])
    assert [d.params for d in make_grid("rpr3", ["mirrored=0,1"])] == [{"mirrored": False}, {"mirrored": True}]
    given = {"b1b2": [15, 16]}
    assert len(make_grid("rpr3", given)) == 2 and given == {"b1b2": [15, 16]}   # the caller's dict as it was


@pytest.mark.parametrize("argv, words", [
    (["sweep", "rpr3", "--param", "b1b2=15:20"], "--param b1b2=15:20"),
    (["sweep", "rpr3", "--param", "bogus=1,2"], "--param bogus"),
    (["sweep", "rpr3"], "--param"),
    (["sweep", "rpr3", "--param", "b1b2=15", "--workers", "0"], "--workers"),
    # each value checked as analyse and dkm check it, before any design runs (a design had failed with
    # make()'s TypeError, and "maybe" had counted as True)
    (["sweep", "rpr2", "--param", "d=5,abc"], "--param d=abc: d takes a number (default 10)"),
    (["sweep", "rpr3", "--param", "mirrored=maybe"], "--param mirrored=maybe: mirrored takes True or False"),
    (["report", "/nonexistent/folder"], "no such folder")])
def test_bad_input_is_one_line_and_exit_2(argv, words, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err


def _summary(domains: list[tuple[int, float]], problems: int = 0) -> dict:
    """A summary with domains of (DKM count, volume); those with 0 solutions are outside Q."""
    return {"workspace": {"volume": 10.0}, "aspects": [{}, {}], "joint_space": {"box_volume": 8.0},
            "joint_space_domains": [{"solutions": k, "volume": v} for k, v in domains],
            "basic_regions": [{}] * 5, "uniqueness_domains": [{}] * 3, "problems": ["x"] * problems}


def test_design_row_reads_the_summary():
    row = design_row(_summary([(2, 3.0), (4, 1.0), (2, 1.0), (0, 2.0)], problems=1))
    assert row == {"W_volume": 10.0, "aspects": 2, "joint_space_domains": 3, "domains[2]": 2, "domains[4]": 1,
                   "basic_regions": 5, "uniqueness_domains": 3, "Q_share[2]": 0.5, "Q_share[4]": 0.125,
                   "problems": 1}


def _table(params: dict) -> SweepTable:
    rows = []
    for i, p in enumerate(params):
        status = "failed" if i == 1 else "done"
        row = {"design": f"d{i}", **p, "status": status, "reason": "make() raised" if i == 1 else "",
               "time_s": 1.0 + i}
        if status == "done":
            row.update(design_row(_summary([(2, 4.0 + i)] * (i % 3) + [(6, 1.0)])))
        rows.append(row)
    return SweepTable(list(params[0]), rows)


def test_table_columns_csv_and_json():
    table = _table([{"b": 1.0}, {"b": 2.0}, {"b": 3.0}])
    assert table.columns[:4] == ["design", "b", "status", "reason"]
    assert table.columns.index("domains[2]") < table.columns.index("domains[6]") < table.columns.index("basic_regions")
    records = table.records()
    assert records[0]["domains[2]"] == 0                     # a finished design without such domains: zero
    assert math.isnan(records[1]["W_volume"])                # a failed design: no number
    lines = table.to_csv().splitlines()
    assert lines[0].startswith("design,b,status,reason,W_volume") and len(lines) == 4
    assert lines[2].split(",")[2:4] == ["failed", "make() raised"]
    assert SweepTable.from_json(json.loads(json.dumps(table.to_json()))) == table


def test_figures_lines_for_one_parameter_heat_maps_for_two(tmp_path):
    one = sweep_figures(_table([{"b": 1.0}, {"b": 2.0}, {"b": 3.0}]), tmp_path / "one")
    two = sweep_figures(_table([{"b": b, "r": r} for b in (1.0, 2.0) for r in (30, 32)]), tmp_path / "two")
    for figs in (one, two):
        names = {p.stem for _, p in figs}
        assert {"W_volume", "domains", "Q_share", "uniqueness_domains", "time_s"} <= names
        assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for _, p in figs)


# b1b2 = 40 cannot close the platform triangle (b2b3 + b3b1 = 37.38): make() raises
GRID = {"b1b2": [17.04, 40.0], "rho_max": [30.0, 32.0]}


def test_pool_and_dask_give_one_table(tmp_path):
    """2 geometries of the 3-RPR (and 2 impossible ones) on the process pool of 2 and on a dask
    LocalCluster of 2: the same table but the timings; the impossible designs have their reason."""
    distributed = pytest.importorskip("distributed")
    pool = sweep("rpr3", GRID, tmp_path / "pool", QUICK, workers=2, report=False, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        dask = sweep("rpr3", GRID, tmp_path / "dask", QUICK, scheduler=c.scheduler_address, report=False,
                     progress=False)
    assert len(pool) == 4 and [r["status"] for r in pool.rows].count("done") == 2
    assert pool.without("time_s") == dask.without("time_s")
    for r in pool.failed:
        assert r["b1b2"] == 40.0 and "math domain error" in r["reason"]
    assert all(r["uniqueness_domains"] > 0 and r["W_volume"] > 0 for r in pool.rows if r["status"] == "done")
    assert load_table(tmp_path / "pool") == pool
    workers = {json.loads(p.read_text())["worker"].split(":")[1]
               for p in (tmp_path / "pool" / "designs").glob("*/result.json") if "40.0" not in p.parent.name}
    assert str(os.getpid()) not in workers                        # analysed in other processes


def _results(folder: Path) -> dict[str, int]:
    return {p.parent.name: p.stat().st_mtime_ns for p in folder.glob("designs/*/result.json")}


def test_interrupted_sweep_resumes_with_the_missing_designs(tmp_path):
    """Ctrl-C halfway through a sweep leaves the finished designs on disk; the rerun analyses
    only the others (and skips everything on a third run)."""
    out = tmp_path / "study"
    argv = [sys.executable, "-m", "analyser", "sweep", "rpr2", "--param", "d=7:12:6", "--depth", "6",
            "--workers", "1", "--no-report", "--out", str(out)]
    # started as a shell starts it, SIGINT neither blocked nor ignored: both are inherited across
    # exec, and a library in this test process may have left either (so a wrapper resets them)
    here = (signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []), signal.getsignal(signal.SIGINT))
    clean = ("import os, signal, sys; signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT]); "
             "signal.signal(signal.SIGINT, signal.SIG_DFL); os.execv(sys.argv[1], sys.argv[1:])")
    proc = subprocess.Popen([sys.executable, "-c", clean, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while len(_results(out)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)                            # as Ctrl-C on a terminal: the whole group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, f"SIGINT blocked, handler in the test process: {here}\n" + err.decode()
    before = _results(out)
    assert 2 <= len(before) < 6, before
    assert {r["design"] for r in load_table(out).rows} <= set(before)   # the table of what had finished
    table = sweep("rpr2", ["d=7:12:6"], out, Options(depth=6), workers=2, report=False, progress=False)
    after = _results(out)
    assert len(table) == 6 and not table.failed
    assert {k: after[k] for k in before} == before                # finished designs were not redone
    assert len(set(after) - set(before)) == 6 - len(before)
    again = sweep("rpr2", ["d=7:12:6"], out, Options(depth=6), workers=1, report=False, progress=False)
    assert _results(out) == after and again.without("time_s") == table.without("time_s")
    other = sweep("rpr2", ["d=7:8:2"], out, Options(depth=6, seed=1), workers=2, report=False, progress=False)
    redone = {k for k, t in _results(out).items() if t > after[k]}
    assert redone == {"d=7.0", "d=8.0"} and len(other) == 2                     # other options: redone
    sweep_module = sys.modules["analyser.study.sweep"]   # the package exports the function under its name
    with pytest.MonkeyPatch.context() as mp:                                     # other code: redone too
        mp.setattr(sweep_module, "source_version", lambda: "another-analyser")
        before = _results(out)
        sweep("rpr2", ["d=7:8:2"], out, Options(depth=6, seed=1), workers=1, report=False, progress=False)
    assert {k for k, t in _results(out).items() if t > before[k]} == {"d=7.0", "d=8.0"}


def test_budget_failure_is_recorded_and_the_sweep_goes_on(tmp_path):
    table = sweep("rpr2", {"d": [9.0, 10.0]}, tmp_path, Options(depth=6), workers=2, time_budget=0.05,
                  report=False, progress=False)
    assert [r["status"] for r in table.rows] == ["failed", "failed"]
    assert all("time budget of 0.05 s" in r["reason"] for r in table.rows)
    redo = sweep("rpr2", {"d": [9.0, 10.0]}, tmp_path, Options(depth=6), workers=2, report=False, progress=False)
    assert not redo.failed                                          # another budget: analysed again
    small = sweep("rpr2", {"d": [9.0]}, tmp_path / "memory", Options(depth=6), workers=1, memory_budget=2**20,
                  report=False, progress=False)
    assert "over its memory budget of 0.000977 GiB" in small.rows[0]["reason"]


BUDGETS_AROUND_THREAD_POOLS = r"""
import signal, sys
from concurrent.futures import ThreadPoolExecutor
from analyser.study import engine
engine._Budget.POLL = 0.005
fired = 0
for it in range(int(sys.argv[1])):
    try:
        with engine._Budget(0.001 * (it % 7), None):
            while True:   # as the analysis's set-up: thread pools started again and again
                with ThreadPoolExecutor(2) as pool:
                    [f.result() for f in [pool.submit(sum, range(20000)) for _ in range(4)]]
    except engine.BudgetExceeded:
        fired += 1
    assert signal.getsignal(signal.SIGUSR1) == signal.SIG_DFL   # the handler there before, back
print(fired)
"""


def test_budgets_never_hang_work_that_starts_threads():
    """A budget's exception raised while the work starts a thread: with an asynchronous
    exception on the work's thread id, the starting thread got it too and died before it said it
    had started, and the work waited forever (a sweep hung in CI so; this loop, checked every 0.1
    s, hung after 20 to 180 budgets in three runs). In a main thread the budget raises from a
    signal handler."""
    out = subprocess.run([sys.executable, "-c", BUDGETS_AROUND_THREAD_POOLS, "600"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["600"] and "Exception ignored in thread" not in out.stderr


def test_a_budget_set_on_two_thread_states_is_undone_and_raised_later(monkeypatch):
    """Outside a main thread (a dask worker's), the budget sets an asynchronous exception; where
    it lands on two thread states (a thread being started holds the work's id), it is undone at
    once and set again at the next check."""
    from analyser.study import engine

    real, calls, outcome = engine._set_async_exc, [], {}

    def first_on_two(thread_id, exc):
        calls.append(exc)
        if len(calls) == 1:
            real(thread_id, exc)
            return 2            # as where a starting thread shares the id
        return real(thread_id, exc)

    def work():
        budget = engine._Budget(0.05, None)
        try:
            with budget:
                for _ in range(100):   # at most 10 s
                    time.sleep(0.1)
        except engine.BudgetExceeded:
            outcome["reason"] = budget.reason

    monkeypatch.setattr(engine, "_set_async_exc", first_on_two)
    worker = threading.Thread(target=work)
    worker.start()
    worker.join()
    assert calls[:2] == [engine.BudgetExceeded, None]              # set on two: undone
    assert calls[2] is engine.BudgetExceeded and len(calls) == 3   # then raised at a later check
    assert outcome["reason"] == "over its time budget of 0.05 s"


def test_unreachable_scheduler_is_bad_input(tmp_path, capsys):
    assert main(["sweep", "rpr2", "--param", "d=9", "--out", str(tmp_path), "--no-report",
                 "--scheduler", "bogus://127.0.0.1:9"]) == 2
    assert "--scheduler bogus://127.0.0.1:9: cannot connect (unknown address scheme" in capsys.readouterr().err
