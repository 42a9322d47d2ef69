"""Benchmark of the direct kinematics (issue: foundation).

    python bench/dkm.py [--n 100000] [--seed 0]

Prints, for the paper's 3-RPR: the compile time of the kinematics and of the homotopy
(in a fresh cache), the time of the start solutions (monodromy), det A throughput on
10^6 points, and the all-solutions DKM throughput on random joint vectors beside that of
the elimination oracle in tests/oracle_rpr3.py, with their ratio (target >= 0.2x; the
project's goal is >= 1x). It also checks that both found the same number of solutions.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ["ANALYSER_CACHE"] = tempfile.mkdtemp(prefix="analyser-bench-")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import numpy as np  # noqa: E402

import oracle_rpr3  # noqa: E402
from analyser import load_robot, solve_dkm  # noqa: E402
from analyser.numerics.kinematics import Kinematics  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    robot = load_robot("rpr3")

    t = time.perf_counter()
    kin = Kinematics(robot)
    t_kin = time.perf_counter() - t
    t = time.perf_counter()
    kin.start_system()
    t_hom = time.perf_counter() - t
    print(f"compile kinematics (F, A, B, det A, det B, g, Newton): {t_kin:.2f} s "
          f"({'C' if kin.compiled else 'casadi VM'})")
    print(f"compile homotopy + start solutions by monodromy:        {t_hom:.2f} s "
          f"({len(kin.dkm.start)} start solutions)")

    rng = np.random.default_rng(args.seed)
    X = rng.uniform(*np.array(robot.pose_bounds).T, size=(1_000_000, 3))
    q = kin.g(X)
    kin.det_A(q[:1000], X[:1000])
    t = time.perf_counter()
    kin.det_A(q, X)
    t_det = time.perf_counter() - t
    print(f"det A on 10^6 points: {1e6 / t_det / 1e6:.1f} M points/s (target >= 15)")

    Q = rng.uniform(10, 32, size=(args.n, 3))
    solve_dkm(kin, Q[:100])
    t = time.perf_counter()
    batch = solve_dkm(kin, Q)
    t_gen = time.perf_counter() - t
    t = time.perf_counter()
    oracle, ambiguous = oracle_rpr3.solve(Q)
    t_orc = time.perf_counter() - t
    same = np.array([len(s) for s in oracle]) == batch.counts
    print(f"DKM, generic homotopy:    {args.n / t_gen:9.0f} joint vectors/s ({t_gen:.2f} s for {args.n})")
    print(f"DKM, elimination oracle:  {args.n / t_orc:9.0f} joint vectors/s ({t_orc:.2f} s)")
    print(f"ratio generic / oracle:   {t_orc / t_gen:.2f}x (target >= 0.2x, goal >= 1x)")
    print(f"same solution count: {same.sum()} of {args.n} "
          f"(differences at {(~same & ~ambiguous).sum()} joint vectors the oracle finds unambiguous); "
          f"flagged near-singular: {sum('near-singular' in f for f in batch.flags)}, "
          f"path-failure: {sum('path-failure' in f for f in batch.flags)}")
    print("solutions per joint vector:", dict(enumerate(np.bincount(batch.counts).tolist())))


if __name__ == "__main__":
    main()
