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
    that whole row vector."""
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
    lam = lambda exprs: (sp.lambdify([Z], exprs, "numpy"), sp.lambdify([Z], sp.Matrix(exprs).jacobian(Z), "numpy"))
    return lam(curve), [lam(curve + [t]) for t in tangency], sp.lambdify([Z], tangency, "numpy")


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
    for i, z in enumerate(Z):
        Jz = np.array(J(z), dtype=float)
        Jz = Jz / np.maximum(np.linalg.norm(Jz, axis=1, keepdims=True), 1e-300)   # equations of any size
        s = np.linalg.svd(Jz, compute_uv=False) if np.isfinite(Jz).all() else np.zeros(1)
        out[i] = s[-1] > tol * s[0]
    return out


def _newton(f, J, X, steps=30, tol=1e-12):
    """Newton (least-norm steps for under-determined systems) from each row of X."""
    X = X.copy()
    ok = np.zeros(len(X), dtype=bool)
    for _ in range(steps):
        for i in np.flatnonzero(~ok):
            r = np.array(f(X[i]), dtype=float).ravel()
            Jm = np.array(J(X[i]), dtype=float)
            if not np.all(np.isfinite(r)) or not np.all(np.isfinite(Jm)):
                continue
            dx = np.linalg.lstsq(Jm, -r, rcond=None)[0]
            X[i] += dx
            if np.abs(dx).max() < tol * (1 + np.abs(X[i]).max()):
                ok[i] = True
    res = np.array([np.abs(np.array(f(x), dtype=float)).max() for x in X])
    return X, res


def section_curve(analysis, kinematics, section: dict | None = None,
                  max_points: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Points of the curve C = S and the section's preimage (C = S for n = 2, no section), and
    their images: (poses, q)."""
    robot, ws = analysis.robot, analysis.workspace
    fixed = _section(robot, section)
    (cf, cJ), _, _ = _systems(kinematics, fixed)
    seeds = ws.tree.centres(ws.singular)
    if len(seeds) > max_points:
        seeds = seeds[np.random.default_rng(analysis.options.seed).choice(len(seeds), max_points, replace=False)]
    with np.errstate(invalid="ignore"):
        seeds = np.hstack([seeds, kinematics.g(seeds)])
    seeds = seeds[np.isfinite(seeds).all(axis=1)]
    Z, res = _newton(cf, cJ, seeds, steps=12, tol=1e-10)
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
    _, systems, tangency = _systems(kinematics, fixed)
    curve = np.hstack(section_curve(analysis, kinematics, section, max_points=max_seeds))
    found, resid = [], []
    for f, J in systems:
        Z, res = _newton(f, J, curve, steps=40)
        Z, res = Z[res < 1e-9], res[res < 1e-9]
        if len(Z):  # the whole tangency vector must vanish, relative to its size on the curve
            t = np.array([np.abs(np.array(tangency(z), dtype=float)).max() for z in Z])
            scale = np.median([np.abs(np.array(tangency(z), dtype=float)).max() for z in curve[:200]]) or 1.0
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
