"""The workspace W as a 2^n-tree of the pose box, and its singular sets (paper, sections 2.2-2.3, 3.1).

A pose cell is classified from sound interval enclosures (`analyser.interval`) of the IKM
g, of det A and of det B over the whole cell, with q = g(X):

- OUTSIDE: some g_i lies beyond its joint limits on the whole cell, or is not real on the
  whole cell (a square root of a number certainly negative: the leg cannot reach);
- INSIDE_POS / INSIDE_NEG: every g_i within its limits and det A > 0 / < 0 on the whole cell;
- SINGULAR: inside the limits but det A not of one sign: the type-2 singular surface may cross it;
- LIMIT: the limits cannot be decided: a joint-limit surface (the boundary of W) may cross it,
  or the edge of g's domain (where a branch stops being real, a leg stretched or folded).

Decided cells are leaves; the others are subdivided down to the maximum depth, where they
are flagged ``undecided`` and also classified at their centre (``centre_inside``,
``centre_sign``). Type-1 singular leaves (det B not of one sign) are a leaf set of their own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..numerics.kinematics import Kinematics
from .tree import Tree, build_tree

__all__ = ["OUTSIDE", "INSIDE_POS", "INSIDE_NEG", "SINGULAR", "LIMIT", "CLASS_NAMES",
           "Workspace", "workspace_classifier", "build_workspace"]

OUTSIDE, INSIDE_POS, INSIDE_NEG, SINGULAR, LIMIT = range(5)
CLASS_NAMES = ("outside", "inside, det A > 0", "inside, det A < 0", "type-2 singular",
               "boundary of W (a joint limit or a leg's reach)")


@dataclass(frozen=True, eq=False)
class Workspace:
    """The workspace tree W and the class of each leaf.

    Attributes
    ----------
    tree : the leaves over the pose box.
    cls : (N,) int8, OUTSIDE, INSIDE_POS, INSIDE_NEG, SINGULAR or LIMIT.
    sign : (N,) int8, the certified sign of det A on the leaf (0: not certified).
    undecided : (N,) bool, the leaf reached the maximum depth undecided.
    centre_inside : (N,) bool, the leaf's centre lies in W.
    centre_sign : (N,) int8, sign of det A at the centre.
    type1 : (N,) bool, det B is not certified nonzero on the leaf (type-1 singular leaves).
    """
    tree: Tree
    cls: np.ndarray
    sign: np.ndarray
    undecided: np.ndarray
    centre_inside: np.ndarray
    centre_sign: np.ndarray
    type1: np.ndarray

    @property
    def in_w(self) -> np.ndarray:
        """(N,) bool: leaves counted in W: inside, singular, or boundary leaves whose centre is in W."""
        return ((self.cls == INSIDE_POS) | (self.cls == INSIDE_NEG) | (self.cls == SINGULAR)
                | ((self.cls == LIMIT) & self.centre_inside))

    def volume(self) -> float:
        """The volume of W: certified leaves plus boundary leaves by their centre (midpoint rule)."""
        return float(self.tree.volumes()[self.in_w].sum())

    def volume_bounds(self) -> tuple[float, float]:
        """Certified lower and upper bounds of vol W: inside leaves, and inside plus every boundary leaf."""
        v = self.tree.volumes()
        certain = np.isin(self.cls, (INSIDE_POS, INSIDE_NEG, SINGULAR))
        return float(v[certain].sum()), float(v[certain | (self.cls == LIMIT)].sum())

    @property
    def singular(self) -> np.ndarray:
        """Indices of the type-2 singular leaves counted in W (det A not certified of one sign;
        boundary leaves by their centre): the leaves drawn and counted as S."""
        return np.flatnonzero((self.cls == SINGULAR) | ((self.cls == LIMIT) & (self.sign == 0)
                                                          & self.centre_inside))

    @property
    def may_meet_singular(self) -> np.ndarray:
        """Indices of every leaf that the type-2 singular surface may cross inside W: det A not
        certified of one sign and not certified outside W. A sound cover of S (a superset of
        `singular`, which judges boundary leaves by their centre)."""
        return np.flatnonzero((self.sign == 0) & (self.cls != OUTSIDE))

    @property
    def boundary(self) -> np.ndarray:
        """Indices of the leaves that the boundary of W may cross: a joint-limit surface, or an
        edge of g's domain (LIMIT leaves)."""
        return np.flatnonzero(self.cls == LIMIT)

    @property
    def type1_singular(self) -> np.ndarray:
        """Indices of the type-1 singular leaves (det B not certified nonzero, in W)."""
        return np.flatnonzero(self.type1 & self.in_w)

    def arrays(self) -> dict[str, np.ndarray]:
        out = self.tree.arrays("w_")
        for name in ("cls", "sign", "undecided", "centre_inside", "centre_sign", "type1"):
            out[f"w_{name}"] = getattr(self, name)
        return out

    @classmethod
    def from_arrays(cls, data) -> "Workspace":
        return cls(tree=Tree.from_arrays(data, "w_"),
                   **{name: np.asarray(data[f"w_{name}"]) for name in
                      ("cls", "sign", "undecided", "centre_inside", "centre_sign", "type1")})


