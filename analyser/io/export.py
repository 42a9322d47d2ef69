"""Exports of trees for other tools: leaves as VTU (meshio) for ParaView."""

from __future__ import annotations

import json
from pathlib import Path

import meshio
import networkx as nx
import numpy as np

from ..numerics.cache import atomic_write_bytes, atomic_write_text

__all__ = ["write_vtu", "write_graphs"]


def write_vtu(tree, path: str | Path, **cell_data: np.ndarray) -> Path:
    """Write the leaves of a 2- or 3-D tree as quads or hexahedra, with per-leaf data."""
    n = tree.n
    if n not in (2, 3):
        raise ValueError(f"VTU export draws 2-D and 3-D trees, this one is {n}-D")
    lo, hi = tree.bounds()
    if n == 2:
        corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
        kind = "quad"
    else:
        corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
        kind = "hexahedron"
    pts = np.stack([np.where(np.array(c, dtype=bool), hi, lo) for c in corners], axis=1)   # (N, k, n)
    points = pts.reshape(-1, n)
    if n == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    cells = np.arange(len(points)).reshape(len(tree), len(corners))
    data = {"level": [tree.level.astype(np.int32)]}
    data.update({k: [np.asarray(v)] for k, v in cell_data.items()})
    mesh = meshio.Mesh(points, [(kind, cells)], cell_data=data)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.vtu")
    mesh.write(tmp)
    atomic_write_bytes(path, tmp.read_bytes())
    tmp.unlink()
    return path


def write_graphs(domains, folder: str | Path) -> list[Path]:
    """The region adjacency graph and the region/domain bijection graph, as GraphML and JSON."""
    folder = Path(folder)
    out = []
    for name, G in (("region_graph", domains.region_graph()), ("bijection_graph", domains.bijection_graph())):
        graphml = folder / f"{name}.graphml"
        atomic_write_text(graphml, "\n".join(nx.generate_graphml(G)) + "\n")
        js = folder / f"{name}.json"
        atomic_write_text(js, json.dumps(nx.node_link_data(G, edges="edges"), indent=1) + "\n")
        out += [graphml, js]
    return out
