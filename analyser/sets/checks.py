"""Sampled checks of Proposition 1 and Theorem 1, run inside the analysis and reported.

Joint vectors are drawn at random in the components of Q - g(S), at least ``margin``
joint cells away from the band around g(S). Each is solved with `solve_dkm` and every
solution is located in the workspace tree. For a joint vector of the domain D_k:

- ``count_mismatch``: its number of solutions differs from the number of basic regions
  mapping onto D_k (the coincident basic components, Proposition 1);
- ``wrong_domain``: a solution lies in a basic region whose basic component is not D_k;
- ``two_in_one_region``: two solutions in one basic region (Theorem 1 fails: the region
  covers its component twice, as around a cusp edge where D_k is not simply connected);
- ``two_in_one_uniqueness_domain``: two solutions in one uniqueness domain (Theorem 2);
- ``unresolved``: a solution in a leaf of S_c, of a sliver region, or of no aspect (the
  tree's resolution, not a failure of the theorems).

Nothing is assumed to be zero: the counts, and the first joint vectors of each kind, are
reported.
"""

from __future__ import annotations

import numpy as np

from ..numerics.kinematics import Kinematics
from .domains import Domains
from .graph import lookup
from .jointspace import JointSpace
from .sampling import dkm_solutions, sample_away_from_singular_image
from .workspace import Workspace

__all__ = ["check_domains"]

KINDS = ("count_mismatch", "wrong_domain", "two_in_one_region", "two_in_one_uniqueness_domain", "unresolved")


def check_domains(kinematics: Kinematics, ws: Workspace, js: JointSpace, domains: Domains, samples: int,
                  margin: int, rng: np.random.Generator, examples: int = 5, dkm_seed: int | None = None) -> dict:
    """Run the sampled checks (see the module docstring); returns the JSON-ready report."""
    q, comp = sample_away_from_singular_image(js, samples, margin, rng)
    report = {"samples": int(len(q)), "margin_cells": margin,
              "margin": float(margin * js.grid.width.max()), "solutions": 0}
    report.update({k: 0 for k in KINDS})
    report["examples"] = {k: [] for k in KINDS}
    report["by_domain"] = {k: {} for k in KINDS}
    report["double_covered_leaves"] = []
    if len(q) == 0:
        return report
    batch = dkm_solutions(kinematics, q, dkm_seed)
    report["solutions"] = int(len(batch.poses))
    leaf = ws.tree.locate(batch.poses)
    region = lookup(domains.region, leaf)
    # the uniqueness domain of a solution inside a basic region (those in S_c are unresolved)
    group = np.full(len(domains.regions) + 1, -1, dtype=np.int64)
    for u in domains.uniqueness_domains:
        group[list(u.regions)] = u.id
    unique = np.where(region >= 0, group[region], -1)
    n_regions = {d.id: d.solutions for d in domains.joint_domains}
    region_domain = np.array([r.domain for r in domains.regions] + [-1], dtype=np.int64)
    owner = batch.owner
    flags = {k: np.zeros(len(q), dtype=bool) for k in KINDS}
    counts = batch.counts
    expected = np.array([n_regions.get(int(k), 0) for k in comp])
    flags["count_mismatch"] = counts != expected
    placed = region >= 0
    flags["unresolved"] = np.bincount(owner[~placed], minlength=len(q)) > 0
    wrong = placed & (region_domain[np.where(placed, region, -1)] != comp[owner])
    flags["wrong_domain"] = np.bincount(owner[wrong], minlength=len(q)) > 0
    pairs = []
    for kind, labels in (("two_in_one_region", region), ("two_in_one_uniqueness_domain", unique)):
        key = owner * (len(domains.regions) + len(domains.uniqueness_domains) + 2) + labels
        valid = np.flatnonzero(labels >= 0)
        uniq, first, cnt = np.unique(key[valid], return_index=True, return_counts=True)
        dup_owner = uniq[cnt > 1] // (len(domains.regions) + len(domains.uniqueness_domains) + 2)
        flags[kind][dup_owner] = True
        if kind == "two_in_one_region":  # the leaves of two solutions sharing a region, to split it
            for k in np.flatnonzero(cnt > 1):
                same = valid[key[valid] == uniq[k]]
                pairs.append((int(leaf[same[0]]), int(leaf[same[1]])))
    report["double_covered_leaves"] = pairs[:50]
    # where the violations are: the joint-space domain of each sampled joint vector concerned
    report["by_domain"] = {k: {str(int(d)): int(c) for d, c in zip(*np.unique(comp[flags[k]], return_counts=True))}
                           for k in KINDS}
    for k in KINDS:
        report[k] = int(flags[k].sum())
        report["examples"][k] = [{"q": [round(float(v), 6) for v in q[i]], "domain": int(comp[i]),
                                  "solutions": int(counts[i]), "expected": int(expected[i])}
                                 for i in np.flatnonzero(flags[k])[:examples]]
    return report
