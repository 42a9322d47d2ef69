"""Basic regions and components, joint-space domains and uniqueness domains (paper, section 5).

Each step is a function of its own, named after the paper's object:

- `basic_regions` (Definition 3): the components of WA - S_c(WA). A leaf of an aspect whose
  image lies in the joint-space domain D_k (`analyser.sets.characteristic`) belongs to
  g^-1(D_k); the regions are the components of the graph joining adjacent leaves of the
  same aspect and the same k.
- `merge_pinched_fragments`: at a finite resolution the band of S_c leaves can pinch a
  region in two where it narrows; regions of one aspect and domain that meet across S_c are
  merged, smallest first, while the tree has more of them than the aspect has DKM solutions
  over the domain (`solutions_per_aspect`).
- `split_double_covered`: a region holding two solutions of one joint vector (found by the
  checks: Theorem 1 fails there) is cut in two between them.
- `name_regions`: ids by aspect and volume; regions below ``min_fraction`` of their aspect
  are slivers, counted apart.
- `region_adjacency`: every S_c leaf goes to the nearest region of its aspect (breadth-first
  growth); regions whose territories touch are adjacent across S_c.
- `joint_space_domains` (Definition 4, Proposition 1): coincident basic components share
  their k; D_k has as many solutions as regions map onto it (Theorem 1).
- `uniqueness_domains` (Theorem 2): a minimum partition of each aspect's region graph into
  connected groups of regions with pairwise distinct k; the largest number of regions of
  one k in the aspect is a lower bound.

`find_domains` runs them in that order.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import networkx as nx
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..numerics.kinematics import Kinematics
from .aspects import Aspects
from .graph import components, lookup
from .jointspace import JointSpace
from .partition import min_partition
from .sampling import dkm_solutions, pick_cells
from .workspace import Workspace

__all__ = ["BasicRegion", "JointDomain", "UniquenessDomain", "Domains", "find_domains", "solutions_per_aspect",
           "basic_regions", "merge_pinched_fragments", "split_double_covered", "name_regions",
           "region_adjacency", "joint_space_domains", "uniqueness_domains"]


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


_LEAF_ARRAYS = ("region", "territory", "uniqueness_domain")


@dataclass(frozen=True, eq=False)
class Domains:
    """The regions and domains of one analysis.

    Attributes
    ----------
    region : (N,) int64, the basic region of each leaf (-1: S_c, a sliver, or no aspect).
    territory : (N,) int64, the region each aspect leaf is assigned to, S_c leaves included.
    uniqueness_domain : (N,) int64, the uniqueness domain of each leaf's territory (-1: none).
    regions, slivers : the basic regions above and below ``min_fraction`` of their aspect.
    joint_domains : the joint-space domains onto which regions map.
    adjacency : pairs of region ids adjacent across S_c (same aspect).
    uniqueness_domains : the uniqueness domains.
    exact : per aspect, whether the partition is a proven minimum (False: the greedy fallback).
    lower_bound : per aspect, the largest number of its regions over one joint-space domain.
    merged_fragments : regions pinched in two by S_c and joined again.
    split_regions : regions cut in two because they held two solutions of one joint vector.
    """
    region: np.ndarray
    territory: np.ndarray
    uniqueness_domain: np.ndarray
    regions: tuple[BasicRegion, ...]
    slivers: tuple[BasicRegion, ...]
    joint_domains: tuple[JointDomain, ...]
    adjacency: tuple[tuple[int, int], ...]
    uniqueness_domains: tuple[UniquenessDomain, ...]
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

    # --- storage --------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        return {f"d_{k}": getattr(self, k) for k in _LEAF_ARRAYS}

    def to_json(self) -> dict:
        """Everything but the per-leaf arrays, unrounded (what reloading needs)."""
        return {"basic_regions": [asdict(r) for r in self.regions],
                "slivers": [asdict(r) for r in self.slivers],
                "joint_space_domains": [{**asdict(j), "solutions_per_aspect": list(j.solutions_per_aspect),
                                         "regions": list(j.regions)} for j in self.joint_domains],
                "uniqueness_domains": [{**asdict(u), "regions": list(u.regions)} for u in self.uniqueness_domains],
                "adjacency": [list(p) for p in self.adjacency], "exact": list(self.exact),
                "lower_bound": list(self.lower_bound), "merged_fragments": self.merged_fragments,
                "split_regions": self.split_regions}

    @classmethod
    def from_saved(cls, data, meta: dict) -> "Domains":
        return cls(**{k: np.asarray(data[f"d_{k}"]) for k in _LEAF_ARRAYS},
                   regions=tuple(BasicRegion(**r) for r in meta["basic_regions"]),
                   slivers=tuple(BasicRegion(**r) for r in meta["slivers"]),
                   joint_domains=tuple(JointDomain(**{**j, "solutions_per_aspect": tuple(j["solutions_per_aspect"]),
                                                      "regions": tuple(j["regions"])})
                                       for j in meta["joint_space_domains"]),
                   adjacency=tuple(tuple(p) for p in meta["adjacency"]),
                   uniqueness_domains=tuple(UniquenessDomain(**{**u, "regions": tuple(u["regions"])})
                                            for u in meta["uniqueness_domains"]),
                   exact=tuple(meta["exact"]), lower_bound=tuple(meta["lower_bound"]),
                   merged_fragments=meta["merged_fragments"], split_regions=meta["split_regions"])


def _grow(territory: np.ndarray, i: np.ndarray, j: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Each ``free`` leaf takes the label of the nearest labelled leaf (in edges along (i, j),
    through free leaves only): a multi-source breadth-first search, by scipy's Dijkstra."""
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


