"""The paper's steps one by one, from Python: each is a function that takes values and returns values.

    python examples/steps.py [depth]

What `analyse()` sequences (analyser/analysis.py), written out, so that a research script can
stop after any step, change its inputs, or replace it.
"""

import sys

import numpy as np

from analyser import compile_robot, load_robot
from analyser.sets.aspects import find_aspects, join_aspects
from analyser.sets.characteristic import characteristic_surfaces
from analyser.sets.checks import check_domains
from analyser.sets.crossings import cross_band
from analyser.sets.domains import find_domains, kept_domains
from analyser.sets.jointspace import build_domains
from analyser.sets.necks import find_necks, join_domains
from analyser.sets.sampling import dkm_solutions, measure_domains, place_in_aspects
from analyser.sets.sheets import carry_sheets, place_sheets, sheet_paths
from analyser.sets.singular_image import mark_singular_image, singular_pieces
from analyser.sets.workspace import build_workspace

depth = int(sys.argv[1]) if len(sys.argv) > 1 else 6
rng = np.random.default_rng(0)
kin = compile_robot(load_robot("rpr3"))
ws = build_workspace(kin, depth, singular_depth=depth + 2)         # 2.2-2.3: W and its singular leaves
print(f"W: {len(ws.tree):,} leaves, volume {ws.volume():.1f}, {len(ws.singular):,} type-2 singular leaves")

jlo, jhi = np.array(kin.robot.joint_limits).T                       # 3.1: the band over g(S), the domains
fine = depth + 3
lo, hi = ws.tree.bounds(ws.may_meet_singular)
remainder = 0.15 * (jhi - jlo) / (1 << fine)
pieces = singular_pieces(kin, lo, hi, remainder)
js = build_domains(mark_singular_image(pieces, jlo, jhi, fine), jlo, jhi, fine)
print(f"Q: {len(pieces):,} pieces of S cover g(S) with {js.band_cells:,} cells; {js.n_domains} components")

ws, image_domain = characteristic_surfaces(kin, ws, js, depth, depth)   # 4: S_c, W refined around it
aspects = find_aspects(ws)                                              # 3.1: the aspects
print(f"aspects: {[round(a.volume, 1) for a in aspects.aspects]}")

kept = kept_domains(js, 5e-5)                                           # 5.1: counts, sheets, regions
counts = measure_domains(kin, js, kept, 3, rng)
necks = find_necks(kin, pieces, js, counts, kept, remainder, rng)     # where the band cut a domain
js, counts = join_domains(js.with_counts(counts), counts, necks.lut)
kept = np.unique(necks.lut[kept])
image_domain = necks.relabel(image_domain)                            # S_c's domains, joined
print(f"necks: {len(necks.necks)} joined by a certified path, of {necks.pairs} pairs tried")
seeds = lambda q: [s.poses[s.owner == i] for s in [dkm_solutions(kin, q)] for i in range(len(q))]
sheets = cross_band(kin, js, carry_sheets(kin, js, seeds, kept), rng=rng)
aspect_of = lambda X: aspects.of_leaves(ws.tree.locate(X))              # a sheet found in two aspects
sheets = place_sheets(sheets, aspect_of, rng)                           # crosses a passage too thin for
aspects, joins = join_aspects(kin, ws, aspects, *sheet_paths(sheets))   # W's leaves: certified, joined
print(f"aspects joined along sheets: {joins['joined']} ({joins['certified']} of {joins['segments']} segments)")
aspect_of = lambda X: aspects.of_leaves(ws.tree.locate(X))              # the solutions in the aspects
counts = place_in_aspects(counts, aspect_of, len(aspects.aspects))
js = js.with_counts(counts)
sheets = place_sheets(sheets, aspect_of, rng)
domains = find_domains(kin, ws, aspects, image_domain, js, counts, sheets)
print("joint-space domains by DKM count:", sorted(j.solutions for j in domains.joint_domains))
print(f"basic regions: {len(domains.regions)}, uniqueness domains: {len(domains.uniqueness_domains)}")

report = check_domains(kin, ws, js, domains, sheets, 1000, rng)        # 5: the sampled checks
print(f"checks on {report['samples']} joint vectors: count mismatch {report['count_mismatch']}, "
      f"two in one region {report['two_in_one_region']}, wrong domain {report['wrong_domain']}")
