"""The sign of a determinant over a box, from interval matrices: no symbolic determinant.

Two sufficient tests; a sign either proves holds.

For an n x n Jacobian whose entries are enclosed over a pose box, M in [Mc - D, Mc + D], the
determinant has one sign over the whole box when the interval matrix is regular (every
matrix in it nonsingular: the set is connected, so det cannot change sign without passing
through 0). Regularity is proved by the midpoint-preconditioned test used by branch-and-prune
solvers (Rump; Neumaier, *Interval methods for systems of equations*, 1990, section 4.1):
with C = Mc^-1 computed in floating point,

    || |I - C Mc| + |C| D ||_inf < 1   =>   C M = I - E with ||E|| < 1 for every M: regular,

and the sign is that of det Mc. It forgets how the entries vary together over the box: the
rotation entries cos t, sin t of a 3-RPS fill the whole interval hull, whose matrices include
singular ones although det is the same at every pose.

The mean-value test (`mean_value_sign`) keeps that correlation to first order. With M(X)
the matrix over a pose box with centre c and half-widths h, Jacobi's formula gives
d det M / dX_k = sum_ij cof_ij(M) dM_ij/dX_k, so by the mean-value theorem

    det M(X)  in  det M(c) + sum_k ( sum_ij cof_ij([M]) [dM_ij/dX_k] ) [-h_k, h_k]

with the cofactors of the interval matrix [M] and the gradient enclosures of its entries
over the box, all in outward-rounded interval arithmetic. It holds where the entries are
continuously differentiable on the box (their centred form applies and their gradient
enclosures are finite), and it shrinks quadratically with the box, where the regularity test
shrinks linearly: on the 3-RPS's pose boxes at depth 5 it decides 86 % where the other
decides 0.2 % (sampling: 92 % have one sign).

At an edge of g's domain (a leg stretched: a square root's radicand at 0) g's gradient is
unbounded, and so are those of A's entries on q = g(X): only the regularity test is left
there, and it decides little (on the 3-PRR's pieces along W's boundary, det A was left
undecided on 80 % of the pieces where it keeps one sign, sampled). A as a function of (X, q)
is smooth there, and for X in a box P with g real, (X, g(X)) lies in the box P x [g(P)]
(the enclosure of g over P's real part), where the mean-value test applies to det A(X, q)
with the 2n-dimensional box's centre; its sign there holds on P. That lifted test loses the
correlation of q with X to first order (tighter elsewhere is the test above), so it is run
only where the others leave det A undecided on a box that g is not real on throughout (a
radicand straddles 0: `SignEnclosure`'s ``lifted``).

The symbolic determinant of a robot with nested square roots or inverse trigonometric IKMs
(a 3-RRR: 150,000 operations) is never formed; the entries of A and B are, n^2 small
expressions each.
"""

from __future__ import annotations

import numpy as np

from .interval import _add, _down, _mul, _recip, _up
from .regularity_c import MAXN, matrix_signs_c, mean_value_sign_c, regular_sign_c

__all__ = ["regular_sign", "mean_value_sign", "lifted_det_sign", "interval_cofactors", "SignEnclosure"]

MEAN_VALUE_MAX_N = MAXN   # the cofactors by Laplace expansion: (n - 1)! products each (compiled up to MAXN)
CHUNK = 1 << 17        # boxes per evaluation of a SignEnclosure (memory: about 2 kB a box)


