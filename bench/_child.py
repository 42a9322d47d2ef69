"""Run one measurement of the 3-RPR's analysis in a fresh process, so that its peak memory is its own."""

import json
import subprocess
import sys

HEADER = r"""
import json, resource, sys, time
from analyser import load_robot, compile_robot
robot = load_robot("rpr3")
depth = int(sys.argv[1])
def peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
"""

ANALYSE = HEADER + r"""
from analyser import analyse, Options
t = time.perf_counter()
a = analyse(robot, Options(depth=depth), progress=False)
total = time.perf_counter() - t
s = a.summary()
"""


def run(code: str, depth: int) -> dict | None:
    """Run ``code`` (a script ending with one JSON line printed) for ``depth`` in a fresh process."""
    out = subprocess.run([sys.executable, "-c", code, str(depth)], capture_output=True, text=True)
    if out.returncode != 0:
        print(f"depth {depth}: failed\n{out.stderr[-2000:]}")
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def warm_up(code: str) -> None:
    """Compile and cache the robot's functions before the timed runs."""
    run(code, 4)
