"""Pieces of S where g is not Lipschitz, cut in the space of (X, q): thin plates of their images.

Near an edge of g's domain (a leg almost stretched: a square root's radicand near 0) g's
Jacobian is unbounded, so the affine enclosure of `analyser.sets.singular_image` cannot run on a
pose box there, and the interval box of g over it is a needle along the stretched leg's joint
(its width shrinks like the square root of the box's). In the space of (X, q) nothing is
singular there: F(X, q) is smooth, and the points of S are those of

    F(X, q) = 0,   det A(X, q) = 0,   q = g(X)

whose projection onto q is g(S). A box P x Q of that space (Q: the enclosure of g over P, the
working mode's branch) is cut until the projection of its part of {F = 0} is a thin plate. By
the mean-value theorem, every (X, q) of the box with F = 0 satisfies

    0  in  F(c) + [A] (X - X_c) + [B] (q - q_c)

with the interval Jacobians [A] = [dF/dX], [B] = [dF/dq] over the box. With w the left singular
vector of mid [A] for its least singular value (on S, A is singular), the row w^T of it gives

    | w^T F(c) + nu^T (q - q_c) |  <=  t,   nu = mid[B]^T w,
    t = |w^T mid[A]| h_X + |w|^T rad[A] h_X + |w|^T rad[B] h_q  (+ F(c)'s rounding),

a slab of q across nu: the part of Q in it is a zonotope whose n - 1 generators span the
slab's plane over Q's other axes, with the slab's half-width t / |nu_k| along the axis k where
it is thinnest (in units of the target). As the box shrinks about a point of S, |w^T mid[A]|
and the radii of [A] and [B] shrink with it: t is second order, as the affine remainder is on
the pose side, and nothing in it is unbounded where g is.

Boxes are dropped where F certainly misses 0, where det A(X, q) keeps its sign over the box
(`analyser.numerics.regularity.lifted_det_sign`), where Q misses the joint box, or where g is
certainly not real; each round Q is intersected with the enclosure of the mode's g over P, and
the boxes still too thick are narrowed along q by the same mean-value form, each equation solved
for each joint whose column of [B] excludes 0 (`contract_joints`: every zero keeps its q), before
one of their axes is halved. On 100,000 of the 3-RRR's default leaves of S (mode 0), the 10,263
cut in (X, q): 1,151,000 -> 408,000 evaluations, 155,000 -> 81,000 pieces, 10.5 -> 4.5 s.
Sound: a point X of S in P gives (X, g(X)) in some box kept, whose plate holds g(X).

On 10,000 of the default preset's leaves of S (mode 0 of the 3-RRR; the 3-PRR's mode 2; the
Delta's mode 0), against the needles cut along the joints that it replaces (`image_cut`):
149,000 -> 38,000 pieces and a band of 1.83 million -> 185,000 fine cells, 7.4 -> 2.4 s; 87,000
-> 21,000 pieces, 585,000 -> 604,000 cells, 5.5 -> 0.7 s; 275,000 -> 99,000 pieces, 570,000 ->
285,000 cells, 19.5 -> 9.3 s. Every point of S found by bisection along random segments in
those leaves (10,000 to 100,000 a robot) lay in a marked cell, with either.
"""

from __future__ import annotations

import numpy as np

from ..numerics.interval import _add, _down, _mul, _recip, _up
from ..numerics.regularity import _float_cofactors
from .image_cut import halves

__all__ = ["LIFTED_SPLITS", "lifted_pieces", "contract_joints", "left_null"]

LIFTED_SPLITS = 24   # rounds of halving a box of (X, q) at most; the rest is taken by its Q
# (the Delta's mode 0: 33 of 3,804 input boxes' descendants reached it; none on the 3-PRR, 3-RRR)