def regular_sign(L: np.ndarray, H: np.ndarray) -> np.ndarray:
    """(N,) int8: the sign of det M for every M in the interval matrices [L, H] (N, n, n) where
    the test proves them regular, 0 where it does not (or an entry is not finite).

    Rump's test: with Mc the midpoint, D a radius such that [Mc - D, Mc + D] holds [L, H] and C
    an approximate inverse of Mc, || |I - C Mc| + |C| D ||_inf < 1 proves every matrix of the
    interval matrix regular, so that det keeps one sign over it: det Mc's. The norm is bounded
    above with outward rounding (each product and sum rounded to nearest, then moved one ulp
    outward) and det Mc's sign is taken from its interval enclosure, so that no rounding makes a
    claim (the approximate inverse needs no care).

    For n <= ``MEAN_VALUE_MAX_N``, C and det Mc come from the Laplace expansion, operation for
    operation as the compiled test (`analyser.numerics.regularity_c`, the same signs bit for
    bit), which runs instead where a compiler is found; above, C from LAPACK and det Mc's sign
    from Gaussian elimination in interval arithmetic (`_point_det_sign`)."""
    N, n, _ = L.shape
    if n <= MEAN_VALUE_MAX_N:
        compiled = regular_sign_c(L, H)
        if compiled is not None:
            return compiled
    out = np.zeros(N, dtype=np.int8)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        Mc = (L + H) / 2
        D = np.fmax(_up(H - Mc), _up(Mc - L))      # as NMAX: a NaN stays NaN
        D = np.where(np.isnan(H - Mc) | np.isnan(Mc - L), np.nan, D)
        ok = np.isfinite(Mc).all(axis=(1, 2)) & np.isfinite(D).all(axis=(1, 2))
        if n > MEAN_VALUE_MAX_N:   # LAPACK's determinant and inverse
            det = np.zeros(N)
            det[ok] = np.linalg.det(Mc[ok])
        else:
            cof = _float_cofactors(Mc)
            det = _first_row_sum(Mc, cof)
        scale = None
        for i in range(n):   # the product of the rows' norms (Hadamard's bound on |det|)
            row = None
            for j in range(n):
                row = Mc[:, i, j] * Mc[:, i, j] if row is None else row + Mc[:, i, j] * Mc[:, i, j]
            scale = np.sqrt(row) if scale is None else scale * np.sqrt(row)
        ok &= np.abs(det) > 1e-13 * scale          # too near singular to precondition
    rows = np.flatnonzero(ok)
    if rows.size == 0:
        return out
    with np.errstate(invalid="ignore", over="ignore"):
        M, D = Mc[rows], D[rows]
        if n > MEAN_VALUE_MAX_N:
            C = np.linalg.inv(M)
        else:
            C = cof[rows].transpose(0, 2, 1) / det[rows][:, None, None]
        norm = None
        for i in range(n):   # an upper bound of || |I - C Mc| + |C| D ||_inf, as the C code bounds it
            total = None
            for j in range(n):
                p = C[:, i, 0] * M[:, 0, j]
                plo, phi, sup = _down(p), _up(p), _up(np.abs(C[:, i, 0]) * D[:, 0, j])
                for m in range(1, n):
                    p = C[:, i, m] * M[:, m, j]
                    plo, phi = _down(plo + _down(p)), _up(phi + _up(p))
                    sup = _up(sup + _up(np.abs(C[:, i, m]) * D[:, m, j]))
                delta = 1.0 if i == j else 0.0
                a, b = np.abs(_down(delta - phi)), np.abs(_up(delta - plo))
                e = _up(np.where(np.isnan(a) | np.isnan(b), np.nan, np.fmax(a, b)) + sup)
                total = e if total is None else _up(total + e)
            norm = total if norm is None else np.where(np.isnan(norm) | np.isnan(total), np.nan, np.fmax(norm, total))
        regular = norm < 1                             # NaN (an overflow) is not below 1
        if n > MEAN_VALUE_MAX_N:
            sign = _point_det_sign(M[regular])
        else:
            d_lo, d_hi = _interval_det(M[regular], M[regular])
            sign = np.where(d_lo > 0, 1, np.where(d_hi < 0, -1, 0))
    out[rows[regular]] = sign
    return out


