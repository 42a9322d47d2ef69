"""Benchmark of the direct kinematics (issue 12), for the paper's 3-RPR, in one run.

    python bench/dkm.py [--n 100000] [--seed 0] [--repeat 2]

In a fresh cache: the compile time of the kinematics and of the homotopy, the start system
(monodromy and trace test), det A throughput. Then, on n random joint vectors:

* the solver alone, in process: `solve_dkm` against the elimination oracle of
  tests/oracle_rpr3.py (target >= 1.5x the oracle's speed);
* certification: `solve_dkm(..., certify=True)` against the uncertified solve (target <= 2x);
* end to end: `analyser dkm rpr3 --q-file FILE --json > out` in a fresh process (the disk
  cache warm, as on a second run) against the oracle producing the same JSON in process
  (poses, det A, residuals, statuses, flags; target: the command at least as fast, >= 1x).

Each timing is the best of --repeat runs, interleaved with the runs it is compared with (the
machine may be shared: a change of load then weighs on both alike). Both outputs are read
back and compared: the same solution counts wherever the oracle is unambiguous, the same
poses to 1e-7.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["ANALYSER_CACHE"] = tempfile.mkdtemp(prefix="analyser-bench-")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import numpy as np  # noqa: E402

import oracle_rpr3  # noqa: E402
from analyser import load_robot, solve_dkm  # noqa: E402
from analyser.numerics.kinematics import Kinematics  # noqa: E402


def interleaved(repeat, *fs):
    """The smallest wall time of ``repeat`` calls of each f, the calls interleaved (f1, f2, ...,
    f1, f2, ...) so that a change of the machine's load weighs on all alike; and the last results."""
    times, outs = [[] for _ in fs], [None] * len(fs)
    for _ in range(repeat):
        for i, f in enumerate(fs):
            t = time.perf_counter()
            outs[i] = f()
            times[i].append(time.perf_counter() - t)
    return [min(t) for t in times], outs


def oracle_json(Q: np.ndarray, lo: float, hi: float) -> str:
    """What `analyser dkm --json` prints, from the elimination oracle: poses, det A (A = dF/dX of
    the squared leg equations), residuals max |F|, statuses, flags."""
    sols, ambiguous = oracle_rpr3.solve(Q)
    counts = np.array([len(s) for s in sols])
    X = np.concatenate(sols) if counts.sum() else np.empty((0, 3))
    owner = np.repeat(np.arange(len(Q)), counts)
    f, J = oracle_rpr3.legs(X)
    det = np.linalg.det(J)
    residual = np.abs(f - Q[owner] ** 2).max(axis=1)
    near = np.linalg.cond(J) > 1e6
    inside = ((Q >= lo) & (Q <= hi)).all(axis=1)
    lines, at = [], 0
    for i in range(len(Q)):
        k = counts[i]
        flags = ([] if inside[i] else ["outside-limits"]) + (["near-singular"] if ambiguous[i] or near[at:at + k].any() else [])
        lines.append(json.dumps({"q": Q[i].tolist(), "flags": flags, "solutions": [
            {"pose": X[s].tolist(), "det_A": float(det[s]), "residual": float(residual[s]),
             "status": "near-singular" if near[s] else "regular"} for s in range(at, at + k)]}))
        at += k
    return "[\n" + ",\n".join(lines) + "\n]\n"


