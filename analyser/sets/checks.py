"""Sampled checks of Proposition 1 and Theorems 1 and 2, run inside the analysis and reported.

Joint vectors are drawn uniformly in the whole joint box. Each is located in the joint
space (a domain, a speck, or the band around g(S)), solved with `solve_dkm` (its DKM count:
solutions in the pose box), and its solutions are located in the workspace tree. For a joint
vector of the domain D outside the band:

- ``count_mismatch``: its DKM count differs from D's measured count (Proposition 1; a hole in
  the band would show here);
- ``wrong_domain``: a solution lies in a basic region over another domain than D;
- ``two_in_one_region``: two solutions in one basic region (Theorem 1 fails);
- ``two_in_one_uniqueness_domain``: two solutions in one uniqueness domain (Theorem 2);
- ``w_q_disagreement``: a solution whose basic region by the W tree (its leaf's label) is not
  the one the Q side gives it (carried to its joint cell's centre and matched with the sheets);
- ``unresolved``: a solution in a leaf of S_c, of no labelled fragment, or of no aspect (the
  tree's resolution, not a failure of the theorems).

``in_band`` counts the joint vectors that fall in the band (in no domain), ``in_specks`` those
in specks; neither is checked further. Nothing is assumed to be zero: the counts, where they
are, and the first examples of each kind are reported.
"""

from __future__ import annotations

import numpy as np

from ..numerics.kinematics import Kinematics
from .domains import Domains
from .graph import lookup
from .jointspace import JointSpace
from .sampling import dkm_solutions
from .sheets import Sheets
from .workspace import Workspace

__all__ = ["check_domains", "KINDS"]

KINDS = ("count_mismatch", "wrong_domain", "two_in_one_region", "two_in_one_uniqueness_domain",
         "w_q_disagreement", "unresolved")


def check_domains(kinematics: Kinematics, ws: Workspace, js: JointSpace, domains: Domains, sheets: Sheets,
                  samples: int, rng: np.random.Generator, examples: int = 5, dkm_seed: int | None = None) -> dict:
    """Run the sampled checks (see the module docstring); returns the JSON-ready report."""
    n = js.n
    q = js.lo + rng.random((samples, n)) * js.span
    where = js.locate(q)
    count_of = {jd.id: jd.solutions for jd in domains.joint_domains}
    in_domain = np.array([int(d) in count_of for d in where], dtype=bool)
    report = {"samples": int(samples), "in_band": int((where == -1).sum()),
              "in_specks": int(((where >= 0) & ~in_domain).sum()), "checked": int(in_domain.sum())}
    sols = dkm_solutions(kinematics, q, dkm_seed)
    report["in_q"] = int((sols.counts > 0).sum())
    report["in_band_and_q"] = int(((where == -1) & (sols.counts > 0)).sum())
    flags = {k: np.zeros(samples, dtype=bool) for k in KINDS}
    expected = np.array([count_of.get(int(d), -1) for d in where])
    flags["count_mismatch"] = in_domain & (sols.counts != expected)
    owner, X = sols.owner, sols.poses
    mine = in_domain[owner]
    owner, X = owner[mine], X[mine]
    leaf = ws.tree.locate(X)
    region = lookup(domains.region, leaf)
    placed = region >= 0
    flags["unresolved"][np.unique(owner[~placed])] = True
    region_domain = np.array([r.domain for r in domains.regions] + [-1], dtype=np.int64)
    wrong = placed & (region_domain[np.where(placed, region, -1)] != where[owner])
    flags["wrong_domain"][np.unique(owner[wrong])] = True
    ud = np.where(placed, lookup(domains.uniqueness_domain, leaf), -1)   # S_c leaves are unresolved
    for kind, labels in (("two_in_one_region", region), ("two_in_one_uniqueness_domain", ud)):
        ok = labels >= 0
        key = owner[ok] * (len(domains.regions) + len(domains.uniqueness_domains) + 2) + labels[ok]
        uniq, cnt = np.unique(key, return_counts=True)
        dup = uniq[cnt > 1] // (len(domains.regions) + len(domains.uniqueness_domains) + 2)
        flags[kind][dup] = True
    # the Q side's region of each solution: carried to its joint cell's centre and matched
    q_leaf = sheets.tree.locate(q[owner])
    sheet = sheets.label(kinematics, q[owner], X, q_leaf)
    region_id = {(r.domain, s_): r.id for r in domains.regions for s_ in r.sheets}
    q_region = np.array([region_id.get((int(where[o]), int(s_)), -1) for o, s_ in zip(owner, sheet)], dtype=np.int64)
    differ = placed & (q_region >= 0) & (q_region != region)
    flags["w_q_disagreement"][np.unique(owner[differ])] = True
    report["q_side_labelled"] = int((q_region >= 0).sum())
    report["solutions"] = int(len(X))
    report["by_domain"] = {k: {str(int(d)): int(c) for d, c in zip(*np.unique(where[flags[k]], return_counts=True))}
                           for k in KINDS}
    report["examples"] = {}
    for k in KINDS:
        report[k] = int(flags[k].sum())
        report["examples"][k] = [{"q": [round(float(v), 6) for v in q[i]], "domain": int(where[i]),
                                  "solutions": int(sols.counts[i]), "expected": int(expected[i])}
                                 for i in np.flatnonzero(flags[k])[:examples]]
    return report
