"""Benchmark of the robot library (issues 10 and 11): `analyser analyse NAME` as a user runs it.

    python bench/library.py [--robots rpr3 fivebar ...] [--preset default] [--depth D] [--mode K]

Each robot in a fresh process from a cold cache (a new, empty ANALYSER_CACHE: the C compiler
runs), every working mode unless ``--mode`` picks one, figures and exports included: the wall
time and peak memory (the child's maximum resident set), then per mode what it found, read
back from its summary.json: vol W, the aspects, the joint-space domains by DKM count, the basic
regions, the uniqueness domains, the problems reported (each printed), what the depth leaves
unresolved (each printed), and the mode's steps in seconds.

Targets: each library robot's default analysis within 60 s (issue 11; the spatial ``rps3``
excepted: its time is stated) and each mode of the 3-RRR within 60 s (issue 10). ``rrr3`` and
``delta`` are left out unless named (at the default preset a mode takes minutes here, about 8
for the 3-RRR's); ``--robots rrr3 --mode 0`` measures the 3-RRR's first mode, ``--robots delta
--mode 0`` the Delta's. Baseline: the README's figures at the stop of 2026-12-18 for the same
command (the 3-RRR's default mode 0: its first run, 2026-12-24, the test suite running beside
it; the Delta's mode 0: its first run to the end, 2026-12-25); the ratio printed is baseline / now (above 1: faster). This
machine's speed varies by hour by up to half: the machine probe (`_speed.py`) is printed
before each robot and at the end, so that a slow hour can be told from a slower code.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _speed import describe as describe_speed, probe

# seconds, MB, for (robot, preset, depth, mode) as measured at the stop of 2026-12-18 (the 3-RRR's default
# mode 0 on 2026-12-24, the Delta's on 2026-12-25, its first run to the end)
BASELINE = {("rpr3", "default", None, None): (23.4, 1540.0), ("rpr2", "default", None, None): (4.2, 250.0),
            ("prr2", "default", None, None): (17.8, 260.0), ("fivebar", "default", None, None): (32.6, 260.0),
            ("prr3", "default", None, None): (641.0, 1730.0), ("upu3", "default", None, None): (5.9, 450.0),
            ("rps3", "default", None, None): (16.6, 460.0), ("rrr3", "default", 5, 0): (222.0, 2200.0),
            ("rrr3", "default", None, 0): (508.0, 5270.0), ("delta", "default", None, 0): (1107.0, 12900.0)}
TARGET_S = 60.0
LIBRARY = ["rpr3", "rpr2", "prr2", "fivebar", "prr3", "upu3", "rps3"]
EXEMPT = {"rps3": "the spatial robot: its time is stated, not held to the target"}
ANALYSER = [sys.executable, "-m", "analyser"]


def run(robot: str, preset: str, depth: int | None, mode: int | None, joint_depth: int | None = None) -> dict:
    """One `analyser analyse ROBOT` process from an empty cache: its time, peak memory, exit code
    and the summaries of its modes."""
    out = Path(tempfile.mkdtemp(prefix=f"analyser-bench-{robot}-"))
    env = {**os.environ, "ANALYSER_CACHE": tempfile.mkdtemp(prefix="analyser-cache-")}
    extra = [*(["--depth", str(depth)] if depth is not None else []), *(["--mode", str(mode)] if mode is not None else []),
             *(["--joint-depth", str(joint_depth)] if joint_depth is not None else [])]
    with tempfile.TemporaryFile("w+") as stderr:   # a file, not a pipe: a long stderr cannot block the child
        t = time.perf_counter()
        p = subprocess.Popen([*ANALYSER, "analyse", robot, "--preset", preset, "--out", str(out), "--no-cache",
                              *extra], env=env, stdout=subprocess.DEVNULL, stderr=stderr, text=True)
        _, status, usage = os.wait4(p.pid, 0)   # the child's own peak memory; p is reaped here
        wall = time.perf_counter() - t
        p.returncode = os.waitstatus_to_exitcode(status)
        stderr.seek(0)
        err = stderr.read()
    shutil.rmtree(env["ANALYSER_CACHE"], ignore_errors=True)
    code = p.returncode
    files = sorted(out.glob("mode_*/summary.json"), key=lambda f: int(f.parent.name[5:])) or [out / "summary.json"]
    if code not in (0, 3) or not all(f.exists() for f in files):   # 3: it ran, and reports problems
        return {"failed": code, "stderr": err[-1500:], "out": str(out)}
    summaries = [json.loads(f.read_text()) for f in files]
    shutil.rmtree(out, ignore_errors=True)
    return {"wall": wall, "peak_mb": usage.ru_maxrss / 1024, "code": code, "summaries": summaries}


def describe(robot: str, key: tuple, r: dict) -> bool:
    """Print one robot's figures; whether it met its target."""
    if "failed" in r:
        print(f"{robot}: exit {r['failed']} (outputs kept in {r['out']})\n{r['stderr']}")
        return False
    base = BASELINE.get(key)
    ratio = f"; baseline {base[0]:.1f} s / {base[1]:.0f} MB -> x{base[0] / r['wall']:.2f} time, " \
            f"x{base[1] / r['peak_mb']:.2f} memory" if base else ""
    modes = len(r["summaries"])
    if robot in EXEMPT:
        verdict = EXEMPT[robot]
    elif robot in ("rrr3", "delta"):
        worst = max(sum(s["timings"].values()) for s in r["summaries"])
        verdict = f"target {TARGET_S:.0f} s a mode {'met' if worst <= TARGET_S else 'NOT met'} (slowest mode's steps {worst:.1f} s)"
    else:
        verdict = f"target {TARGET_S:.0f} s {'met' if r['wall'] <= TARGET_S else 'NOT met'}"
    problems = sum(len(s["problems"]) for s in r["summaries"])
    print(f"{robot}: {r['wall']:.1f} s, peak {r['peak_mb']:.0f} MB, {modes} mode{'s' * (modes > 1)}{ratio}; {verdict}"
          + (f"; {problems} problems reported (exit {r['code']})" if problems else ""))
    for s in r["summaries"]:
        by_count: dict[int, int] = {}
        for d in s["joint_space_domains"]:
            by_count[d["solutions"]] = by_count.get(d["solutions"], 0) + 1
        print(f"   mode {s['mode']}: vol W {s['workspace']['volume']:.4g}, aspects {len(s['aspects'])}, domains by DKM "
              f"count {dict(sorted(by_count.items()))}, basic regions {len(s['basic_regions'])}, uniqueness domains "
              f"{len(s['uniqueness_domains'])}, problems {len(s['problems'])}; steps {sum(s['timings'].values()):.1f} s")
        for problem in s["problems"]:   # printed whole: the run's outputs are deleted
            print(f"      ! {problem}")
        for aspect, why in s.get("uniqueness_unresolved", {}).items():   # not resolved at this depth
            print(f"      ? uniqueness domains in {aspect} not proven minimal: {why}")
    return "NOT met" not in verdict


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=LIBRARY, help=f"default: {' '.join(LIBRARY)} (rrr3, delta when named)")
    ap.add_argument("--preset", default="default")
    ap.add_argument("--depth", type=int, help="the workspace tree's depth instead of the preset's")
    ap.add_argument("--mode", type=int, help="one working mode instead of all")
    ap.add_argument("--joint-depth", type=int, help="the fine joint grid's depth instead of the preset's")
    args = ap.parse_args()
    met = []
    for robot in args.robots:
        print(describe_speed(*probe()), flush=True)
        met.append(describe(robot, (robot, args.preset, args.depth, args.mode),
                            run(robot, args.preset, args.depth, args.mode, args.joint_depth)))
    print(describe_speed(*probe()))
    print(f"{sum(met)} of {len(met)} within their targets")


if __name__ == "__main__":
    main()
