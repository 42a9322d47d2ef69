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
- `lifted_a(kin)`, `lifted_f(kin)`, `g_real(kin)`: A and F as functions of (X, q), and g with
  its conditions, for the pieces of S cut in the space of (X, q) where g is not Lipschitz
  (`analyser.sets.lifted_pieces`).
- `domain_edges(kin)`: each edge {c = 0} of g's domain that is a square root's radicand, with
  g on it, whose image bounds Q inside the joint box.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .enclosure import IntervalFunction
from .expression_facts import domain_conditions
from .interval import _half_integer, _sqrt
from .regularity import MEAN_VALUE_MAX_N, SignEnclosure

__all__ = ["DETERMINANT_OPS", "conditions", "domain_edges", "enclosure", "singular_enclosure", "lifted_a", "lifted_f",
           "g_real", "sign_test", "g_jacobian_enclosure", "DomainEdge", "RootedJacobian"]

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
        if any(e.has(c) for e in on_edge) or c.is_Piecewise or tuple(on_edge) == tuple(g):
            continue   # not (only) a plain square root of c (an acos's argument's 1 - u^2, where g
            #            keeps acos(+-1), not Lipschitz): such an edge is cut by boxes alone
        others = [o for o in kin.conditions if o != c]
        out.append(DomainEdge(kin, c, tuple(on_edge), others))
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
        return IntervalFunction(exprs, kin.robot.pose, mean_value=centred, key=f"{kin.version}-pose")
    exprs = [*g, *sym.A, *sym.B, *kin.conditions]
    entries = IntervalFunction(exprs, kin.robot.pose, mean_value=centred, key=f"{kin.version}-entries")
    return SignEnclosure(entries, kin.robot.n, len(kin.conditions))


def singular_enclosure(kin):
    """What the pieces of S are cut with: `enclosure(kin, True)`, and where its signs come from
    the interval matrices and g has edges, det A's sign also from A as a function of (X, q)
    where the others leave it undecided on a box that g is not real on throughout (a radicand
    straddles 0: `SignEnclosure`'s ``lifted``, `lifted_a`)."""
    enclose = kin.enclosure(centred=True)
    if not isinstance(enclose, SignEnclosure) or kin.lifted_a is None:
        return enclose
    return SignEnclosure(enclose.entries, kin.robot.n, len(kin.conditions), kin.lifted_a)


def lifted_a(kin) -> IntervalFunction | None:
    """A = dF/dX as a function of (X, q) (q not replaced by g(X)) with the centred form, where g
    has edges and n is small enough for the mean-value test of its determinant, else None: det A's
    sign over boxes of (X, q) for `singular_enclosure` (where the signs come from the interval
    matrices) and for the pieces of S cut in that space (`analyser.sets.lifted_pieces`)."""
    robot = kin.robot
    if not kin.conditions or robot.n > MEAN_VALUE_MAX_N:
        return None
    A = sp.Matrix(robot.equations).jacobian(robot.pose)
    lifted = IntervalFunction(list(A), (*robot.pose, *robot.joints), mean_value=True, key=f"{kin.version}-lifted-A")
    return lifted if all(lifted.centred) else None


def lifted_f(kin) -> IntervalFunction | None:
    """F as a function of (X, q) with the centred form (its gradient: [A B] over a box), where
    `lifted_a` is, and F's outputs all have that form; else None (no pieces cut in (X, q))."""
    robot = kin.robot
    if kin.lifted_a is None:
        return None
    F = IntervalFunction(list(robot.equations), (*robot.pose, *robot.joints), mean_value=True,
                         key=f"{kin.version}-lifted-F")
    return F if all(F.centred) else None


def g_real(kin) -> IntervalFunction:
    """(g_1..g_n, conditions) over pose boxes, centred form: where the mode's branch lies over a box
    and whether g is real on part of it, for the pieces of S cut in (X, q)."""
    g = kin.symbolic.require_ikm("the image of the singular surface")
    return IntervalFunction([*g, *kin.conditions], kin.robot.pose, mean_value=True, key=f"{kin.version}-g-real")


def g_jacobian_enclosure(kin):
    """Sound enclosures over pose boxes of dg/dX (n^2 outputs, row-major), natural interval form,
    with g's square roots taken from their radicands' centred form (`RootedJacobian`)."""
    g = kin.symbolic.require_ikm("the image of the singular surface")
    return RootedJacobian(sp.Matrix(g).jacobian(kin.robot.pose), kin.robot.pose, kin.conditions, f"{kin.version}-dg")


