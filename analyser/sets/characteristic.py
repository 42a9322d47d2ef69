"""Characteristic surfaces (paper, section 4): S_c(WA) = g^-1(g(boundary of WA)) inside WA, as leaves.

The boundary of an aspect is made of type-2 singular and joint-limit surfaces; the
joint-limit surfaces map onto the faces of the joint box, so only the image g(S) of the
singular surface cuts Q. The joint space already holds a band B covering g(S)
conservatively, and the components D_k of the rest (`analyser.jointspace`).

A pose cell of an aspect whose image lies in one D_k belongs to g^-1(D_k); one whose
image meets B, or two components, is in S_c. This is watertight by construction: cells
of different k are never joined, whatever the sampling (DESIGN.md section 4 measured the
leak of marking sampled preimages). The leaves of W that straddle (the image of a cell is
the interval enclosure of g over it, its cells counted in B with a summed-area table) are
refined with W's own classifier plus this image test, down to ``depth + levels``, and stay
in S_c there. S_c is thus a band a few leaves thick around the
true surface, thinner with each extra level; thin basic regions along S and S_c are
resolved by that refinement, and a finer joint grid (``joint_depth``) thins B itself.
(Cutting each straddling leaf into pieces whose enclosures are checked one by one thins
S_c further but cost 15 s at depth 6, against 1 s for one more level.)
"""

from __future__ import annotations

import itertools

import numpy as np

from ..numerics.kinematics import Kinematics
from .jointspace import JointSpace
from .tree import refine_tree
from .workspace import OUTSIDE, Workspace, workspace_classifier

__all__ = ["BandIndex", "characteristic_surfaces"]


class BandIndex:
    """Counts of band cells in integer boxes of the joint grid, by a summed-area table."""

    def __init__(self, js: JointSpace):
        self.grid = js.grid
        self.domain = js.cell_domain
        band = (self.domain < 0).reshape(js.grid.shape).astype(np.int32)
        sat = np.zeros(tuple(s + 1 for s in band.shape), dtype=np.int32)
        sat[(slice(1, None),) * band.ndim] = band
        for axis in range(band.ndim):
            np.cumsum(sat, axis=axis, out=sat)
        self.sat = sat

    def box_cells(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integer cell ranges [a, b] of joint boxes clipped to the grid, and whether they meet it."""
        g = self.grid
        res = 1 << g.depth
        a = np.floor((lo - g.lo) / g.width).astype(np.int64)
        b = np.floor((hi - g.lo) / g.width).astype(np.int64)
        meets = np.all((b >= 0) & (a < res), axis=1)
        return np.clip(a, 0, res - 1), np.clip(b, 0, res - 1), meets

    def band_count(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        n = a.shape[1]
        total = np.zeros(len(a), dtype=np.int64)
        for corner in itertools.product((0, 1), repeat=n):
            idx = tuple(np.where(c, b[:, i] + 1, a[:, i]) for i, c in enumerate(corner))
            sign = (-1) ** (n - sum(corner))
            total += sign * self.sat[idx]
        return total

    def domain_of_box(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The domain holding each joint box, -1 if it meets the band, -2 if it misses the grid."""
        a, b, meets = self.box_cells(lo, hi)
        free = self.band_count(a, b) == 0
        first = np.ravel_multi_index(a.T, self.grid.shape)
        return np.where(~meets, -2, np.where(free, self.domain[first], -1))


def characteristic_surfaces(kinematics: Kinematics, ws: Workspace, js: JointSpace, levels: int = 1,
                            mean_value: bool = True, progress=None) -> tuple[Workspace, np.ndarray]:
    """S_c of every aspect (Definition 2): W refined around it, and the domain of each leaf's image.

    The leaves of ``ws`` whose image straddles the band around g(S) are subdivided down to
    ``levels`` levels below W's depth (see the module docstring); the others stay as they are.

    Returns
    -------
    ws : the refined workspace tree (the classes of `analyser.sets.workspace`).
    image_domain : (N,) int64, for leaves that can belong to an aspect (det A of one sign):
        the joint-space domain D_k holding the leaf's image; -1 for leaves of S_c; -2 for the
        other leaves.
    """
    depth = ws.tree.depth
    last = depth + levels
    w_classify = workspace_classifier(kinematics, depth, mean_value)
    g_bounds = kinematics.enclosure(centred=mean_value)
    n = kinematics.robot.n
    index = BandIndex(js)

    def image_domain(lo, hi, cls, sign):
        out = np.full(len(lo), -2, dtype=np.int64)
        cand = np.flatnonzero((cls != OUTSIDE) & (sign != 0))
        if cand.size:
            L, H = g_bounds(lo[cand], hi[cand])
            out[cand] = index.domain_of_box(L[:, :n], H[:, :n])
        return out

    def classify(lo, hi, level, final):
        labels, w_decided = w_classify(lo, hi, level, final)
        comp = image_domain(lo, hi, labels["cls"], labels["sign"])
        straddles = comp == -1
        # W-undecided cells stop at W's depth, cells straddling S_c at `depth + levels`
        decided = (w_decided & ~straddles) | ((~w_decided) & (level >= depth)) | (level >= last)
        labels["image_domain"] = comp
        labels["w_decided"] = w_decided
        return labels, decided

    lo, hi = ws.tree.bounds()
    comp = image_domain(lo, hi, ws.cls, ws.sign)
    labels = {"cls": ws.cls, "sign": ws.sign, "type1": ws.type1, "centre_inside": ws.centre_inside,
              "centre_sign": ws.centre_sign, "image_domain": comp, "w_decided": ~ws.undecided}
    split = (comp == -1) & ~ws.undecided & (ws.tree.level < last)
    tree, labels = refine_tree(ws.tree, {**labels, "decided": np.ones(len(comp), dtype=bool)}, split,
                               classify, last, progress=progress)
    refined = Workspace(tree=tree, cls=labels["cls"], sign=labels["sign"], undecided=~labels["w_decided"],
                        centre_inside=labels["centre_inside"], centre_sign=labels["centre_sign"],
                        type1=labels["type1"])
    return refined, labels["image_domain"]
