"""The Krawczyk operator of `analyser.numerics.certify_c` in numpy, for machines without a C compiler.

The same complex interval operations on pairs of real intervals rounded outward (the
helpers of `analyser.numerics.interval`), vectorised over the boxes; Y is numpy's inverse of
the midpoint Jacobian, which may differ from the C code's in the last bits (any Y is sound).
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .interval import _add, _down, _mul, _pow, _recip, _scale, _sqrt, _up, NumpyOps, walk

__all__ = ["krawczyk_numpy"]

_INF = np.inf


def _whole(shape):
    return (np.full(shape, -_INF), np.full(shape, _INF))


def _real(a):
    zero = np.zeros_like(a[0])
    return (a, (zero, zero))


def _isreal(a) -> np.ndarray:
    return (a[1][0] == 0) & (a[1][1] == 0)


def _neg(a):
    return (-a[1], -a[0])


def _pick(mask, a, b):
    """Where mask, the complex interval a, else b."""
    return tuple(tuple(np.where(mask, x, y) for x, y in zip(pa, pb)) for pa, pb in zip(a, b))


def _constant(a) -> bool:
    """An exact real constant (a number node of the tree): scalars with equal bounds."""
    return np.ndim(a[0][0]) == 0 and a[0][0] == a[0][1] and a[1][0] == 0 and a[1][1] == 0


class ComplexNumpyOps:
    """Complex interval operations on ((re_lo, re_hi), (im_lo, im_hi)) pairs of numpy arrays."""

    @staticmethod
    def number(v, exact):
        lo, hi = NumpyOps.number(v, exact)
        return ((lo, hi), (np.float64(0.0), np.float64(0.0)))

    @staticmethod
    def add(a, b):
        return (_add(a[0], b[0]), _add(a[1], b[1]))

    @staticmethod
    def mul(a, b):
        if _constant(a) or _constant(b):  # an exact constant: a scaling, as the C code emits it
            c, other = (float(a[0][0]), b) if _constant(a) else (float(b[0][0]), a)
            return ComplexNumpyOps.scale(c, other)
        ra, rb = _isreal(a), _isreal(b)
        general = (_add(_mul(a[0], b[0]), _neg(_mul(a[1], b[1]))), _add(_mul(a[0], b[1]), _mul(a[1], b[0])))
        left = (_mul(a[0], b[0]), _mul(a[0], b[1]))
        right = (_mul(a[0], b[0]), _mul(a[1], b[0]))
        return _pick(ra & rb, _real(_mul(a[0], b[0])), _pick(ra, left, _pick(rb, right, general)))

    @staticmethod
    def scale(c, a):
        return (_scale(c, a[0]), _scale(c, a[1]))

    @staticmethod
    def pow(a, k):
        real = _real(_pow(a[0], k))
        if k < 0:
            general = _whole(np.shape(a[0][0]))
            general = (general, general)
        else:
            general = _real((np.ones_like(a[0][0]), np.ones_like(a[0][0])))
            for _ in range(k):
                general = ComplexNumpyOps.mul(general, a)
        return _pick(_isreal(a), real, general)

    @staticmethod
    def _real_only(a, value, valid):
        w = _whole(np.shape(a[0][0]))
        return _pick(_isreal(a) & valid, _real(value), (w, w))

    @staticmethod
    def sqrt(a):
        return ComplexNumpyOps._real_only(a, _sqrt(a[0]), a[0][0] >= 0)

    @staticmethod
    def recip(a):
        return ComplexNumpyOps._real_only(a, _recip(a[0]), np.ones_like(a[0][0], dtype=bool))

    @staticmethod
    def func(name, a):
        valid = a[0][0] > 0 if name == "log" else np.ones_like(a[0][0], dtype=bool)
        return ComplexNumpyOps._real_only(a, NumpyOps.func(name, a[0]), valid)


def _evaluate(exprs, env):
    replacements, reduced = sp.cse(list(exprs), optimizations="basic")
    env, memo = dict(env), {}
    for sym, sub in replacements:
        env[sym] = walk(sub, env, memo, ComplexNumpyOps)
    return [walk(e, env, memo, ComplexNumpyOps) for e in reduced]


def _pmul(yr, yi, a):
    """The point yr + i yi (arrays) times the complex interval a."""
    def sc(c, x):
        lo, hi = np.where(c >= 0, c * x[0], c * x[1]), np.where(c >= 0, c * x[1], c * x[0])
        return _down(lo), _up(hi)
    return (_add(sc(yr, a[0]), sc(-yi, a[1])), _add(sc(yr, a[1]), sc(yi, a[0])))


def krawczyk_numpy(equations, unknowns, parameters, zc, zr, plo, phi):
    """`krawczyk` of the C code over N boxes: ok (N,), klo, khi (N, 2m), contraction (N,)."""
    m, n, N = len(unknowns), len(parameters), len(zc)
    with np.errstate(all="ignore"):
        Z = [((_down(zc[:, j] - zr[:, j]), _up(zc[:, j] + zr[:, j])),
              (_down(zc[:, m + j] - zr[:, m + j]), _up(zc[:, m + j] + zr[:, m + j]))) for j in range(m)]
        C = [((zc[:, j], zc[:, j]), (zc[:, m + j], zc[:, m + j])) for j in range(m)]
        D = [((_down(Z[j][0][0] - zc[:, j]), _up(Z[j][0][1] - zc[:, j])),
              (_down(Z[j][1][0] - zc[:, m + j]), _up(Z[j][1][1] - zc[:, m + j]))) for j in range(m)]
        Q = {p: ((plo[:, j], phi[:, j]), (plo[:, n + j], phi[:, n + j])) for j, p in enumerate(parameters)}
        G = _evaluate(equations, {**{u: C[j] for j, u in enumerate(unknowns)}, **Q})
        J = _evaluate([sp.diff(e, u) for e in equations for u in unknowns], {**{u: Z[j] for j, u in enumerate(unknowns)}, **Q})
        G = [tuple(tuple(np.broadcast_to(x, (N,)) for x in part) for part in g) for g in G]
        J = [tuple(tuple(np.broadcast_to(x, (N,)) for x in part) for part in g) for g in J]
        mid = np.array([[0.5 * (g[0][0] + g[0][1]) + 0.5j * (g[1][0] + g[1][1]) for g in J[i * m:(i + 1) * m]]
                        for i in range(m)]).transpose(2, 0, 1)
        good = np.isfinite(mid).all(axis=(1, 2))
        good &= np.abs(np.linalg.det(np.where(good[:, None, None], mid, np.eye(m)))) > 0
        Y = np.linalg.inv(np.where(good[:, None, None], mid, np.eye(m)))
        klo, khi = np.empty((N, 2 * m)), np.empty((N, 2 * m))
        ok = good.copy()
        worst = np.zeros(N)
        for i in range(m):
            yg = _real((np.zeros(N), np.zeros(N)))
            for j in range(m):
                yg = ComplexNumpyOps.add(yg, _pmul(Y[:, i, j].real, Y[:, i, j].imag, G[j]))
            acc = ComplexNumpyOps.add(C[i], (_neg(yg[0]), _neg(yg[1])))
            for k in range(m):
                a = _real((np.full(N, float(i == k)), np.full(N, float(i == k))))
                for j in range(m):
                    p = _pmul(Y[:, i, j].real, Y[:, i, j].imag, J[j * m + k])
                    a = ComplexNumpyOps.add(a, (_neg(p[0]), _neg(p[1])))
                acc = ComplexNumpyOps.add(acc, ComplexNumpyOps.mul(a, D[k]))
            klo[:, i], khi[:, i], klo[:, m + i], khi[:, m + i] = acc[0][0], acc[0][1], acc[1][0], acc[1][1]
            ok &= ((acc[0][0] > Z[i][0][0]) & (acc[0][1] < Z[i][0][1]) & (acc[1][0] > Z[i][1][0])
                   & (acc[1][1] < Z[i][1][1]))
            for part in (0, 1):
                w = (acc[part][1] - acc[part][0]) / (Z[i][part][1] - Z[i][part][0])
                worst = np.where(~(w <= worst), w, worst)
        worst = np.where(good, worst, np.inf)
    return ok, klo, khi, worst