def lifted_pieces(kinematics, lo: np.ndarray, hi: np.ndarray, q_lo: np.ndarray, q_hi: np.ndarray,
                  target: np.ndarray, rounds: int = LIFTED_SPLITS):
    """Pieces of S in the pose boxes [lo, hi] (M, n), with [q_lo, q_hi] (M, n) enclosing g over
    each, cut in the space of (X, q) until the enclosure of their images is within ``target``
    (n,) of a plane (module docstring). Returns the enclosures' centres z (P, n), generators
    G (P, n, n) and remainders r (P, n), the pieces' pose boxes lo, hi (P, n), the input box
    each comes from (P,) and the number of boxes evaluated."""
    n = kinematics.robot.n
    F, g_real, det_sign = kinematics.lifted_f, kinematics.g_real, kinematics.lifted_det_sign
    stop_lo, stop_hi = kinematics.stops
    src = np.arange(len(lo))
    out = []
    evaluations = 0
    for it in range(rounds + 1):
        if len(lo) == 0:
            break
        L, H = g_real(lo, hi)                      # g over P (the mode's branch), and where it is real
        evaluations += len(lo)
        q_lo, q_hi = np.maximum(np.maximum(q_lo, L[:, :n]), stop_lo), np.minimum(np.minimum(q_hi, H[:, :n]), stop_hi)
        keep = np.all(q_lo <= q_hi, axis=1) & np.all(H[:, n:] >= 0, axis=1)
        lo, hi, q_lo, q_hi, src = lo[keep], hi[keep], q_lo[keep], q_hi[keep], src[keep]
        FL, FH, cL, cH, JL, JH = F.derivatives(np.concatenate([lo, q_lo], axis=1), np.concatenate([hi, q_hi], axis=1))
        keep = np.all((FL <= 0) & (FH >= 0), axis=1)
        rows = np.flatnonzero(keep)
        keep[rows[det_sign(lo[rows], hi[rows], q_lo[rows], q_hi[rows]) != 0]] = False
        lo, hi, q_lo, q_hi, src = lo[keep], hi[keep], q_lo[keep], q_hi[keep], src[keep]
        cL, cH, JL, JH = cL[keep], cH[keep], JL[keep], JH[keep]
        if len(lo) == 0:
            break
        z, G, r, thick, score = _plates(cL, cH, JL, JH, (hi - lo) / 2, q_lo, q_hi, target)
        done = thick <= 1.0
        if it == rounds:   # the rest by its Q (a zonotope with axis generators)
            q_c, q_h = (q_lo + q_hi) / 2, (q_hi - q_lo) / 2
            out.append((q_c[~done], np.zeros((int((~done).sum()), n, n)), q_h[~done] * (1 + 1e-12) + 1e-12 * (1 + np.abs(q_c[~done])),
                        lo[~done], hi[~done], src[~done]))
        out.append((z[done], G[done], r[done], lo[done], hi[done], src[done]))
        if it == rounds:
            break
        go = np.flatnonzero(~done)
        # Q narrowed by F's mean-value form over this box (each equation solved for each joint),
        # then the axis of (X, q) that widens the slab most halved
        c_lo, c_hi = contract_joints(cL[go], cH[go], JL[go], JH[go], lo[go], hi[go], q_lo[go], q_hi[go])
        score = score[go]
        with np.errstate(invalid="ignore", divide="ignore"):
            score[:, n:] *= np.nan_to_num((c_hi - c_lo) / (q_hi[go] - q_lo[go]), nan=1.0, posinf=1.0)
        left = np.all(c_lo <= c_hi, axis=1)   # an empty Q: F has no zero in the box
        go, c_lo, c_hi, score = go[left], c_lo[left], c_hi[left], score[left]
        lo, hi, q_lo, q_hi, src = lo[go], hi[go], c_lo, c_hi, src[go]
        b_lo, b_hi = halves(np.concatenate([lo, q_lo], axis=1), np.concatenate([hi, q_hi], axis=1),
                            np.argmax(score, axis=1))
        lo, hi, q_lo, q_hi = b_lo[:, :n], b_hi[:, :n], b_lo[:, n:], b_hi[:, n:]
        src = np.concatenate([src, src])
    if not out:
        e = np.empty((0, n))
        return e, np.empty((0, n, n)), e, e, e, np.empty(0, dtype=np.int64), evaluations
    return (*(np.concatenate([o[i] for o in out]) for i in range(6)), evaluations)


def _plates(cL, cH, JL, JH, h_X, q_lo, q_hi, target):
    """The slab of each box (module docstring) as a zonotope: centres z (P, n), generators G
    (P, n, n), remainders r (P, n); its half-width across, in units of ``target`` (P,); and each
    axis of (X, q)'s share of t (P, 2n), which says where to split."""
    P, n = h_X.shape
    Jm, Jr = (JL + JH) / 2, (JH - JL) / 2 * (1 + 1e-12)
    Am, Bm, Ar, Br = Jm[:, :, :n], Jm[:, :, n:], Jr[:, :, :n], Jr[:, :, n:]
    w = left_null(Am)                                  # mid A's left singular vector of its least value
    aw = np.abs(w)
    Fc, Fr = (cL + cH) / 2, (cH - cL) / 2
    h_q = (q_hi - q_lo) / 2
    q_c = (q_lo + q_hi) / 2
    e = (w * Fc).sum(axis=1)
    nu = np.einsum("pi,pij->pj", w, Bm)
    wA = np.einsum("pi,pij->pj", w, Am)
    # each axis's share: the first-order rest of A along w, the radii of A and B; and the rounding
    # of the products above (a relative 1e-12 of their magnitudes: far above float's 2e-16 n)
    share = np.concatenate([(np.abs(wA) + np.einsum("pi,pij->pj", aw, Ar)) * h_X,
                            np.einsum("pi,pij->pj", aw, Br) * h_q], axis=1)
    rounding = 1e-12 * ((aw * np.abs(Fc)).sum(axis=1) + np.einsum("pi,pij->p", aw, np.abs(Am)) * h_X.max(axis=1)
                        + np.einsum("pi,pij->p", aw, np.abs(Bm)) * h_q.max(axis=1) + 1e-300)
    t = (share.sum(axis=1) + (aw * Fr).sum(axis=1)) * (1 + 1e-9) + rounding
    with np.errstate(divide="ignore", invalid="ignore"):
        across = t[:, None] / np.abs(nu) / target         # the slab's half-width along each joint
    across = np.where(np.isfinite(across), across, np.inf)
    k = np.argmin(across, axis=1)
    rows = np.arange(P)
    nu_k = nu[rows, k]
    safe = np.where(nu_k != 0, nu_k, 1.0)
    z = q_c.copy()
    z[rows, k] -= e / safe
    G = np.zeros((P, n, n))
    for j in range(n):   # column j: axis j over Q's half-width, and the slab's slope along k
        G[:, j, j] = h_q[:, j]
        G[rows, k, j] -= nu[:, j] / safe * h_q[:, j]
    G[rows, :, k] = 0.0
    r = np.zeros((P, n))
    r[rows, k] = t / np.abs(safe)
    r = r + 1e-12 * (1 + np.abs(z))
    return z, G, r, across[rows, k], share


