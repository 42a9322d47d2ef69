"""All solutions over one generic parameter, by monodromy, proved complete by the trace test.

Monodromy. Let P(z; c) = 0 be a family whose solution variety V = {(z, c) : P = 0} is
irreducible. Over a generic c*, the paths of a loop c* -> c1 -> c2 -> c* (through random
complex c1, c2) carry the known solutions to solutions again, permuted; since V is
irreducible the permutations act transitively, so repeated loops reach every solution.
`monodromy` stops after ``stable_loops`` loops in a row that found nothing new: a heuristic.

The trace test (Leykin, Rodriguez and Sottile, "Trace test", Arnold Math. J. 2018; the form
of HomotopyContinuation.jl's verify_solution_completeness). Take the line c* + lambda v
through c* (v random): its points form the curve C = {(z, lambda) : P(z; c* + lambda v) = 0},
irreducible by Bertini's theorem. Cut C with the pencil of hypersurfaces

    (a . z - 1) lambda + tau = 0,     a random, tau in C:

at tau = 0 the cut is the fibre over c* (lambda = 0, the set S under test) together with the
witnesses W = {a . z = 1} of C (found by monodromy over (c, v, a) with tau = 0, starting from
points built on purpose). In the coordinates (z, lambda, lambda a . z) the pencil is one of
parallel hyperplanes, so the sum of the cut's points is an affine function of tau exactly
when the set tracked is the whole cut: tracking S + W to tau = gamma / 2 and tau = gamma, the
trace at gamma / 2 is the mean of the traces at 0 and gamma, up to rounding, only if S is
all of the fibre (and W complete). A proper subset of an irreducible curve's cut is never
affine, so one missing solution makes the test fail (a test in tests/test_monodromy.py
removes one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import sympy as sp

from .tolerances import SAME_POINT, TRACE
from .tracker import CONSERVATIVE_TRACKER, ParametricSystem, TrackerOptions

__all__ = ["monodromy", "trace_test", "TraceTest", "distinct", "median_scale"]


def distinct(system: ParametricSystem, known: np.ndarray, new: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The rows of ``new`` that are neither a row of ``known`` nor an earlier row of ``new``:
    points agree when every unknown agrees to SAME_POINT times its length scale at c."""
    out = []
    if len(new) == 0:
        return new
    L = system.scale(new, c)
    for row, scale in zip(new, L):
        ref = np.vstack([known] + out) if (len(known) or out) else np.empty((0, len(row)), dtype=complex)
        d = np.abs(ref - row) <= SAME_POINT * scale
        if not d.all(axis=1).any():
            out.append(row[None, :])
    return np.vstack(out) if out else np.empty((0, new.shape[1]), dtype=complex)


def monodromy(system: ParametricSystem, S: np.ndarray, c_star: np.ndarray,
              sample: Callable[[np.random.Generator], np.ndarray], rng: np.random.Generator,
              stable_loops: int, max_loops: int, options: TrackerOptions = CONSERVATIVE_TRACKER):
    """Loops c* -> c1 -> c2 -> c* (c1, c2 drawn by ``sample``) from the solutions S (s, m) over c*,
    until ``stable_loops`` loops in a row find nothing new, or ``max_loops`` loops.

    Returns the solutions found (S first), the number of loops and of paths tracked.
    """
    loops = paths = quiet = 0
    while loops < max_loops and quiet < stable_loops:
        scale = median_scale(system, S, c_star)
        z, c, ok = S, c_star, np.ones(len(S), dtype=bool)
        for nxt in (sample(rng), sample(rng), c_star):
            z, status = system.track(z, c, nxt, options, scale)
            ok &= status == 0
            paths += len(S)
            c = nxt
        loops += 1
        found = distinct(system, S, z[ok], c_star)
        quiet = 0 if len(found) else quiet + 1
        S = np.vstack([S, found])
    return S, loops, paths


