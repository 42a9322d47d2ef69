"""Basic regions and components, joint-space domains and uniqueness domains (paper, section 5).

- Basic regions (Definition 3): the components of WA - S_c(WA). A leaf of an aspect whose
  image lies in the joint-space component D_k (`analyser.characteristic`) belongs to
  g^-1(D_k); the regions are the components of the graph joining adjacent leaves of the
  same aspect and the same k. Regions below ``min_fraction`` of their aspect's volume are
  slivers: counted apart, not used for the uniqueness domains.
- Basic components (Definition 4) g(WAb) = D_k: coincident components share their k, so
  the joint-space domain D_k has as many DKM solutions as regions map onto it (Theorem 1).
- Uniqueness domains (Theorem 2): the regions of one aspect are adjacent when they meet
  across S_c (each S_c leaf goes to the nearest region, by breadth-first growth); a minimum
  partition of that graph into connected groups of regions with pairwise distinct k.
  The largest number of regions of one k in the aspect is a lower bound.

At a finite resolution the band of S_c leaves can pinch a region in two where it narrows.
Theorem 1 says how many regions an aspect has over D_k: as many as the DKM solutions of a
joint vector of D_k that lie in the aspect. Where the tree finds more, regions of that
aspect and domain that meet across S_c are merged, smallest first, down to that number;
the sampled checks then test that no merged region holds two solutions.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from .aspects import Aspects
from .graph import components, lookup
from .jointspace import JointSpace
from .partition import min_partition
from .workspace import Workspace

__all__ = ["BasicRegion", "JointDomain", "UniquenessDomain", "Domains", "find_domains", "solutions_per_aspect"]


@dataclass(frozen=True)
class BasicRegion:
    id: int
    aspect: int
    domain: int          # the joint-space domain (component of Q - g(S)) of its image
    volume: float
    leaves: int


@dataclass(frozen=True)
class JointDomain:
    id: int
    solutions: int                      # regions mapping onto it: DKM solutions by Theorem 1
    solutions_per_aspect: tuple[int, ...]
    dkm_solutions: int                  # counted by solve_dkm at sampled joint vectors
    volume: float
    regions: tuple[int, ...]


@dataclass(frozen=True)
class UniquenessDomain:
    id: int
    aspect: int
    regions: tuple[int, ...]
    volume: float


@dataclass(frozen=True, eq=False)
class Domains:
    """The regions and domains of one analysis.

    Attributes
    ----------
    region : (N,) int64, the basic region of each leaf (-1: S_c, a sliver, or no aspect).
    territory : (N,) int64, the region each aspect leaf is assigned to, S_c leaves included.
    regions, slivers : the basic regions above and below ``min_fraction`` of their aspect.
    joint_domains : the joint-space domains onto which regions map.
    adjacency : pairs of region ids adjacent across S_c (same aspect).
    uniqueness : the uniqueness domains; ``unique`` (N,) maps leaves to them.
    exact : per aspect, whether the partition is a proven minimum.
    lower_bound : per aspect, the largest number of its regions over one joint-space domain.
    merged_fragments : regions pinched in two by S_c and joined again (see `find_domains`).
    split_regions : regions cut in two because they held two solutions of one joint vector.
    """
    region: np.ndarray
    territory: np.ndarray
    regions: tuple[BasicRegion, ...]
    slivers: tuple[BasicRegion, ...]
    joint_domains: tuple[JointDomain, ...]
    adjacency: tuple[tuple[int, int], ...]
    uniqueness: tuple[UniquenessDomain, ...]
    unique: np.ndarray
    exact: tuple[bool, ...]
    lower_bound: tuple[int, ...]
    merged_fragments: int = 0
    split_regions: int = 0

    def region_graph(self) -> nx.Graph:
        """Basic regions as nodes (aspect, domain, volume, leaves), adjacency across S_c as edges."""
        G = nx.Graph()
        for r in self.regions:
            G.add_node(r.id, aspect=r.aspect, domain=r.domain, volume=r.volume, leaves=r.leaves)
        G.add_edges_from(self.adjacency)
        return G

    def bijection_graph(self) -> nx.Graph:
        """Regions and joint-space domains as nodes, an edge from each region to its domain."""
        G = nx.Graph()
        for d in self.joint_domains:
            G.add_node(f"D{d.id}", kind="domain", solutions=d.solutions, dkm_solutions=d.dkm_solutions,
                       volume=d.volume)
        for r in self.regions:
            G.add_node(f"R{r.id}", kind="region", aspect=r.aspect, volume=r.volume, leaves=r.leaves)
            G.add_edge(f"R{r.id}", f"D{r.domain}")
        return G


def _grow(territory: np.ndarray, i: np.ndarray, j: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Each ``free`` leaf takes the label of the nearest labelled leaf (in edges along (i, j),
    through free leaves only): a multi-source breadth-first search, by scipy's Dijkstra."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra
    take = (territory >= 0) | free
    idx = np.flatnonzero(take)
    where = np.full(len(territory), -1, dtype=np.int64)
    where[idx] = np.arange(idx.size)
    keep = take[i] & take[j]
    a, b = where[i[keep]], where[j[keep]]
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(idx.size, idx.size)).tocsr()
    seeds = np.flatnonzero(territory[idx] >= 0)
    out = territory.copy()
    if seeds.size == 0:
        return out
    _, _, source = dijkstra(graph, directed=False, indices=seeds, min_only=True, return_predecessors=True)
    reached = source >= 0
    out[idx[reached]] = territory[idx[source[reached]]]
    return out


def _territories(labels: np.ndarray, asp: np.ndarray, i: np.ndarray, j: np.ndarray):
    """Every leaf of an aspect goes to the nearest labelled leaf of that aspect; returns the
    territories and the pairs of labels whose territories touch (each pair once, sorted)."""
    same_aspect = asp[i] == asp[j]
    terr = _grow(labels, i[same_aspect], j[same_aspect], asp >= 0)
    a, b = terr[i], terr[j]
    touch = same_aspect & (a >= 0) & (b >= 0) & (a != b)
    return terr, np.unique(np.sort(np.stack([a[touch], b[touch]], axis=1), axis=1), axis=0)


def _region_stats(lab, count, nodes, vol, asp, component):
    """Volume, leaf count, aspect and domain of each raw region."""
    r_vol = np.bincount(lab[nodes], weights=vol[nodes], minlength=count)
    r_leaves = np.bincount(lab[nodes], minlength=count)
    r_aspect = np.zeros(count, dtype=np.int64)
    r_aspect[lab[nodes]] = asp[nodes]
    r_comp = np.zeros(count, dtype=np.int64)
    r_comp[lab[nodes]] = component[nodes]
    return r_vol, r_leaves, r_aspect, r_comp


def solutions_per_aspect(kinematics, ws: Workspace, aspects: Aspects, js: JointSpace,
                         rng: np.random.Generator, samples: int = 3) -> dict[tuple[int, int], int]:
    """(aspect, domain k) -> number of DKM solutions of a joint vector of D_k lying in that aspect
    (the majority over ``samples`` random joint vectors of D_k; solutions outside every
    aspect, in singular leaves, are not counted)."""
    from .dkm import solve_dkm
    comp = js.cell_component
    ks = np.flatnonzero(js.counts > 0)
    order = np.argsort(comp, kind="stable")
    starts = np.searchsorted(comp[order], ks)
    sizes = np.bincount(comp[comp >= 0], minlength=len(js.counts))[ks]
    pick = order[starts[:, None] + (rng.random((len(ks), samples)) * sizes[:, None]).astype(np.int64)]
    idx = np.stack(np.unravel_index(pick.ravel(), js.grid.shape), axis=1)
    q = js.grid.lo + (idx + 0.5) * js.grid.width
    batch = solve_dkm(kinematics, q)
    leaf = ws.tree.locate(batch.poses)
    a = lookup(aspects.label, leaf)
    n_a = len(aspects.aspects)
    table = np.zeros((len(q), n_a), dtype=np.int64)
    ok = a >= 0
    np.add.at(table, (batch.owner[ok], a[ok]), 1)
    table = table.reshape(len(ks), samples, n_a)
    out = {}
    for row, k in enumerate(ks):
        for asp in range(n_a):
            vals = table[row, :, asp]
            out[(asp, int(k))] = int(np.bincount(vals).argmax())
    return out


def _merge_fragments(lab, count, r_aspect, r_comp, r_vol, asp, i, j, expected):
    """Merge regions of one aspect and one domain that meet across S_c, while there are more of
    them than the aspect has solutions over the domain (a region pinched in two by the band of
    S_c leaves). Returns the new labels, their count, and how many merges were made."""
    if count == 0:
        return lab, 0, 0
    _, pairs = _territories(lab, asp, i, j)
    parent = np.arange(count)

    def root(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    vol = r_vol.copy()
    merges = 0
    groups: dict[tuple[int, int], set] = {}
    for r in range(count):
        groups.setdefault((int(r_aspect[r]), int(r_comp[r])), set()).add(r)
    group_of = {r: key for key, members in groups.items() for r in members}
    group_pairs: dict[tuple[int, int], list] = {}
    for p, q in pairs:
        if group_of[int(p)] == group_of[int(q)]:
            group_pairs.setdefault(group_of[int(p)], []).append((int(p), int(q)))
    for key, members in groups.items():
        want = expected.get(key)
        if want is None or want <= 0:
            continue
        while len({root(r) for r in members}) > want:
            best = None
            for p, q in group_pairs.get(key, ()):
                rp, rq = root(p), root(q)
                if rp != rq:
                    small = min(vol[rp], vol[rq])
                    if best is None or small < best[0]:
                        best = (small, rp, rq)
            if best is None:
                break
            _, rp, rq = best
            keep, drop = (rp, rq) if vol[rp] >= vol[rq] else (rq, rp)
            parent[drop] = keep
            vol[keep] += vol[drop]
            merges += 1
    roots = np.array([root(r) for r in range(count)], dtype=np.int64)
    uniq, new = np.unique(roots, return_inverse=True)
    return lookup(new, lab), len(uniq), merges


def find_domains(ws: Workspace, aspects: Aspects, component: np.ndarray, js: JointSpace,
                 min_fraction: float = 1e-4, exact_limit: int = 40,
                 expected: dict[tuple[int, int], int] | None = None,
                 splits: list[tuple[int, int]] = ()) -> Domains:
    """Basic regions, joint-space domains and uniqueness domains (see the module docstring).

    ``expected`` (from `solutions_per_aspect`) allows merging regions pinched in two by S_c.
    ``splits`` lists pairs of leaves that hold two solutions of one joint vector in one
    region (found by the checks: Theorem 1 fails there); each such region is cut in two,
    every leaf going to the nearer of the two (through the region's own leaves).
    """
    N = len(ws.tree)
    i, j, _ = ws.tree.adjacency()
    asp = aspects.label
    nodes = (asp >= 0) & (component >= 0)
    same = (asp[i] == asp[j]) & (component[i] == component[j])
    count, lab = components(N, i[same], j[same], nodes)
    vol = ws.tree.volumes()
    merges = 0
    if expected:
        r_vol, _, r_aspect, r_comp = _region_stats(lab, count, nodes, vol, asp, component)
        lab, count, merges = _merge_fragments(lab, count, r_aspect, r_comp, r_vol, asp, i, j, expected)
    split_count = 0
    for a, b in splits:
        if lab[a] < 0 or lab[a] != lab[b]:
            continue
        inside = lab == lab[a]
        seeds = np.full(N, -1, dtype=np.int64)
        seeds[a], seeds[b] = 0, 1
        part = _grow(seeds, i, j, inside)
        lab = np.where(inside & (part == 1), count, lab)
        count += 1
        split_count += 1
    r_vol, r_leaves, r_aspect, r_comp = _region_stats(lab, count, nodes, vol, asp, component)
    a_vol = np.array([a.volume for a in aspects.aspects])
    resolved = r_vol >= min_fraction * a_vol[r_aspect] if count else np.zeros(0, dtype=bool)
    # ids: resolved regions by aspect, then volume (largest first); slivers after
    order = np.lexsort((np.arange(count), -r_vol, r_aspect, ~resolved))
    new_id = np.empty(count, dtype=np.int64)
    new_id[order] = np.arange(count)
    n_res = int(resolved.sum())
    make = lambda k: BasicRegion(id=int(new_id[k]), aspect=int(r_aspect[k]), domain=int(r_comp[k]),
                                 volume=float(r_vol[k]), leaves=int(r_leaves[k]))
    regions = tuple(make(k) for k in order[:n_res])
    slivers = tuple(make(k) for k in order[n_res:])
    region = np.where(nodes, lookup(new_id, lab), -1)
    region = np.where(region < n_res, region, -1)
    # territories: S_c leaves and slivers go to the nearest region of their aspect
    territory, pairs = _territories(region, asp, i, j)
    adjacency = tuple((int(p), int(q)) for p, q in pairs)
    # joint-space domains
    doms = []
    n_aspects = len(aspects.aspects)
    for k in sorted({r.domain for r in regions}):
        members = tuple(r.id for r in regions if r.domain == k)
        per = tuple(sum(1 for r in regions if r.domain == k and r.aspect == a_) for a_ in range(n_aspects))
        doms.append(JointDomain(id=k, solutions=len(members), solutions_per_aspect=per,
                                dkm_solutions=int(js.counts[k]), volume=_component_volume(js, k),
                                regions=members))
    # uniqueness domains, aspect by aspect
    uniq, exact, bound = [], [], []
    label_of = {r.id: r.domain for r in regions}
    t_vol = np.bincount(np.maximum(territory, 0), weights=vol * (territory >= 0), minlength=n_res)
    for a_ in range(n_aspects):
        ids = [r.id for r in regions if r.aspect == a_]
        edges = [(p, q) for p, q in adjacency if p in set(ids)]
        groups, is_exact = min_partition(ids, label_of, edges, exact_limit)
        counts = {}
        for r in ids:
            counts[label_of[r]] = counts.get(label_of[r], 0) + 1
        bound.append(max(counts.values(), default=0))
        exact.append(is_exact)
        for grp in groups:
            uniq.append(UniquenessDomain(id=len(uniq), aspect=a_, regions=tuple(sorted(grp)),
                                         volume=float(sum(t_vol[r] for r in grp))))
    group_of = np.full(max(n_res, 1), -1, dtype=np.int64)
    for u in uniq:
        group_of[list(u.regions)] = u.id
    unique = lookup(group_of, territory)
    return Domains(region=region, territory=territory, regions=regions, slivers=slivers,
                   joint_domains=tuple(doms), adjacency=adjacency, uniqueness=tuple(uniq), unique=unique,
                   exact=tuple(exact), lower_bound=tuple(bound), merged_fragments=merges,
                   split_regions=split_count)


def _component_volume(js: JointSpace, k: int) -> float:
    return float(js.tree.volumes()[js.component == k].sum())
