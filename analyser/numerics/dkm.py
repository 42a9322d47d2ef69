"""All real direct-kinematic solutions of joint vectors, and continuation of one solution along a joint path.

`solve_dkm(kinematics, q)` returns every real pose X with F(q, X) = 0:

>>> kin = compile_robot(load_robot("rpr3"))
>>> res = solve_dkm(kin, [14.98, 15.38, 12.0])
>>> len(res)                       # Table 1 of the paper
6

Why it is complete. The solutions are the real endpoints of a parameter homotopy
(`analyser.homotopy`): every complex solution of the target system is the endpoint of a
path from the robot's start solutions, which are all the solutions over a random complex
parameter (found once per robot by monodromy, whose group acts transitively because the
solution variety is irreducible). A random complex start makes the straight parameter path
miss the discriminant with probability one. Random multi-start Newton has no such argument.
What the argument does not cover is numerical: a path that jumps to another; colliding
endpoints reveal it, and such joint vectors are tracked again with smaller steps, then
flagged (``flags`` holds "path-failure") if they still collide.

Outside the joint limits the equations are solved all the same (they know nothing of the
limits) and the result is flagged "outside-limits". A joint vector outside Q = g(W) has no
real solution: an empty result. Near the image of the singular surface two real solutions
merge; the solutions are then flagged "near-singular" (condition number of A above 1e6,
or a path that stalled where they merge), and so is a joint vector with a complex pair of
solutions almost real or a nearly real candidate that failed to polish into a solution.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.errors import InputError
from .homotopy import CONSERVATIVE_TRACKER, DEFAULT_START_SEED, DEFAULT_TRACKER, TrackerOptions
from .kinematics import Kinematics, as_points, wrap_pose

__all__ = ["solve_dkm", "DKMResult", "DKMBatch", "track", "Track"]

NEAR_SINGULAR_COND = 1e6
REAL_TOL = 1e-6
SINGULAR_REAL_TOL = 1e-2
RESIDUAL_TOL = 1e-10


@dataclass(frozen=True)
class DKMResult:
    """The real direct-kinematic solutions of one joint vector q.

    Attributes
    ----------
    q : (n,) joint vector.
    poses : (k, n) solutions, periodic coordinates wrapped, ordered by the periodic
        coordinates then the others (Table 1's order for the 3-RPR).
    det_A : (k,) det A at each solution; its sign names the aspect.
    residual : (k,) max |F(q, X)| after the Newton polish.
    cond_A : (k,) condition number of A.
    status : (k,) "regular" or "near-singular".
    flags : joint-vector level flags: "outside-limits", "near-singular", "path-failure".
    """
    q: np.ndarray
    poses: np.ndarray
    det_A: np.ndarray
    residual: np.ndarray
    cond_A: np.ndarray
    status: tuple[str, ...]
    flags: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.poses)

    def __repr__(self) -> str:
        lines = [f"DKMResult with {len(self)} real solutions at q = {np.round(self.q, 6).tolist()}"
                 + (f" [{', '.join(self.flags)}]" if self.flags else "")]
        for i, (X, d, r, s) in enumerate(zip(self.poses, self.det_A, self.residual, self.status)):
            lines.append(f"  {i + 1}: X = {np.round(X, 6).tolist()}, det A {'+' if d > 0 else '-'}, "
                         f"residual {r:.1e}{'' if s == 'regular' else ', ' + s}")
        return "\n".join(lines)

    def to_json(self) -> dict:
        return {"q": self.q.tolist(), "flags": list(self.flags),
                "solutions": [{"pose": X.tolist(), "det_A": float(d), "residual": float(r), "status": s}
                              for X, d, r, s in zip(self.poses, self.det_A, self.residual, self.status)]}


@dataclass(frozen=True)
class DKMBatch:
    """The solutions of N joint vectors, as flat arrays; ``batch[i]`` is the `DKMResult` of q[i].

    Attributes
    ----------
    q : (N, n) joint vectors.
    owner : (M,) index into q of each solution; solutions of one q are contiguous.
    poses, det_A, residual, cond_A : (M, n), (M,), (M,), (M,).
    near_singular : (M,) bool, the solution is near a type-2 singularity (cond A > 1e6, or its
        path stalled at a merging pair).
    counts : (N,) number of real solutions per joint vector.
    flags : N tuples of flags.
    """
    q: np.ndarray
    owner: np.ndarray
    poses: np.ndarray
    det_A: np.ndarray
    residual: np.ndarray
    cond_A: np.ndarray
    near_singular: np.ndarray
    flags: tuple[tuple[str, ...], ...] = field(repr=False)

    @property
    def counts(self) -> np.ndarray:
        return np.bincount(self.owner, minlength=len(self.q))

    def __len__(self) -> int:
        return len(self.q)

    def __getitem__(self, i: int) -> DKMResult:
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i %= len(self)
        sel = self.owner == i
        return DKMResult(q=self.q[i], poses=self.poses[sel], det_A=self.det_A[sel],
                         residual=self.residual[sel], cond_A=self.cond_A[sel],
                         status=tuple("near-singular" if s else "regular" for s in self.near_singular[sel]),
                         flags=self.flags[i])

    def __iter__(self):
        return (self[i] for i in range(len(self)))


CHUNK = 4096  # joint vectors tracked together: large enough to amortise numpy, small enough for the cache


def _paths(hom, q: np.ndarray, options) -> tuple[np.ndarray, np.ndarray]:
    """Endpoints (N, k, m) and statuses (N, k) of the start solutions of ``hom`` tracked to each q."""
    N, k = len(q), len(hom.start)
    z = np.empty((N, k, hom.m), dtype=complex)
    status = np.empty((N, k), dtype=np.int8)
    for lo in range(0, N, CHUNK):
        part = q[lo:lo + CHUNK]
        target = np.repeat(part, k, axis=0).astype(complex)
        zc, sc = hom.track(np.tile(hom.start, (len(part), 1)), (hom.q_start, hom.e_start),
                           (target, np.zeros_like(target)), options)
        z[lo:lo + CHUNK], status[lo:lo + CHUNK] = zc.reshape(len(part), k, -1), sc.reshape(len(part), k)
    return z, status


def _collisions(z: np.ndarray, status: np.ndarray) -> np.ndarray:
    """(N,) bool: a path failed early, or two finished paths of one joint vector end at the same
    non-real point (a real double point is a singular target, not a failure)."""
    scale = 1 + np.abs(z).max(axis=2)
    d = np.abs(z[:, :, None, :] - z[:, None, :, :]).max(axis=3) / scale[:, :, None]
    done = status == 0
    complex_end = np.abs(z.imag).max(axis=2) > REAL_TOL * scale
    both = (done & complex_end)[:, :, None] & done[:, None, :]
    k = z.shape[1]
    same = (d < 1e-7) & both & ~np.eye(k, dtype=bool)[None]
    return same.any(axis=(1, 2)) | (status == 2).any(axis=1)


def _poses_of(hom, z: np.ndarray) -> np.ndarray:
    robot = hom.robot
    X = np.zeros((len(z), robot.n))
    for i, s in enumerate(robot.pose):
        if robot.periods[i] is None:
            X[:, i] = z[:, hom.unknowns.index(s)].real
    for i, ci, si, period in hom.angles:
        X[:, i] = np.arctan2(z[:, si].real, z[:, ci].real) * period / (2 * np.pi)
    return X


def solve_dkm(kinematics: Kinematics, q, tracker: TrackerOptions = DEFAULT_TRACKER,
              seed: int = DEFAULT_START_SEED) -> DKMResult | DKMBatch:
    """All real direct-kinematic solutions of one joint vector (n,) or of many (N, n).

    Parameters
    ----------
    kinematics : from `compile_robot`.
    q : a joint vector (n,) or an (N, n) array of joint vectors.
    tracker : step control of the path tracker: DEFAULT_TRACKER, FAST_TRACKER or
        CONSERVATIVE_TRACKER (`analyser.numerics.homotopy`); colliding paths are always tracked
        again with CONSERVATIVE_TRACKER.
    seed : the seed of the start system's monodromy loops (`Kinematics.start_system`).

    Returns
    -------
    DKMResult for one joint vector, DKMBatch for an (N, n) array.

    Raises
    ------
    InputError
        For a q of the wrong shape or with NaN or infinite values.
    """
    robot = kinematics.robot
    qa, single = as_points(q, robot.n, "q")
    hom = kinematics.start_system(seed)
    z, status = _paths(hom, qa, tracker)
    retry = np.flatnonzero(_collisions(z, status))
    if retry.size:
        z[retry], status[retry] = _paths(hom, qa[retry], CONSERVATIVE_TRACKER)
    failed = _collisions(z, status)
    N, k, m = z.shape
    z, status, owner = z.reshape(N * k, m), status.reshape(-1), np.repeat(np.arange(N), k)
    imag = np.abs(z.imag).max(axis=1) / (1 + np.abs(z).max(axis=1))
    # endpoints of paths that stalled near t = 1 sit near a real double point: looser realness
    realish = ((status == 0) & (imag <= REAL_TOL)) | ((status == 3) & (imag <= SINGULAR_REAL_TOL))
    # a complex pair almost real: q lies close to the image of the singular surface
    nearly_real = np.bincount(owner, weights=(status == 0) & (imag > REAL_TOL) & (imag < 1e-3),
                              minlength=N) > 0
    stalled, owner = status[realish] == 3, owner[realish]
    X = _poses_of(hom, z[realish])
    qc = qa[owner]
    # F is in the robot's own units (squared lengths for leg equations): scale by |q|^2
    tol = RESIDUAL_TOL * (1 + (qc ** 2).max(axis=1))
    X, residual = _polish(kinematics, qc, X, 6)
    slow = np.flatnonzero(residual > tol)  # Newton converges linearly at a double point
    if slow.size:
        X[slow], residual[slow] = _polish(kinematics, qc[slow], X[slow], 40)
    good = residual <= tol
    lost = np.bincount(owner[~good], minlength=N) > 0
    X, qc, owner, residual, stalled = wrap_pose(robot, X[good]), qc[good], owner[good], residual[good], stalled[good]
    keep, merged = _unique(robot, X, owner, N)
    X, qc, owner, residual, stalled = X[keep], qc[keep], owner[keep], residual[keep], stalled[keep]
    A = kinematics.A(qc, X).reshape(len(X), robot.n, robot.n)
    det_A = np.linalg.det(A) if len(X) else np.empty(0)
    cond = np.linalg.cond(A) if len(X) else np.empty(0)
    near = stalled | (cond > NEAR_SINGULAR_COND)
    order = np.lexsort(_sort_keys(robot, X, owner))
    X, owner, residual, det_A, cond, near = (a[order] for a in (X, owner, residual, det_A, cond, near))
    inside = kinematics.within_limits(qa)
    near_q = (np.bincount(owner, weights=near, minlength=N) > 0) | lost | merged | nearly_real
    flags = tuple(tuple(f for f, on in (("outside-limits", not inside[i]), ("near-singular", near_q[i]),
                                          ("path-failure", failed[i])) if on)
                  for i in range(N))
    batch = DKMBatch(q=qa, owner=owner, poses=X, det_A=det_A, residual=residual, cond_A=cond,
                     near_singular=near, flags=flags)
    return batch[0] if single else batch


def _polish(kinematics: Kinematics, q: np.ndarray, X: np.ndarray, steps: int):
    """Newton on the real system F(q, .) = 0: poses and their residual max |F|."""
    for _ in range(steps):
        X, _ = kinematics.newton_X(q, X)
    F = kinematics.F(q, X).reshape(len(X), kinematics.robot.n)
    residual = np.abs(F).max(axis=1, initial=0.0)
    return X, np.where(np.isfinite(residual), residual, np.inf)


def _sort_keys(robot, X, owner):
    periodic = [i for i, p in enumerate(robot.periods) if p is not None]
    others = [i for i, p in enumerate(robot.periods) if p is None]
    # np.lexsort sorts by the last key first; rounding makes ties (mirror solutions) exact
    R = np.round(X, 8)
    return tuple(R[:, i] for i in reversed(periodic + others)) + (owner,)


def _unique(robot, X, owner, N):
    """Which polished candidates to keep: not those that landed on the pose of an earlier one of
    the same joint vector (a near-singular pair that Newton merged); and which q had such merges."""
    keep = np.ones(len(X), dtype=bool)
    order = np.lexsort((X[:, 0], owner))
    Xs, os_ = X[order], owner[order]
    k = int(np.bincount(owner, minlength=N).max(initial=0))
    for lag in range(1, k):  # compare each candidate with the next ones of the same owner
        a, b = np.arange(len(Xs) - lag), np.arange(lag, len(Xs))
        d = np.abs(wrap_pose(robot, Xs[a] - Xs[b])).max(axis=1)
        dup = (os_[a] == os_[b]) & (d <= 1e-7 * (1 + np.abs(Xs[a]).max(axis=1))) & keep[order[a]]
        keep[order[b[dup]]] = False
    return keep, np.bincount(owner[~keep], minlength=N) > 0


@dataclass(frozen=True)
class Track:
    """One solution followed along a joint path.

    Attributes
    ----------
    q : (K, n) the joint path (with any points inserted where Newton needed smaller steps).
    poses : (K, n) the followed solution (periodic coordinates unwrapped along the path).
    det_A : (K,) det A along the path.
    cond_A : (K,) condition number of A.
    sign_changes : indices k where sign(det A) differs between points k - 1 and k.
    ill_conditioned : indices k where cond A exceeds 1e6 (NEAR_SINGULAR_COND).
    ok : False if Newton failed to follow the solution (it was lost at ``q[len(q) - 1]``).
    """
    q: np.ndarray
    poses: np.ndarray
    det_A: np.ndarray
    cond_A: np.ndarray
    sign_changes: tuple[int, ...]
    ill_conditioned: tuple[int, ...]
    ok: bool


def track(kinematics: Kinematics, X0, q_path, max_halvings: int = 20) -> Track:
    """Follow the solution X0 of q_path[0] along the joint path q_path by Newton continuation.

    Each step starts from the previous pose, predicted linearly, and is corrected by Newton
    to 1e-12; a step whose Newton iteration does not converge is halved (points are
    inserted into the path), up to ``max_halvings`` times.

    Raises
    ------
    InputError
        For a malformed X0 or q_path, or an X0 that does not solve F(q_path[0], X0) = 0.
    """
    robot = kinematics.robot
    X, _ = as_points(X0, robot.n, "X0")
    qs, _ = as_points(q_path, robot.n, "q_path")
    X = X[0]
    r0 = np.abs(kinematics.F(qs[0], X)).max()
    if r0 > 1e-6 * (1 + np.abs(qs[0]).max() ** 2):
        raise InputError(f"X0 does not solve F(q_path[0], X0) = 0 (residual {r0:.3g})")
    X, ok0 = _correct(kinematics, qs[0], X)
    out_q, out_X = [qs[0]], [X]
    prev_X, prev_dq = None, 1.0
    ok = ok0
    for k in range(1, len(qs)):
        q_from, q_to = out_q[-1], qs[k]
        s, ds = 0.0, 1.0
        halvings = 0
        while s < 1.0 and ok:
            s1 = min(1.0, s + ds)
            qt = q_from + s1 * (q_to - q_from)
            # a linear predictor from the last step, scaled to this step's length in q
            dq = np.abs(qt - (q_from + s * (q_to - q_from))).max()
            guess = X if prev_X is None else X + (X - prev_X) * (dq / prev_dq)
            Xn, conv = _correct(kinematics, qt, guess)
            if not conv or np.abs(Xn - X).max() > 0.1 * (1 + np.abs(X).max()):
                Xn, conv = _correct(kinematics, qt, X)
            if conv and np.abs(Xn - X).max() <= 0.1 * (1 + np.abs(X).max()):
                prev_X, X, s, prev_dq = X, Xn, s1, max(dq, 1e-300)
                if s < 1.0:
                    out_q.append(qt)
                    out_X.append(X)
            else:
                ds /= 2
                halvings += 1
                prev_X = None
                if halvings > max_halvings:
                    ok = False
        if not ok:
            break
        out_q.append(q_to)
        out_X.append(X)
    q_arr, X_arr = np.array(out_q), np.array(out_X)
    A = kinematics.A(q_arr, X_arr)
    det = np.linalg.det(A)
    cond = np.linalg.cond(A)
    sign = np.sign(det)
    return Track(q=q_arr, poses=X_arr, det_A=det, cond_A=cond,
                 sign_changes=tuple(int(i) for i in np.flatnonzero(sign[1:] != sign[:-1]) + 1),
                 ill_conditioned=tuple(int(i) for i in np.flatnonzero(cond > NEAR_SINGULAR_COND)),
                 ok=ok)


def _correct(kinematics: Kinematics, q: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, bool]:
    X = X.copy()
    scale = 1 + np.abs(q).max() ** 2
    for _ in range(8):
        Xn, F = kinematics.newton_X(q[None], X[None])
        if not np.isfinite(Xn).all():
            return X, False
        step = np.abs(Xn[0] - X).max()
        X = Xn[0]
        if step <= 1e-12 * (1 + np.abs(X).max()):
            break
    res = np.abs(kinematics.F(q, X)).max()
    return X, bool(res <= 1e-9 * scale)