def median_scale(system: ParametricSystem, z: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The tracker's scale S (m,): the median length scale of each unknown at the points z
    (non-finite scales, of an unknown that no equation involves at a point, left out)."""
    L = system.scale(z, c)
    L = np.where(np.isfinite(L) & (L > 0), L, np.nan)
    med = np.nanmedian(L, axis=0) if np.isfinite(L).any() else np.ones(system.m)
    return np.where(np.isfinite(med), med, np.nanmax(med) if np.isfinite(med).any() else 1.0)


@dataclass(frozen=True)
class TraceTest:
    """The verdict of `trace_test`.

    passed : the traces are affine to TRACE: the set is complete.
    residual : max over the coordinates of |T(gamma/2) - (T(0) + T(gamma))/2| / sum of |z|.
    witnesses : the number of further points W of the trace curve.
    loops, paths : the monodromy loops that found W, and every path tracked.
    reason : why the test could not decide, or "".
    """
    passed: bool
    residual: float
    witnesses: int
    loops: int
    paths: int
    reason: str = ""


def _trace_system(system: ParametricSystem, label: str, key: str | None) -> ParametricSystem:
    """[P(z; c + lambda v); (a . z - 1) lambda + tau] in (z, lambda), parameters (tau, c, v, a)."""
    lam, tau = sp.Dummy("lambda"), sp.Dummy("tau")
    v = [sp.Dummy(f"v{i}") for i in range(system.k)]
    a = [sp.Dummy(f"a{j}") for j in range(system.m)]
    shift = {c: c + lam * vi for c, vi in zip(system.parameters, v)}
    equations = [e.xreplace(shift) for e in system.equations]
    equations.append((sum(aj * z for aj, z in zip(a, system.unknowns)) - 1) * lam + tau)
    return ParametricSystem((*system.unknowns, lam), (tau, *system.parameters, *v, *a), equations,
                            label, key=key)


def trace_test(system: ParametricSystem, S: np.ndarray, c_star: np.ndarray,
               sample: Callable[[np.random.Generator], np.ndarray], rng: np.random.Generator,
               stable_loops: int, max_loops: int, label: str, key: str | None = None,
               options: TrackerOptions = CONSERVATIVE_TRACKER, attempts: int = 3) -> TraceTest:
    """Whether S (s, m) is every solution over c* (see the module docstring).

    A pencil along which a path is lost decides nothing; up to ``attempts`` pencils are drawn.
    """
    curve = _trace_system(system, f"{label}_trace", None if key is None else f"{key}-trace")
    loops = paths = 0
    for _ in range(attempts):
        verdict = _trace_once(system, curve, S, c_star, sample, rng, stable_loops, max_loops, options)
        loops, paths = loops + verdict.loops, paths + verdict.paths
        if np.isfinite(verdict.residual):
            break
    return TraceTest(verdict.passed, verdict.residual, verdict.witnesses, loops, paths, verdict.reason)


def _trace_once(system, curve, S, c_star, sample, rng, stable_loops, max_loops, options) -> TraceTest:
    m = system.m
    scale = median_scale(system, S, c_star)
    # witnesses to start from: some solutions moved to c* + v, and a chosen so that a . z = 1 there
    c1 = sample(rng)
    v = c1 - c_star
    z1, status = system.track(S[:m], c_star, c1, options, scale)
    z1 = z1[status == 0]
    paths = len(S[:m])
    if len(z1) == 0:
        return TraceTest(False, np.inf, 0, 0, paths, "no solution could be moved along the line")
    a, *_ = np.linalg.lstsq(z1, np.ones(len(z1), dtype=complex), rcond=None)
    null = np.eye(m) - np.linalg.pinv(z1) @ z1
    a = a + null @ (rng.normal(size=m) + 1j * rng.normal(size=m))
    base = np.concatenate([[0.0], c_star, v, a])

    def sample_curve(r):
        c = sample(r)
        return np.concatenate([[0.0], c, sample(r) - c, r.normal(size=m) + 1j * r.normal(size=m)])

    W0 = np.hstack([z1, np.ones((len(z1), 1))])
    W, loops, more = monodromy(curve, distinct(curve, np.empty((0, m + 1)), W0, base), base, sample_curve, rng,
                               stable_loops, max_loops, options)
    paths += more
    points = np.vstack([np.hstack([S, np.zeros((len(S), 1))]), W])
    gamma = 0.5 * np.exp(2j * np.pi * rng.random())
    cscale = median_scale(curve, points, base)
    mid, end = base.copy(), base.copy()
    mid[0], end[0] = gamma / 2, gamma
    P1, s1 = curve.track(points, base, mid, options, cscale)
    P2, s2 = curve.track(P1, mid, end, options, cscale)
    paths += 2 * len(points)
    if (s1 != 0).any() or (s2 != 0).any():
        return TraceTest(False, np.inf, len(W), loops, paths, "a path of the pencil was lost")
    T0, T1, T2 = points.sum(axis=0), P1.sum(axis=0), P2.sum(axis=0)
    size = np.abs(P1).sum(axis=0)
    residual = float(np.max(np.abs(T1 - (T0 + T2) / 2) / size))
    return TraceTest(residual <= TRACE, residual, len(W), loops, paths)
