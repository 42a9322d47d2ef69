"""All real direct-kinematic solutions of joint vectors; continuation of one along a joint path.

`solve_dkm(kinematics, q)` returns every real pose X with F(q, X) = 0:

>>> kin = compile_robot(load_robot("rpr3"))
>>> res = solve_dkm(kin, [14.98, 15.38, 12.0])
>>> len(res)                       # Table 1 of the paper
6
>>> solve_dkm(kin, [14.98, 15.38, 12.0], certify=True).count_certified
True

Why it is complete. The solutions are the real endpoints of a parameter homotopy
(`analyser.numerics.homotopy`) from the robot's start solutions: all the solutions over a
random complex parameter, found once per robot by monodromy and proved complete by the
trace test, which also certifies the root count d. A random complex start makes the straight
parameter path miss the discriminant with probability one. What the argument leaves open is
numerical: a path that jumps to another; two paths ending together reveal it, and such
joint vectors are tracked again with smaller steps, then flagged ("path-failure", or
"near-singular" for a real double point) if they still collide.

Certified. With ``certify=True`` each endpoint is proved by the Krawczyk test
(`analyser.numerics.certify`): a box around it holds exactly one solution, real (a box
symmetric under conjugation) or not. Where all d are certified in disjoint boxes the real
count is certified; a solution's ``certified`` says that its box was.

Outside the joint limits the equations are solved all the same (they know nothing of the
limits) and the result is flagged "outside-limits". A joint vector outside Q = g(W) has no
real solution: an empty result. Near the image of the singular surface two real solutions
merge; the solutions are then flagged "near-singular" (A's scaled condition number above
NEAR_SINGULAR_COND, or a path that stalled where they merge), and so is a joint vector with
a complex pair of solutions almost real or a nearly real candidate that failed to polish into
a solution. Every tolerance is relative to the equations' own scale (`analyser.numerics.tolerances`).
"""

from __future__ import annotations

import numpy as np

from .certify import GENUINE, REASONS, certify_targets
from .conditioning import condition_numbers
from .continuation import Track, track
from .dkmresult import FLAGS, DKMBatch, DKMResult
from .homotopy import CONSERVATIVE_TRACKER, DEFAULT_START_SEED, DEFAULT_TRACKER, Homotopy, TrackerOptions
from .kinematics import Kinematics, as_points, wrap_pose
from .tolerances import DISTINCT, NEAR_SINGULAR_COND, NEARLY_REAL, REAL, RESIDUAL, ROUNDING, SAME_POINT, SINGULAR_REAL

__all__ = ["solve_dkm", "DKMResult", "DKMBatch", "track", "Track", "FLAGS"]