def solutions_per_aspect(kinematics: Kinematics, ws: Workspace, aspects: Aspects, js: JointSpace,
                         rng: np.random.Generator, samples: int = 3,
                         dkm_seed: int | None = None) -> dict[tuple[int, int], int]:
    """(aspect, domain k) -> the DKM solutions of a joint vector of D_k lying in that aspect
    (the majority over ``samples`` random joint vectors of D_k; solutions outside every
    aspect, in singular leaves, are not counted)."""
    ks = np.flatnonzero(js.counts > 0)
    pick = pick_cells(js.cell_domain, ks, samples, rng)
    idx = np.stack(np.unravel_index(pick.ravel(), js.grid.shape), axis=1)
    q = js.grid.lo + (idx + 0.5) * js.grid.width
    sols = dkm_solutions(kinematics, q, dkm_seed)
    a = lookup(aspects.label, ws.tree.locate(sols.poses))
    n_a = len(aspects.aspects)
    table = np.zeros((len(q), n_a), dtype=np.int64)
    ok = a >= 0
    np.add.at(table, (sols.owner[ok], a[ok]), 1)
    table = table.reshape(len(ks), samples, n_a)
    out = {}
    for row, k in enumerate(ks):
        for asp in range(n_a):
            out[(asp, int(k))] = int(np.bincount(table[row, :, asp]).argmax())
    return out


def merge_pinched_fragments(lab, count, r_aspect, r_comp, r_vol, asp, i, j, expected):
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


