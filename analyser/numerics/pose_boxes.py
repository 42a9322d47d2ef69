"""What a robot's kinematics say about whole pose boxes: the sound enclosures the trees use.

`Kinematics` (`analyser.numerics.kinematics`) evaluates its compiled functions at points;
this module builds, once per robot, the interval functions over boxes of the pose:

- `enclosure(kin, centred)`: (g_1..g_n, det A, det B, conditions) on q = g(X). The signs of
  det A and det B come from the symbolic determinant where the entries of A and B are small
  (`sign_test`), else from the regularity of the interval matrices
  (`analyser.numerics.regularity`). The conditions (`conditions`) are >= 0 exactly where g
  is real: a box where one is certainly negative lies outside W.
- `singular_enclosure(kin)`: the same, for the pieces of S, with det A's sign also from A as a
  function of (X, q) where g has edges (its mean-value form is bounded where g's is not).
- `g_jacobian_enclosure(kin)`: dg/dX, for the affine enclosures of images of boxes.
- `domain_edges(kin)`: each edge {c = 0} of g's domain that is a square root's radicand, with
  g on it, whose image bounds Q inside the joint box.
"""

from __future__ import annotations

import sympy as sp

from .enclosure import IntervalFunction
from .expression_facts import domain_conditions
from .regularity import MEAN_VALUE_MAX_N, SignEnclosure

__all__ = ["DETERMINANT_OPS", "conditions", "domain_edges", "enclosure", "singular_enclosure", "sign_test",
           "g_jacobian_enclosure", "DomainEdge"]

DETERMINANT_OPS = 120   # operations in the entries of A and B up to which the symbolic determinant is formed


def conditions(kin) -> tuple[sp.Expr, ...]:
    """Expressions of the pose, each >= 0 exactly where the IKM g is real (its square roots'
    radicands, the arguments of acos/asin within [-1, 1]); none where g is real everywhere."""
    g = kin.symbolic.g
    return () if g is None else domain_conditions(g)


def domain_edges(kin) -> tuple["DomainEdge", ...]:
    """The edges of g's domain where a square root's radicand c vanishes (a leg stretched or
    folded: a type-1 singular surface bounding W), each with g on it (sqrt(c) = 0 there)."""
    g = kin.symbolic.g
    out = []
    for c in kin.conditions:
        on_edge = [e.replace(lambda a: a.is_Pow and a.base == c and a.exp == sp.S.Half, lambda a: sp.S.Zero)
                   for e in g]
        if any(e.has(c) for e in on_edge) or c.is_Piecewise:
            continue   # not a plain square root of c: such an edge is cut by boxes alone
        others = [o for o in kin.conditions if o != c]
        out.append(DomainEdge(kin, c, tuple(on_edge), others, len(out)))
    return tuple(out)


def sign_test(kin) -> str:
    """How the sign of det A and det B over a pose box is decided: "determinant" (the enclosure
    of the symbolic determinant on q = g(X)) where the entries of A and B are small expressions
    and n <= 3, else "regularity" (the interval matrices' regularity: no symbolic determinant)."""
    if kin.robot.n > 3:
        return "regularity"
    ops = sum(sp.count_ops(e) for e in [*kin.symbolic.A, *kin.symbolic.B])
    return "determinant" if ops <= DETERMINANT_OPS else "regularity"


def enclosure(kin, centred: bool):
    """Sound enclosures over pose boxes of (g_1..g_n, det A, det B, conditions), with q = g(X):
    the natural interval form, or the centred (mean-value) form intersected with it. Where a
    condition is negative on part of a box, the other enclosures hold on the rest (g's real
    part)."""
    sym = kin.symbolic
    g = sym.require_ikm("the workspace tree")
    if kin.sign_test == "determinant":
        exprs = [*g, sym.det_A, sym.det_B, *kin.conditions]
        return IntervalFunction(exprs, kin.robot.pose, mean_value=centred, key=f"{kin.key}-pose-{int(centred)}")
    exprs = [*g, *sym.A, *sym.B, *kin.conditions]
    entries = IntervalFunction(exprs, kin.robot.pose, mean_value=centred, key=f"{kin.key}-entries-{int(centred)}")
    return SignEnclosure(entries, kin.robot.n, len(kin.conditions))


def singular_enclosure(kin):
    """What the pieces of S are cut with: `enclosure(kin, True)`, and where its signs come from
    the interval matrices and g has edges, det A's sign also from A as a function of (X, q)
    where the others leave it undecided on a box that g is not real on throughout (a radicand
    straddles 0: `SignEnclosure`'s ``lifted``)."""
    enclose = kin.enclosure(centred=True)
    if not isinstance(enclose, SignEnclosure) or not kin.conditions or kin.robot.n > MEAN_VALUE_MAX_N:
        return enclose
    robot = kin.robot
    A = sp.Matrix(robot.equations).jacobian(robot.pose)     # of (X, q): q not replaced by g(X)
    lifted = IntervalFunction(list(A), (*robot.pose, *robot.joints), mean_value=True, key=f"{kin.key}-lifted-A")
    if not all(lifted.centred):
        return enclose
    return SignEnclosure(enclose.entries, robot.n, len(kin.conditions), lifted)


def g_jacobian_enclosure(kin) -> IntervalFunction:
    """Sound enclosures over pose boxes of dg/dX (n^2 outputs, row-major), natural interval form."""
    g = kin.symbolic.require_ikm("the image of the singular surface")
    J = sp.Matrix(g).jacobian(kin.robot.pose)
    return IntervalFunction(list(J), kin.robot.pose, key=f"{kin.key}-dg")


class DomainEdge:
    """An edge {c(X) = 0} of the IKM's domain and g on it (g with sqrt(c) replaced by 0): smooth
    along the edge, where g itself is not Lipschitz, so that the image of the edge, part of the
    boundary of Q inside the joint box, is enclosed as thinly as g(S) is."""

    def __init__(self, kin, condition: sp.Expr, g: tuple[sp.Expr, ...], others, index: int):
        self.condition, self.g = condition, g
        pose = kin.robot.pose
        # outputs: g on the edge (n), the edge's condition, the other conditions (where g is real)
        self.enclosure = IntervalFunction([*g, condition, *others], pose, mean_value=True,
                                          key=f"{kin.key}-edge{index}")
        J = sp.Matrix(g).jacobian(pose)
        self.jacobian = IntervalFunction(list(J), pose, key=f"{kin.key}-edge{index}-dg")