def solve_dkm(kinematics: Kinematics, q, tracker: TrackerOptions = DEFAULT_TRACKER,
              seed: int = DEFAULT_START_SEED, certify: bool = False) -> DKMResult | DKMBatch:
    """All real direct-kinematic solutions of one joint vector (n,) or of many (N, n).

    Parameters
    ----------
    kinematics : from `compile_robot`.
    q : a joint vector (n,) or an (N, n) array of joint vectors.
    tracker : step control of the path tracker: DEFAULT_TRACKER, FAST_TRACKER or
        CONSERVATIVE_TRACKER (`analyser.numerics.homotopy`); colliding paths are always tracked
        again with CONSERVATIVE_TRACKER.
    seed : the seed of the start system (`Kinematics.start_system`).
    certify : prove each solution and the count by the Krawczyk test.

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
    fan = hom.fan(qa, tracker, CONSERVATIVE_TRACKER, SAME_POINT, REAL)
    N, k, m = fan.z.shape
    z, status, L, imag = fan.z.reshape(N * k, m), fan.status.ravel(), fan.scale.reshape(N * k, m), fan.imag.ravel()
    owner = np.repeat(np.arange(N), k)
    # endpoints of paths that stalled near t = 1 sit near a real double point: looser realness
    realish = ((status == 0) & (imag <= REAL)) | ((status == 3) & (imag <= SINGULAR_REAL))
    if hom.roots:  # a negative square root solves the polynomial system, not F
        realish &= (z[:, list(hom.roots)].real >= -REAL * L[:, list(hom.roots)]).all(axis=1)
    # a complex pair almost real: q lies close to the image of the singular surface
    nearly_real = np.bincount(owner, weights=(status == 0) & (imag > REAL) & (imag < NEARLY_REAL),
                              minlength=N) > 0
    src = np.flatnonzero(realish)
    qc = qa[owner[src]]
    X, rel, scale, A, mag, residual = kinematics.polish(qc, hom.poses_of(z[src]))
    slow = np.flatnonzero(rel > RESIDUAL)  # Newton converges linearly at a double point
    if slow.size:
        X[slow], rel[slow], scale[slow], A[slow], mag[slow], residual[slow] = \
            _polish_more(kinematics, qc[slow], X[slow])
    good = rel <= RESIDUAL
    lost = np.bincount(owner[src[~good]], minlength=N) > 0
    # which candidates remain, in their final order: solutions, not merged, sorted; each array is
    # then indexed once
    sel = np.flatnonzero(good)

    def merge():   # the wrapped poses, which to keep, which q had a merge
        Xw = wrap_pose(robot, X[sel])
        return (Xw, *_unique(robot, Xw, scale[sel], _error_bounds(A[sel], rel[sel], mag[sel]), owner[src[sel]], N))

    Xw, keep, merged = merge()
    again = sel[merged[owner[src[sel]]]]
    if again.size:  # two seem one: polish the candidates of those q to the end before believing it
        out = _polish_more(kinematics, qc[again], X[again])
        improved = out[1] <= rel[again]
        better = again[improved]
        X[better], rel[better], scale[better], A[better], mag[better], residual[better] = (o[improved] for o in out)
        Xw, keep, merged = merge()
    sel, X = sel[keep], Xw[keep]
    order = np.lexsort(_sort_keys(robot, X, owner[src[sel]]))
    sel, X = sel[order], X[order]
    src, qc, scale, A, mag, residual = src[sel], qc[sel], scale[sel], A[sel], mag[sel], residual[sel]
    sol_owner = owner[src]
    det_A = np.linalg.det(A) if len(X) else np.empty(0)
    near = (status[src] == 3) | _ill_conditioned(A, det_A, mag, scale)
    outside = ~kinematics.within_limits(qa)
    near_q = (np.bincount(sol_owner, weights=near, minlength=N) > 0) | lost | merged | nearly_real | fan.double
    bits = (outside.astype(np.uint8) | (near_q.astype(np.uint8) << 1) | (fan.failed.astype(np.uint8) << 2))
    extra = {}
    if certify:
        extra = _certify(kinematics, hom, qa, fan, src, X, qc, sol_owner)
    batch = DKMBatch(q=qa, owner=sol_owner, poses=X, det_A=det_A, residual=residual, A=A,
                     near_singular=near, flag_bits=bits, **extra)
    return batch[0] if single else batch


def _polish_more(kinematics: Kinematics, q: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, ...]:
    """40 Newton steps on F(q, .) = 0 from X, then `Kinematics.polish` (its outputs): enough
    for the linear convergence at a double point, or for a start Newton's two steps left short."""
    for _ in range(40):
        X, _ = kinematics.newton_X(q, X)
    return kinematics.polish(q, X)


