"""Characteristic surfaces (paper, section 4): S_c(WA) = g^-1(g(boundary of WA)) inside WA, as leaves.

The boundary of an aspect is made of type-2 singular and joint-limit surfaces; the
joint-limit surfaces map onto the faces of the joint box, so only the image g(S) of the
singular surface cuts Q. The joint space already holds a band B covering g(S)
conservatively, and the components D_k of the rest (`analyser.jointspace`).

A pose cell of an aspect whose image lies in one D_k belongs to g^-1(D_k); one whose
image meets B, or two components, is in S_c. This is watertight by construction: cells
of different k are never joined, whatever the sampling (DESIGN.md section 4 measured the
leak of marking sampled preimages). The workspace tree is rebuilt with its own classifier
plus this image test (the image of a cell is the interval enclosure of g over it, its
cells counted in B with a summed-area table); cells that straddle are refined down to
``depth + extra`` and stay in S_c there. S_c is thus a band a few leaves thick around the
true surface, thinner with each extra level; thin basic regions along S and S_c are
resolved by that refinement, and a finer joint grid (``joint_depth``) thins B itself.
(Cutting each straddling leaf into pieces whose enclosures are checked one by one thins
S_c further but cost 15 s at depth 6, against 1 s for one more level.)
"""

from __future__ import annotations

import itertools

import numpy as np

from .interval import IntervalFunction
from .jointspace import JointSpace
from .kinematics import Kinematics
from .robot import Robot
from .tree import build_tree
from .workspace import OUTSIDE, Workspace, workspace_classifier, workspace_expressions

__all__ = ["BandIndex", "build_characteristic"]


class BandIndex:
    """Counts of band cells in integer boxes of the joint grid, by a summed-area table."""

    def __init__(self, js: JointSpace):
        self.grid = js.grid
        self.component = js.cell_component
        band = (self.component < 0).reshape(js.grid.shape).astype(np.int32)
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

    def component_of_box(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The component holding each joint box, -1 if it meets the band, -2 if it misses the grid."""
        a, b, meets = self.box_cells(lo, hi)
        free = self.band_count(a, b) == 0
        first = np.ravel_multi_index(a.T, self.grid.shape)
        return np.where(~meets, -2, np.where(free, self.component[first], -1))


def build_characteristic(robot: Robot, kinematics: Kinematics, js: JointSpace, depth: int, extra: int = 1,
                         min_depth: int = 2, mean_value: bool = True,
                         progress=None) -> tuple[Workspace, np.ndarray]:
    """The workspace tree refined around S_c, and the joint-space component of each leaf's image.

    Returns
    -------
    ws : the refined workspace tree (the classes of `analyser.workspace`).
    component : (N,) int64, for leaves that can belong to an aspect (det A of one sign): the
        component D_k of Q - g(S) holding the leaf's image; -1 for leaves of S_c; -2 for
        the other leaves.
    """
    w_classify = workspace_classifier(robot, kinematics, depth, mean_value)
    g, _, _ = workspace_expressions(robot)
    g_bounds = IntervalFunction(g, robot.pose, mean_value=mean_value)
    index = BandIndex(js)
    last = depth + extra

    def classify(lo, hi, level, final):
        labels, w_decided = w_classify(lo, hi, level, final)
        comp = np.full(len(lo), -2, dtype=np.int64)
        cand = np.flatnonzero((labels["cls"] != OUTSIDE) & (labels["sign"] != 0))
        if cand.size:
            L, H = g_bounds(lo[cand], hi[cand])
            comp[cand] = index.component_of_box(L, H)
        straddles = comp == -1
        # W-undecided cells stop at `depth`, cells straddling S_c at `depth + extra`
        decided = (w_decided & ~straddles) | ((~w_decided) & (level >= depth)) | (level >= last)
        labels["component"] = comp
        labels["w_decided"] = w_decided
        return labels, decided

    lo, hi = np.array(robot.pose_bounds).T
    periodic = [p is not None for p in robot.periods]
    tree, labels = build_tree(lo, hi, periodic, classify, last, min_depth=min(min_depth, depth),
                              progress=progress)
    ws = Workspace(tree=tree, cls=labels["cls"], sign=labels["sign"], undecided=~labels["w_decided"],
                   centre_inside=labels["centre_inside"], centre_sign=labels["centre_sign"],
                   type1=labels["type1"])
    return ws, labels["component"]