def compare(ours: list, theirs: list, ambiguous: np.ndarray) -> tuple[int, int]:
    """(joint vectors with different counts where the oracle is unambiguous, poses differing by > 1e-7)."""
    counts, poses = 0, 0
    for a, b, amb in zip(ours, theirs, ambiguous):
        if amb:
            continue
        if len(a["solutions"]) != len(b["solutions"]):
            counts += 1
        elif a["solutions"] and not np.allclose([s["pose"] for s in a["solutions"]],
                                                [s["pose"] for s in b["solutions"]], atol=1e-7):
            poses += 1
    return counts, poses


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = load_robot("rpr3")
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f} at the start")

    t = time.perf_counter()
    kin = Kinematics(robot)
    t_kin = time.perf_counter() - t
    t = time.perf_counter()
    hom = kin.start_system()
    t_hom = time.perf_counter() - t
    print(f"compile kinematics (F, A, B, det A, det B, g, Newton, scales): {t_kin:.2f} s "
          f"({'C' if kin.compiled else 'casadi VM'})")
    print(f"compile homotopy + start system (monodromy, trace test):       {t_hom:.2f} s")
    print("start system: " + repr(hom.start_system).replace("\n", "\n  "))

    rng = np.random.default_rng(args.seed)
    X = rng.uniform(*np.array(robot.pose_bounds).T, size=(1_000_000, 3))
    q = kin.g(X)
    kin.det_A(q[:1000], X[:1000])
    (t_det,), _ = interleaved(args.repeat, lambda: kin.det_A(q, X))
    print(f"det A on 10^6 points: {1e6 / t_det / 1e6:.1f} M points/s")

    lo, hi = robot.joint_limits[0]
    Q = rng.uniform(lo, hi, size=(args.n, 3))
    solve_dkm(kin, Q[:100], certify=True)
    (t_gen, t_orc, t_cert), (batch, (oracle, ambiguous), cbatch) = interleaved(
        args.repeat, lambda: solve_dkm(kin, Q), lambda: oracle_rpr3.solve(Q), lambda: solve_dkm(kin, Q, certify=True))
    steps = hom.system.last_steps / (len(Q) * hom.start_system.root_count)  # of the last solve
    same = np.array([len(s) for s in oracle]) == batch.counts
    near = np.array(["near-singular" in f for f in batch.flags])
    print(f"\nsolver in process, {args.n} joint vectors:")
    print(f"  solve_dkm:                {args.n / t_gen:9.0f} joint vectors/s ({t_gen:.2f} s)")
    print(f"  elimination oracle:       {args.n / t_orc:9.0f} joint vectors/s ({t_orc:.2f} s)")
    print(f"  ratio solve_dkm / oracle: {t_orc / t_gen:.2f}x (target >= 1.5x)")
    print(f"  tracker: {steps:.2f} predictor-corrector steps a path, {hom.start_system.cells} start cells "
          f"per joint axis")
    print(f"  same solution count: {same.sum()} of {args.n} (differences at {(~same & ~ambiguous).sum()} joint "
          f"vectors the oracle finds unambiguous); flagged near-singular: {near.sum()}, "
          f"path-failure: {sum('path-failure' in f for f in batch.flags)}")
    print(f"  solutions per joint vector: {dict(enumerate(np.bincount(batch.counts).tolist()))}")
    cc = cbatch.count_certified
    print(f"\ncertification: solve_dkm(certify=True) {t_cert:.2f} s, {t_cert / t_gen:.2f}x the uncertified solve "
          f"(target <= 2x)")
    print(f"  counts certified: {cc.sum()} of {args.n}; not certified: {(~cc).sum()} "
          f"({(~cc & near).sum()} of them flagged near-singular); certified counts differing from the "
          f"oracle: {((cbatch.counts != np.array([len(s) for s in oracle])) & cc).sum()}")

    with tempfile.TemporaryDirectory() as tmp:
        qfile, out = Path(tmp) / "q.txt", Path(tmp) / "out.json"
        np.savetxt(qfile, Q, fmt="%.17g")
        cmd = [sys.executable, "-m", "analyser", "dkm", "rpr3", "--q-file", str(qfile), "--json"]

        def cli():
            with open(out, "w") as fh:
                subprocess.run(cmd, stdout=fh, check=True)

        def oracle_end_to_end():
            (Path(tmp) / "oracle.json").write_text(oracle_json(Q, lo, hi))

        (t_cli, t_oj), _ = interleaved(args.repeat, cli, oracle_end_to_end)
        ours, theirs = json.loads(out.read_text()), json.loads((Path(tmp) / "oracle.json").read_text())
        counts, poses = compare(ours, theirs, ambiguous)
        size = out.stat().st_size / 1e6
    print(f"\nend to end, {args.n} joint vectors to JSON:")
    print(f"  analyser dkm rpr3 --q-file FILE --json > out (fresh process): {t_cli:.2f} s ({size:.0f} MB)")
    print(f"  oracle + the same JSON, in process:                          {t_oj:.2f} s")
    print(f"  ratio: {t_oj / t_cli:.2f}x (target >= 1x)")
    print(f"  outputs compared: {counts} count differences, {poses} pose differences > 1e-7 "
          f"(where the oracle is unambiguous)")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
