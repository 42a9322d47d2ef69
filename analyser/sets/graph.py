"""Graphs over tree leaves: connected components in scipy.sparse, small graphs in networkx.

Leaf-level graphs have millions of nodes: their components are computed with
scipy.sparse.csgraph (0.1 s for 10^6 nodes, where networkx takes 7 s; DESIGN.md section 3).
networkx serves region-level graphs, exports, and the leaf graph of small trees.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["components", "leaf_graph", "lookup"]


def lookup(table: np.ndarray, index: np.ndarray, default=-1) -> np.ndarray:
    """table[index] where index >= 0, ``default`` where index < 0 (also for an empty table)."""
    index = np.asarray(index)
    table = np.asarray(table)
    if table.size == 0:
        return np.full(index.shape, default, dtype=table.dtype if table.dtype != bool else bool)
    return np.where(index >= 0, table[np.clip(index, 0, len(table) - 1)], default)


def components(n_nodes: int, i: np.ndarray, j: np.ndarray, nodes: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of the subgraph induced by ``nodes`` (a bool mask over n_nodes).

    Parameters
    ----------
    n_nodes : the number of leaves.
    i, j : (E,) the edges (face-adjacent leaf pairs).
    nodes : (n_nodes,) bool, which leaves take part.

    Returns
    -------
    count : the number of components.
    label : (n_nodes,) int64, the component of each leaf, -1 for leaves not taking part.
        Components are numbered by their smallest leaf index, so that numbering is reproducible.
    """
    idx = np.flatnonzero(nodes)
    where = np.full(n_nodes, -1, dtype=np.int64)
    where[idx] = np.arange(idx.size)
    keep = nodes[i] & nodes[j]
    a, b = where[i[keep]], where[j[keep]]
    m = coo_matrix((np.ones(a.size, dtype=np.int8), (a, b)), shape=(idx.size, idx.size))
    count, lab = connected_components(m, directed=False)
    # renumber by first appearance so that component ids do not depend on scipy's internals
    first = np.full(count, idx.size, dtype=np.int64)
    np.minimum.at(first, lab, np.arange(idx.size))
    rank = np.empty(count, dtype=np.int64)
    rank[np.argsort(first)] = np.arange(count)
    label = np.full(n_nodes, -1, dtype=np.int64)
    label[idx] = rank[lab]
    return count, label


def leaf_graph(tree, **attributes: np.ndarray) -> nx.Graph:
    """The face-adjacency graph of a tree's leaves as networkx, with scalar node attributes.

    Meant for small trees and exports: every leaf is a Python object here.
    """
    i, j, axis = tree.adjacency()
    G = nx.Graph()
    centres = tree.centres()
    vol = tree.volumes()
    for k in range(len(tree)):
        data = {"level": int(tree.level[k]), "volume": float(vol[k])}
        data.update({f"x{d}": float(centres[k, d]) for d in range(tree.n)})
        data.update({name: values[k].item() for name, values in attributes.items()})
        G.add_node(k, **data)
    G.add_edges_from((int(a), int(b), {"axis": int(c)}) for a, b, c in zip(i, j, axis))
    return G
