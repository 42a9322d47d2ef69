"""Cusp points of the image of the singular surface: in Q for n = 2, in a joint section for n >= 3.

For n >= 3, fix n - 2 joints (the section, e.g. rho1 = 14.98). The singular surface S meets
the section's preimage in a curve C; its image g(C) is the section's singular curve. For
n = 2 there is nothing to fix: S itself is a curve of the pose plane (det A = 0), C = S, and
g(S) is a curve of Q. Since dg = -B^-1 A, the image of C stops (a cusp) exactly where the
tangent of C lies in the kernel of A, i.e. where the kernel of A is tangent to S. With
k = adj(A) e spanning that kernel (e a fixed generic vector), the cusps solve the square system

    F(q, X) = 0,   det A(q, X) = 0,   q_j = c_j  (the fixed joints; none for n = 2),
    grad_X det A(q, X) . k(q, X) = 0,

in the unknowns (X, q): A = dF/dX of the robot's own equations, never composed with the IKM
(whose determinant, for a robot with revolute actuators, is too large to build), solved by
Newton from points of C (the centres of the workspace tree's singular leaves, with q = g(X),
pulled onto C); a root is kept where q = g(X), the working mode's IKM. For n = 2 these are
isolated points of Q itself. Three DKM solutions meet at a cusp: two of one aspect and one of
the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from .model.errors import InputError
from .numerics.kinematics import wrap_pose

__all__ = ["CuspPoints", "cusp_points", "section_curve", "check_section"]


@dataclass(frozen=True)
class CuspPoints:
    """Cusp points of one section ({} for n = 2, Q itself): poses X (K, n), joint vectors q (K, n),
    residuals (K,)."""
    section: dict
    poses: np.ndarray
    q: np.ndarray
    residual: np.ndarray

    def to_json(self) -> dict:
        return {"section": self.section, "count": len(self.poses),
                "cusps": [{"pose": X.tolist(), "q": q.tolist(), "residual": float(r)}
                          for X, q, r in zip(self.poses, self.q, self.residual)]}

    def to_csv(self, names_pose, names_joints) -> str:
        head = ",".join([*names_pose, *names_joints, "residual"])
        rows = [",".join(f"{v:.12g}" for v in [*X, *q, r]) for X, q, r in zip(self.poses, self.q, self.residual)]
        return "\n".join([head, *rows]) + "\n"


def check_section(robot, section: dict | None, what: str = "section") -> dict[int, float]:
    """The fixed joints of a 2-D joint section, {joint index: value}; {} for n = 2 (Q itself).

    Raises InputError naming ``what`` for a section given to a 2-DOF robot (whose Q is
    already the plane), a joint the robot lacks, a number of fixed joints other than n - 2,
    or a value outside the joint's limits (where the section holds no point of Q, so no cusp).
    """
    names = [s.name for s in robot.joints]
    section = section or {}
    if robot.n < 2:
        raise InputError(f"{what}: {robot.name!r} has {robot.n} joint, its singular image has no cusps")
    if robot.n == 2 and section:
        raise InputError(f"{what}: {robot.name!r} has 2 joints {names}, so its cusps are points of Q "
                         f"itself: give no section")
    fixed = {}
    for key, value in section.items():
        name = key.name if hasattr(key, "name") else str(key)
        if name not in names:
            raise InputError(f"{what}: {name!r} is not a joint of {robot.name!r} ({names})")
        fixed[names.index(name)] = float(value)
    if len(fixed) != robot.n - 2:
        raise InputError(f"{what}: fix {robot.n - 2} of the joints {names} (a 2-D section), got {len(fixed)}")
    for j, value in fixed.items():
        lo, hi = robot.joint_limits[j]
        if not lo <= value <= hi:
            raise InputError(f"{what}: {names[j]}={value:g} lies outside the joint limits of {names[j]} "
                             f"({lo:g} .. {hi:g}): the section holds no joint vector of Q")
    return fixed


_section = check_section


def _systems(kinematics, fixed: dict[int, float]):
    """In the unknowns Z = (X, q): the curve system (F = 0, det A = 0, fixed joints) and, for
    each i, the cusp system whose last equation is component i of grad_X det A . adj(A); and
    that whole row vector. Each as functions of the rows of an array (`_rows`)."""
    robot = kinematics.robot
    kinematics.symbolic.require_ikm("the cusp points")
    Z = [*robot.pose, *robot.joints]
    F = sp.Matrix(robot.equations)
    A = F.jacobian(robot.pose)
    det_A = A.det()
    # on S, adj(A) = k w^T with k spanning ker A and w its left kernel, so grad . adj(A) =
    # (grad . k) w^T: each component vanishes where grad . k does, or where w_i = 0 (a
    # spurious root, rejected below by requiring the whole vector to vanish)
    tangency = list(sp.Matrix([det_A]).jacobian(robot.pose) * A.adjugate())
    curve = [*F, det_A] + [robot.joints[j] - c for j, c in fixed.items()]
    lam = lambda exprs: (_rows(exprs, Z), _rows(list(sp.Matrix(exprs).jacobian(Z)), Z, (len(exprs), len(Z))))
    return lam(curve), [lam(curve + [t]) for t in tangency], _rows(tangency, Z)


def _rows(exprs, Z, shape=None):
    """``exprs`` in the unknowns Z as a function of the rows of an array (M, len(Z)) -> (M, len(exprs)),
    or (M, *shape): one numpy evaluation of each expression over all the rows (a constant entry
    broadcast), NaN where an expression is not real."""
    f = sp.lambdify([Z], exprs, "numpy")
    shape = (len(exprs),) if shape is None else shape

    def call(rows: np.ndarray) -> np.ndarray:
        rows = np.asarray(rows, dtype=float)
        out = np.empty((len(rows), len(exprs)))
        with np.errstate(all="ignore"):
            for j, v in enumerate(f(rows.T)):   # (the generated code unpacks the columns, one per unknown)
                out[:, j] = v
        return out.reshape(len(rows), *shape)
    return call


def _in_mode(kinematics, Z: np.ndarray):
    """The poses X, joint vectors q (wrapped into the joint window) of the rows of Z = (X, q),
    and which rows have q = g(X), the working mode's IKM (F = 0 alone admits the other modes')."""
    n = kinematics.robot.n
    X, q = Z[:, :n], kinematics.wrap_joints(Z[:, n:])
    return X, q, kinematics.in_mode(q, X)


def _isolated(J, Z: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """(K,) bool: the square system's Jacobian at each root Z is regular (rows scaled to unit
    norm, its smallest singular value above ``tol`` times its largest). A cusp is an isolated root; a continuum of roots
    (the five-bar with its elbows together: a whole circle of poses, det A = 0 all along) is
    not a cusp, and its Jacobian is singular along it."""
    out = np.zeros(len(Z), dtype=bool)
    Jz = J(Z)
    Jz = Jz / np.maximum(np.linalg.norm(Jz, axis=2, keepdims=True), 1e-300)   # equations of any size
    finite = np.flatnonzero(np.isfinite(Jz).all(axis=(1, 2)))
    if len(finite):
        s = np.linalg.svd(Jz[finite], compute_uv=False)
        out[finite] = s[:, -1] > tol * s[:, 0]
    return out


def _newton(f, J, X, steps=30, tol=1e-12):
    """Newton from each row of X, all rows at once (least-norm steps for under-determined
    systems: the pseudo-inverse, cut off as `numpy.linalg.lstsq` cuts); a row stops when its
    step is below ``tol`` relative to it, or where f or J is not finite. Returns the rows and
    their residuals max |f|."""
    X = X.copy()
    ok = np.zeros(len(X), dtype=bool)
    for _ in range(steps):
        rows = np.flatnonzero(~ok)
        r, Jm = f(X[rows]), J(X[rows])
        finite = np.isfinite(r).all(axis=1) & np.isfinite(Jm).all(axis=(1, 2))
        rows, r, Jm = rows[finite], r[finite], Jm[finite]
        if len(rows) == 0:
            break
        dx = -np.matmul(np.linalg.pinv(Jm, rcond=np.finfo(float).eps * max(Jm.shape[1:])), r[:, :, None])[:, :, 0]
        X[rows] += dx
        ok[rows] = np.abs(dx).max(axis=1) < tol * (1 + np.abs(X[rows]).max(axis=1))
    return X, np.abs(f(X)).max(axis=1) if len(X) else np.empty(0)


def section_curve(analysis, kinematics, section: dict | None = None,
                  max_points: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Points of the curve C = S and the section's preimage (C = S for n = 2, no section), and
    their images: (poses, q)."""
    fixed = _section(analysis.robot, section)
    curve, _, _ = _systems(kinematics, fixed)
    return _curve_points(analysis, kinematics, curve, max_points)