def _point_det_sign(M: np.ndarray) -> np.ndarray:
    """(N,) int8: the sign of det M of the point matrices M (N, n, n), certified by Gaussian
    elimination in interval arithmetic (rows pivoted on the midpoints' magnitudes), 0 where a
    pivot's enclosure holds 0."""
    N, n, _ = M.shape
    lo, hi = M.astype(float), M.astype(float)
    sign, ok, every = np.ones(N), np.ones(N, dtype=bool), np.arange(N)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for k in range(n):
            p = k + np.argmax(np.abs(lo[:, k:, k] + hi[:, k:, k]), axis=1)
            sign[p != k] *= -1
            for a in (lo, hi):
                a[every, k], a[every, p] = a[every, p], a[every, k].copy()
            pivot = (lo[:, k, k], hi[:, k, k])
            ok &= (pivot[0] > 0) | (pivot[1] < 0)
            sign *= np.where(pivot[0] > 0, 1.0, -1.0)
            inv = _recip(pivot)
            for i in range(k + 1, n):
                f = _mul((lo[:, i, k], hi[:, i, k]), inv)
                for j in range(k + 1, n):
                    t = _neg(_mul(f, (lo[:, k, j], hi[:, k, j])))
                    lo[:, i, j], hi[:, i, j] = _add((lo[:, i, j], hi[:, i, j]), t)
    return np.where(ok, sign, 0).astype(np.int8)


def _float_cofactors(M: np.ndarray, row: int | None = None) -> np.ndarray:
    """The cofactors (N, m, m) of the point matrices M (N, m, m), each minor's determinant by
    Laplace expansion along its first row, as `interval_cofactors` (with ``row``, that row's only)."""
    N, m, _ = M.shape
    out = np.zeros((N, m, m))
    for i in range(m) if row is None else (row,):
        for j in range(m):
            keep_r = [a for a in range(m) if a != i]
            keep_c = [b for b in range(m) if b != j]
            d = _float_det(M[:, keep_r][:, :, keep_c]) if m > 1 else np.ones(N)
            out[:, i, j] = -d if (i + j) % 2 else d
    return out


def _float_det(M: np.ndarray) -> np.ndarray:
    return M[:, 0, 0] if M.shape[1] == 1 else _first_row_sum(M, _float_cofactors(M, row=0))


def _first_row_sum(M: np.ndarray, cof: np.ndarray) -> np.ndarray:
    """sum_j M_0j cof_0j, in order: the determinant by Laplace expansion along the first row."""
    out = None
    for j in range(M.shape[1]):
        p = M[:, 0, j] * cof[:, 0, j]
        out = p if out is None else out + p
    return out


def _neg(a):
    return -a[1], -a[0]


def _interval_det(L: np.ndarray, H: np.ndarray):
    """The enclosure (lo, hi) (N,) of det M for M in [L, H] (N, m, m), by Laplace expansion along
    the first row, outward rounded."""
    m = L.shape[1]
    if m == 1:
        return L[:, 0, 0], H[:, 0, 0]
    cof_l, cof_h = interval_cofactors(L, H, row=0)
    out = None
    for j in range(m):
        t = _mul((L[:, 0, j], H[:, 0, j]), (cof_l[:, 0, j], cof_h[:, 0, j]))
        out = t if out is None else _add(out, t)
    return out


def interval_cofactors(L: np.ndarray, H: np.ndarray, row: int | None = None):
    """Enclosures (lo, hi) (N, m, m) of the cofactors (-1)^(i+j) det(minor_ij) of the interval
    matrices [L, H] (N, m, m); with ``row``, that row's only (the others left 0)."""
    N, m, _ = L.shape
    lo, hi = np.zeros((N, m, m)), np.zeros((N, m, m))
    for i in range(m) if row is None else (row,):
        for j in range(m):
            keep_r = [a for a in range(m) if a != i]
            keep_c = [b for b in range(m) if b != j]
            ml, mh = _interval_det(L[:, keep_r][:, :, keep_c], H[:, keep_r][:, :, keep_c]) if m > 1 \
                else (np.ones(N), np.ones(N))
            if (i + j) % 2:
                ml, mh = _neg((ml, mh))
            lo[:, i, j], hi[:, i, j] = ml, mh
    return lo, hi


