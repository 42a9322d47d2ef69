"""The casadi Functions of a robot's equations and IKM, before they are compiled (`Kinematics`).

`equation_functions(robot)`: of F(q, X) alone (shared by a robot's working modes): F, A = dF/dX,
B = dF/dq, their determinants, Newton steps on X and on q, the DKM's continuation corrector,
the equations' magnitudes and the pose axes' length scales (`analyser.numerics.tolerances`),
and the polishing pass of `solve_dkm`. `ikm_functions(robot, g)`: g, its Jacobian and, for a
robot with working modes, every branch of every joint.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from .tolerances import CONTRACTION, LAST_STEP_TOL
from .translate import to_casadi, to_casadi_magnitude

__all__ = ["equation_functions", "ikm_functions"]


def _symbols(robot):
    n = robot.n
    q, X = ca.SX.sym("q", n), ca.SX.sym("X", n)
    env = {**dict(zip(robot.joints, ca.vertsplit(q))), **dict(zip(robot.pose, ca.vertsplit(X)))}
    return q, X, env


def _flat(M):  # row-major flattening of a dense matrix
    return ca.reshape(ca.densify(M).T, -1, 1)


def equation_functions(robot) -> list[ca.Function]:
    """The Functions of F(q, X) (see the module docstring), each of (q, X)."""
    q, X, env = _symbols(robot)
    F = ca.vertcat(*[to_casadi(e, env) for e in robot.equations])
    A = ca.jacobian(F, X)
    B = ca.jacobian(F, q)
    functions = [
        ca.Function("F", [q, X], [ca.densify(F)], ["q", "X"], ["F"]),
        ca.Function("A", [q, X], [_flat(A)], ["q", "X"], ["A"]),
        ca.Function("B", [q, X], [_flat(B)], ["q", "X"], ["B"]),
        ca.Function("det_A", [q, X], [ca.densify(ca.det(A))], ["q", "X"], ["det_A"]),
        ca.Function("det_B", [q, X], [ca.densify(ca.det(B))], ["q", "X"], ["det_B"]),
        # one Newton step on F(q, .) = 0 from X, and on F(., X) = 0 from q
        ca.Function("newton_X", [q, X], [ca.densify(X - ca.solve(A, F)), ca.densify(F)],
                    ["q", "X"], ["X_next", "F"]),
        ca.Function("newton_q", [q, X], [ca.densify(q - ca.solve(B, F))], ["q", "X"], ["q_next"]),
        corrector(q, X, F, A),
        *scale_functions(robot, q, X, env),
    ]
    functions.append(polish_function(functions, q, X))
    return functions


def ikm_functions(robot, g) -> list[ca.Function]:
    """g(X) and dg/dX (where the IKM ``g`` is known, else none) and, for a robot with working
    modes, every branch of every joint (to attribute poses to working modes), each of X."""
    q, X, env = _symbols(robot)
    out = []
    if g is not None:
        gx = ca.vertcat(*[to_casadi(e, env) for e in g])
        out.append(ca.Function("g", [X], [ca.densify(gx)], ["X"], ["q"]))
        out.append(ca.Function("g_jacobian", [X], [_flat(ca.jacobian(gx, X))], ["X"], ["dg"]))
    if len(robot.modes) > 1:
        every = [to_casadi(e, env) for b in robot.branches for e in b]
        out.append(ca.Function("g_branches", [X], [ca.densify(ca.vertcat(*every))], ["X"], ["q"]))
    return out


def corrector(q, X, F, A, substeps: int = 1, newton: int = 3) -> ca.Function:
    """Continuation from a solution X of F(q0, .) = 0 to q1 in one call: ``substeps`` equal steps,
    each a tangent predictor X - A^-1 B dq and ``newton`` Newton steps. Returns the pose at q1,
    ``bad`` (at most 1 where every step converged: its last Newton step below LAST_STEP_TOL
    relative to 1 + |X| and below a tenth of its first), and det A at the start and at the end."""
    B = ca.jacobian(F, q)
    f = ca.Function("FAB", [q, X], [F, A, B])
    q1 = ca.SX.sym("q1", q.size1())
    dq = (q1 - q) / substeps
    Xk, bad = X, ca.SX(0)
    for k in range(substeps):
        qa = q + k * dq
        _, Aa, Ba = f(qa, Xk)
        Xk = Xk - ca.solve(Aa, Ba @ dq)
        first = last = None
        for _ in range(newton):
            Fk, Ak, _ = f(qa + dq, Xk)
            dX = ca.solve(Ak, Fk)
            Xk = Xk - dX
            size = ca.norm_inf(dX)
            first = size if first is None else first
            last = size
        scale = 1 + ca.norm_inf(Xk)
        bad = ca.fmax(bad, ca.fmax(last / (LAST_STEP_TOL * scale), last / (CONTRACTION * first + 1e-15 * scale)))
    det0 = ca.det(A)
    det1 = ca.substitute(ca.substitute(det0, X, Xk), q, q1)
    return ca.Function("corrector", [q, q1, X], [ca.densify(Xk), ca.densify(bad), ca.densify(det0),
                                                 ca.densify(det1)],
                       ["q0", "q1", "X"], ["X_next", "bad", "det_A_start", "det_A_end"])


def polish_function(functions, q, X) -> ca.Function:
    """Two Newton steps on F(q, .) = 0 from X, and at the point reached: F, the equations'
    magnitudes, the pose axes' length scales and A (row-major): one pass for solve_dkm."""
    f = {fn.name(): fn for fn in functions}
    X2 = f["newton_X"](q, f["newton_X"](q, X)[0])[0]
    return ca.Function("polish", [q, X], [X2, f["F"](q, X2), f["F_magnitude"](q, X2), f["X_scale"](q, X2),
                                          f["A"](q, X2)], ["q", "X"], ["X_polished", "F", "F_mag", "L", "A"])


def scale_functions(robot, q, X, env) -> list[ca.Function]:
    """The magnitude of each equation and the length scale of each pose axis
    (`analyser.numerics.tolerances`), as casadi Functions of (q, X)."""
    absolute = {s: ca.fabs(v) for s, v in env.items()}

    def abs_value(node):
        return ca.fabs(to_casadi(node, env))

    mags = [to_casadi_magnitude(e, absolute, abs_value) for e in robot.equations]
    scales = []
    for s in robot.pose:
        L = ca.SX(np.inf)
        for e, mag in zip(robot.equations, mags):
            d = sp.diff(e, s)
            if d != 0:
                L = ca.fmin(L, mag / to_casadi_magnitude(d, absolute, abs_value))
        scales.append(L)
    return [ca.Function("F_magnitude", [q, X], [ca.densify(ca.vertcat(*mags))], ["q", "X"], ["F_mag"]),
            ca.Function("X_scale", [q, X], [ca.densify(ca.vertcat(*scales))], ["q", "X"], ["L"])]
