"""Minimum partition of a labelled graph into connected groups of pairwise distinct labels.

This is the combinatorial core of Theorem 2: nodes are the basic regions of one aspect,
labels their joint-space domains, edges their adjacency across S_c. The largest number of
nodes sharing a label is a lower bound on the number of groups.
"""

from __future__ import annotations

import itertools

__all__ = ["min_partition", "SEARCH_BUDGET"]

SEARCH_BUDGET = 200_000_000   # candidates scanned by the exact search: 3 to 20 s here (the 3-RRR at depth 6 took 250 s)


def min_partition(nodes, label: dict, edges, exact_limit: int = 40,
                  budget: int = SEARCH_BUDGET) -> tuple[list[set], bool]:
    """A partition of a graph into the fewest connected groups whose labels are pairwise distinct.

    Exact (branch and bound over the connected label-distinct subsets) for at most
    ``exact_limit`` nodes and 200,000 candidate groups, within ``budget`` steps of the search;
    otherwise greedy growth from the node with the rarest label (the fallback), or, where the
    search ran out of steps, the smaller of its best partition and the greedy one. Returns the
    groups and whether the result is proven minimal (False: not proven).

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
            groups, complete = _exact_cover(nodes, cands, label, budget)
            if complete:
                return groups, True
            greedy = _greedy(nodes, adj, label)
            return (groups if groups is not None and len(groups) <= len(greedy) else greedy), False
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


class _OutOfSteps(Exception):
    pass


def _exact_cover(nodes, cands, label, budget: int):
    """The fewest candidate groups covering ``nodes`` exactly, by depth-first search from the node
    with the fewest candidates left, pruned by the lower bound; (groups, True), or after
    ``budget`` steps the best cover found so far (None if none) and False."""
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

    steps = [0]
    sizes = {v: len(c) for v, c in by_node.items()}

    def search(uncovered, chosen):
        if not uncovered:
            if best[0] is None or len(chosen) < len(best[0]):
                best[0] = list(chosen)
            return
        steps[0] += len(uncovered)   # the work of the bound, and of choosing the node (their candidates scanned)
        if best[0] is not None and len(chosen) + lower(uncovered) >= len(best[0]):
            return
        steps[0] += sum(sizes[u] for u in uncovered)
        if steps[0] > budget:
            raise _OutOfSteps
        v = min(uncovered, key=lambda u: sum(1 for c in by_node[u] if c <= uncovered))
        for c in by_node[v]:
            if c <= uncovered:
                chosen.append(c)
                search(uncovered - c, chosen)
                chosen.pop()

    try:
        search(frozenset(nodes), [])
    except _OutOfSteps:
        return (None if best[0] is None else [set(c) for c in best[0]]), False
    return [set(c) for c in best[0]], True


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