def _ill_conditioned(A: np.ndarray, det_A: np.ndarray, magnitude: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(M,) bool: the scaled condition number of A (`Kinematics.condition`) exceeds NEAR_SINGULAR_COND.

    The singular values of the scaled matrix S satisfy, by the arithmetic-geometric mean
    inequality, cond S <= |S|_F (|S|_F^2 / (n - 1))^((n - 1) / 2) / |det S|, and det S follows
    from det A; only where that bound exceeds the threshold is the SVD computed.
    """
    M, n = A.shape[0], A.shape[-1]
    if M == 0 or n == 1:
        return np.zeros(M, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        S = A / magnitude[:, :, None] * scale[:, None, :]
        fro = np.sqrt((S * S).sum(axis=(1, 2)))
        det_S = det_A * np.prod(scale, axis=1) / np.prod(magnitude, axis=1)
        bound = fro * (fro * fro / (n - 1)) ** ((n - 1) / 2) / np.abs(det_S)
    out = np.zeros(M, dtype=bool)
    check = np.flatnonzero(~(bound <= NEAR_SINGULAR_COND))
    out[check] = condition_numbers(S[check]) > NEAR_SINGULAR_COND
    return out


def _sort_keys(robot, X, owner):
    periodic = [i for i, p in enumerate(robot.periods) if p is not None]
    others = [i for i, p in enumerate(robot.periods) if p is None]
    # np.lexsort sorts by the last key first; rounding makes ties (mirror solutions) exact
    R = np.round(X, 8)
    return tuple(R[:, i] for i in reversed(periodic + others)) + (owner,)


def _error_bounds(A: np.ndarray, rel: np.ndarray, magnitude: np.ndarray) -> np.ndarray:
    """(M, n) first-order bounds on how far each polished pose lies from its solution on each
    axis: |A^-1| (|F| + ROUNDING |F|~), with |F_i| <= rel |F_i|~; inf where A is singular."""
    M, n = A.shape[0], A.shape[-1]
    out = np.full((M, n), np.inf)
    if M == 0:
        return out
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ok = np.flatnonzero(np.isfinite(A).all(axis=(1, 2)) & (np.linalg.det(A) != 0))
        b = (rel[ok, None] + ROUNDING) * magnitude[ok]
        out[ok] = np.einsum("kij,kj->ki", np.abs(np.linalg.inv(A[ok])), b)
    return np.where(np.isnan(out), np.inf, out)


def _unique(robot, X, scale, error, owner, N):
    """Which polished candidates to keep: not those that landed on the pose of an earlier one of
    the same joint vector (a near-singular pair that Newton merged: every pose axis within
    SAME_POINT length scales, and none apart by more than DISTINCT times the sum of their
    error bounds ``error``); and which q had such merges."""
    keep = np.ones(len(X), dtype=bool)
    if len(X) == 0:
        return keep, np.zeros(N, dtype=bool)
    periods = np.array([np.nan if p is None else p for p in robot.periods])
    periodic = np.isfinite(periods)
    order = np.lexsort((X[:, 0], owner))
    Xs, os_, tol, err = X[order], owner[order], SAME_POINT * scale[order], DISTINCT * error[order]
    k = int(np.bincount(owner, minlength=N).max(initial=0))
    for lag in range(1, k):  # compare each candidate with the next ones of the same owner
        a = np.flatnonzero(os_[:-lag] == os_[lag:])
        if a.size == 0:
            break
        d = Xs[a] - Xs[a + lag]
        d[:, periodic] = (d[:, periodic] + periods[periodic] / 2) % periods[periodic] - periods[periodic] / 2
        apart = (np.abs(d) > err[a] + err[a + lag]).any(axis=1)
        dup = (np.abs(d) <= tol[a]).all(axis=1) & ~apart & keep[order[a]]
        keep[order[a[dup] + lag]] = False
    return keep, np.bincount(owner[~keep], minlength=N) > 0


def _certify(kinematics: Kinematics, hom: Homotopy, qa, fan, src, X, qc, sol_owner) -> dict:
    """The certification fields of a DKMBatch (see `analyser.numerics.certify`)."""
    N, k, m = fan.z.shape
    st = hom.start_system
    bits, centre, radius, reason = certify_targets(kinematics, qa, fan.z, fan.status, fan.scale, st.root_count,
                                                   st.certified)
    bits, centre, radius = bits.reshape(N * k), centre.reshape(N * k, m), radius.reshape(N * k, m)
    genuine = (bits & GENUINE) > 0
    # each returned solution: its endpoint's box is a certified real one, and its pose lies in it
    certified = np.zeros(len(X), dtype=bool)
    if len(X):
        dz = hom.unknowns_of(X, qc) - centre[src]
        certified = genuine[src] & (np.abs(dz.real) <= radius[src]).all(axis=1) & (np.abs(dz.imag) <= radius[src]).all(axis=1)
    real_count = np.bincount(np.repeat(np.arange(N), k), weights=genuine, minlength=N)
    returned = np.bincount(sol_owner, minlength=N)
    differs = (returned != real_count) | (np.bincount(sol_owner, weights=certified, minlength=N) != returned)
    reason = np.where((reason == 0) & differs, len(REASONS), reason)
    texts = np.array(REASONS + ("the returned solutions are not the certified ones",), dtype=object)
    return dict(certified=certified, count_certified=reason == 0, why=tuple(texts[reason].tolist()))
