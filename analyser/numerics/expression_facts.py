"""What an expression's structure says, before any evaluation: where it is real, whether it may jump.

- `domain_conditions(exprs)`: expressions c_j >= 0 exactly where every expression is real (the
  radicands of square roots, 1 - a^2 for acos(a) and asin(a), the argument of log): where
  an IKM branch is defined, so where a leg can reach.
- `centred_form_applies(exprs)`: per expression, False where it may jump (a bare atan2 at its cut,
  Piecewise, sign): the mean-value form assumes continuity and would then be unsound.
- `untangled(expr)`: an angle wrapped as atan2(sin(E), cos(E)) rewritten with sin E and cos E
  algebraic, for the interval evaluation (an enclosure of E across its own atan2's cut is the
  whole turn).
"""

from __future__ import annotations

import sympy as sp

from .interval import _half_integer

__all__ = ["domain_conditions", "centred_form_applies", "untangled"]


def _nonnegative(e) -> bool:
    """Whether e >= 0 wherever it is real, the symbols real: from its structure (even powers,
    square roots, Abs, exp, positive constants, and sums and products of these), then sympy's
    assumptions as a cheap last try."""
    if e.is_number:
        return bool(e.is_nonnegative)
    if e.is_Add or e.is_Mul:
        if all(_nonnegative(a) for a in e.args):
            return True
    elif e.is_Pow:
        k = _half_integer(e.exp)
        if k is None and e.exp.is_number or k is not None and (k % 4 == 0 or k % 2) or _nonnegative(e.base):
            return True  # a principal root (nonnegative where real), an even power, a power of a nonnegative
    elif isinstance(e, (sp.Abs, sp.exp, sp.cosh, sp.acos)):
        return True
    return bool(e.is_nonnegative)


def domain_conditions(exprs) -> tuple[sp.Expr, ...]:
    """Expressions c_j of the same symbols such that all ``exprs`` are real exactly where every
    c_j >= 0 (the symbols real): the radicands of square roots and of other non-integer powers,
    1 - a**2 for acos(a) and asin(a), the argument of log (log 0 = -inf counts as real, as the
    interval's log takes it). One met only in a branch of a
    Piecewise counts only where that branch is taken: Piecewise((c, taken), (1, True)).
    Radicands that are nonnegative by their form (sums of squares, positive constants) are
    left out; an expression holding the imaginary unit gives the condition -1."""
    out: dict = {}
    stack, seen = [(sp.sympify(e), sp.true) for e in reversed(list(exprs))], set()
    while stack:
        e, guard = stack.pop()
        if (e, guard) in seen:
            continue
        seen.add((e, guard))
        c, k = None, _half_integer(e.exp) if e.is_Pow else None
        if e is sp.I:
            c = sp.S.NegativeOne
        elif e.is_Pow and (k is None or k % 2):   # not an integer power
            c = e.base
        elif isinstance(e, (sp.asin, sp.acos)):
            c = 1 - e.args[0] ** 2
        elif isinstance(e, sp.log):
            c = e.args[0]
        if c is not None and not _nonnegative(c):
            out.setdefault(c if guard is sp.true else sp.Piecewise((c, guard), (1, True)), None)
        if isinstance(e, sp.Piecewise):
            reached, todo = guard, []
            for p in e.args:
                todo += [(p.cond, reached), (p.expr, sp.And(reached, p.cond))]
                reached = sp.And(reached, sp.Not(p.cond))
            stack.extend(reversed(todo))
        else:
            stack.extend((a, guard) for a in reversed(e.args))
    return tuple(out)


def _jumps(e, memo) -> int:
    """0 where e is continuous (where defined), 1 where it jumps by multiples of 2 pi only (atan2,
    sums and integer multiples of it), 2 where it may jump otherwise (Piecewise, sign, Heaviside,
    a function of a jump); -1 for a constant. Abs of an argument not known to be real counts as
    2 (sympy's derivative of it holds re, im and unevaluated derivatives)."""
    if e in memo:
        return memo[e]
    if e.is_Atom:
        out = 0 if e.is_Symbol else -1
    else:
        kinds = [_jumps(a, memo) for a in e.args]
        inner = max(kinds)
        if inner < 0 and isinstance(e, sp.Expr):
            out = -1
        elif isinstance(e, sp.Piecewise):
            out = 2
        elif isinstance(e, sp.atan2):
            out = 1 if inner <= 0 else 2
        elif e.is_Add:
            out = inner
        elif e.is_Mul:
            coeff, factors = e.as_coeff_mul()
            out = inner if inner <= 0 or (coeff.is_Integer and len(factors) == 1) else 2
        elif isinstance(e, (sp.sin, sp.cos, sp.tan)):
            out = 0 if inner == 1 else inner
        elif isinstance(e, (sp.sign, sp.Heaviside)) or (isinstance(e, sp.Abs) and not e.args[0].is_extended_real):
            out = 2
        else:
            out = 0 if inner <= 0 else 2
    memo[e] = out
    return out


def centred_form_applies(exprs) -> tuple[bool, ...]:
    """Per expression, whether the centred form f(c) + grad f(box) . (box - c) encloses it: it must
    be continuous (atan2 is not across its branch cut, unless only its sine, cosine or tangent
    is taken; a Piecewise may jump at its switches; sign, Heaviside do) and its gradient made of
    functions the walk evaluates."""
    memo: dict = {}
    return tuple(_jumps(sp.sympify(e), memo) <= 0 for e in exprs)


def _wrapped_angle(e):
    """E where e is atan2(sin(E), cos(E)) (sympy may have written sin(E) as -sin(-E)), else None."""
    y, x = e.args
    if not isinstance(x, sp.cos):
        return None
    for E in (x.args[0], -x.args[0]):
        if sp.sin(E) == y and sp.cos(E) == x:
            return E
    return None


def untangled(e):
    """``e`` with every atan2(sin(E), cos(E)) (an angle wrapped into the turn about 0: the form a
    user writes to keep a branch m + that of E = g - m within stops about m) written atan2(S, C),
    S and C sin E and cos E expanded, where the atan2, acos and asin inside E become algebraic
    (sin(atan2(y, x)) = y / sqrt(x^2 + y^2), sin(acos u) = sqrt(1 - u^2)). The same value wherever
    E is defined, and continuous where E's own atan2 jumps by 2 pi: an interval enclosure of E
    over a box across that jump is the whole turn, whose sine and cosine are [-1, 1] (a five-bar
    with stops, so written, had its W cut along those curves into five aspects)."""
    e = sp.sympify(e)
    if not e.has(sp.atan2):
        return e

    def rule(a):
        E = _wrapped_angle(a)
        if E is None or not E.has(sp.atan2, sp.acos, sp.asin):
            return a
        return sp.atan2(sp.expand_trig(sp.sin(E)), sp.expand_trig(sp.cos(E)))
    return e.replace(lambda a: isinstance(a, sp.atan2), rule)
