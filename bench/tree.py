"""Benchmark of the trees (issue: trees and aspects).

    python bench/tree.py [--depths 5 6 7 8]

For the paper's 3-RPR at each depth, in a fresh process (so that peak memory is its own):
the leaf counts of W and Q, the time of building W, the aspects and Q, the peak memory,
and the growth of the leaf count per depth step (an adaptive tree grows about 4x per step
in 3-D where a uniform grid grows 8x). Target: depth 8 (256 cells per axis) in <= 20 s and
<= 2 GB on 2 cores. Compilation is cached before the timed runs.
"""

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
from analyser import load_robot
from analyser.analysis import analyse, Options
robot = load_robot("rpr3")
t = time.perf_counter()
a = analyse(robot, Options(depth=int(sys.argv[1])), progress=False)
total = time.perf_counter() - t
s = a.summary()
print(json.dumps({"timings": a.timings, "total": total, "w_leaves": s["workspace"]["leaves"],
                  "q_leaves": s["joint_space"]["leaves"], "w_volume": s["workspace"]["volume"],
                  "aspects": [x["volume"] for x in s["aspects"]], "q_volume": s["joint_space"]["volume"],
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--depths", type=int, nargs="+", default=[5, 6, 7, 8])
    args = ap.parse_args()
    subprocess.run([sys.executable, "-c", CHILD, "4"], check=True, capture_output=True)  # compile, cache
    print(f"{'depth':>5} {'cells/axis':>10} {'W leaves':>10} {'growth':>6} {'Q leaves':>10} "
          f"{'W s':>6} {'aspects s':>9} {'Q s':>6} {'total s':>8} {'peak MB':>8}  vol W    aspects        vol Q")
    prev = None
    for d in args.depths:
        out = subprocess.run([sys.executable, "-c", CHILD, str(d)], check=True, capture_output=True, text=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        t = r["timings"]
        growth = f"{r['w_leaves'] / prev:.1f}x" if prev else "-"
        prev = r["w_leaves"]
        print(f"{d:>5} {1 << d:>10} {r['w_leaves']:>10,} {growth:>6} {r['q_leaves']:>10,} "
              f"{t['workspace']:>6.2f} {t['aspects']:>9.2f} {t['joint space']:>6.2f} {r['total']:>8.2f} "
              f"{r['peak_mb']:>8.0f}  {r['w_volume']:.1f}  {' + '.join(f'{v:.1f}' for v in r['aspects'])}  "
              f"{r['q_volume']:.1f}")
    print("target: depth 8 in <= 20 s and <= 2048 MB")


if __name__ == "__main__":
    main()