def basic_regions(ws: Workspace, aspects: Aspects, image_domain: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """Definition 3: the components of WA - S_c(WA), as raw labels.

    Returns the number of components, the (N,) label of each leaf (-1: not in a region),
    and the (N,) bool mask of the leaves taking part (in an aspect, image in one domain).
    """
    i, j, _ = ws.tree.adjacency()
    asp = aspects.label
    nodes = (asp >= 0) & (image_domain >= 0)
    same = (asp[i] == asp[j]) & (image_domain[i] == image_domain[j])
    count, lab = components(len(ws.tree), i[same], j[same], nodes)
    return count, lab, nodes


def split_double_covered(lab: np.ndarray, count: int, i: np.ndarray, j: np.ndarray,
                         splits) -> tuple[np.ndarray, int, int]:
    """Theorem 1's gap: each region holding the two leaves of a pair in ``splits`` (two solutions
    of one joint vector) is cut in two, every leaf going to the nearer of the two through the
    region's own leaves. Returns the labels, their count and how many regions were cut."""
    N = len(lab)
    cut = 0
    for a, b in splits:
        if lab[a] < 0 or lab[a] != lab[b]:
            continue
        inside = lab == lab[a]
        seeds = np.full(N, -1, dtype=np.int64)
        seeds[a], seeds[b] = 0, 1
        part = _grow(seeds, i, j, inside)
        lab = np.where(inside & (part == 1), count, lab)
        count += 1
        cut += 1
    return lab, count, cut


def name_regions(lab, count, nodes, vol, asp, image_domain, aspect_volumes, min_fraction):
    """Ids for the raw regions: resolved ones by aspect, then volume (largest first), slivers after.

    Returns the resolved regions, the slivers and the (N,) region id of each leaf (-1 for
    leaves of no resolved region)."""
    r_vol, r_leaves, r_aspect, r_comp = _region_stats(lab, count, nodes, vol, asp, image_domain)
    a_vol = np.asarray(aspect_volumes, dtype=float)
    resolved = r_vol >= min_fraction * a_vol[r_aspect] if count else np.zeros(0, dtype=bool)
    order = np.lexsort((np.arange(count), -r_vol, r_aspect, ~resolved))
    new_id = np.empty(count, dtype=np.int64)
    new_id[order] = np.arange(count)
    n_res = int(resolved.sum())
    make = lambda k: BasicRegion(id=int(new_id[k]), aspect=int(r_aspect[k]), domain=int(r_comp[k]),
                                 volume=float(r_vol[k]), leaves=int(r_leaves[k]))
    regions = tuple(make(k) for k in order[:n_res])
    slivers = tuple(make(k) for k in order[n_res:])
    region = np.where(nodes, lookup(new_id, lab), -1)
    return regions, slivers, np.where(region < n_res, region, -1)


def region_adjacency(region: np.ndarray, asp: np.ndarray, i: np.ndarray, j: np.ndarray):
    """Regions adjacent across S_c: S_c leaves and slivers go to the nearest region of their
    aspect; returns those territories (N,) and the touching pairs of region ids."""
    territory, pairs = _territories(region, asp, i, j)
    return territory, tuple((int(p), int(q)) for p, q in pairs)


def joint_space_domains(regions, js: JointSpace, n_aspects: int) -> tuple[JointDomain, ...]:
    """Definition 4 and Proposition 1: the domains D_k onto which regions map, with the regions
    (coincident basic components) of each, per aspect, and the DKM count sampled in D_k."""
    leaf_volume = js.tree.volumes()
    out = []
    for k in sorted({r.domain for r in regions}):
        members = tuple(r.id for r in regions if r.domain == k)
        per = tuple(sum(1 for r in regions if r.domain == k and r.aspect == a) for a in range(n_aspects))
        out.append(JointDomain(id=k, solutions=len(members), solutions_per_aspect=per,
                               dkm_solutions=int(js.counts[k]), volume=float(leaf_volume[js.domain == k].sum()),
                               regions=members))
    return tuple(out)


def uniqueness_domains(regions, adjacency, territory: np.ndarray, vol: np.ndarray, n_aspects: int,
                       exact_limit: int = 40):
    """Theorem 2, aspect by aspect: a minimum partition of the region graph into connected groups
    over pairwise distinct domains. Returns the domains, whether each aspect's partition is a
    proven minimum, the lower bound per aspect, and the (N,) uniqueness domain of each leaf."""
    uniq, exact, bound = [], [], []
    label_of = {r.id: r.domain for r in regions}
    n_res = len(regions)
    t_vol = np.bincount(np.maximum(territory, 0), weights=vol * (territory >= 0), minlength=n_res)
    for a in range(n_aspects):
        ids = [r.id for r in regions if r.aspect == a]
        members = set(ids)
        edges = [(p, q) for p, q in adjacency if p in members]
        groups, is_exact = min_partition(ids, label_of, edges, exact_limit)
        counts: dict[int, int] = {}
        for r in ids:
            counts[label_of[r]] = counts.get(label_of[r], 0) + 1
        bound.append(max(counts.values(), default=0))
        exact.append(is_exact)
        for grp in groups:
            uniq.append(UniquenessDomain(id=len(uniq), aspect=a, regions=tuple(sorted(grp)),
                                         volume=float(sum(t_vol[r] for r in grp))))
    group_of = np.full(max(n_res, 1), -1, dtype=np.int64)
    for u in uniq:
        group_of[list(u.regions)] = u.id
    return tuple(uniq), tuple(exact), tuple(bound), lookup(group_of, territory)


def find_domains(ws: Workspace, aspects: Aspects, image_domain: np.ndarray, js: JointSpace,
                 min_fraction: float = 1e-4, exact_limit: int = 40,
                 expected: dict[tuple[int, int], int] | None = None,
                 splits: list[tuple[int, int]] = ()) -> Domains:
    """The paper's section 5, step by step (see the module docstring).

    ``expected`` (from `solutions_per_aspect`) allows merging regions pinched in two by S_c.
    ``splits`` lists pairs of leaves that hold two solutions of one joint vector in one region.
    """
    i, j, _ = ws.tree.adjacency()
    asp = aspects.label
    vol = ws.tree.volumes()
    count, lab, nodes = basic_regions(ws, aspects, image_domain)
    merges = 0
    if expected:
        r_vol, _, r_aspect, r_comp = _region_stats(lab, count, nodes, vol, asp, image_domain)
        lab, count, merges = merge_pinched_fragments(lab, count, r_aspect, r_comp, r_vol, asp, i, j, expected)
    lab, count, cut = split_double_covered(lab, count, i, j, splits)
    regions, slivers, region = name_regions(lab, count, nodes, vol, asp, image_domain,
                                            [a.volume for a in aspects.aspects], min_fraction)
    territory, adjacency = region_adjacency(region, asp, i, j)
    n_aspects = len(aspects.aspects)
    doms = joint_space_domains(regions, js, n_aspects)
    uniq, exact, bound, leaf_ud = uniqueness_domains(regions, adjacency, territory, vol, n_aspects, exact_limit)
    return Domains(region=region, territory=territory, uniqueness_domain=leaf_ud, regions=regions,
                   slivers=slivers, joint_domains=doms, adjacency=adjacency, uniqueness_domains=uniq,
                   exact=exact, lower_bound=bound, merged_fragments=merges, split_regions=cut)
