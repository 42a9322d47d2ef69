"""The symbolic model of a robot: everything derived from its equations with sympy, once.

`SymbolicModel(robot)` holds the IKM q = g(X) as expressions of the pose, det A and det B
on q = g(X) (the type-2 and type-1 singularity tests of the paper's section 2.3), and the
polynomial form of F that the direct-kinematics homotopy solves. It is built once per robot
and kept with the robot's compiled kinematics (`analyser.numerics.kinematics`), so that no
step rebuilds it. No numerics here beyond sympy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from .errors import RobotError
from .robot import Robot

__all__ = ["SymbolicModel", "PolynomialForm", "polynomial_form", "ikm_expressions"]


class SymbolicModel:
    """The sympy expressions derived once from a robot's equations.

    Attributes (built on first use, then kept)
    ----------
    g : n expressions of the pose, the IKM (the robot's own, or solved from F), or None.
    A, B : the n x n matrices dF/dX and dF/dq on q = g(X), as expressions of the pose.
    det_A, det_B : their determinants (type-2 and type-1 singularities).
    polynomial : the `PolynomialForm` of F, for the homotopy.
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
                             "file (analyser solves it from F only where each equation involves one joint, "
                             "linearly, quadratically or as a cos q + b sin q + c, an angle's limits span at "
                             "most a turn, and a branch lands within the limits at some of 4096 seeded poses)")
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
    def polynomial(self) -> "PolynomialForm":
        r = self.robot
        try:
            return polynomial_form(r.equations, r.pose, r.periods)
        except RobotError as exc:
            raise RobotError(f"robot {r.name!r}: {exc}") from None


@dataclass(frozen=True)
class PolynomialForm:
    """F(q, X) = 0 as a polynomial system G(z; q) = 0 (see `polynomial_form`).

    unknowns : the m sympy symbols z: the non-periodic pose axes, then (c, s) per periodic
        axis, then one auxiliary unknown per square root.
    system : m expressions: the robot's n equations, then c^2 + s^2 - 1 per periodic axis,
        then w^2 - b per square root w = sqrt(b).
    angles : (pose index, c index, s index, period) per periodic axis, to rebuild X from z.
    roots : the indices in z of the auxiliary unknowns; each is a principal square root, so
        a real solution of G is one of F only where they are >= 0.
    """
    unknowns: tuple
    system: tuple
    angles: tuple
    roots: tuple = ()

    @property
    def n_equations(self) -> int:
        """How many of the equations are the robot's own (the first ones)."""
        return len(self.system) - len(self.angles) - len(self.roots)


def polynomial_form(equations, pose, periods) -> PolynomialForm:
    """Rewrite F(q, X) as a polynomial system in the non-periodic pose axes and (cos, sin) pairs.

    Each periodic axis phi of period T becomes the pair (c, s) = (cos u, sin u), u = 2 pi phi / T,
    tied by c^2 + s^2 = 1. Each square root sqrt(b) (leg lengths written unsquared, say)
    becomes an auxiliary unknown w tied by w^2 = b, and denominators are cleared (a solution
    where one vanishes is no solution of F; the real solutions are checked against F itself).
    The solutions of F are then those of the polynomial system with every w >= 0.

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
    roots: dict = {}  # radicand -> its auxiliary unknown

    def root_of(b):
        if b not in roots:
            roots[b] = sp.Symbol(f"w{len(roots) + 1}_sqrt")
        return roots[b]

    system = []
    for k, written in enumerate(equations):
        e = sp.expand(sp.expand_trig(sp.expand(written.subs(subs))))
        for u, c, si in circles:
            e = e.subs({sp.cos(u): c, sp.sin(u): si})
        e = e.replace(lambda a: a.is_Pow and a.exp.is_Rational and a.exp.q == 2,
                      lambda a: root_of(sp.expand(a.base)) ** a.exp.p)
        e = sp.expand(sp.fraction(sp.together(e))[0])
        bad = [u for u, _, _ in circles if e.has(u)]
        if bad or not all(e.is_polynomial(s) for s in [*unknowns, *roots.values()]):
            inputs = [*unknowns, *roots.values(), *(u for u, _, _ in circles)]
            culprits = sorted({str(a.xreplace({v: k for k, v in subs.items()})) for a in e.atoms(sp.Function, sp.Pow)
                               if a.has(*inputs) and not (a.is_Pow and a.exp.is_Integer and a.exp >= 0)})
            raise RobotError(f"equations[{k}] = {written} is not polynomial in the non-periodic pose axes, in "
                             f"(cos, sin) of the periodic ones and in square roots of these, as the "
                             f"direct-kinematics solver needs" + (f" (it holds {', '.join(culprits[:3])})" if culprits else ""))
        system.append(e)
    system += [c**2 + si**2 - 1 for _, c, si in circles]
    aux = list(roots.values())
    system += [w**2 - b for b, w in roots.items()]
    first = len(unknowns)
    return PolynomialForm(tuple(unknowns + aux), tuple(system), tuple(angle_of),
                          tuple(range(first, first + len(aux))))


def ikm_expressions(robot) -> tuple[sp.Expr, ...] | None:
    """The IKM q = g(X) of the robot's working mode as sympy expressions: its own, or the one
    solved from F when its file gives none (`analyser.model.ikm.solved_ikm`), else None."""
    return robot.mode_ikm
