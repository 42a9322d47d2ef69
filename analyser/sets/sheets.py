"""The joint-space side of the inventory: the DKM solutions of each domain carried over its clean cells.

Over a joint-space domain D (no singular value inside), g is a covering: the solutions at
one joint vector continue to every other joint vector of D. Here they are carried over the
clean coarse cells of D (the leaves of the compressed coarse grid), which are boxes: the
segment between the centres of two face-adjacent clean boxes stays inside them, so it meets
no singular value and the continuation there is safe (`analyser.numerics.continuation`).

1. A seed cell per domain: its DKM solutions (`solve_dkm`) in a fixed order, the *sheets*.
2. A breadth-first spanning tree of D's cells carries the sheets to every cell.
3. Every other edge of the graph closes a loop: the solutions carried across it come back
   permuted. The orbits of these permutations are the basic regions over D (paper,
   Theorem 1): more than one sheet in an orbit is Theorem 1's gap (a domain covered twice by
   one region), found by computation, not assumed away.
4. The aspect of each sheet, where its poses lie in W's aspect leaves (`place_sheets`, once
   the W side has found the aspects: the analysis carries the sheets meanwhile).

Crossing g(S) between the domains, the region adjacency, is `analyser.sets.crossings`.

Cells of D that its seed's component of clean coarse cells does not reach (small islands
joined to it only through fine cells in the band's blocks) are counted and left out.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import reduce

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from ..numerics.continuation import CONVERGED, continue_along
from ..numerics.kinematics import Kinematics
from .jointspace import JointSpace
from .tree import Tree

__all__ = ["Sheets", "carry_sheets", "clean_cells", "place_sheets", "sheet_paths", "solution_slots", "MATCH_TOL"]

MATCH_TOL = 1e-6     # two poses are one solution when they agree to this, relative to 1 + |X|
LOOP_CHUNK = 200_000  # loops checked together


@dataclass(frozen=True, eq=False)
class Sheets:
    """The sheets of every joint-space domain over its clean coarse cells.

    Attributes
    ----------
    tree : the compressed coarse grid of the joint box (every leaf; clean ones are nodes).
    node_domain : (N,) the domain of each leaf, -1 for mixed leaves.
    reached : (N,) bool, the leaf carries its domain's sheets (the seed's component).
    solutions : (N, K, n) the sheets at each reached leaf's centre (NaN where absent).
    seeds : {domain: leaf index}.
    sheet_aspect : {domain: (k,) aspect of each sheet, where its poses lie in W's aspect leaves
        (-1: in none at the cells looked at, or not placed yet: `place_sheets`)}.
    orbit : {domain: (k,) orbit of each sheet: the basic regions over the domain}.
    loops : {domain: number of loops (non-tree edges) checked}.
    nontrivial : list of (domain, leaf u, leaf v, permutation) where a loop permuted the sheets.
    failures : {domain: continuations that failed (tree or loop edges)}.
    unreached_volume : {domain: volume of its clean coarse cells outside the seed's component}.
    mixed_aspects : (domain, sheet, aspects) where one sheet's poses lay in several aspects.
    adjacency : set of ((domain, sheet), (domain, sheet)) pairs joined across g(S) by a
        regular solution (the two ends in one aspect).
    crossings : number of crossings tracked.
    """
    tree: Tree
    node_domain: np.ndarray
    reached: np.ndarray
    solutions: np.ndarray
    seeds: dict
    sheet_aspect: dict
    orbit: dict
    loops: dict
    nontrivial: list
    failures: dict
    unreached_volume: dict
    adjacency: set = field(default_factory=set)
    crossings: int = 0
    mixed_aspects: list = field(default_factory=list)

    def summary(self) -> dict:
        """What the carrying did, JSON-ready: per domain the seed cell, the loops checked, the
        continuations that failed and the volume not reached; the loops that permuted sheets."""
        return {"domains": {str(d): {"sheets": len(self.sheet_aspect[d]), "regions": self.regions(d),
                                     "loops": int(self.loops.get(d, 0)), "failures": int(self.failures.get(d, 0)),
                                     "unreached_volume": float(self.unreached_volume.get(d, 0.0)),
                                     "seed": self.tree.centres(np.array([self.seeds[d]]))[0].round(6).tolist()}
                            for d in sorted(self.seeds)},
                "nontrivial_loops": [{"domain": d, "permutation": p} for d, _, _, p in self.nontrivial],
                "sheets_in_two_aspects": [{"domain": d, "sheet": s_, "aspects": a} for d, s_, a in self.mixed_aspects],
                "crossings": int(self.crossings), "adjacent_sheets": len(self.adjacency),
                "cells": int(self.reached.sum())}

    def regions(self, domain: int) -> int:
        """The number of basic regions over ``domain``: the orbits of its sheets."""
        o = self.orbit.get(domain)
        return 0 if o is None else len(np.unique(o))

    def region_of(self, domain: int, sheet: int) -> tuple[int, int]:
        """The region (domain, orbit) that a sheet belongs to."""
        return domain, int(self.orbit[domain][sheet])

    def label(self, kin: Kinematics, q: np.ndarray, X: np.ndarray, leaf: np.ndarray) -> np.ndarray:
        """The sheet of each solution X (M, n) of q (M, n), where q lies in the reached leaf ``leaf``
        (M,): X is carried from q to the leaf's centre (inside the leaf, safe) and matched; -1 where
        it matches no sheet or the leaf is not reached."""
        out = np.full(len(X), -1, dtype=np.int64)
        ok = (leaf >= 0) & self.reached[np.maximum(leaf, 0)]
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return out
        c = self.tree.centres(leaf[idx])
        Xc, status = continue_along(kin, q[idx], c, X[idx])
        good = status == CONVERGED
        out[idx[good]] = _match(kin.robot, Xc[good], self.solutions[leaf[idx[good]]])
        return out


def _periodic_difference(robot, d: np.ndarray) -> np.ndarray:
    """The difference of poses d (..., n) with each periodic coordinate wrapped, in place."""
    for axis, period in enumerate(robot.periods):
        if period is not None:
            v = d[..., axis]
            v += period / 2
            np.mod(v, period, out=v)
            v -= period / 2
    return d


def _same(robot, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """(M,) bool: the poses X[i] and Y[i] (M, n) are one solution (to MATCH_TOL)."""
    d = _periodic_difference(robot, Y - X)
    np.abs(d, out=d)
    return _row_max(d) <= MATCH_TOL * (1 + _row_max(np.abs(X)))


def _row_max(a: np.ndarray) -> np.ndarray:
    """The maximum of each row of a (M, n): column by column (a reduction along a short last axis
    is several times slower); NaN where a row holds one."""
    return reduce(np.maximum, [a[:, k] for k in range(a.shape[1])]) if a.shape[1] else np.full(len(a), -np.inf)


def _match(robot, X: np.ndarray, S: np.ndarray) -> np.ndarray:
    """For each pose X[i] (M, n), the index of the candidate S[i, k] (M, K, n) it equals, else -1."""
    diff = _periodic_difference(robot, S - X[:, None, :])
    np.abs(diff, out=diff)
    d = diff.max(axis=2)
    d[np.isnan(d)] = np.inf
    k = np.argmin(d, axis=1) if S.shape[1] else np.full(len(X), -1)
    best = d[np.arange(len(X)), k] if S.shape[1] else np.full(len(X), np.inf)
    return np.where(best <= MATCH_TOL * (1 + np.abs(X).max(axis=1)), k, -1)


def clean_cells(js: JointSpace) -> tuple[Tree, np.ndarray]:
    """The clean leaves of the compressed coarse grid (a tree at the fine depth, with holes), the
    domain of each, and their face adjacency computed (cached in the tree): the sheets' graph.
    A join of domains only relabels it (a block of clean coarse cells lies in one domain), so the
    analysis builds it beside the DKM counts and the necks."""
    tree, dom = js.coarse_tree
    keep = dom >= 0
    nodes = Tree(lo=js.lo, hi=js.hi, periodic=tree.periodic, depth=js.fine, level=tree.level[keep],
                 coords=tree.coords[keep])
    nodes.adjacency()
    return nodes, dom[keep][nodes.build_order]


def _node_tree(js: JointSpace, domains, clean=None) -> tuple[Tree, np.ndarray]:
    """The cells that carry the sheets: the clean leaves of the compressed coarse grid (``clean``,
    from `clean_cells`, if given), and, for a domain without any (thinner than a coarse cell
    everywhere), its fine cells. A tree with holes where the other fine cells are; returns it and
    the domain of each leaf."""
    tree, dom = js.coarse_tree if clean is None else clean
    has_coarse = np.zeros(js.n_domains + 1, dtype=bool)
    has_coarse[dom[dom >= 0]] = True
    thin = [int(d) for d in domains if not has_coarse[int(d)]]
    if clean is not None and not thin:
        return clean
    keep = dom >= 0
    level, coords, labels = [tree.level[keep]], [tree.coords[keep]], [dom[keep]]
    if thin:
        blk, loc = np.nonzero(np.isin(js.block_domain, thin))
        n, s_lev = js.n, js.fine - js.coarse
        b_c = np.stack(np.unravel_index(js.blocks[blk], (1 << js.coarse,) * n), axis=1)
        level.append(np.full(len(blk), js.fine, dtype=np.int8))
        coords.append((b_c << s_lev) + np.stack(np.unravel_index(loc, (js.sub,) * n), axis=1))
        labels.append(js.block_domain[blk, loc].astype(np.int64))
    nodes = Tree(lo=js.lo, hi=js.hi, periodic=tree.periodic, depth=js.fine, level=np.concatenate(level),
                 coords=np.concatenate(coords))
    return nodes, np.concatenate(labels)[nodes.build_order]


def _graph(tree: Tree, dom: np.ndarray):
    i, j, _ = tree.adjacency()
    same = (dom[i] >= 0) & (dom[i] == dom[j])
    return i[same], j[same]


def carry_sheets(kin: Kinematics, js: JointSpace, seed_solutions, domains,
                 expected: np.ndarray | None = None, clean=None) -> Sheets:
    """Carry each domain's sheets over its clean coarse cells (see the module docstring); their
    aspects are placed by `place_sheets`.

    Parameters
    ----------
    seed_solutions : callable (q (M, n)) -> list of (k_i, n) arrays: the DKM solutions in the
        pose box (the one definition of the DKM count, `analyser.sets.sampling`).
    domains : the domains to carry (the others get no sheets).
    expected : the measured DKM count of each domain: the seed is a cell with that count.
    clean : `clean_cells` of ``js`` (built beside), or None to build them here.
    """
    robot = kin.robot
    n = robot.n
    tree, dom = _node_tree(js, domains, clean)
    N = len(tree)
    i, j = _graph(tree, dom)
    G = coo_matrix((np.ones(len(i), dtype=bool), (i, j)), shape=(N, N)).tocsr()
    _, comp = connected_components(G, directed=False)
    vol = tree.volumes()
    K = 1
    seeds, solutions_at_seed = {}, {}
    for d in (int(v) for v in domains):
        members = np.flatnonzero(dom == d)
        if members.size == 0:
            continue
        # the seed: a large cell of the largest component, whose DKM count is the domain's measured one
        cvol = np.bincount(comp[members], weights=vol[members])
        main = np.argmax(cvol)
        cand = members[comp[members] == main]
        cand = cand[np.argsort(-vol[cand], kind="stable")][:8]
        sols = seed_solutions(tree.centres(cand))
        want = None if expected is None else int(expected[d])
        pick = next((k for k, S in enumerate(sols) if len(S) == want), None) if want is not None else 0
        if pick is None:   # no cell with the measured count: the most common count among them
            lens = [len(S) for S in sols]
            pick = lens.index(max(set(lens), key=lens.count))
        if len(sols[pick]):
            seeds[d], solutions_at_seed[d] = int(cand[pick]), sols[pick]
            K = max(K, len(sols[pick]))
    solutions = np.full((N, K, n), np.nan)
    reached = np.zeros(N, dtype=bool)
    sheet_aspect, orbit, loops, failures, unreached = {}, {}, {}, {}, {}
    nontrivial = []
    parent = np.full(N, -1, dtype=np.int64)
    depth = np.full(N, -1, dtype=np.int64)
    if seeds:   # breadth-first trees from all seeds at once (edges join cells of one domain only)
        roots = np.array(list(seeds.values()), dtype=np.int64)
        dist, pred, _ = dijkstra(G, directed=False, indices=roots, unweighted=True, return_predecessors=True,
                                 min_only=True)
        order = np.flatnonzero(np.isfinite(dist))
        reached[order] = True
        parent[order] = pred[order]
        parent[roots] = -1
        depth[order] = dist[order].astype(np.int64)
    unreached_vol = np.bincount(dom[(dom >= 0) & ~reached], weights=vol[(dom >= 0) & ~reached],
                                minlength=js.n_domains)
    for d, leaf in seeds.items():
        S = solutions_at_seed[d]
        solutions[leaf, :len(S)] = S
        sheet_aspect[d] = np.full(len(S), -1, dtype=np.int64)   # not placed yet: `place_sheets`
        unreached[d] = float(unreached_vol[d])
        failures[d] = 0
        loops[d] = 0
    # carry the sheets down the trees, one depth at a time, every domain at once
    centres = tree.centres()
    k_of = np.zeros(N, dtype=np.int64)
    for d, leaf in seeds.items():
        k_of[dom == d] = len(solutions_at_seed[d])
    fail_node = np.zeros(N, dtype=bool)
    by_depth = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[by_depth], np.arange(int(depth.max(initial=0)) + 2))
    for level in range(1, int(depth.max(initial=0)) + 1):
        v = np.sort(by_depth[bounds[level]:bounds[level + 1]])
        if v.size == 0:
            continue
        p = parent[v]
        rows_v, rows_k = solution_slots(v, k_of[v])
        src = p[np.searchsorted(v, rows_v)]
        X0 = solutions[src, rows_k]
        X1, status = continue_along(kin, centres[src], centres[rows_v], X0)
        ok = (status == CONVERGED) & ~fail_node[src]
        solutions[rows_v[ok], rows_k[ok]] = X1[ok]
        bad = np.unique(rows_v[~ok])
        fail_node[bad] = True
        for d_, c in zip(*np.unique(dom[bad], return_counts=True)):
            failures[int(d_)] += int(c)
    reached &= ~fail_node
    # every other edge closes a loop: the sheets come back permuted
    in_tree = np.zeros(len(i), dtype=bool)
    in_tree |= (parent[j] == i) | (parent[i] == j)
    loop = np.flatnonzero(~in_tree & reached[i] & reached[j])
    perms = np.empty((0, K), dtype=np.int64)
    if loop.size:
        u, w = i[loop], j[loop]
        perms = np.full((len(loop), K), -1, dtype=np.int64)
        for start in range(0, len(loop), LOOP_CHUNK):   # in chunks: the rows of a chunk are all in memory
            part = np.arange(start, min(start + LOOP_CHUNK, len(loop)))
            rows_e, rows_k = solution_slots(part, k_of[u[part]])
            X1, status = continue_along(kin, centres[u[rows_e]], centres[w[rows_e]], solutions[u[rows_e], rows_k])
            # most loops bring each sheet back to itself: check that first, match the others in full
            got = np.where(_same(robot, X1, solutions[w[rows_e], rows_k]), rows_k, -1)
            other = np.flatnonzero(got < 0)
            if other.size:
                got[other] = _match(robot, X1[other], solutions[w[rows_e[other]]])
            perms[rows_e, rows_k] = np.where(status == CONVERGED, got, -1)
        for d_ in np.unique(dom[u]):
            loops[int(d_)] += int((dom[u] == d_).sum())
    union = {d: np.arange(len(sheet_aspect[d])) for d in seeds}
    if len(perms):
        k_e = k_of[i[loop]]
        cols = np.arange(K)[None, :]
        used = cols < k_e[:, None]
        filled = np.where(used, perms, K + cols)          # unused slots: distinct fillers
        identity = np.all(np.where(used, perms == cols, True), axis=1)
        valid = identity.copy()   # the others: every slot matched, no two to one sheet
        rest = np.flatnonzero(~identity)
        valid[rest] = np.all(np.where(used[rest], perms[rest] >= 0, True), axis=1) \
            & np.all(np.diff(np.sort(filled[rest], axis=1), axis=1) > 0, axis=1)
        for d_, c in zip(*np.unique(dom[i[loop[~valid]]], return_counts=True)):
            failures[int(d_)] += int(c)
        for e in np.flatnonzero(valid & ~identity):
            d = int(dom[i[loop[e]]])
            pm = perms[e, :len(sheet_aspect[d])]
            nontrivial.append((d, int(i[loop[e]]), int(j[loop[e]]), pm.tolist()))
            for a, b in enumerate(pm):
                _union(union[d], a, int(b))
    for d in seeds:
        roots = np.array([_find(union[d], a) for a in range(len(union[d]))])
        orbit[d] = np.unique(roots, return_inverse=True)[1]
    return Sheets(tree=tree, node_domain=dom, reached=reached, solutions=solutions, seeds=seeds,
                  sheet_aspect=sheet_aspect, orbit=orbit, loops=loops, nontrivial=nontrivial,
                  failures=failures, unreached_volume=unreached)


def place_sheets(sheets: Sheets, aspect_of_pose, rng: np.random.Generator) -> Sheets:
    """``sheets`` with the aspect of each sheet: where its poses lie in aspect leaves of W
    (``aspect_of_pose`` (M, n) -> (M,), -1 in none), at up to 256 of its domain's cells (a sheet
    stays in one aspect: det A keeps its sign along it); a sheet found in several is listed in
    ``mixed_aspects``."""
    n = sheets.solutions.shape[2]
    sheet_aspect, mixed_aspects = {}, []
    for d in sheets.seeds:
        cells = np.flatnonzero((sheets.node_domain == d) & sheets.reached)
        if len(cells) > 256:
            cells = rng.choice(cells, 256, replace=False)
        k = len(sheets.sheet_aspect[d])
        X = sheets.solutions[cells, :k].reshape(-1, n)
        asp = np.full(len(X), -1, dtype=np.int64)
        ok = np.isfinite(X).all(axis=1)
        asp[ok] = aspect_of_pose(X[ok])
        asp = asp.reshape(len(cells), k)
        found = []
        for s_ in range(k):
            labels = asp[:, s_][asp[:, s_] >= 0]
            values, freq = np.unique(labels, return_counts=True)
            found.append(int(values[np.argmax(freq)]) if len(values) else -1)
            if len(values) > 1:
                mixed_aspects.append((d, s_, values.tolist()))
        sheet_aspect[d] = np.array(found, dtype=np.int64)
    return replace(sheets, sheet_aspect=sheet_aspect, mixed_aspects=mixed_aspects)


def sheet_paths(sheets: Sheets, mixed=None) -> tuple[np.ndarray, np.ndarray]:
    """The poses of the sheets found in several aspects (``mixed``: (domain, sheet, ...) items,
    default `Sheets.mixed_aspects`) at their domain's cells, and the pairs of them at
    face-adjacent cells: points (P, n) and edges (E, 2), the pose segments along which a
    sheet runs from one aspect to another (`analyser.sets.aspects.join_aspects` certifies them)."""
    n = sheets.solutions.shape[2]
    i, j, _ = sheets.tree.adjacency()
    points, edges, base = [], [], 0
    for d, s_, *_ in (sheets.mixed_aspects if mixed is None else mixed):
        cells = np.flatnonzero((sheets.node_domain == d) & sheets.reached)
        X = sheets.solutions[cells, s_]
        cells = cells[np.isfinite(X).all(axis=1)]
        where = np.full(len(sheets.node_domain), -1, dtype=np.int64)
        where[cells] = np.arange(len(cells))
        both = (where[i] >= 0) & (where[j] >= 0)
        points.append(sheets.solutions[cells, s_])
        edges.append(np.stack([where[i[both]], where[j[both]]], axis=1) + base)
        base += len(cells)
    if not points:
        return np.empty((0, n)), np.empty((0, 2), dtype=np.int64)
    return np.concatenate(points), np.concatenate(edges)


def solution_slots(items: np.ndarray, counts: np.ndarray):
    """Rows (item, slot) for the counts[i] solution slots of each item (counts aligned with items)."""
    rows = np.repeat(items, counts)
    slots = np.arange(len(rows)) - np.repeat(np.cumsum(counts) - counts, counts)
    return rows, slots


def _find(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


def _union(parent, a, b):
    ra, rb = _find(parent, a), _find(parent, b)
    if ra != rb:
        parent[max(ra, rb)] = min(ra, rb)
