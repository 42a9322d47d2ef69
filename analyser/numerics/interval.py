"""Sound interval arithmetic on numpy arrays, driven from sympy trees.

An interval is a pair (lo, hi) of arrays; every operation rounds outward (one ulp for
+, -, *, /, sqrt, which IEEE rounds correctly; four for sin, cos, exp, log, which libm
does not), so enclosures hold in floating point too. `walk` evaluates a sympy tree with
any operation set: `NumpyOps` here, or the C-writing operations of
`analyser.numerics.interval_c`, so that both apply exactly the same operations.
`analyser.numerics.enclosure.IntervalFunction` is what the analysis calls.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from ..model.errors import RobotError

__all__ = ["NumpyOps", "walk", "evaluate_plan", "SUPPORTED_FUNCTIONS"]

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


_FUNCS = {"sin": _sin, "cos": _cos, "exp": _monotone(np.exp),
          "log": _monotone(lambda v: np.log(np.maximum(v, 0.0))), "atan": _monotone(np.arctan)}
SUPPORTED_FUNCTIONS = _SYMPY_FUNCS = {sp.sin: "sin", sp.cos: "cos", sp.exp: "exp", sp.log: "log", sp.atan: "atan"}


class NumpyOps:
    """Interval operations on pairs (lo, hi) of numpy arrays."""

    @staticmethod
    def number(v: float, exact: bool):
        v = np.float64(v)
        return (v, v) if exact else (_down(v), _up(v))

    add, mul, scale, pow, sqrt, recip = (staticmethod(f) for f in (_add, _mul, _scale, _pow, _sqrt, _recip))

    @staticmethod
    def func(name: str, a):
        return _FUNCS[name](a)


def walk(e, env: dict, memo: dict, ops):
    """Evaluate the sympy tree ``e`` with the interval operations ``ops`` (numpy arrays, or C code).

    Every node is evaluated once (``memo``); symbols take their values from ``env``.
    """
    if e in memo:
        return memo[e]
    if e.is_Symbol:
        if e not in env:
            raise RobotError(f"symbol {e} has no interval")
        out = env[e]
    elif e.is_Number or isinstance(e, sp.NumberSymbol):
        # integers and binary floats are exact; 1/3 or pi are not: widen by an ulp
        out = ops.number(float(e), bool(e.is_Integer or e.is_Float))
    elif e.is_Add:
        out = walk(e.args[0], env, memo, ops)
        for a in e.args[1:]:
            out = ops.add(out, walk(a, env, memo, ops))
    elif e.is_Mul:
        coeff, factors = e.as_coeff_mul()
        out = walk(factors[0], env, memo, ops)
        for f in factors[1:]:
            out = ops.mul(out, walk(f, env, memo, ops))
        if coeff != 1:
            out = (ops.scale(float(coeff), out) if (coeff.is_Integer or coeff.is_Float)
                   else ops.mul(out, walk(coeff, env, memo, ops)))
    elif e.is_Pow:
        base, p = e.args
        b = walk(base, env, memo, ops)
        if p.is_Integer:
            out = ops.pow(b, int(p))
        elif p == sp.Rational(1, 2):
            out = ops.sqrt(b)
        elif p == -sp.Rational(1, 2):
            out = ops.recip(ops.sqrt(b))
        else:
            raise RobotError(f"interval evaluation does not support the power {e}")
    elif type(e) in _SYMPY_FUNCS:
        out = ops.func(_SYMPY_FUNCS[type(e)], walk(e.args[0], env, memo, ops))
    else:
        raise RobotError(f"interval evaluation does not support {type(e).__name__} (in {e})")
    memo[e] = out
    return out


def evaluate_plan(plan, symbols, lo, hi):
    """Enclosures (N, m) of the expressions of a cse ``plan`` over the boxes lo, hi (N, k)."""
    replacements, reduced = plan
    env = {s: (lo[:, i], hi[:, i]) for i, s in enumerate(symbols)}
    memo: dict = {}
    for sym, sub in replacements:
        env[sym] = walk(sub, env, memo, NumpyOps)
    values = [walk(e, env, memo, NumpyOps) for e in reduced]
    N = len(lo)
    return (np.stack([np.broadcast_to(v[0], (N,)) for v in values], axis=1),
            np.stack([np.broadcast_to(v[1], (N,)) for v in values], axis=1))
