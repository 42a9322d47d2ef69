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

Where W's leaves at the tree's depth cannot certify det A's sign along a thin passage (W and S
pass close, a leg near its stretch), the leaves cut one component of W - S into several
aspects. `join_aspects` joins them where a path in W - S between them is certified: a chain
of pose segments, each covered by boxes on which W's own classifier certifies the box inside W
with det A of one sign (the analysis takes the segments from the sheets of DKM solutions that
were found in two aspects; any source of paths would do: the certificate alone joins).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..numerics.kinematics import Kinematics
from .graph import components, lookup
from .workspace import INSIDE_NEG, INSIDE_POS, LIMIT, OUTSIDE, Workspace, workspace_classifier

__all__ = ["Aspect", "Aspects", "find_aspects", "join_aspects", "certified_segments"]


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
    joined : the components of W's leaves that certified paths joined, each as the list of the
        ids they had before the join (an aspect's id, or -2 - k for the speck k); empty when
        none was joined.
    """
    label: np.ndarray
    aspects: tuple[Aspect, ...]
    specks: tuple[Aspect, ...]
    joined: tuple[tuple[int, ...], ...] = ()

    def of_leaves(self, leaves: np.ndarray) -> np.ndarray:
        """The aspect id of each leaf index (-1: none, or a leaf outside the tree)."""
        leaves = np.asarray(leaves)
        out = lookup(self.label, leaves)
        return np.where(out >= 0, out, -1)

    # --- storage --------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        return {"aspect_label": self.label}

    def to_json(self) -> dict:
        return {"aspects": [asdict(a) for a in self.aspects], "specks": [asdict(a) for a in self.specks],
                "aspects_joined": [list(j) for j in self.joined]}

    @classmethod
    def from_saved(cls, data, meta: dict) -> "Aspects":
        return cls(label=np.asarray(data["aspect_label"]), aspects=tuple(Aspect(**a) for a in meta["aspects"]),
                   specks=tuple(Aspect(**a) for a in meta["specks"]),
                   joined=tuple(tuple(j) for j in meta.get("aspects_joined", ())))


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
    return _ranked(ws, np.where(nodes, comp, -1), count, speck_fraction)


def _ranked(ws: Workspace, comp: np.ndarray, count: int, speck_fraction: float) -> Aspects:
    """Aspects and specks from the component of each leaf (-1: none), largest first."""
    nodes = comp >= 0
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


def certified_segments(kinematics: Kinematics, ws: Workspace, start: np.ndarray, end: np.ndarray,
                       halvings: int = 6, mean_value: bool = True) -> np.ndarray:
    """(E,) the sign of det A certified on the whole pose segment [start, end] (E, n) inside W
    (+1 or -1), else 0. Each segment is covered by the box hulls of its parts, halved where W's
    classifier does not certify a box inside W with a sign of det A, at most ``halvings`` times
    (2^halvings parts); a part that leaves the pose box fails (W is taken inside it); periodic
    pose coordinates run the short way round."""
    start = np.asarray(start, dtype=float)
    d = np.asarray(end, dtype=float) - start
    for axis, period in enumerate(kinematics.robot.periods):
        if period is not None:
            d[:, axis] = (d[:, axis] + period / 2) % period - period / 2
    classify = workspace_classifier(kinematics, ws.tree.depth + 1, mean_value)
    box_lo, box_hi = np.array(kinematics.robot.pose_bounds, dtype=float).T
    bounded = np.array([p is None for p in kinematics.robot.periods])   # W lies inside the pose box there
    sign = np.zeros(len(start), dtype=np.int64)
    alive = np.ones(len(start), dtype=bool)
    seg = np.arange(len(start))
    t0, t1 = np.zeros(len(start)), np.ones(len(start))
    for k in range(halvings + 1):
        a, b = start[seg] + t0[:, None] * d[seg], start[seg] + t1[:, None] * d[seg]
        lo, hi = np.nextafter(np.minimum(a, b), -np.inf), np.nextafter(np.maximum(a, b), np.inf)   # (the ends' rounding)
        labels, _ = classify(lo, hi, 0, False)
        cls = np.where(np.all(((lo >= box_lo) & (hi <= box_hi)) | ~bounded, axis=1), labels["cls"], OUTSIDE)
        s = np.where(cls == INSIDE_POS, 1, np.where(cls == INSIDE_NEG, -1, 0))
        pos, neg = np.zeros(len(start), dtype=bool), np.zeros(len(start), dtype=bool)
        pos[seg[s > 0]] = True
        neg[seg[s < 0]] = True
        # a segment fails where a part is certainly outside W, or two parts differ in sign
        fail = cls == OUTSIDE
        alive[seg[fail]] = False
        alive &= ~((pos & neg) | (pos & (sign < 0)) | (neg & (sign > 0)))
        sign = np.where(pos, 1, np.where(neg, -1, sign))
        undecided = np.flatnonzero((s == 0) & ~fail)
        if k == halvings:
            alive[seg[undecided]] = False
            break
        seg, t0, t1 = seg[undecided], t0[undecided], t1[undecided]
        keep = alive[seg]
        seg, t0, t1 = seg[keep], t0[keep], t1[keep]
        if seg.size == 0:
            break
        mid = (t0 + t1) / 2
        seg, t0, t1 = np.concatenate([seg, seg]), np.concatenate([t0, mid]), np.concatenate([mid, t1])
    return np.where(alive, sign, 0)


def join_aspects(kinematics: Kinematics, ws: Workspace, aspects: Aspects, points: np.ndarray, edges: np.ndarray,
                 speck_fraction: float = 1e-4, halvings: int = 6, mean_value: bool = True) -> tuple[Aspects, dict]:
    """Aspects (and specks) joined where a chain of certified pose segments runs between them.

    ``points`` (P, n) are poses, ``edges`` (E, 2) pairs of them: the segments tried. A segment
    certified inside W with det A of one sign (`certified_segments`) joins its two end points; a
    point inside a leaf that lies wholly in W with det A certified of one sign (classes
    INSIDE_POS, INSIDE_NEG: a box of W - S, connected) joins that leaf's aspect or speck. Every
    aspect and speck that one component of this graph reaches is one component of W - S.

    Returns the aspects after the join (`Aspects.joined` lists what was joined) and what was
    tried: ``{"segments": E, "certified": ..., "joined": [[ids before], ...]}``."""
    points = np.asarray(points, dtype=float).reshape(-1, ws.tree.n)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    report = {"segments": int(len(edges)), "certified": 0, "joined": []}
    if len(edges) == 0:
        return aspects, report
    ok = certified_segments(kinematics, ws, points[edges[:, 0]], points[edges[:, 1]], halvings, mean_value) != 0
    report["certified"] = int(ok.sum())
    # nodes: the old components (aspects 0..A-1, specks A..A+S-1), then the points
    A, S, P = len(aspects.aspects), len(aspects.specks), len(points)
    node = lambda label: np.where(label >= -1, label, A + (-2 - label))   # (-1, no component, stays)
    leaf = ws.tree.locate(points)
    old = node(lookup(aspects.label, leaf, default=-1))
    whole = (leaf >= 0) & np.isin(lookup(ws.cls, leaf, default=0), (INSIDE_POS, INSIDE_NEG))
    attach = np.flatnonzero(whole & (old >= 0))
    i = np.concatenate([A + S + edges[ok, 0], A + S + attach])
    j = np.concatenate([A + S + edges[ok, 1], old[attach]])
    N = A + S + P
    _, comp = connected_components(coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(N, N)),
                                   directed=False)
    groups = {}
    for u in range(A + S):
        groups.setdefault(int(comp[u]), []).append(u)
    signs = [a.sign for a in aspects.aspects] + [a.sign for a in aspects.specks]
    for g in groups.values():   # (of one sign always: a point of two certified boxes)
        if len({signs[u] for u in g}) > 1:
            raise AssertionError(f"certified segments joined components of both signs of det A: {g}")
    name = lambda u: u if u < A else -2 - (u - A)
    joined = tuple(tuple(name(u) for u in g) for g in groups.values() if len(g) > 1)
    report["joined"] = [list(g) for g in joined]
    if not joined:
        return aspects, report
    root = np.unique(comp[:A + S], return_inverse=True)[1]     # the new component of each old one
    new = _ranked(ws, lookup(root, node(aspects.label)), int(root.max()) + 1, speck_fraction)
    return replace(new, joined=aspects.joined + joined), report
