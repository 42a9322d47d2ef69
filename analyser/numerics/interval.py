"""Sound interval arithmetic on numpy arrays, driven from sympy trees.

An interval is a pair (lo, hi) of arrays; every operation rounds outward (one ulp for
+, -, *, /, sqrt, which IEEE rounds correctly; four for sin, cos, exp, log, atan2, acos and the
other functions of libm, which does not), so enclosures hold in floating point too. `walk`
evaluates a sympy tree with any operation set: `NumpyOps` here, or the C-writing operations of
`analyser.numerics.interval_c`, so that both apply exactly the same operations.
`analyser.numerics.enclosure.IntervalFunction` is what the analysis calls.

What the walk evaluates: sums, products, integer and half-integer powers (and powers of a
positive constant), the functions of `SUPPORTED_FUNCTIONS`, atan2, Min, Max, Piecewise (with
relational conditions, And, Or, Not), and any constant (sqrt(3), pi / 3, acos(1/3)), taken
whole as the double nearest its value, widened by an ulp unless it is exact. `check_supported`
tells, before common-subexpression elimination, what it would refuse.

Conventions: every symbol is real. Outside a function's real domain its argument is clamped
into it (sqrt and half-integer powers of a negative number: 0; acos, asin beyond [-1, 1]:
+-1; log of a negative number: log 0), so an enclosure holds where the expression is real
and the caller treats the rest apart (`analyser.numerics.expression_facts.domain_conditions`). A condition is three-valued on a
box: certainly false (0), undecided (1) or certainly true (2); a Piecewise takes the hull of
the branches it may take on the box. atan2 over a box meeting its branch cut (x < 0, y
changing sign) is [-pi, pi].
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from sympy.core.evalf import PrecisionExhausted
from sympy.functions.elementary.piecewise import ExprCondPair

from ..model.errors import RobotError

__all__ = ["NumpyOps", "walk", "evaluate_plan", "SUPPORTED_FUNCTIONS", "check_supported"]

_INF = np.inf


def _down(a, ulps=1):
    for _ in range(ulps):
        a = np.nextafter(a, -_INF)
    return a


def _up(a, ulps=1):
    for _ in range(ulps):
        a = np.nextafter(a, _INF)
    return a


# Signs first: a sum or product whose operands' signs fix its own keeps that sign through the
# outward rounding (a square plus a square stays >= 0, not -5e-324), so that a reciprocal of
# an interval [0, b] is [1 / b, inf], not the whole line.
def _signed(lo, hi, nonneg, nonpos):
    return np.where(nonneg, np.maximum(lo, 0.0), lo), np.where(nonpos, np.minimum(hi, 0.0), hi)


def _add(a, b):
    return _signed(_down(a[0] + b[0]), _up(a[1] + b[1]), (a[0] >= 0) & (b[0] >= 0), (a[1] <= 0) & (b[1] <= 0))


def _mul(a, b):
    with np.errstate(invalid="ignore"):
        p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    lo = np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))
    hi = np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
    if np.isnan(lo).any() or np.isnan(hi).any():  # 0 * inf: an unbounded factor, an unbounded product
        lo, hi = np.where(np.isnan(lo), -_INF, lo), np.where(np.isnan(hi), _INF, hi)
    pos_a, neg_a, pos_b, neg_b = a[0] >= 0, a[1] <= 0, b[0] >= 0, b[1] <= 0
    return _signed(_down(lo), _up(hi), (pos_a & pos_b) | (neg_a & neg_b), (pos_a & neg_b) | (neg_a & pos_b))


def _scale(c: float, a):
    if c >= 0:
        return _signed(_down(c * a[0]), _up(c * a[1]), a[0] >= 0, a[1] <= 0)
    return _signed(_down(c * a[1]), _up(c * a[0]), a[1] <= 0, a[0] >= 0)


def _recip(a):
    """1 / a: [1 / b, inf] over [0, b] and [-inf, 1 / a] over [a, 0] (where it is defined), the
    whole line where a strictly straddles 0 or is [0, 0]."""
    with np.errstate(divide="ignore"):
        lo, hi = _down(1.0 / a[1]), _up(1.0 / a[0])
    straddle = (a[0] < 0) & (a[1] > 0) | ((a[0] == 0) & (a[1] == 0))
    return (np.where(straddle | (a[1] == 0), -_INF, lo), np.where(straddle | (a[0] == 0), _INF, hi))


def _pow(a, k: int):
    if k == 0:
        return np.ones_like(a[0]), np.ones_like(a[0])
    if k < 0:
        return _pow(_recip(a), -k)
    lo, hi = a[0] ** k, a[1] ** k
    if k % 2:   # odd: the operand's sign is the power's
        return _signed(_down(lo, k), _up(hi, k), a[0] >= 0, a[1] <= 0)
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


def _tan(a):
    """Increasing between its poles pi/2 + k pi: the whole line over a box holding one."""
    pole = ~((a[1] - a[0]) < math.pi) | _contains(a, math.pi / 2, math.pi)
    lo, hi = _down(np.tan(a[0]), 4), _up(np.tan(a[1]), 4)
    return np.where(pole, -_INF, lo), np.where(pole, _INF, hi)


def _cosh(a):
    """Even, least (1) at 0."""
    far = np.maximum(np.abs(a[0]), np.abs(a[1]))
    near = np.where((a[0] <= 0) & (a[1] >= 0), 0.0, np.minimum(np.abs(a[0]), np.abs(a[1])))
    return np.maximum(_down(np.cosh(near), 4), 1.0), _up(np.cosh(far), 4)


def _asin(a):
    """Increasing on [-1, 1]; the argument clamped into it."""
    return _down(np.arcsin(np.clip(a[0], -1.0, 1.0)), 4), _up(np.arcsin(np.clip(a[1], -1.0, 1.0)), 4)


def _acos(a):
    """Decreasing on [-1, 1], into [0, pi]; the argument clamped into [-1, 1]."""
    return np.maximum(_down(np.arccos(np.clip(a[1], -1.0, 1.0)), 4), 0.0), _up(np.arccos(np.clip(a[0], -1.0, 1.0)), 4)


def _abs(a):
    lo = np.where(a[0] >= 0, a[0], np.where(a[1] <= 0, -a[1], 0.0))
    hi = np.where(a[0] >= 0, a[1], np.where(a[1] <= 0, -a[0], np.maximum(-a[0], a[1])))
    return lo, hi


def _step(f):
    """A non-decreasing step function (sign, Heaviside): exact at both ends."""
    return lambda a: (f(a[0]), f(a[1]))


def _monotone(f, ulps=4):
    def op(a):
        with np.errstate(invalid="ignore", divide="ignore"):
            return _down(f(a[0]), ulps), _up(f(a[1]), ulps)
    return op


def _atan2(y, x):
    """atan2(y, x) in (-pi, pi]: over a box that holds the origin or meets the branch cut
    (x < 0, y < 0 <= y_hi) the whole [-pi, pi], else the hull of its corners (the box lies in a
    half plane through the origin, where the angle is continuous and extreme at corners)."""
    yl, yh = np.where(y[0] == 0, 0.0, y[0]), np.where(y[1] == 0, 0.0, y[1])  # -0.0 would give -pi on the cut
    c = [np.arctan2(v, u) for v in (yl, yh) for u in (x[0], x[1])]
    lo = np.minimum(np.minimum(c[0], c[1]), np.minimum(c[2], c[3]))
    hi = np.maximum(np.maximum(c[0], c[1]), np.maximum(c[2], c[3]))
    whole = (((x[0] < 0) & (y[0] < 0) & (y[1] >= 0))
             | ((x[0] <= 0) & (x[1] >= 0) & (y[0] <= 0) & (y[1] >= 0)))
    return np.where(whole, _down(-math.pi), _down(lo, 4)), np.where(whole, _up(math.pi), _up(hi, 4))


def _piecewise(branches):
    """The hull of the branches (value, condition) a box may take: those after no certainly true
    condition whose own condition is not certainly false; the whole line if none (or a NaN)."""
    lo, hi, open_ = _INF, -_INF, True
    for v, c in branches:
        take = open_ & (c != 0)
        bad = np.isnan(v[0]) | np.isnan(v[1])
        lo = np.where(take, np.minimum(lo, np.where(bad, -_INF, v[0])), lo)
        hi = np.where(take, np.maximum(hi, np.where(bad, _INF, v[1])), hi)
        open_ = open_ & (c != 2)
    ok = lo <= hi
    return np.where(ok, lo, -_INF), np.where(ok, hi, _INF)


def _compare(op: str, a, b):
    """The three-valued truth (0 false, 1 undecided, 2 true) of ``a op b`` over the box."""
    if op in ("<", "<="):
        op, a, b = op.replace("<", ">"), b, a
    if op == ">":
        yes, no = a[0] > b[1], a[1] <= b[0]
    elif op == ">=":
        yes, no = a[0] >= b[1], a[1] < b[0]
    else:
        yes, no = (a[0] == a[1]) & (b[0] == b[1]) & (a[0] == b[0]), (a[1] < b[0]) | (b[1] < a[0])
        if op == "!=":
            yes, no = no, yes
    return np.where(yes, 2, np.where(no, 0, 1))


def _exp(a):
    lo, hi = _monotone(np.exp)(a)
    return np.where(lo < 0, 0.0, lo), hi   # positive: its rounding down stops at 0 (NaN stays NaN)


_FUNCS = {"sin": _sin, "cos": _cos, "tan": _tan, "exp": _exp,
          "log": _monotone(lambda v: np.log(np.maximum(v, 0.0))), "atan": _monotone(np.arctan),
          "asin": _asin, "acos": _acos, "sinh": _monotone(np.sinh), "cosh": _cosh, "tanh": _monotone(np.tanh),
          "abs": _abs, "sign": _step(np.sign), "heaviside": _step(lambda v: np.heaviside(v, 0.5))}
# the functions of one argument, by the name of their operation (NumpyOps.func, I_<name> in C)
SUPPORTED_FUNCTIONS = _SYMPY_FUNCS = {
    sp.sin: "sin", sp.cos: "cos", sp.tan: "tan", sp.exp: "exp", sp.log: "log", sp.atan: "atan", sp.asin: "asin",
    sp.acos: "acos", sp.sinh: "sinh", sp.cosh: "cosh", sp.tanh: "tanh", sp.Abs: "abs", sp.sign: "sign",
    sp.Heaviside: "heaviside"}
_RELATIONS = {">", ">=", "<", "<=", "==", "!="}


class NumpyOps:
    """Interval operations on pairs (lo, hi) of numpy arrays; truth values are arrays of 0, 1, 2."""

    @staticmethod
    def number(v: float, exact: bool):
        v = np.float64(v)
        return (v, v) if exact else (_down(v), _up(v))

    add, mul, scale, pow, sqrt, recip, atan2, piecewise, compare = (
        staticmethod(f) for f in (_add, _mul, _scale, _pow, _sqrt, _recip, _atan2, _piecewise, _compare))

    @staticmethod
    def func(name: str, a):
        with np.errstate(invalid="ignore", over="ignore"):
            return _FUNCS[name](a)

    @staticmethod
    def min(a, b):
        return np.minimum(a[0], b[0]), np.minimum(a[1], b[1])

    @staticmethod
    def max(a, b):
        return np.maximum(a[0], b[0]), np.maximum(a[1], b[1])

    @staticmethod
    def truth(v: int):
        return v

    @staticmethod
    def both(a, b):
        return np.minimum(a, b)

    @staticmethod
    def either(a, b):
        return np.maximum(a, b)

    @staticmethod
    def negate(a):
        return 2 - a


# --- what the walk evaluates ------------------------------------------------------------

def _half_integer(p) -> int | None:
    """2 p for an exponent p that is an integer or half an odd one (2, 1/2, -3/2, 0.5), else None."""
    if p.is_Integer:
        return 2 * int(p)
    if p.is_Rational and p.q == 2:
        return int(p.p)
    if p.is_Float:
        t = 2 * float(p)
        if t.is_integer() and abs(t) < 2**31:
            return int(t)
    return None


def _real_constant(e) -> tuple[float, bool] | None:
    """(the double nearest the value of e, whether it is e exactly) for a real constant node
    (2, 0.1, 1/3, sqrt(3), pi/2, acos(1/3)); None for another node, a constant that is not real,
    or one sympy cannot tell from 0 (those are evaluated node by node)."""
    if not isinstance(e, sp.Expr) or not e.is_number:
        return None
    if e.is_Rational or e.is_Float:
        try:
            f = float(e)
        except OverflowError:
            return None
        return (f, sp.Rational(f) == sp.Rational(e)) if math.isfinite(f) else None
    if isinstance(e, sp.NumberSymbol):
        return float(e), False
    try:
        re, im = e.evalf(30, strict=True).as_real_imag()
    except (PrecisionExhausted, TypeError, ValueError):
        return None
    if im != 0 or not re.is_Float:
        return None
    f = float(re)
    return (f, False) if math.isfinite(f) else None


def _constant(e, memo):
    """`_real_constant` of e, kept in ``memo`` (under a key of its own): a walk asks it of every node."""
    known = memo.setdefault(_constant, {})
    if e not in known:
        known[e] = _real_constant(e) if not e.is_Atom or e.is_Number or isinstance(e, sp.NumberSymbol) else None
    return known[e]


def _positive_constant(e) -> bool:
    c = _real_constant(e)
    return c is not None and c[0] > 0


def _unsupported(e) -> str | None:
    """What the walk cannot evaluate about the node e itself (its arguments aside), or None."""
    if (e.is_Symbol or e.is_Add or e.is_Mul or (type(e) in _SYMPY_FUNCS and type(e) is not sp.Heaviside)
            or isinstance(e, (sp.atan2, sp.Min, sp.Max, sp.Piecewise, ExprCondPair, sp.And, sp.Or, sp.Not))
            or e is sp.true or e is sp.false or (e.is_Relational and e.rel_op in _RELATIONS)
            or _real_constant(e) is not None):
        return None
    if isinstance(e, sp.Heaviside):
        h0 = e.args[1] if len(e.args) > 1 else sp.S.Half
        return None if h0.is_number and float(h0) == 0.5 else f"Heaviside with H(0) = {h0}"
    if e.is_Pow:
        return None if _half_integer(e.exp) is not None or _positive_constant(e.base) else f"the power {e}"
    if e is sp.I:
        return "the imaginary unit I (a complex value)"
    if e.is_Number or isinstance(e, sp.NumberSymbol):
        return f"the value {e}"
    return type(e).__name__


def check_supported(exprs) -> None:
    """Raise RobotError naming the first node of ``exprs`` that `walk` cannot evaluate and the
    expression as written: run it on the expressions before common-subexpression elimination,
    so that no temporary of cse shows in the message."""
    for e in exprs:
        e = sp.sympify(e)
        stack, seen = [e], set()
        while stack:
            node = stack.pop()
            if node in seen:
                continue
            seen.add(node)
            why = _unsupported(node)
            if why is not None:
                raise RobotError(f"interval evaluation does not support {why} (in {e})")
            if _real_constant(node) is None:  # a real constant is taken whole
                stack.extend(node.args)


def walk(e, env: dict, memo: dict, ops):
    """Evaluate the sympy tree ``e`` with the interval operations ``ops`` (numpy arrays, or C code).

    Every node is evaluated once (``memo``); symbols take their values from ``env`` (a cse
    temporary may stand for a condition: its value is then a truth value).
    """
    if e in memo:
        return memo[e]
    if e.is_Symbol:
        if e not in env:
            raise RobotError(f"symbol {e} has no interval")
        out = env[e]
    elif (c := _constant(e, memo)) is not None:
        out = ops.number(*c)
    elif e.is_Add:
        out = walk(e.args[0], env, memo, ops)
        for a in e.args[1:]:
            out = ops.add(out, walk(a, env, memo, ops))
    elif e.is_Mul:
        coeff, factors = e.as_coeff_mul(rational=False)   # a Float coefficient too: a scaling
        out = walk(factors[0], env, memo, ops)
        for f in factors[1:]:
            out = ops.mul(out, walk(f, env, memo, ops))
        if coeff != 1:
            exact = _constant(coeff, memo)
            out = (ops.scale(exact[0], out) if exact is not None and exact[1]
                   else ops.mul(out, walk(coeff, env, memo, ops)))
    elif e.is_Pow:
        out = _power(e, env, memo, ops)
    elif type(e) in _SYMPY_FUNCS and _unsupported(e) is None:
        out = ops.func(_SYMPY_FUNCS[type(e)], walk(e.args[0], env, memo, ops))
    elif isinstance(e, sp.atan2):
        out = ops.atan2(walk(e.args[0], env, memo, ops), walk(e.args[1], env, memo, ops))
    elif isinstance(e, (sp.Min, sp.Max, sp.And, sp.Or)):   # folds over their arguments
        combine = {sp.Min: ops.min, sp.Max: ops.max, sp.And: ops.both, sp.Or: ops.either}[type(e)]
        out = walk(e.args[0], env, memo, ops)
        for a in e.args[1:]:
            out = combine(out, walk(a, env, memo, ops))
    elif isinstance(e, sp.Piecewise):
        out = ops.piecewise([(walk(p.expr, env, memo, ops), walk(p.cond, env, memo, ops)) for p in e.args])
    elif e.is_Relational and e.rel_op in _RELATIONS:
        out = ops.compare(e.rel_op, walk(e.lhs, env, memo, ops), walk(e.rhs, env, memo, ops))
    elif isinstance(e, sp.Not):
        out = ops.negate(walk(e.args[0], env, memo, ops))
    elif e is sp.true or e is sp.false:
        out = ops.truth(2 if e is sp.true else 0)
    else:
        raise RobotError(f"interval evaluation does not support {_unsupported(e) or type(e).__name__} (in {e})")
    memo[e] = out
    return out


def _power(e, env, memo, ops):
    """b**p: an integer or half-integer p from powers and square roots; a positive constant b
    as exp(p log b)."""
    base, p = e.args
    k = _half_integer(p)
    if k is not None:
        b = walk(base, env, memo, ops)
        if k % 2 == 0:
            return ops.pow(b, k // 2)
        if k == 1:
            return ops.sqrt(b)
        if k == -1:
            return ops.recip(ops.sqrt(b))
        return ops.pow(ops.sqrt(b), k)
    if _positive_constant(base):
        return ops.func("exp", ops.mul(walk(p, env, memo, ops), walk(sp.log(base), env, memo, ops)))
    raise RobotError(f"interval evaluation does not support the power {e}")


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


# --- where expressions are real, and where the centred form holds ------------------------
