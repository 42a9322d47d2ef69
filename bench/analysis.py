"""Benchmark of the whole pipeline (issue: domains).

    python bench/analysis.py [--depths 6 7 8]

For the paper's 3-RPR at each depth, in a fresh process: the time and peak memory of the
full analysis (W, Q, characteristic surfaces, aspects, basic regions, domains, uniqueness
domains, the sampled checks), the number of basic regions above 0.01 % of their aspect's
volume, the joint-space domains by their number of solutions and the uniqueness domains,
beside the paper's (28 basic regions; domains of 2, 4 and 6 solutions; 6 uniqueness domains).
Target: every basic region resolved in <= 60 s and <= 4 GB on 2 cores.
"""

import argparse

from _child import ANALYSE, run, warm_up

REPORT = ANALYSE + r"""
doms = {}
for d in s["joint_space_domains"]:
    doms.setdefault(d["solutions"], []).append(round(d["volume"], 1))
print(json.dumps({"total": total, "timings": a.timings, "regions": len(s["basic_regions"]),
                  "slivers": s["sliver_regions"], "merged": s["merged_fragments"],
                  "domains": doms, "uniqueness": len(s["uniqueness_domains"]),
                  "ud_volumes": [round(u["volume"], 1) for u in s["uniqueness_domains"]],
                  "checks": {k: v for k, v in s["checks"].items() if k not in ("examples", "double_covered_leaves")},
                  "peak_mb": peak_mb()}))
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--depths", type=int, nargs="+", default=[6, 7, 8])
    args = ap.parse_args()
    warm_up(REPORT)
    for d in args.depths:
        r = run(REPORT, d)
        if r is None:
            continue
        c = r["checks"]
        print(f"depth {d}: {r['total']:.1f} s, peak {r['peak_mb']:.0f} MB; "
              f"basic regions above 0.01 % of their aspect: {r['regions']} (slivers {r['slivers']}, "
              f"fragments merged {r['merged']}); uniqueness domains: {r['uniqueness']} {r['ud_volumes']}")
        print("   joint-space domains by solutions (volumes): "
              + "; ".join(f"{k}: {len(v)} {v}" for k, v in sorted(r["domains"].items(), key=lambda kv: int(kv[0]))))
        print(f"   checks on {c['samples']} joint vectors: count mismatch {c['count_mismatch']}, wrong domain "
              f"{c['wrong_domain']}, two in one region {c['two_in_one_region']}, two in one uniqueness domain "
              f"{c['two_in_one_uniqueness_domain']}, unresolved {c['unresolved']}")
        print("   timings: " + ", ".join(f"{k} {v:.1f}" for k, v in r["timings"].items()))
    print("paper (1997 octrees): 28 basic regions; domains with 2, 4 and 6 solutions; 6 uniqueness domains")
    print("target: every basic region resolved in <= 60 s and <= 4096 MB")


if __name__ == "__main__":
    main()
