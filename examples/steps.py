"""The paper's steps one by one, from Python: each is a function that takes values and returns values.

    python examples/steps.py [depth]

What `analyse()` sequences (analyser/analysis.py), written out, so that a research script can
stop after any step, change its inputs, or replace it.
"""

import sys

import numpy as np

from analyser import compile_robot, load_robot
from analyser.sets.aspects import find_aspects
from analyser.sets.characteristic import characteristic_surfaces
from analyser.sets.checks import check_domains
from analyser.sets.domains import find_domains
from analyser.sets.jointspace import build_joint_space
from analyser.sets.workspace import build_workspace

depth = int(sys.argv[1]) if len(sys.argv) > 1 else 6
kin = compile_robot(load_robot("rpr3"))
ws = build_workspace(kin, depth)                                     # 2.2-2.3: W and its singular leaves
print(f"W: {len(ws.tree):,} leaves, volume {ws.volume():.1f}, {len(ws.singular):,} type-2 singular leaves")
lo, hi = ws.tree.bounds(ws.may_meet_singular)
js = build_joint_space(kin, lo, hi, depth + 1)                       # 3.1: Q and its domains
print(f"Q: volume {js.volume():.1f}; {len(js.counts)} components of Q - g(S), DKM counts {sorted(set(js.counts.tolist()))}")
ws, image_domain = characteristic_surfaces(kin, ws, js)              # 4: S_c, W refined around it
aspects = find_aspects(ws)                                           # 3.1: the aspects
print(f"aspects: {[round(a.volume, 1) for a in aspects.aspects]}")
domains = find_domains(ws, aspects, image_domain, js)                # 5: regions, domains, uniqueness domains
print(f"basic regions: {len(domains.regions)}, uniqueness domains: {len(domains.uniqueness_domains)}")
report = check_domains(kin, ws, js, domains, 500, 1, np.random.default_rng(0))
print(f"checks on {report['samples']} joint vectors: two in one region {report['two_in_one_region']}, "
      f"wrong domain {report['wrong_domain']}")
