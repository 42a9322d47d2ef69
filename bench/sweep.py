"""Benchmark of design studies (issue 13): a sweep of N designs on the local process pool against
N / cores times one analysis, and the Dask path's start-up and wall time.

    python bench/sweep.py [--designs 8] [--depth 6] [--workers CORES]

Each measurement starts from an empty cache (ANALYSER_CACHE in a fresh temporary folder), so
that every design pays its own code generation and compilation, as a new geometry does:
  one analysis   analyse() of one design in a fresh process (the mean of two designs)
  pool           sweep() of N designs of the 3-RPR (b1b2 from 15.5 to 18.5) on `workers` processes
  dask           a LocalCluster of `workers` single-threaded worker processes: its start-up, then
                 the same sweep through its scheduler
Target: pool / (N / cores x one analysis) about 1; the Dask path adds at most a few seconds.
Since one analysis alone runs its kernels on more than one core, the bound the pool can reach
is N x (CPU seconds of one analysis) / cores; its ratio is printed too.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ONE = r"""
import json, resource, sys, time
from analyser import Options, analyse, load_robot
robot = load_robot("rpr3", b1b2=float(sys.argv[2]))
t = time.perf_counter()
analyse(robot, Options(depth=int(sys.argv[1])), progress=False)
r = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"seconds": time.perf_counter() - t, "cpu": r.ru_utime + r.ru_stime}))
"""


def fresh_env() -> dict:
    return {**os.environ, "ANALYSER_CACHE": tempfile.mkdtemp(prefix="bench-sweep-")}


def one_analysis(depth: int, b1b2: float) -> tuple[float, float]:
    """(wall seconds of the analysis, CPU seconds of the whole process) in a fresh process."""
    out = subprocess.run([sys.executable, "-c", ONE, str(depth), str(b1b2)], capture_output=True, text=True,
                         env=fresh_env(), check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    return r["seconds"], r["cpu"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=8)
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    args = ap.parse_args()
    os.environ.update(fresh_env())
    import distributed

    from analyser import Options
    from analyser.study import sweep

    n, w = args.designs, args.workers
    grid = {"b1b2": [round(15.5 + 3.0 * k / max(n - 1, 1), 4) for k in range(n)]}
    options = Options(depth=args.depth)
    runs = [one_analysis(args.depth, b) for b in (grid["b1b2"][0], grid["b1b2"][-1])]
    one, cpu = sum(r[0] for r in runs) / 2, sum(r[1] for r in runs) / 2
    print(f"one analysis of the 3-RPR at depth {args.depth} (fresh process, empty cache): {one:.2f} s "
          f"({cpu:.2f} CPU s in the process: its kernels use {cpu / one:.2f} cores on average)")

    t = time.perf_counter()
    table = sweep("rpr3", grid, tempfile.mkdtemp(prefix="bench-pool-"), options, workers=w, report=False,
                  progress=False)
    pool = time.perf_counter() - t
    ideal = n / w * one
    print(f"pool: {n} designs on {w} processes: {pool:.2f} s; N / cores x one analysis = {ideal:.2f} s; "
          f"ratio {pool / ideal:.2f} (designs in their workers: mean {sum(r['time_s'] for r in table.rows) / n:.2f} s)")
    # one analysis alone already uses more than one core (threaded kernels): the pool cannot beat
    # the CPU time of the N analyses spread over the cores
    busy = n * cpu / min(w, os.cpu_count() or 1)
    print(f"pool against the CPU bound: N x CPU seconds of one analysis / cores = {busy:.2f} s; ratio {pool / busy:.2f}")

    os.environ.update(fresh_env())
    t = time.perf_counter()
    with distributed.LocalCluster(n_workers=w, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        started = time.perf_counter() - t
        t = time.perf_counter()
        dask_table = sweep("rpr3", grid, tempfile.mkdtemp(prefix="bench-dask-"), options, scheduler=c.scheduler_address,
                           report=False, progress=False)
        on_dask = time.perf_counter() - t
    same = dask_table.without("time_s") == table.without("time_s")
    print(f"dask: LocalCluster of {w} workers started in {started:.2f} s; the sweep {on_dask:.2f} s "
          f"(+{on_dask + started - pool:.2f} s over the pool, start-up included); same table: {same}")
    print(f"target: pool ratio about 1; dask within a few seconds of the pool "
          f"(load average over the run: {os.getloadavg()[1]:.2f} on {os.cpu_count()} cores, this run included)")


if __name__ == "__main__":
    main()
