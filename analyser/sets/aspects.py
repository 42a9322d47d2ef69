"""Aspects: the connected components of W minus the type-2 singular surface (paper, section 3).

An aspect is a maximal connected set of leaves on which det A is certified of one sign
(Definition 1, equation 10). Boundary leaves (a joint-limit surface crosses them) take part
when det A has a certified sign on them and their centre lies in W. Connectivity is face
adjacency in the tree, across the seams of periodic axes, and it also runs through the
boundary leaves of a certified sign whose centre lies outside W: they hold W along its
boundary, and without them a strip of boundary leaves cut a piece of an aspect off as an
aspect of its own (the 3-RPS at depth 5 had seven such, each crossed by one sheet of DKM
solutions together with the aspect it was cut from). Components smaller than
``speck_fraction`` of W's volume are specks: reported apart, never dropped.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .graph import components, lookup
from .workspace import INSIDE_NEG, INSIDE_POS, LIMIT, Workspace

__all__ = ["Aspect", "Aspects", "find_aspects"]


@dataclass(frozen=True)
class Aspect:
    """One aspect: its id (aspects ordered by volume, largest first), sign of det A, volume, leaf count."""
    id: int
    sign: int
    volume: float
    leaves: int



@dataclass(frozen=True, eq=False)
class Aspects:
    """The aspects and specks of a workspace tree.

    Attributes
    ----------
    label : (N,) int64, the aspect of each leaf (ids of `aspects`), -1 for leaves of no aspect;
        leaves of specks carry -2 - (speck index).
    aspects : the aspects, largest first.
    specks : components below the volume threshold, largest first.
    """
    label: np.ndarray
    aspects: tuple[Aspect, ...]
    specks: tuple[Aspect, ...]

    def of_leaves(self, leaves: np.ndarray) -> np.ndarray:
        """The aspect id of each leaf index (-1: none, or a leaf outside the tree)."""
        leaves = np.asarray(leaves)
        out = lookup(self.label, leaves)
        return np.where(out >= 0, out, -1)

    # --- storage --------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        return {"aspect_label": self.label}

    def to_json(self) -> dict:
        return {"aspects": [asdict(a) for a in self.aspects], "specks": [asdict(a) for a in self.specks]}

    @classmethod
    def from_saved(cls, data, meta: dict) -> "Aspects":
        return cls(label=np.asarray(data["aspect_label"]), aspects=tuple(Aspect(**a) for a in meta["aspects"]),
                   specks=tuple(Aspect(**a) for a in meta["specks"]))


def aspect_nodes(ws: Workspace) -> np.ndarray:
    """(N,) bool: the leaves that belong to some aspect."""
    definite = (ws.cls == INSIDE_POS) | (ws.cls == INSIDE_NEG)
    return definite | ((ws.cls == LIMIT) & (ws.sign != 0) & ws.centre_inside)


def find_aspects(ws: Workspace, speck_fraction: float = 1e-4) -> Aspects:
    """The aspects of W (see the module docstring)."""
    i, j, _ = ws.tree.adjacency()
    nodes = aspect_nodes(ws)
    links = nodes | ((ws.cls == LIMIT) & (ws.sign != 0))   # connect, without belonging to an aspect
    same_sign = ws.sign[i] == ws.sign[j]
    count, comp = components(len(ws.tree), i[same_sign], j[same_sign], links)
    comp = np.where(nodes, comp, -1)
    vol = ws.tree.volumes()
    comp_vol = np.bincount(comp[nodes], weights=vol[nodes], minlength=count)
    comp_leaves = np.bincount(comp[nodes], minlength=count)
    comp_sign = np.zeros(count, dtype=int)
    comp_sign[comp[nodes]] = ws.sign[nodes]
    # largest first; ties by the component's first leaf, so ids are reproducible
    order = np.lexsort((np.arange(count), -comp_vol))
    threshold = speck_fraction * ws.volume()
    order = order[comp_leaves[order] > 0]                  # a component of links alone is none
    big = [c for c in order if comp_vol[c] >= threshold]
    small = [c for c in order if comp_vol[c] < threshold]
    remap = np.full(count, -1, dtype=np.int64)
    remap[big] = np.arange(len(big))
    remap[small] = -2 - np.arange(len(small))
    label = lookup(remap, comp)
    make = lambda ids: tuple(Aspect(id=k, sign=int(comp_sign[c]), volume=float(comp_vol[c]),
                                    leaves=int(comp_leaves[c])) for k, c in enumerate(ids))
    return Aspects(label=label, aspects=make(big), specks=make(small))