def left_null(A: np.ndarray) -> np.ndarray:
    """(P, n) unit vectors w, each about the left singular vector of the matrix A (P, n, n) for its
    least singular value: for n = 2 and 3, the largest column of A's cofactor matrix C
    (`regularity._float_cofactors`) after one step of the power iteration w <- C C^T w (C = det A
    U S^-1 V^T, whose largest singular value is |det A| / s_min, along that vector; C^T A = det A
    I), a few products instead of a LAPACK call a
    matrix (np.linalg.svd, 0.8 of the 3-RRR's 5.3 s in this module on a sample); elsewhere, and
    where C vanishes, by the SVD. Any w gives a sound slab: only its thickness depends on it."""
    P, n = A.shape[:2]
    if n not in (2, 3):
        return np.linalg.svd(A)[0][:, :, -1]
    C = _float_cofactors(A)
    columns = (C * C).sum(axis=1)
    best = np.argmax(columns, axis=1)
    w = C[np.arange(P), :, best]
    w = np.einsum("pij,pj->pi", C, np.einsum("pji,pj->pi", C, w))   # C (C^T w)
    norm = np.sqrt((w * w).sum(axis=1))
    # rank n - 2 or below: the cofactors are rounding (of A's size to the n - 1), the SVD decides
    bad = ~(np.sqrt(columns.max(axis=1)) > 1e-10 * np.abs(A).max(axis=(1, 2)) ** (n - 1)) | ~(norm > 0) | ~np.isfinite(norm)
    w = w / np.where(bad, 1.0, norm)[:, None]
    if bad.any():
        w[bad] = np.linalg.svd(A[bad])[0][:, :, -1]
    return w


def contract_joints(cL, cH, JL, JH, lo, hi, q_lo, q_hi):
    """Q narrowed to where F(X, q) = 0 may hold for some X in [lo, hi] (N, n): by the mean-value
    form over the box, every zero has 0 in F_i(c) + [A_i] (X - X_c) + [B_i] (q - q_c), so that
    wherever [B_ik] excludes 0, q_k - q_ck lies in -(the other terms) / [B_ik]. ``cL, cH`` (N, n):
    F at the box's centre; ``JL, JH`` (N, n, 2n): [A B] over the box (`IntervalFunction.derivatives`
    of F on (X, q)). Returns the narrowed (q_lo, q_hi); lo > hi on some axis: no zero in the box."""
    N, n = lo.shape
    c_x, c_q = (lo + hi) / 2, (q_lo + q_hi) / 2
    d = [(_down(lo - c_x), _up(hi - c_x)), (_down(q_lo - c_q), _up(q_hi - c_q))]
    offset = lambda j: (d[j >= n][0][:, j % n], d[j >= n][1][:, j % n])
    new_lo, new_hi = q_lo.copy(), q_hi.copy()
    with np.errstate(invalid="ignore", over="ignore"):
        for i in range(n):
            terms = [_mul((JL[:, i, j], JH[:, i, j]), offset(j)) for j in range(2 * n)]
            for k in range(n):
                b = (JL[:, i, n + k], JH[:, i, n + k])
                rows = np.flatnonzero((b[0] > 0) | (b[1] < 0))
                if len(rows) == 0:
                    continue
                rest = (cL[rows, i], cH[rows, i])
                for j in range(2 * n):
                    if j != n + k:
                        rest = _add(rest, (terms[j][0][rows], terms[j][1][rows]))
                step = _mul((-rest[1], -rest[0]), _recip((b[0][rows], b[1][rows])))
                ok = np.isfinite(step[0]) & np.isfinite(step[1])
                rows, step = rows[ok], (step[0][ok], step[1][ok])
                new_lo[rows, k] = np.maximum(new_lo[rows, k], _down(c_q[rows, k] + step[0]))
                new_hi[rows, k] = np.minimum(new_hi[rows, k], _up(c_q[rows, k] + step[1]))
    return new_lo, new_hi