class RootedJacobian:
    """Enclosures over pose boxes of a Jacobian whose entries hold powers c^(k/2) of radicands c
    (g's conditions), with each sqrt(c) an input of its own: [sqrt(max(cL, 0)), sqrt(cH)] from the
    centred form [cL, cH] of c over the box, then the entries in the natural form.

    Why: the derivative of sqrt(c) is c' / (2 sqrt(c)), and the natural form of a radicand that is
    a difference of large terms (the 3-RRR's l1^2 d^2 - k^2) reaches 0 on boxes far from the edge
    of g's domain, where the centred form does not: on 100,000 of the 3-RRR's leaves of S, 38,500
    Jacobians were unbounded with the natural form alone and 10,263 with the roots as inputs (those
    that do reach an edge), and the bounded ones were narrower (median width x0.79). Sound: for X
    in the box, sqrt(c(X)) lies in the root's input wherever g is real. Called as an
    `IntervalFunction` is, (lo, hi) -> (lo, hi) (N, n^2) (no derivatives)."""

    def __init__(self, J: sp.Matrix, pose, conditions, key: str):
        self.n_conditions = len(conditions)
        # every odd power c^(k/2) of a condition c in J, replaced at once and from the top, so that
        # a radicand holding another's root (sqrt(x - sqrt(y))) is matched as written
        index = {c: i for i, c in enumerate(conditions)}
        powers = [a for a in J.atoms(sp.Pow) if a.base in index and (k := _half_integer(a.exp)) is not None and k % 2]
        self.radicand_columns = sorted({index[a.base] for a in powers})   # which conditions have roots in J
        roots = {i: sp.Dummy(f"root{i}", nonnegative=True) for i in self.radicand_columns}
        J = J.xreplace({a: roots[index[a.base]] ** int(2 * a.exp) for a in powers})
        radicands = [conditions[i] for i in self.radicand_columns]
        self.radicands = IntervalFunction(radicands, pose, mean_value=True, key=f"{key}-radicands") if radicands else None
        self.entries = IntervalFunction(list(J), (*pose, *roots.values()), key=f"{key}-rooted" if radicands else key)

    @property
    def n_roots(self) -> int:
        return len(self.radicand_columns)

    def __call__(self, lo: np.ndarray, hi: np.ndarray, conditions=None) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (N, n^2) over the boxes; ``conditions``: enclosures (lo, hi) (N, m) of all the
        conditions it was built with, in their order, over the same boxes, where the caller has them
        (the pieces of S and of the edges: among their outputs), else the radicands' own centred
        form is evaluated."""
        if self.radicands is None:
            return self.entries(lo, hi)
        if conditions is None:
            cL, cH = self.radicands(lo, hi)
        elif conditions[0].shape[1] != self.n_conditions:
            raise ValueError(f"{conditions[0].shape[1]} conditions given, the Jacobian was built with {self.n_conditions}")
        else:
            cL, cH = conditions[0][:, self.radicand_columns], conditions[1][:, self.radicand_columns]
        with np.errstate(invalid="ignore"):   # a NaN bound (no real point known) gives [0, inf]
            rL, rH = _sqrt((cL, cH))
        rL, rH = np.where(np.isnan(rL), 0.0, rL), np.where(np.isnan(rH), np.inf, rH)
        return self.entries(np.concatenate([lo, rL], axis=1), np.concatenate([hi, rH], axis=1))


class DomainEdge:
    """An edge {c(X) = 0} of the IKM's domain and g on it (g with sqrt(c) replaced by 0): smooth
    along the edge, where g itself is not Lipschitz, so that the image of the edge, part of the
    boundary of Q inside the joint box, is enclosed as thinly as g(S) is."""

    def __init__(self, kin, condition: sp.Expr, g: tuple[sp.Expr, ...], others):
        self.condition, self.g, self.others = condition, g, tuple(others)
        self.pose, self.key = kin.robot.pose, f"{kin.version}-edge"
        self._built: dict[str, object] = {}

    # built on first use (`analyser.analysis` builds them beside the others, one job each: no
    # cached_property, whose lock in Python 3.11 is one for all the instances of a class)
    @property
    def enclosure(self) -> IntervalFunction:
        """Outputs: g on the edge (n), the edge's condition, the other conditions (where g is real)."""
        if "enclosure" not in self._built:
            self._built["enclosure"] = IntervalFunction([*self.g, self.condition, *self.others], self.pose,
                                                        mean_value=True, key=self.key)
        return self._built["enclosure"]

    @property
    def jacobian(self) -> "RootedJacobian":
        """d(g on the edge)/dX, n^2 outputs row-major, natural interval form with the other
        conditions' square roots as inputs (`RootedJacobian`)."""
        if "jacobian" not in self._built:
            J = sp.Matrix(self.g).jacobian(self.pose)
            self._built["jacobian"] = RootedJacobian(J, self.pose, self.others, f"{self.key}-dg")
        return self._built["jacobian"]

    @property
    def condition_gradient(self) -> IntervalFunction:
        """dc/dX (n outputs), natural interval form: with c's value at a box's centre, it confines
        the edge within the box to a slab (`analyser.sets.edge_plates.flatten_on_edge`)."""
        if "gradient" not in self._built:
            self._built["gradient"] = IntervalFunction([sp.diff(self.condition, x) for x in self.pose], self.pose,
                                                       key=f"{self.key}-dc")
        return self._built["gradient"]

    @property
    def condition_value(self) -> IntervalFunction:
        """c alone (one output), for its value at points (degenerate boxes)."""
        if "value" not in self._built:
            self._built["value"] = IntervalFunction([self.condition], self.pose, key=f"{self.key}-c")
        return self._built["value"]
