"""Benchmark of the trees (issue: trees and aspects).

    python bench/tree.py [--depths 5 6 7 8]

For the paper's 3-RPR at each depth, in a fresh process (so that peak memory is its own):
the leaf counts of W and Q, the time of building W, the aspects and Q, the peak memory,
and the growth of the leaf count per depth step (an adaptive tree grows about 4x per step
in 3-D where a uniform grid grows 8x). Target: depth 8 (256 cells per axis) in <= 20 s and
<= 2 GB on 2 cores. Compilation is cached before the timed runs.
"""

import argparse

from _child import HEADER, run, warm_up

# the steps of the trees-and-aspects issue only: W, its aspects, and Q at the same depth
CODE = HEADER + r"""
import numpy as np
from analyser.sets.aspects import find_aspects
from analyser.sets.jointspace import build_joint_space
from analyser.sets.workspace import build_workspace
kin = compile_robot(robot)
kin.enclosure(centred=False), kin.enclosure(centred=True)
t0 = time.perf_counter()
ws = build_workspace(kin, depth)
t1 = time.perf_counter()
asp = find_aspects(ws)
t2 = time.perf_counter()
lo, hi = ws.tree.bounds(ws.may_meet_singular)
js = build_joint_space(kin, lo, hi, depth, rng=np.random.default_rng(0))
t3 = time.perf_counter()
print(json.dumps({"timings": {"workspace": t1 - t0, "aspects": t2 - t1, "joint space": t3 - t2},
                  "total": t3 - t0, "w_leaves": len(ws.tree), "q_leaves": len(js.tree),
                  "w_volume": ws.volume(), "aspects": [a.volume for a in asp.aspects],
                  "q_volume": js.volume(), "peak_mb": peak_mb()}))
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--depths", type=int, nargs="+", default=[5, 6, 7, 8])
    args = ap.parse_args()
    warm_up(CODE)
    print(f"{'depth':>5} {'cells/axis':>10} {'W leaves':>10} {'growth':>6} {'Q leaves':>10} "
          f"{'W s':>6} {'aspects s':>9} {'Q s':>6} {'total s':>8} {'peak MB':>8}  vol W    aspects        vol Q")
    prev = None
    for d in args.depths:
        r = run(CODE, d)
        if r is None:
            continue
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