def _curve_points(analysis, kinematics, curve, max_points: int):
    robot, ws = analysis.robot, analysis.workspace
    seeds = ws.tree.centres(ws.singular)
    if len(seeds) > max_points:
        seeds = seeds[np.random.default_rng(analysis.options.seed).choice(len(seeds), max_points, replace=False)]
    with np.errstate(invalid="ignore"):
        seeds = np.hstack([seeds, kinematics.g(seeds)])
    seeds = seeds[np.isfinite(seeds).all(axis=1)]
    Z, res = _newton(*curve, seeds, steps=12, tol=1e-10)
    X, q, mine = _in_mode(kinematics, Z[res < 1e-8])
    X, q = X[mine], q[mine]
    lo, hi = np.array(robot.joint_limits).T
    inside = np.all((q >= lo) & (q <= hi), axis=1)
    return wrap_pose(robot, X[inside]), q[inside]


def cusp_points(analysis, kinematics, section: dict | None = None, max_seeds: int = 1500) -> CuspPoints:
    """The cusp points of the image of S in a 2-D joint-space section, or in Q for n = 2 (no
    section; see the module docstring)."""
    robot = analysis.robot
    fixed = _section(robot, section)
    curve_system, systems, tangency = _systems(kinematics, fixed)
    curve = np.hstack(_curve_points(analysis, kinematics, curve_system, max_seeds))
    found, resid = [], []
    for f, J in systems:
        Z, res = _newton(f, J, curve, steps=40)
        Z, res = Z[res < 1e-9], res[res < 1e-9]
        if len(Z):  # the whole tangency vector must vanish, relative to its size on the curve
            t = np.abs(tangency(Z)).max(axis=1)
            scale = np.median(np.abs(tangency(curve[:200])).max(axis=1)) or 1.0
            keep = (t <= 1e-8 * scale) & _isolated(J, Z)
            found.append(Z[keep])
            resid.append(res[keep])
    Z = np.concatenate(found) if found else np.empty((0, 2 * robot.n))
    res = np.concatenate(resid) if resid else np.empty(0)
    X, q, mine = _in_mode(kinematics, Z)
    X, q, res = wrap_pose(robot, X[mine]), q[mine], res[mine]
    lo, hi = np.array(robot.joint_limits).T
    keep = np.all((q >= lo) & (q <= hi), axis=1)
    X, q, res = X[keep], q[keep], res[keep]
    # distinct cusps: poses closer than 1e-6 (periodic axes wrapped) are one
    out = []
    for i in np.argsort(q[:, -1] if len(q) else []):
        if not out or np.abs(wrap_pose(robot, X[out] - X[i])).max(axis=1).min() > 1e-6:
            out.append(i)
    out = np.array(out, dtype=int)
    name = {robot.joints[j].name: c for j, c in fixed.items()}
    return CuspPoints(section=name, poses=X[out] if len(out) else np.empty((0, robot.n)),
                      q=q[out] if len(out) else np.empty((0, robot.n)),
                      residual=res[out] if len(out) else np.empty(0))