def _sign(lo, hi) -> np.ndarray:
    return np.where(lo > 0, 1, np.where(hi < 0, -1, 0)).astype(np.int8)


def workspace_classifier(kinematics: Kinematics, depth: int, mean_value: bool = True):
    """The vectorised classifier of pose cells (see the module docstring).

    Returns classify(lo, hi, level, final) -> (labels, decided) for `build_tree`; cells at
    ``depth`` or deeper get their centre classified, as leaves that may stay undecided. At
    ``depth`` and below, only cells that the singular surface may cross (det A not certified
    of one sign) are still subdivided, down to the tree's depth: the aspects' boundary is
    resolved more finely than the joint-limit boundary.
    """
    robot = kinematics.robot
    n = robot.n
    # the centred form is intersected with the natural one inside it: one call a cell (the natural
    # form first, then the centred where it did not decide, evaluated both on 91 % of the 3-PRR's
    # cells: mode 1's tree 11.4 -> 9.1 s)
    enclose = kinematics.enclosure(centred=mean_value)
    qlo, qhi = kinematics.stops
    m = len(kinematics.conditions)  # outputs n + 2.. : where g is real (each >= 0)

    def classify(lo, hi, level, final):
        L, H = enclose(lo, hi)
        gl, gh = L[:, :n], H[:, :n]
        outside = np.any((gh < qlo) | (gl > qhi), axis=1)
        inside = np.all((gl >= qlo) & (gh <= qhi), axis=1)
        if m:
            outside |= np.any(H[:, n + 2:] < 0, axis=1)
            inside &= np.all(L[:, n + 2:] >= 0, axis=1)
        sign = _sign(L[:, n], H[:, n])
        b_ok = _sign(L[:, n + 1], H[:, n + 1]) != 0
        decided = outside | (inside & (sign != 0) & b_ok) | ((level >= depth) & (sign != 0))
        cls = np.where(outside, OUTSIDE, np.where(~inside, LIMIT, np.where(sign == 0, SINGULAR,
                       np.where(sign > 0, INSIDE_POS, INSIDE_NEG)))).astype(np.int8)
        labels = {"cls": cls, "sign": sign, "type1": ~outside & ~b_ok}
        if final or level >= depth:
            c = (lo + hi) / 2
            with np.errstate(invalid="ignore"):
                qc = kinematics.g(c)
            real = np.isfinite(qc).all(axis=1)   # a centre where g is not real lies outside W
            labels["centre_inside"] = real & np.all((qc >= qlo) & (qc <= qhi), axis=1)
            centre_sign = np.zeros(len(c), dtype=np.int8)
            if real.any():
                centre_sign[real] = np.sign(kinematics.det_A(qc[real], c[real]))
            labels["centre_sign"] = centre_sign
        else:
            labels["centre_inside"] = ~outside
            labels["centre_sign"] = sign
        return labels, decided

    return classify


def build_workspace(kinematics: Kinematics, depth: int, min_depth: int = 2,
                    mean_value: bool = True, progress=None, singular_depth: int | None = None) -> Workspace:
    """The workspace tree W of the robot down to ``depth`` (2^depth cells per axis at most), and
    down to ``singular_depth`` (default ``depth``) where the singular surface may pass."""
    robot = kinematics.robot
    singular_depth = depth if singular_depth is None else max(depth, singular_depth)
    classify = workspace_classifier(kinematics, depth, mean_value)
    lo, hi = np.array(robot.pose_bounds).T
    periodic = [p is not None for p in robot.periods]
    tree, labels = build_tree(lo, hi, periodic, classify, singular_depth, min_depth=min(min_depth, depth),
                              progress=progress)
    return Workspace(tree=tree, cls=labels["cls"], sign=labels["sign"], undecided=~labels["decided"],
                     centre_inside=labels["centre_inside"], centre_sign=labels["centre_sign"],
                     type1=labels["type1"])
