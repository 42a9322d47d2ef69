"""Refuse degenerate robots at load: equations that cannot determine the pose, or the joints.

A robot is degenerate when

* one of its equations involves no pose symbol (it ties the joints together and leaves
  the pose free);
* det A = det(dF/dX) vanishes identically: the robot is architecturally singular, its
  equations do not determine the pose (say they depend on x + y only, or a pose symbol
  appears in none of them);
* det B = det(dF/dq) vanishes identically: the equations do not determine the joints
  (say they depend on rho1 + rho2 only);
* its IKM does not solve its equations: in some working mode, q = g(X) leaves F(q, X) far
  from 0 at most of the poses where g is real (a branch of another leg, a sign slip).

Every analysis of such a robot is meaningless (no real DKM solution, or a continuum of
them), so `load_robot` refuses it with a `RobotError` naming the robot and the problem.

The test is numerical, since symbolic determinants are far too costly (det A of a 3-RRR
has some 150,000 operations): the Jacobians are evaluated at seeded random points
(q, X) with X in the pose box and q = g(X) by the IKM where it is real (q drawn in the
joint limits when there is no IKM, or when it is real at few of the points), and their numeric rank is taken from the singular values of the
row- and column-equilibrated matrix. Only a Jacobian that is rank deficient at every
point tried is refused, and an IKM whose residual |F_j(g(X), X)|, relative to F_j's magnitude
there (every sum taken as a sum of absolute values), passes ``_IKM_RTOL`` at more than half of at least 4
poses where the mode's g is real; when no point can be evaluated nothing is said.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from ..numerics.translate import to_casadi, to_casadi_magnitude
from .errors import RobotError

__all__ = ["check_not_degenerate"]

_POINTS = 32          # points tried
_RTOL = 1e-9          # s_min / s_max below this: rank deficient
_IKM_POINTS = 512     # poses drawn for the IKM's check (a 3-RRR's legs all reach at 1 in 10)
_IKM_RTOL = 1e-6      # relative residual of F on the IKM above this: not a solution (float64 rounding
#                       near a leg's edge, acos at 1, stays many orders below)
_SEED = 20240610
_passed: set[str] = set()   # fingerprints of the robots already checked (load_robot runs often)


def _first_branches(ikm) -> tuple | None:
    """The IKM as n expressions: as given, or the first branch of each leg when it is
    given per leg as n tuples of branches."""
    if ikm is None:
        return None
    legs = tuple(tuple(leg) if isinstance(leg, (tuple, list)) else (leg,) for leg in ikm)
    if not legs or not all(legs):
        return None
    return tuple(sp.sympify(leg[0]) for leg in legs)


def _evaluate(f, columns, size: int) -> np.ndarray:
    """f(*columns) for a lambdified tuple of k expressions, as a (size, k) complex array."""
    with np.errstate(all="ignore"):
        values = f(*columns)
        return np.stack([np.broadcast_to(np.asarray(v, dtype=complex), (size,)) for v in values], axis=1)


def _real(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The real part of rows of values, and which rows are real and finite."""
    ok = np.all(np.isfinite(values) & (np.abs(values.imag) <= 1e-9 * (1 + np.abs(values.real))), axis=1)
    return values.real, ok


def _ranks(M: np.ndarray) -> np.ndarray:
    """The numeric rank of each n x n matrix of M (shape (k, n, n)), after equilibration."""
    n = M.shape[1]
    rows = np.linalg.norm(M, axis=2)
    cols = np.linalg.norm(M, axis=1)
    ranks = np.empty(len(M), dtype=int)
    for k, (m, r, c) in enumerate(zip(M, rows, cols)):
        keep_r, keep_c = r > 0, c > 0
        m = m[keep_r][:, keep_c] / r[keep_r, None] / c[None, keep_c]
        if m.size == 0:
            ranks[k] = 0
            continue
        s = np.linalg.svd(m, compute_uv=False)
        ranks[k] = int(np.sum(s > _RTOL * s[0])) if s[0] > 0 else 0
    return np.minimum(ranks, n)


def _points(robot, g, rng) -> tuple[np.ndarray, np.ndarray] | None:
    """(q, X) points, each of shape (k, n): on the IKM where it is real, else (or also, when
    it is real at few points) q in the joint limits."""
    lo, hi = np.array(robot.pose_bounds, dtype=float).T
    X = rng.uniform(lo, hi, size=(_POINTS, robot.n))
    qlo, qhi = np.array(robot.joint_limits, dtype=float).T
    q_random = rng.uniform(qlo, qhi, size=(_POINTS, robot.n))
    if g is not None:
        try:
            f = sp.lambdify(robot.pose, g, "numpy")
            q, ok = _real(_evaluate(f, X.T, _POINTS))
        except Exception:   # an IKM numpy cannot evaluate: fall back to random joints
            ok = np.zeros(_POINTS, dtype=bool)
        if ok.sum() >= _POINTS // 4:
            return q[ok], X[ok]
        # the IKM is real on little of the pose box: add points off the assembly manifold
        # (rank deficient there at every point still means identically, so refusing stays sound)
        return np.concatenate([q[ok], q_random]), np.concatenate([X[ok], X])
    return q_random, X


def _names(symbols) -> str:
    return ", ".join(s.name for s in symbols)


