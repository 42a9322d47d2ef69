"""Minimum partition of a labelled graph into connected groups of pairwise distinct labels.

This is the combinatorial core of Theorem 2: nodes are the basic regions of one aspect,
labels their joint-space domains, edges their adjacency across S_c. The largest number of
nodes sharing a label is a lower bound on the number of groups.
"""

from __future__ import annotations

import itertools

__all__ = ["min_partition"]


def min_partition(nodes, label: dict, edges, exact_limit: int = 40) -> tuple[list[set], bool]:
    """A partition of a graph into the fewest connected groups whose labels are pairwise distinct.

    Exact (branch and bound over the connected label-distinct subsets) for at most
    ``exact_limit`` nodes and 200,000 candidate groups; otherwise greedy growth from the
    node with the rarest label (the fallback). Returns the groups and whether the result is
    proven minimal (False: the greedy fallback was used).

    Examples
    --------
    >>> min_partition([0, 1, 2], {0: "a", 1: "b", 2: "a"}, [(0, 1), (1, 2)])
    ([{0, 1}, {2}], True)
    """
    nodes = list(nodes)
    if not nodes:
        return [], True
    adj = {v: set() for v in nodes}
    for p, q in edges:
        if p in adj and q in adj:
            adj[p].add(q)
            adj[q].add(p)
    if len(nodes) <= exact_limit:
        cands = _connected_distinct_subsets(nodes, adj, label, limit=200_000)
        if cands is not None:
            return _exact_cover(nodes, cands, label), True
    return _greedy(nodes, adj, label), False


def _connected_distinct_subsets(nodes, adj, label, limit):
    """All connected subsets whose labels are pairwise distinct, each enumerated exactly once.

    Wernicke's ESU enumeration (2006): a subset is grown from its first node (in the order of
    ``nodes``), the root; a node taken from the extension set leaves it for the branches after
    its own, and only its exclusive neighbours (neither in the subset nor next to it) that come
    after the root join the extension set. A node whose label the subset already has is skipped:
    no superset can take it. Returns None if there are more than ``limit`` subsets.
    """
    rank = {v: k for k, v in enumerate(nodes)}
    out = []

    def extend(sub, labels, ext, near, root):
        out.append(frozenset(sub))
        if len(out) > limit:
            raise OverflowError
        ext = list(ext)
        while ext:
            w = ext.pop()
            if label[w] in labels:
                continue
            grown = ext + [u for u in adj[w] if rank[u] > rank[root] and u not in near]
            extend(sub | {w}, labels | {label[w]}, grown, near | adj[w], root)

    try:
        for v in nodes:
            extend({v}, {label[v]}, sorted((u for u in adj[v] if rank[u] > rank[v]), key=rank.get),
                   {v} | adj[v], v)
    except OverflowError:
        return None
    return out


def _exact_cover(nodes, cands, label):
    by_node = {v: [c for c in cands if v in c] for v in nodes}
    for v in by_node:
        by_node[v].sort(key=len, reverse=True)
    best = [None]
    biggest = max(len(c) for c in cands)

    def lower(uncovered):
        counts = {}
        for v in uncovered:
            counts[label[v]] = counts.get(label[v], 0) + 1
        return max(max(counts.values()), -(-len(uncovered) // biggest))

    def search(uncovered, chosen):
        if not uncovered:
            if best[0] is None or len(chosen) < len(best[0]):
                best[0] = list(chosen)
            return
        if best[0] is not None and len(chosen) + lower(uncovered) >= len(best[0]):
            return
        v = min(uncovered, key=lambda u: sum(1 for c in by_node[u] if c <= uncovered))
        for c in by_node[v]:
            if c <= uncovered:
                chosen.append(c)
                search(uncovered - c, chosen)
                chosen.pop()

    search(frozenset(nodes), [])
    return [set(c) for c in best[0]]


def _greedy(nodes, adj, label):
    left = set(nodes)
    freq = {}
    for v in nodes:
        freq[label[v]] = freq.get(label[v], 0) + 1
    groups = []
    while left:
        seed = min(left, key=lambda v: (freq[label[v]], v))
        grp, used = {seed}, {label[seed]}
        grew = True
        while grew:
            grew = False
            for v in sorted(itertools.chain.from_iterable(adj[u] for u in grp)):
                if v in left and v not in grp and label[v] not in used:
                    grp.add(v)
                    used.add(label[v])
                    grew = True
        groups.append(grp)
        left -= grp
    return groups
