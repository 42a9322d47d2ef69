"""sympy expressions to casadi graphs, in real arithmetic and in split complex arithmetic.

casadi has no complex numbers (DESIGN.md section 3), so the homotopy's complex system is
built on pairs (real part, imaginary part) of casadi SX expressions. Both walks read the
sympy tree once, node by node; converting F alone and letting casadi differentiate it gives
the smallest graphs.
"""

from __future__ import annotations

from typing import Callable, Mapping

import casadi as ca
import sympy as sp

from ..model.errors import RobotError

__all__ = ["to_casadi", "to_casadi_complex", "Complex"]

_REAL_FUNCS: dict[type, Callable] = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
    sp.asin: ca.asin, sp.acos: ca.acos, sp.atan: ca.atan, sp.sinh: ca.sinh, sp.cosh: ca.cosh,
    sp.tanh: ca.tanh, sp.Abs: ca.fabs,
}


def _number(expr) -> float | None:
    if expr.is_Number or isinstance(expr, sp.NumberSymbol):
        return float(expr)
    return None


def _fold(expr, leaf: Callable, node: Callable):
    """Evaluate a sympy tree bottom up, each distinct node once: ``leaf(e)`` gives the value of a
    number, of I or of a symbol (None for any other node), ``node(e, values of e.args)`` the
    value of the others."""
    cache: dict = {}

    def walk(e):
        if e in cache:
            return cache[e]
        out = leaf(e)
        if out is None:
            out = node(e, [walk(a) for a in e.args])
        cache[e] = out
        return out

    return walk(sp.sympify(expr))


def _arithmetic(e, args):
    """The value of a sum or a product from the values of its terms (None for another node)."""
    if e.is_Add:
        return sum(args[1:], args[0])
    if e.is_Mul:
        out = args[0]
        for v in args[1:]:
            out = out * v
        return out
    return None


def _lookup(env, e):
    if e not in env:
        raise RobotError(f"symbol {e} has no value in this expression")
    return env[e]


def to_casadi(expr: sp.Expr, env: Mapping[sp.Symbol, ca.SX]) -> ca.SX:
    """The casadi SX graph of a real sympy expression, with symbols replaced through ``env``."""
    def leaf(e):
        value = _number(e)
        if value is not None:
            return ca.SX(value)
        return _lookup(env, e) if e.is_Symbol else None

    def node(e, args):
        if e.is_Add or e.is_Mul:
            return _arithmetic(e, args)
        if e.is_Pow:
            p = e.args[1]
            return ca.sqrt(args[0]) if p == sp.Rational(1, 2) else args[0] * args[0] if p == 2 else args[0] ** args[1]
        if isinstance(e, sp.atan2):
            return ca.atan2(args[0], args[1])
        if type(e) in _REAL_FUNCS:
            return _REAL_FUNCS[type(e)](args[0])
        raise RobotError(f"analyser cannot compile {type(e).__name__} in {e}")

    return _fold(expr, leaf, node)


class Complex:
    """A complex casadi expression as a pair (re, im) of SX, with the operations of analytic maps."""

    __slots__ = ("re", "im")

    def __init__(self, re, im=0.0):
        self.re, self.im = ca.SX(re), ca.SX(im)

    def __add__(self, o: "Complex") -> "Complex":
        return Complex(self.re + o.re, self.im + o.im)

    def __mul__(self, o: "Complex") -> "Complex":
        return Complex(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)

    def reciprocal(self) -> "Complex":
        d = self.re * self.re + self.im * self.im
        return Complex(self.re / d, -self.im / d)

    def power(self, k: int) -> "Complex":
        if k < 0:
            return self.reciprocal().power(-k)
        out, base = Complex(1.0), self
        while k:
            if k & 1:
                out = out * base
            k >>= 1
            if k:
                base = base * base
        return out

    def exp(self) -> "Complex":
        r = ca.exp(self.re)
        return Complex(r * ca.cos(self.im), r * ca.sin(self.im))

    def sin(self) -> "Complex":
        return Complex(ca.sin(self.re) * ca.cosh(self.im), ca.cos(self.re) * ca.sinh(self.im))

    def cos(self) -> "Complex":
        return Complex(ca.cos(self.re) * ca.cosh(self.im), -ca.sin(self.re) * ca.sinh(self.im))


_COMPLEX_FUNCS = {sp.sin: Complex.sin, sp.cos: Complex.cos, sp.exp: Complex.exp}


def _complex_leaf(env):
    def leaf(e):
        value = _number(e) if not e.has(sp.I) else None
        if value is not None:
            return Complex(value)
        if e == sp.I:
            return Complex(0.0, 1.0)
        return _lookup(env, e) if e.is_Symbol else None
    return leaf


def to_casadi_complex(expr: sp.Expr, env: Mapping[sp.Symbol, Complex]) -> Complex:
    """The split complex graph of an analytic sympy expression (polynomials, sin, cos, exp).

    Raises
    ------
    RobotError
        For a node that is not analytic everywhere (sqrt, abs, a non-integer power, ...).
    """
    def node(e, args):
        if e.is_Add or e.is_Mul:
            return _arithmetic(e, args)
        if e.is_Pow and e.args[1].is_Integer:
            return args[0].power(int(e.args[1]))
        if type(e) in _COMPLEX_FUNCS:
            return _COMPLEX_FUNCS[type(e)](args[0])
        raise RobotError(f"the direct-kinematics solver needs equations analytic in the joints; "
                         f"{e} is not (use polynomials, sin, cos, exp)")

    return _fold(expr, _complex_leaf(env), node)


def to_casadi_magnitude(expr: sp.Expr, env: Mapping[sp.Symbol, ca.SX],
                        abs_value: Callable[[sp.Expr], ca.SX]) -> ca.SX:
    """The magnitude of a sympy expression: its value with every sum taken as a sum of absolute values.

    The magnitude bounds the absolute value and measures what rounding and truncation errors
    are relative to: for a polynomial it is sum |c_a| |z|^a over its terms, so a residual
    |F| much smaller than the magnitude of F means F vanishes to working precision whatever
    the units or the form of F (squared or unsquared lengths). ``env`` maps each symbol to the
    SX of its absolute value. sin and cos count as 1 (their range); a node that no rule bounds
    (a negative power, another function) counts as its absolute value, ``abs_value(node)``.
    """
    def leaf(e):
        value = _number(e) if not e.has(sp.I) else None
        if value is not None:
            return ca.SX(abs(value))
        if e == sp.I:
            return ca.SX(1.0)
        return _lookup(env, e) if e.is_Symbol else None

    def node(e, args):
        if e.is_Add or e.is_Mul:
            return _arithmetic(e, args)
        if e.is_Pow and e.args[1].is_Rational and e.args[1] > 0:
            p = e.args[1]
            return args[0] ** int(p) if p.is_Integer else args[0] ** float(p)
        if isinstance(e, (sp.sin, sp.cos)):
            return ca.SX(1.0)
        return abs_value(e)

    return _fold(expr, leaf, node)
