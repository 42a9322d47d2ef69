"""The partition search of Theorem 2: its enumeration of connected label-distinct subsets
against brute force on small random graphs (each subset exactly once), and the minimum
partition against an exhaustive search over all set partitions."""

import itertools

import networkx as nx
import numpy as np
import pytest

from analyser.sets.partition import _connected_distinct_subsets, min_partition


def _brute_subsets(G, label):
    out = set()
    nodes = list(G)
    for k in range(1, len(nodes) + 1):
        for sub in itertools.combinations(nodes, k):
            if len({label[v] for v in sub}) == k and nx.is_connected(G.subgraph(sub)):
                out.add(frozenset(sub))
    return out


def _graph(seed, n, p, labels):
    rng = np.random.default_rng(seed)
    G = nx.gnp_random_graph(n, p, seed=seed)
    return G, {v: int(rng.integers(0, labels)) for v in G}


@pytest.mark.parametrize("seed", range(12))
def test_each_connected_distinct_subset_is_found_once(seed):
    G, label = _graph(seed, n=8 + seed % 3, p=0.35, labels=4 + seed % 4)
    adj = {v: set(G[v]) for v in G}
    found = _connected_distinct_subsets(list(G), adj, label, limit=10**6)
    assert len(found) == len(set(found))                   # no subset twice
    assert set(found) == _brute_subsets(G, label)          # and every one


def test_all_distinct_labels_on_a_path_gives_the_intervals():
    G = nx.path_graph(8)
    found = _connected_distinct_subsets(list(G), {v: set(G[v]) for v in G}, {v: v for v in G}, limit=10**6)
    assert len(found) == 8 * 9 // 2                        # the 36 intervals of a path, once each


def _brute_min_partition(G, label):
    nodes = list(G)
    best = None
    for assignment in itertools.product(range(len(nodes)), repeat=len(nodes)):
        groups = {}
        for v, g in zip(nodes, assignment):
            groups.setdefault(g, []).append(v)
        if best is not None and len(groups) >= best:
            continue
        if all(len({label[v] for v in grp}) == len(grp) and nx.is_connected(G.subgraph(grp))
               for grp in groups.values()):
            best = len(groups)
    return best


@pytest.mark.parametrize("seed", range(6))
def test_min_partition_is_minimal(seed):
    G, label = _graph(100 + seed, n=6, p=0.45, labels=3)
    parts, exact = min_partition(list(G), label, list(G.edges))
    assert exact and len(parts) == _brute_min_partition(G, label)


def test_the_cap_sends_large_cases_to_the_greedy_fallback():
    G = nx.complete_graph(14)
    label = {v: v for v in G}                              # 2^14 - 1 connected subsets
    parts, exact = min_partition(list(G), label, list(G.edges), exact_limit=40)
    assert len(parts) == 1 and exact                       # below the cap: exact
    adj = {v: set(G[v]) for v in G}
    assert _connected_distinct_subsets(list(G), adj, label, limit=1000) is None


def _valid(parts, G, label):
    covered = sorted(v for p in parts for v in p)
    return covered == sorted(G) and all(len({label[v] for v in p}) == len(p) and nx.is_connected(G.subgraph(p))
                                        for p in parts)


def test_a_search_out_of_budget_returns_a_valid_partition_not_proven_minimal():
    """The exact search stops after its budget (candidates scanned) with the best partition found
    or the greedy one, whichever is smaller, flagged as not proven; with the default budget the
    same graph is solved exactly, with no more groups."""
    G, label = _graph(7, n=18, p=0.2, labels=5)
    small, exact_small = min_partition(list(G), label, list(G.edges), budget=50)
    full, exact_full = min_partition(list(G), label, list(G.edges))
    assert not exact_small and exact_full
    assert _valid(small, G, label) and _valid(full, G, label)
    assert len(full) <= len(small)


def test_a_search_stopped_midway_returns_its_best_partition_when_smaller_than_the_greedy_one():
    """A budget that stops the search after it has found partitions but before it has proven one
    minimal: the result is the search's best, valid, fewer groups than the greedy fallback gives
    on this graph, and no fewer than the exact minimum."""
    G, label = _graph(14, n=18, p=0.2, labels=5)
    greedy, exact_greedy = min_partition(list(G), label, list(G.edges), exact_limit=0)
    midway, exact_midway = min_partition(list(G), label, list(G.edges), budget=2000)
    full, exact_full = min_partition(list(G), label, list(G.edges))
    assert not exact_greedy and not exact_midway and exact_full
    assert _valid(midway, G, label) and _valid(greedy, G, label)
    assert len(full) <= len(midway) < len(greedy)   # 6 <= 8 < 9
