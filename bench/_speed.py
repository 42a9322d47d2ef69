"""How fast this machine runs now, against the hour the benchmarks' baselines were taken in.

This machine's speed varies by hour (the same process, the same code: the 3-PRR's mode 2 took
72 s, then 117 s twenty minutes later, with 118 and 183 s of CPU time; no steal time is
reported). `probe` times a fixed workload of the analysis's kinds (numpy array passes, a
Python loop, a sort), single-threaded, fifteen times: its median and its best, so that a
benchmark can print them before and after its runs and a reader can tell a slow hour from a
slower code. (Within a minute the workload's time varies from 0.415 to 0.83 s, the best
staying at 0.415 s: the median says more of the hour.)
"""

import time

import numpy as np

# the probe's median, 2026-12-24 17:20 UTC, around a 3-RPR default analysis of 34.4 s
# (`python bench/library.py --robots rpr3`; 22.8 s at 16:50, 23.4 s at the baseline of
# 2026-12-18): x1.50 means an hour in which that analysis would take about 23 s
REFERENCE_S = 0.66


def _workload() -> float:
    rng = np.random.default_rng(0)
    a = rng.uniform(-1.0, 1.0, 2_000_000)
    acc = 0.0
    for _ in range(8):
        b = np.sqrt(np.abs(a)) * a + np.sin(a)
        acc += float(np.sort(b)[1000])
    x = 0
    for i in range(1_500_000):
        x = (x * 31 + i) % 1_000_003
    return acc + x


def probe(repeats: int = 15) -> tuple[float, float]:
    """The fixed workload's seconds over ``repeats`` runs: (median, best)."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        _workload()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), min(times)


def describe(median: float, best: float) -> str:
    return (f"machine probe: median {median:.3f} s, best {best:.3f} s (median {REFERENCE_S:.3f} s at the "
            f"reference: this hour runs at x{REFERENCE_S / median:.2f} of its speed)")


if __name__ == "__main__":
    print(describe(*probe()))
