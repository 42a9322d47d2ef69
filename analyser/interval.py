"""Sound interval evaluation of sympy expressions over many boxes at once.

`IntervalFunction(exprs, symbols)` reads the (common-subexpression-eliminated) sympy trees
once; calling it on boxes lo, hi of shape (N, k) returns enclosures lo, hi of shape (N, m):
for every point of each box, each expression's value lies in its enclosure. Every
operation rounds outward (one ulp for +, -, *, /, sqrt, which IEEE rounds correctly; four
for sin, cos, exp, log, which libm does not), so the enclosures hold in floating point too.

`mean_value=True` adds the centred (mean-value) form f(c) + grad f(box) . (box - c),
intersected with the natural enclosure: its overestimation shrinks quadratically with the
box, which keeps the band of undecided cells along a surface thin.

Examples
--------
>>> x, y = sp.symbols("x y")
>>> f = IntervalFunction([x * y - x], [x, y])
>>> f(np.array([[0.0, 1.0]]), np.array([[1.0, 2.0]]))   # x in [0, 1], y in [1, 2]
(array([[-0...]]), array([[1...]]))
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .errors import RobotError

__all__ = ["IntervalFunction"]

_INF = np.inf


def _down(a, ulps=1):
    for _ in range(ulps):
        a = np.nextafter(a, -_INF)
    return a


def _up(a, ulps=1):
    for _ in range(ulps):
        a = np.nextafter(a, _INF)
    return a


def _add(a, b):
    return _down(a[0] + b[0]), _up(a[1] + b[1])


def _mul(a, b):
    with np.errstate(invalid="ignore"):
        p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    lo = np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))
    hi = np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
    if np.isnan(lo).any() or np.isnan(hi).any():  # 0 * inf: an unbounded factor, an unbounded product
        lo, hi = np.where(np.isnan(lo), -_INF, lo), np.where(np.isnan(hi), _INF, hi)
    return _down(lo), _up(hi)


def _scale(c: float, a):
    if c >= 0:
        return _down(c * a[0]), _up(c * a[1])
    return _down(c * a[1]), _up(c * a[0])


def _recip(a):
    straddle = (a[0] <= 0) & (a[1] >= 0)
    with np.errstate(divide="ignore"):
        lo, hi = _down(1.0 / a[1]), _up(1.0 / a[0])
    return np.where(straddle, -_INF, lo), np.where(straddle, _INF, hi)


def _pow(a, k: int):
    if k == 0:
        return np.ones_like(a[0]), np.ones_like(a[0])
    if k < 0:
        return _pow(_recip(a), -k)
    lo, hi = a[0] ** k, a[1] ** k
    if k % 2:
        return _down(lo, k), _up(hi, k)
    m = np.maximum(lo, hi)
    low = np.where((a[0] <= 0) & (a[1] >= 0), 0.0, np.minimum(lo, hi))
    return np.maximum(_down(low, k), 0.0), _up(m, k)


def _sqrt(a):
    return np.maximum(_down(np.sqrt(np.maximum(a[0], 0.0))), 0.0), _up(np.sqrt(np.maximum(a[1], 0.0)))


def _contains(a, point: float, period: float):
    """Whether [a0, a1] contains point + k * period for some integer k (generously)."""
    k = np.ceil((a[0] - point) / period - 1e-12)
    return point + k * period <= a[1] + 1e-12 * (1 + np.abs(a[1]))


def _sin(a):
    lo, hi = np.sin(a[0]), np.sin(a[1])
    low, high = np.minimum(lo, hi), np.maximum(lo, hi)
    wide = (a[1] - a[0]) >= 2 * math.pi
    high = np.where(_contains(a, math.pi / 2, 2 * math.pi) | wide, 1.0, high)
    low = np.where(_contains(a, -math.pi / 2, 2 * math.pi) | wide, -1.0, low)
    return np.maximum(_down(low, 4), -1.0), np.minimum(_up(high, 4), 1.0)


def _cos(a):
    lo, hi = np.cos(a[0]), np.cos(a[1])
    low, high = np.minimum(lo, hi), np.maximum(lo, hi)
    wide = (a[1] - a[0]) >= 2 * math.pi
    high = np.where(_contains(a, 0.0, 2 * math.pi) | wide, 1.0, high)
    low = np.where(_contains(a, math.pi, 2 * math.pi) | wide, -1.0, low)
    return np.maximum(_down(low, 4), -1.0), np.minimum(_up(high, 4), 1.0)


def _monotone(f, ulps=4):
    def op(a):
        with np.errstate(invalid="ignore", divide="ignore"):
            return _down(f(a[0]), ulps), _up(f(a[1]), ulps)
    return op


_FUNCS = {sp.sin: _sin, sp.cos: _cos, sp.exp: _monotone(np.exp),
          sp.log: _monotone(lambda v: np.log(np.maximum(v, 0.0))), sp.atan: _monotone(np.arctan)}


class IntervalFunction:
    """Enclosures of ``exprs`` over boxes of ``symbols``: call with lo, hi of shape (N, k)."""

    def __init__(self, exprs, symbols, mean_value: bool = False):
        self.symbols = tuple(symbols)
        self.exprs = tuple(sp.sympify(e) for e in exprs)
        self._replacements, self._reduced = sp.cse(self.exprs, optimizations="basic")
        self.mean_value = mean_value
        if mean_value:
            grads = [[sp.diff(e, s) for s in self.symbols] for e in self.exprs]
            self._grad = IntervalFunction([g for row in grads for g in row], self.symbols)
        for e in self.exprs:
            self._check(e)

    def _check(self, e):
        for node in sp.preorder_traversal(e):
            if node.is_Function and type(node) not in _FUNCS:
                raise RobotError(f"interval evaluation does not support {type(node).__name__} (in {e})")

    CHUNK = 8192  # boxes per pass: the temporaries stay in cache

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        if len(lo) > self.CHUNK:
            parts = [self(lo[i:i + self.CHUNK], hi[i:i + self.CHUNK]) for i in range(0, len(lo), self.CHUNK)]
            return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # infinities are valid bounds
            out_lo, out_hi = self._natural(lo, hi)
            if not self.mean_value:
                return out_lo, out_hi
            mlo, mhi = self._centred(lo, hi)
            out_lo, out_hi = np.maximum(out_lo, mlo), np.minimum(out_hi, mhi)
        return out_lo, out_hi

    def _natural(self, lo, hi):
        env = {s: (lo[:, i], hi[:, i]) for i, s in enumerate(self.symbols)}
        memo: dict = {}
        for sym, sub in self._replacements:
            env[sym] = self._walk(sub, env, memo)
        values = [self._walk(e, env, memo) for e in self._reduced]
        N = len(lo)
        return (np.stack([np.broadcast_to(v[0], (N,)) for v in values], axis=1),
                np.stack([np.broadcast_to(v[1], (N,)) for v in values], axis=1))

    def _centred(self, lo, hi):
        c = (lo + hi) / 2
        f_lo, f_hi = self._natural(c, c)
        g_lo, g_hi = self._grad(lo, hi)
        k = len(self.symbols)
        d = (_down(lo - c), _up(hi - c))
        for j in range(len(self.exprs)):
            for i in range(k):
                t = _mul((g_lo[:, j * k + i], g_hi[:, j * k + i]), (d[0][:, i], d[1][:, i]))
                f_lo[:, j], f_hi[:, j] = _add((f_lo[:, j], f_hi[:, j]), t)
        return f_lo, f_hi

    def _walk(self, e, env, memo):
        if e in memo:
            return memo[e]
        if e.is_Symbol:
            if e not in env:
                raise RobotError(f"symbol {e} has no interval")
            out = env[e]
        elif e.is_Number or isinstance(e, sp.NumberSymbol):
            v = np.float64(float(e))
            # integers and binary floats are exact; 1/3 or pi are not: widen by an ulp
            out = (v, v) if (e.is_Integer or e.is_Float) else (_down(v), _up(v))
        elif e.is_Add:
            out = self._walk(e.args[0], env, memo)
            for a in e.args[1:]:
                out = _add(out, self._walk(a, env, memo))
        elif e.is_Mul:
            coeff, factors = e.as_coeff_mul()
            out = self._walk(factors[0], env, memo)
            for f in factors[1:]:
                out = _mul(out, self._walk(f, env, memo))
            if coeff != 1:
                out = (_scale(float(coeff), out) if (coeff.is_Integer or coeff.is_Float)
                       else _mul(out, self._walk(coeff, env, memo)))
        elif e.is_Pow:
            base, p = e.args
            b = self._walk(base, env, memo)
            if p.is_Integer:
                out = _pow(b, int(p))
            elif p == sp.Rational(1, 2):
                out = _sqrt(b)
            elif p == -sp.Rational(1, 2):
                out = _recip(_sqrt(b))
            else:
                raise RobotError(f"interval evaluation does not support the power {e}")
        elif type(e) in _FUNCS:
            out = _FUNCS[type(e)](self._walk(e.args[0], env, memo))
        else:
            raise RobotError(f"interval evaluation does not support {type(e).__name__} (in {e})")
        memo[e] = out
        return out
