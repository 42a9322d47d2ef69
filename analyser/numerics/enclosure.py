"""Sound enclosures of sympy expressions over many boxes at once: `IntervalFunction`.

`IntervalFunction(exprs, symbols)` reads the (common-subexpression-eliminated) sympy trees
once; calling it on boxes lo, hi of shape (N, k) returns enclosures lo, hi of shape (N, m):
for every point of each box, each expression's value lies in its enclosure. The
enclosures are computed by compiled C (`analyser.numerics.interval_c`) where a compiler is
found, else by numpy (`analyser.numerics.interval`); both apply the same operations with
the same outward rounding.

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

import hashlib
from functools import cached_property

import numpy as np
import sympy as sp

from .expression_facts import centred_form_applies, untangled
from .interval import _add, _down, _mul, _up, check_supported, evaluate_plan
from .interval_c import compile_intervals

__all__ = ["IntervalFunction"]

LARGE_GRADIENTS = 10_000  # operations in all the gradients: above, cse without preprocessing


class IntervalFunction:
    """Enclosures of ``exprs`` over boxes of ``symbols``: call with lo, hi of shape (N, k).

    ``backend`` says which evaluates ("c" or "numpy"); ``compiled=False`` forces numpy.
    ``mean_value`` is dropped for the expressions that may jump (`expression_facts.centred_form_applies`):
    ``centred[j]`` says whether output j has it.
    ``key`` (the generator's version, the expressions' role), with a hash of the expressions
    themselves (`content_key`), lets a cached compiled library be loaded without the symbolic
    work of writing its source, and be shared by whatever builds the same expressions (a
    robot's working modes, where their functions coincide).
    """

    CHUNK = 8192  # boxes per numpy pass: the temporaries stay in cache

    def __init__(self, exprs, symbols, mean_value: bool = False, compiled: bool = True, key: str | None = None):
        self.symbols = tuple(symbols)
        written = tuple(sp.sympify(e) for e in exprs)
        check_supported(written)  # on the expressions as written, before cse names their parts
        self.exprs = tuple(untangled(e) for e in written)   # (an angle wrapped by atan2(sin, cos): algebraic)
        # the centred form holds for continuous expressions only (atan2 across its cut, a Piecewise
        # at a switch jump): those that may jump keep the natural form alone, the others gain it
        self.centred = centred_form_applies(self.exprs) if mean_value else (False,) * len(self.exprs)
        self.mean_value = any(self.centred)
        self._c = compile_intervals(self, None if key is None else f"{key}-{self.content_key()}") if compiled else None
        self.backend = "numpy" if self._c is None else "c"

    def content_key(self) -> str:
        """A hash of what the compiled code computes: the expressions with each input replaced by a
        placeholder named after its position (with its assumptions: a Dummy input's
        process-dependent index does not enter, and two inputs of one name stay apart), and which
        outputs have the centred form. (Every free symbol is an input: a function with another
        is refused when its code is written.)"""
        inputs = {s: sp.Symbol(f"_input{k}", **s.assumptions0) for k, s in enumerate(self.symbols)}
        exprs = tuple(e.xreplace(inputs) for e in self.exprs)
        return hashlib.sha256(f"{sp.srepr(exprs)} {self.centred}".encode()).hexdigest()[:20]

    @property
    def n_out(self) -> int:
        return len(self.exprs)

    @cached_property
    def gradients(self) -> tuple:
        """d expr_j / d symbol_i, row-major (j, i), for the outputs with the centred form."""
        return tuple(sp.diff(e, s) for e, c in zip(self.exprs, self.centred) if c for s in self.symbols)

    @cached_property
    def plan(self):
        """The common-subexpression-eliminated expressions: (replacements, reduced)."""
        return sp.cse(self.exprs, optimizations="basic")

    @cached_property
    def joint_plan(self):
        """The expressions and their gradients in one cse plan, so that the gradients reuse the
        expressions' parts (the 3-RRR's singular enclosure: 801 operations in two plans, 646 in
        one); without sympy's preprocessing (factor_terms) where the gradients are large, as the
        3-RRR's and the five-bar's (10 of the 3-RRR's 11 s of set-up went there). The centres
        are evaluated with `plan`, which holds no gradient."""
        if not self.mean_value:
            return None
        large = sum(sp.count_ops(g) for g in self.gradients) > LARGE_GRADIENTS
        return sp.cse([*self.exprs, *self.gradients], optimizations=None if large else "basic")

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._enclose(lo, hi, derivatives=False)

    def derivatives(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, ...]:
        """The enclosures (lo, hi) as `__call__` gives them, then, for the outputs with the
        centred form (``centred``), their values at the boxes' centres (N, mc) and their
        gradients over the boxes (N, mc, k), each as a (lo, hi) pair: six arrays."""
        if not self.mean_value:
            raise ValueError("derivatives need the centred form (mean_value=True)")
        return self._enclose(lo, hi, derivatives=True)

    def _enclose(self, lo, hi, derivatives: bool) -> tuple[np.ndarray, ...]:
        lo = np.ascontiguousarray(lo, dtype=float)
        hi = np.ascontiguousarray(hi, dtype=float)
        if self._c is not None:
            return self._c(lo, hi, derivatives=derivatives)
        if len(lo) > self.CHUNK:
            parts = [self._enclose(lo[i:i + self.CHUNK], hi[i:i + self.CHUNK], derivatives)
                     for i in range(0, len(lo), self.CHUNK)]
            return tuple(np.concatenate(arrays) for arrays in zip(*parts))
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # infinities are valid bounds
            if not self.mean_value:
                return evaluate_plan(self.plan, self.symbols, lo, hi)
            (out_lo, out_hi), (mlo, mhi), centre, grads = self._centred(lo, hi)
        # fmax, fmin as the C code: a NaN bound of one form (a centre where the expression is
        # not real) leaves the other's
        bounds = np.fmax(out_lo, mlo), np.fmin(out_hi, mhi)
        if not derivatives:
            return bounds
        rows = np.flatnonzero(self.centred)
        shape = (len(lo), len(rows), len(self.symbols))
        return (*bounds, centre[0][:, rows], centre[1][:, rows], grads[0].reshape(shape), grads[1].reshape(shape))

    def _centred(self, lo, hi):
        """The natural enclosures, the centred form's bounds, the values at the centres and the
        gradients' enclosures."""
        c = (lo + hi) / 2
        f_lo, f_hi = evaluate_plan(self.plan, self.symbols, c, c)
        m = len(self.exprs)
        b_lo, b_hi = evaluate_plan(self.joint_plan, self.symbols, lo, hi)
        natural = b_lo[:, :m], b_hi[:, :m]
        g_lo, g_hi = b_lo[:, m:], b_hi[:, m:]
        centre = (f_lo.copy(), f_hi.copy())
        k = len(self.symbols)
        d = (_down(lo - c), _up(hi - c))
        rows = [j for j, centred in enumerate(self.centred) if centred]
        for j in set(range(len(self.exprs))) - set(rows):  # no centred form: no bound from it
            f_lo[:, j], f_hi[:, j] = -np.inf, np.inf
        for row, j in enumerate(rows):
            for i in range(k):
                t = _mul((g_lo[:, row * k + i], g_hi[:, row * k + i]), (d[0][:, i], d[1][:, i]))
                f_lo[:, j], f_hi[:, j] = _add((f_lo[:, j], f_hi[:, j]), t)
        return natural, (f_lo, f_hi), centre, (g_lo, g_hi)