def mean_value_sign(centre: tuple, entries: tuple, gradients: tuple, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N,) int8: the sign of det M(X) over the boxes [lo, hi] (N, k) by the mean-value theorem
    (module docstring), 0 where its enclosure holds 0 or is not finite.

    centre : (lo, hi) (N, n, n), the entries at the boxes' centres (lo + hi) / 2;
    entries : (lo, hi) (N, n, n), their enclosures over the boxes;
    gradients : (lo, hi) (N, n, n, k), d M_ij / d X_l over the boxes.

    Compiled (`analyser.numerics.regularity_c`, the same signs) where a compiler is found.
    """
    compiled = mean_value_sign_c(centre, entries, gradients, lo, hi)
    if compiled is not None:
        return compiled
    c = (lo + hi) / 2
    offset = (_down(lo - c), _up(hi - c))          # X - c, as the centred form takes it
    with np.errstate(invalid="ignore", over="ignore"):
        det = _interval_det(*centre)
        cof = interval_cofactors(*entries)
        _, n, _ = cof[0].shape
        for l in range(lo.shape[1]):
            slope = None
            for i in range(n):
                for j in range(n):
                    t = _mul((cof[0][:, i, j], cof[1][:, i, j]), (gradients[0][:, i, j, l], gradients[1][:, i, j, l]))
                    slope = t if slope is None else _add(slope, t)
            det = _add(det, _mul(slope, (offset[0][:, l], offset[1][:, l])))
        d_lo, d_hi = det
    return np.where(d_lo > 0, 1, np.where(d_hi < 0, -1, 0)).astype(np.int8)


class SignEnclosure:
    """Enclosures over pose boxes laid out as `Kinematics.enclosure` gives them, (g_1..g_n,
    det A, det B, conditions), with the two determinants decided on the enclosures of the
    entries of A and B by `regular_sign`, and where it does not decide, by `mean_value_sign`
    (on boxes where g is real throughout and the matrix's entries have the centred form): a
    certified sign s gives the bounds (s * tiny, s * inf), an undecided one (-inf, inf). Only the
    signs are meaningful, which is all that the workspace and the pieces of S use.

    ``lifted``: A's entries as an `IntervalFunction` of (X, q) with the centred form: det A's
    sign also by the lifted test (module docstring) where the others leave it undecided and g
    is not real on the whole box (`analyser.numerics.pose_boxes.singular_enclosure`)."""

    def __init__(self, entries, n: int, n_conditions: int, lifted=None):
        self.entries, self.n, self.m, self.lifted = entries, n, n_conditions, lifted
        self.backend = entries.backend
        k = n * n
        row = np.cumsum(entries.centred) - 1          # output index -> row among the centred outputs
        # per matrix (A at output n, B at n + n^2): its entries' centred rows, where all have the form
        self.mean_value = [row[o:o + k] if n <= MEAN_VALUE_MAX_N and all(entries.centred[o:o + k]) else None
                           for o in (n, n + k)]   # (consecutive rows: all centred)

    def __call__(self, lo: np.ndarray, hi: np.ndarray, det_b: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The enclosures over the boxes [lo, hi]; without ``det_b``, det B is left undecided
        (-inf, inf), its tests skipped (the pieces of S ask for det A alone). Taken ``CHUNK``
        boxes at a time: the entries' gradients and the tests' temporaries take about 2 kB a
        box, and a round of the pieces of S holds millions."""
        if len(lo) <= CHUNK:
            return self._enclose(lo, hi, det_b)
        parts = [self._enclose(lo[k:k + CHUNK], hi[k:k + CHUNK], det_b) for k in range(0, len(lo), CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def _enclose(self, lo: np.ndarray, hi: np.ndarray, det_b: bool) -> tuple[np.ndarray, np.ndarray]:
        n, m = self.n, self.m
        k = n * n
        lo = np.ascontiguousarray(lo, dtype=float)
        hi = np.ascontiguousarray(hi, dtype=float)
        derivatives = any(r is not None for r in self.mean_value) and len(lo) > 0
        if derivatives:
            L, H, cL, cH, gL, gH = self.entries.derivatives(lo, hi)
            real = np.all(L[:, n + 2 * k:] > 0, axis=1)   # g real on the whole box (no edge of its domain)
        else:
            L, H = self.entries(lo, hi)
        signs = []
        for o, rows in zip((n, n + k), self.mean_value):
            if o == n + k and not det_b:
                signs.append(np.zeros(len(L), dtype=np.int8))
                continue
            # compiled: both tests on the outputs as they are (no gathering), the same signs
            compiled = matrix_signs_c(n, L, H, o, n + 2 * k, (cL, cH, gL, gH) if derivatives else None,
                                      None if rows is None or not derivatives else int(rows[0]), lo, hi)
            s = compiled if compiled is not None else \
                regular_sign(L[:, o:o + k].reshape(-1, n, n), H[:, o:o + k].reshape(-1, n, n))
            if compiled is None and derivatives and rows is not None:
                todo = np.flatnonzero((s == 0) & real)
                shape = (len(todo), n, n)
                s[todo] = mean_value_sign((cL[todo][:, rows].reshape(shape), cH[todo][:, rows].reshape(shape)),
                                          (L[todo, o:o + k].reshape(shape), H[todo, o:o + k].reshape(shape)),
                                          (gL[todo][:, rows].reshape(*shape, n), gH[todo][:, rows].reshape(*shape, n)),
                                          lo[todo], hi[todo])
            if o == n and self.lifted is not None:
                todo = np.flatnonzero((s == 0) & ~real) if derivatives else np.flatnonzero(s == 0)
                s[todo] = self.lifted_sign(lo[todo], hi[todo], L[todo, :n], H[todo, :n])
            signs.append(s)
        tiny = np.finfo(float).tiny
        out_lo = np.empty((len(L), n + 2 + m))
        out_hi = np.empty_like(out_lo)
        out_lo[:, :n], out_hi[:, :n] = L[:, :n], H[:, :n]
        for col, s in zip((n, n + 1), signs):
            out_lo[:, col] = np.where(s > 0, tiny, -np.inf)
            out_hi[:, col] = np.where(s < 0, -tiny, np.inf)
        out_lo[:, n + 2:], out_hi[:, n + 2:] = L[:, n + 2 * k:], H[:, n + 2 * k:]
        return out_lo, out_hi

    def lifted_sign(self, lo, hi, q_lo, q_hi) -> np.ndarray:
        """`lifted_det_sign` with this enclosure's ``lifted``."""
        return lifted_det_sign(self.lifted, self.n, lo, hi, q_lo, q_hi)


def lifted_det_sign(lifted, n: int, lo, hi, q_lo, q_hi) -> np.ndarray:
    """The sign of det A(X, q) over the boxes [lo, hi] x [q_lo, q_hi] by the mean-value test
    with A's entries ``lifted`` as an `IntervalFunction` of (X, q) (module docstring); 0 where it
    does not decide or the joint box is not finite."""
    out = np.zeros(len(lo), dtype=np.int8)
    blo, bhi = np.concatenate([lo, q_lo], axis=1), np.concatenate([hi, q_hi], axis=1)
    rows = np.flatnonzero(np.isfinite(blo).all(axis=1) & np.isfinite(bhi).all(axis=1) & (blo <= bhi).all(axis=1))
    if len(rows) == 0:
        return out
    blo, bhi = blo[rows], bhi[rows]
    aL, aH, cL, cH, gL, gH = lifted.derivatives(blo, bhi)
    shape = (len(rows), n, n)
    out[rows] = mean_value_sign((cL.reshape(shape), cH.reshape(shape)), (aL.reshape(shape), aH.reshape(shape)),
                                (gL.reshape(*shape, 2 * n), gH.reshape(*shape, 2 * n)), blo, bhi)
    return out
