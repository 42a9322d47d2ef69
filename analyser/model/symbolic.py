"""The symbolic model of a robot: everything derived from its equations with sympy, once.

`SymbolicModel(robot)` holds the IKM q = g(X) as expressions of the pose, det A and det B
on q = g(X) (the type-2 and type-1 singularity tests of the paper's section 2.3), and the
polynomial form of F that the direct-kinematics homotopy solves. It is built once per robot
and kept with the robot's compiled kinematics (`analyser.numerics.kinematics`), so that no
step rebuilds it. No numerics here beyond sympy.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np
import sympy as sp

from .errors import RobotError
from .robot import Robot

__all__ = ["SymbolicModel", "polynomial_form", "ikm_expressions"]


class SymbolicModel:
    """The sympy expressions derived once from a robot's equations.

    Attributes (built on first use, then kept)
    ----------
    g : n expressions of the pose, the IKM (the robot's own, or solved from F), or None.
    A, B : the n x n matrices dF/dX and dF/dq on q = g(X), as expressions of the pose.
    det_A, det_B : their determinants (type-2 and type-1 singularities).
    polynomial : (unknowns, system, angle_of) of `polynomial_form`, for the homotopy.
    """

    def __init__(self, robot: Robot):
        self.robot = robot

    @cached_property
    def g(self) -> tuple[sp.Expr, ...] | None:
        return ikm_expressions(self.robot)

    def require_ikm(self, what: str) -> tuple[sp.Expr, ...]:
        """g, or a RobotError saying that ``what`` needs it."""
        if self.g is None:
            raise RobotError(f"robot {self.robot.name!r}: {what} needs the IKM g(X); give ikm=... in the robot "
                             "file (it cannot be solved from F one joint per equation)")
        return self.g

    @cached_property
    def _on_g(self) -> dict:
        return dict(zip(self.robot.joints, self.require_ikm("the workspace tree")))

    @cached_property
    def A(self) -> sp.Matrix:
        return sp.Matrix(self.robot.equations).jacobian(self.robot.pose).xreplace(self._on_g)

    @cached_property
    def B(self) -> sp.Matrix:
        return sp.Matrix(self.robot.equations).jacobian(self.robot.joints).xreplace(self._on_g)

    @cached_property
    def det_A(self) -> sp.Expr:
        F = sp.Matrix(self.robot.equations)
        return sp.expand(F.jacobian(self.robot.pose).det().xreplace(self._on_g))

    @cached_property
    def det_B(self) -> sp.Expr:
        F = sp.Matrix(self.robot.equations)
        return F.jacobian(self.robot.joints).det().xreplace(self._on_g)

    @cached_property
    def polynomial(self):
        r = self.robot
        return polynomial_form(r.equations, r.pose, r.periods)


def polynomial_form(equations, pose, periods):
    """Rewrite F(q, X) as a polynomial system in the non-periodic pose axes and (cos, sin) pairs.

    Each periodic axis phi of period T becomes the pair (c, s) = (cos u, sin u), u = 2 pi phi / T,
    tied by c^2 + s^2 = 1, so that F is polynomial in the unknowns z.

    Returns
    -------
    unknowns : tuple of the m sympy symbols z (the non-periodic pose axes, then c and s per periodic axis)
    system : tuple of m sympy expressions in z and the joints
    angle_of : list of (pose index, c index, s index, period) for rebuilding X from z

    Raises
    ------
    RobotError
        When an equation is not polynomial in z after the rewrite.
    """
    unknowns, angle_of, subs = [], [], {}
    circles = []
    for i, (s, period) in enumerate(zip(pose, periods)):
        if period is None:
            unknowns.append(s)
            continue
        u = sp.Dummy(f"u_{s.name}")
        c, si = sp.symbols(f"c_{s.name} s_{s.name}")
        subs[s] = u * period / (2 * math.pi) if period != 2 * math.pi else u
        angle_of.append((i, len(unknowns), len(unknowns) + 1, period))
        unknowns += [c, si]
        circles.append((u, c, si))
    system = []
    for k, e in enumerate(equations):
        e = sp.expand(sp.expand_trig(sp.expand(e.subs(subs))))
        for u, c, si in circles:
            e = e.subs({sp.cos(u): c, sp.sin(u): si})
        e = sp.expand(e)
        bad = [u for u, _, _ in circles if e.has(u)]
        non_poly = [s for s in unknowns if not e.is_polynomial(s)]
        if bad or non_poly:
            raise RobotError(f"equations[{k}] is not polynomial in the non-periodic pose axes and in "
                             f"(cos, sin) of the periodic ones, as the direct-kinematics solver needs")
        system.append(e)
    system += [c**2 + si**2 - 1 for _, c, si in circles]
    return tuple(unknowns), tuple(system), angle_of


def ikm_expressions(robot) -> tuple[sp.Expr, ...] | None:
    """The IKM q = g(X) as sympy expressions: the robot's own, or solved from F when each
    equation involves one joint (choosing the branch that lands in the joint limits), else None."""
    if robot.ikm is not None:
        return robot.ikm
    joints = set(robot.joints)
    used = [e.free_symbols & joints for e in robot.equations]
    if any(len(u) != 1 for u in used) or len({next(iter(u)) for u in used}) != robot.n:
        return None
    rng = np.random.default_rng(0)
    lo, hi = np.array(robot.pose_bounds).T
    samples = rng.uniform(lo, hi, size=(200, robot.n))
    by_joint = {}
    for e, u in zip(robot.equations, used):
        qj = next(iter(u))
        k = robot.joints.index(qj)
        jlo, jhi = robot.joint_limits[k]
        best, best_hits = None, 0
        for branch in sp.solve(e, qj):
            f = sp.lambdify(robot.pose, branch, "numpy")
            with np.errstate(all="ignore"):
                v = np.asarray(f(*samples.T), dtype=complex) * np.ones(len(samples))
            hits = int(np.sum((np.abs(v.imag) < 1e-12) & (v.real >= jlo) & (v.real <= jhi)))
            if hits > best_hits:
                best, best_hits = branch, hits
        if best is None:
            return None
        by_joint[k] = best
    return tuple(by_joint[k] for k in range(robot.n))