def check_not_degenerate(robot) -> None:
    """Raise a `RobotError` if ``robot`` is degenerate (see the module's docstring); else return.

    Raises
    ------
    RobotError
        "robot 'NAME': ..." saying which equation involves no pose symbol, that det A or
        det B vanishes at every point tried, or that the IKM does not solve the equations (in
        which working mode, and at which pose).
    """
    name, n = robot.name, robot.n
    pose, joints = tuple(robot.pose), tuple(robot.joints)
    for i, e in enumerate(robot.equations):
        if not e.free_symbols & set(pose):
            raise RobotError(f"robot {name!r}: equations[{i}] = {e} involves no pose symbol "
                             f"({_names(pose)}): it constrains the joints alone, so the joints cannot "
                             "move independently and the equations do not determine the pose")
    key = robot.fingerprint()
    if key in _passed:
        return
    rng = np.random.default_rng(_SEED)
    try:
        g = _first_branches(robot.ikm)   # (the file's IKM, or the one solved from F: `Robot`)
        points = _points(robot, g, rng)
        F = sp.Matrix(robot.equations)
        entries = list(F.jacobian(pose)) + list(F.jacobian(joints))
        f = sp.lambdify(joints + pose, entries, "numpy")
        q, X = points
        values, ok = _real(_evaluate(f, np.concatenate([q, X], axis=1).T, len(q)))
    except RobotError:
        raise
    except Exception:   # something numpy cannot evaluate: say nothing, the analysis will
        return
    if not ok.any():
        return
    A = values[ok, :n * n].reshape(-1, n, n)
    B = values[ok, n * n:].reshape(-1, n, n)
    tried = int(ok.sum())
    rank_A, rank_B = _ranks(A), _ranks(B)
    if np.all(rank_A < n):
        unused = [s.name for s in pose if not any(e.has(s) for e in robot.equations)]
        hint = (f"the pose symbols {unused} appear in no equation" if unused else
                "e.g. they depend on fewer than n combinations of the pose symbols, such as x + y")
        raise RobotError(f"robot {name!r}: det A = det(dF/dX) vanishes at every pose tried ({tried} poses; "
                         f"dF/dX has rank at most {int(rank_A.max())} < {n}): the robot is architecturally "
                         f"singular (its equations do not determine the pose ({_names(pose)}); {hint})")
    if np.all(rank_B < n):
        unused = [s.name for s in joints if not any(e.has(s) for e in robot.equations)]
        hint = (f"the joints {unused} appear in no equation" if unused else
                "e.g. they depend on fewer than n combinations of the joints, such as rho1 + rho2")
        raise RobotError(f"robot {name!r}: det B = det(dF/dq) vanishes at every pose tried ({tried} poses; "
                         f"dF/dq has rank at most {int(rank_B.max())} < {n}): the equations do not "
                         f"determine the joints ({_names(joints)}) from the pose, so every pose is a "
                         f"type-1 singularity ({hint})")
    _check_ikm(robot, rng)
    _passed.add(key)


def _check_ikm(robot, rng) -> None:
    """Refuse an IKM that does not solve the equations (the module's docstring): each working
    mode's q = g(X) at seeded poses of the pose box where it is real, |F(q, X)| against F's
    magnitude there (every sum taken as a sum of absolute values, as the DKM's residuals are:
    `analyser.numerics.translate.to_casadi_magnitude`; a product or a quotient is measured
    whole, not by its top-level terms). Says nothing where the expressions cannot be evaluated."""
    branches = robot.branches
    if branches is None:
        return
    lo, hi = np.array(robot.pose_bounds, dtype=float).T
    X = rng.uniform(lo, hi, size=(_IKM_POINTS, robot.n))
    pose, joints = tuple(robot.pose), tuple(robot.joints)
    try:
        flat = [b for leg in branches for b in leg]
        G = _evaluate(sp.lambdify(pose, flat, "numpy"), X.T, _IKM_POINTS)
        q_sx, x_sx = ca.SX.sym("q", robot.n), ca.SX.sym("X", robot.n)
        env = {**{s: q_sx[i] for i, s in enumerate(joints)}, **{s: x_sx[i] for i, s in enumerate(pose)}}
        absolute = {s: ca.fabs(v) for s, v in env.items()}
        F = ca.vertcat(*(to_casadi(e, env) for e in robot.equations))
        mag = ca.vertcat(*(to_casadi_magnitude(e, absolute, lambda node: ca.fabs(to_casadi(node, env)))
                           for e in robot.equations))
        residual_of = ca.Function("ikm_residual", [q_sx, x_sx], [F, mag])
    except Exception:
        return
    start = np.cumsum([0] + [len(leg) for leg in branches])
    for mode, choice in enumerate(robot.modes):
        g_mode, ok = _real(G[:, [start[i] + k for i, k in enumerate(choice)]])
        if ok.sum() < 4:
            continue
        q, x = g_mode[ok], X[ok]
        try:
            values, size = (np.array(v).T for v in residual_of.map(len(q))(q.T, x.T))
        except Exception:
            return
        with np.errstate(all="ignore"):
            residual = np.abs(values) / (1e-300 + size)
        residual = np.where(np.isfinite(residual), residual, 0.0)   # (a NaN says nothing)
        bad = residual > _IKM_RTOL
        if bad.any(axis=1).sum() * 2 > len(q):
            r, j = np.unravel_index(np.argmax(residual), residual.shape)
            where = ", ".join(f"{s.name}={v:.6g}" for s, v in zip(pose, x[r]))
            got = ", ".join(f"{s.name}={v:.6g}" for s, v in zip(joints, q[r]))
            label = f" in working mode {mode} (branches {' '.join(str(k + 1) for k in choice)})" \
                if len(robot.modes) > 1 else ""
            raise RobotError(f"robot {robot.name!r}: the ikm does not solve the equations{label}: at "
                             f"{int(bad.any(axis=1).sum())} of {len(q)} poses where it is real, e.g. at ({where}) it "
                             f"gives ({got}) and equations[{j}] = {values[r, j]:.3g} there ({residual[r, j]:.1e} "
                             f"of its magnitude, not 0); check ikm against equations")
