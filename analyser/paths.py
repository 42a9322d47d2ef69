"""Non-singular assembly-mode changing trajectories (paper, sections 3.2 and 5.2).

Two direct-kinematic solutions of one joint vector in the same aspect can be joined
without meeting a singularity. `find_path` searches the leaf graph of that aspect (leaves
certified inside the joint limits and of one sign of det A) for a shortest path between
the leaves holding them, smooths it by shortcuts that pass a dense check, and checks the
result twice: densely with the compiled det A and joint limits, and by continuation: the
solution tracked from the start along q(t) = g(X(t)) must arrive at the goal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .model.errors import InputError, counted
from .numerics.dkm import solve_dkm, track
from .numerics.kinematics import Kinematics, wrap_pose
from .sets.graph import lookup
from .sets.workspace import INSIDE_NEG, INSIDE_POS

__all__ = ["TrajectoryResult", "find_path", "check_solution_indices", "check_within_limits"]


@dataclass(frozen=True)
class TrajectoryResult:
    """A checked assembly-mode changing trajectory, or why there is none.

    Attributes
    ----------
    found : whether a path was found and passed both checks.
    reason : why not, when not found.
    waypoints : (K, n) poses of the smoothed path (periodic coordinates unwrapped).
    poses, q : (M, n) the dense path X(t) and its joint trajectory q(t) = g(X(t)).
    min_abs_det_A : the smallest |det A| along the dense path.
    q_min, q_max : the smallest and largest joint values along it.
    domains : the joint-space domains (components of Q - g(S)) crossed, in order.
    tracked : continuation from the start along q(t) arrives at the goal.
    """
    found: bool
    reason: str = ""
    start: np.ndarray = field(default_factory=lambda: np.empty(0))
    goal: np.ndarray = field(default_factory=lambda: np.empty(0))
    waypoints: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    poses: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    q: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    min_abs_det_A: float = float("nan")
    q_min: np.ndarray = field(default_factory=lambda: np.empty(0))
    q_max: np.ndarray = field(default_factory=lambda: np.empty(0))
    domains: tuple[int, ...] = ()
    tracked: bool = False

    def to_json(self) -> dict:
        return {"found": self.found, "reason": self.reason, "start": self.start.tolist(), "goal": self.goal.tolist(),
                "waypoints": self.waypoints.tolist(), "min_abs_det_A": self.min_abs_det_A,
                "q_min": self.q_min.tolist(), "q_max": self.q_max.tolist(),
                "domains": list(self.domains), "tracked": self.tracked}


def _dense(robot, waypoints: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Points along the polyline through ``waypoints`` every ``step`` (per axis scale) at most."""
    pts = [waypoints[:1]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        k = max(2, int(np.ceil(np.abs((b - a) / step).max())) + 1)
        pts.append(a + np.linspace(0, 1, k)[1:, None] * (b - a))
    return np.concatenate(pts)


def _ok(kin: Kinematics, X: np.ndarray, sign: int, margin: float) -> np.ndarray:
    q = kin.g(X)
    d = kin.det_A(q, X)
    lo, hi = np.array(kin.robot.joint_limits).T
    return (np.sign(d) == sign) & np.all((q >= lo + margin) & (q <= hi - margin), axis=1)


def check_solution_indices(q, count: int, start: int | None = None, goal: int | None = None) -> None:
    """Refuse a joint vector ``q`` with no real DKM solution, and 1-based solution indices
    ``start`` (--from) and ``goal`` (--to), where given, beyond its ``count`` solutions."""
    if count == 0:
        raise InputError(f"--q {' '.join(f'{float(v):g}' for v in q)}: the joint vector has no real DKM solution "
                         f"(it lies outside Q)")
    for name, k in (("--from", start), ("--to", goal)):
        if k is not None and not 1 <= k <= count:
            raise InputError(f"{name} {k}: the joint vector has {counted(count, 'real solution')} (1 to {count})")


def check_within_limits(robot, q) -> None:
    """Refuse a joint vector ``q`` outside the joint limits (a periodic joint has none): its
    solutions lie outside W, where no path keeps the limits."""
    out = [f"{j.name} = {float(v):g} not in [{lo:g}, {hi:g}]"
           for j, v, (lo, hi), p in zip(robot.joints, q, robot.joint_limits, robot.joint_periods)
           if p is None and not lo <= v <= hi]
    if out:
        raise InputError(f"--q {' '.join(f'{float(v):g}' for v in q)}: the joint vector lies outside the joint "
                         f"limits ({'; '.join(out)}): no path keeps them")


def find_path(analysis, kinematics: Kinematics, q, start: int, goal: int, margin: float = 0.0,
              resolution: int = 2000) -> TrajectoryResult:
    """A trajectory from DKM solution ``start`` to ``goal`` of joint vector ``q`` (1-based indices,
    as `analyser dkm` lists them) keeping the sign of det A and the joint limits shrunk by
    ``margin``; ``resolution`` dense samples per box width for the checks."""
    robot, ws = analysis.robot, analysis.workspace
    check_within_limits(robot, q)
    sols = solve_dkm(kinematics, q)
    check_solution_indices(q, len(sols), start, goal)
    Xs, Xg = sols.poses[start - 1], sols.poses[goal - 1]
    leaf_s, leaf_g = ws.tree.locate(np.stack([Xs, Xg]))
    asp = analysis.aspects.label
    a_s, a_g = lookup(asp, np.array([leaf_s, leaf_g]))
    sign_s, sign_g = np.sign(sols.det_A[start - 1]), np.sign(sols.det_A[goal - 1])
    base = dict(start=Xs, goal=Xg)
    if sign_s != sign_g:
        return TrajectoryResult(False, "the solutions lie in different aspects (det A of opposite signs): "
                                "any path between them crosses the singular surface", **base)
    if a_s < 0 or a_g < 0:
        return TrajectoryResult(False, "a solution lies in a singular or boundary leaf of the tree "
                                "(too close to a singularity at this depth)", **base)
    if a_s != a_g:
        return TrajectoryResult(False, f"the solutions lie in different aspects (WA{a_s + 1}, WA{a_g + 1})", **base)
    nodes = (asp == a_s) & np.isin(ws.cls, (INSIDE_POS, INSIDE_NEG))
    nodes[[leaf_s, leaf_g]] = True
    i, j, _ = ws.tree.adjacency_within(nodes)
    keep = np.ones(len(i), dtype=bool)
    span = np.array([hi - lo for lo, hi in robot.pose_bounds])
    c = ws.tree.centres()
    w = np.linalg.norm(wrap_pose(robot, c[j[keep]] - c[i[keep]]) / span, axis=1) + 1e-12
    G = coo_matrix((w, (i[keep], j[keep])), shape=(len(ws.tree),) * 2).tocsr()
    dist, pred = dijkstra(G, directed=False, indices=leaf_s, return_predecessors=True)
    if not np.isfinite(dist[leaf_g]):
        return TrajectoryResult(False, "no path in the leaf graph of the aspect (the margin may cut it)", **base)
    chain = [leaf_g]
    while chain[-1] != leaf_s:
        chain.append(pred[chain[-1]])
    pts = np.vstack([Xs, c[chain[::-1][1:-1]], Xg]) if len(chain) > 2 else np.stack([Xs, Xg])
    pts = Xs + np.concatenate([[np.zeros(robot.n)], np.cumsum(wrap_pose(robot, pts[1:] - pts[:-1]), axis=0)])
    step = span / resolution
    sign = int(sign_s)
    # shortcuts: from each kept waypoint, jump to the farthest one the dense check accepts
    smooth, k = [pts[0]], 0
    while k < len(pts) - 1:
        nxt = k + 1
        for m in range(len(pts) - 1, k + 1, -1):
            if _ok(kinematics, _dense(robot, np.stack([pts[k], pts[m]]), step), sign, margin).all():
                nxt = m
                break
        smooth.append(pts[nxt])
        k = nxt
    waypoints = np.array(smooth)
    X = _dense(robot, waypoints, step)
    if not _ok(kinematics, X, sign, margin).all():
        return TrajectoryResult(False, "the path through leaf centres fails the dense check", **base)
    qt = kinematics.g(X)
    det = np.abs(kinematics.det_A(qt, X))
    tr = track(kinematics, Xs, qt)
    arrived = tr.ok and np.abs(wrap_pose(robot, Xg - tr.poses[-1])).max() < 1e-6
    # the joint-space domains crossed, in order: the band around g(S) between them is left out
    comp = analysis.joint_space.locate(qt)
    comp = comp[comp >= 0]
    domains = tuple(int(v) for k_, v in enumerate(comp) if k_ == 0 or v != comp[k_ - 1])
    return TrajectoryResult(found=bool(arrived), reason="" if arrived else "continuation did not arrive at the goal",
                            start=Xs, goal=Xg, waypoints=waypoints, poses=X, q=qt,
                            min_abs_det_A=float(det.min()), q_min=qt.min(axis=0), q_max=qt.max(axis=0),
                            domains=domains, tracked=bool(arrived))
