"""Upper bounds on the number of isolated solutions of a polynomial system G(z; q) = 0, for every q.

* The Bezout number, the product of the equations' total degrees in z.
* The mixed volume of the Newton polytopes, each with the origin added (Li and Wang 1996:
  a bound on the isolated solutions in C^m, not only in the torus; Bernstein's theorem
  otherwise). The support of an equation is every monomial in z whose coefficient (an
  expression in q) is not identically zero, so the bound holds for all q. Computed by
  inclusion-exclusion over the Minkowski sums, MV = sum over nonempty T of
  (-1)^(m - |T|) vol(sum_{i in T} P_i), which is cheap for the few unknowns of a robot.

Examples
--------
>>> x, y = sp.symbols("x y")
>>> bezout_number([x**2 + y**2 - 1, x - y], [x, y]), mixed_volume([x**2 + y**2 - 1, x - y], [x, y])
(2, 2)
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import sympy as sp
from scipy.spatial import ConvexHull, QhullError

__all__ = ["bezout_number", "mixed_volume"]

MAX_UNKNOWNS = 5  # beyond, the 2^m Minkowski sums take seconds (7 unknowns: 14 s)


def bezout_number(equations, unknowns) -> int:
    """The product of the total degrees in ``unknowns``."""
    return math.prod(int(sp.Poly(e, *unknowns).total_degree()) for e in equations)


def _support(e, unknowns) -> np.ndarray:
    monomials = sp.Poly(e, *unknowns).monoms()
    return np.array(sorted(set(monomials) | {(0,) * len(unknowns)}), dtype=float)


def _hull_points(points: np.ndarray) -> np.ndarray:
    """The vertices of the convex hull of points (all of them when the hull is flat)."""
    try:
        return points[ConvexHull(points).vertices]
    except (QhullError, ValueError):
        return np.unique(points, axis=0)


def _volume(points: np.ndarray) -> float:
    try:
        return ConvexHull(points).volume
    except (QhullError, ValueError):  # flat: volume zero
        return 0.0


def mixed_volume(equations, unknowns) -> int | None:
    """The mixed volume of the Newton polytopes (origin added); None beyond MAX_UNKNOWNS unknowns."""
    m = len(unknowns)
    if m > MAX_UNKNOWNS or len(equations) != m:
        return None
    polytopes = [_hull_points(_support(e, unknowns)) for e in equations]
    total = 0.0
    for size in range(1, m + 1):
        for subset in itertools.combinations(range(m), size):
            acc = polytopes[subset[0]]
            for i in subset[1:]:
                acc = _hull_points((acc[:, None, :] + polytopes[i][None, :, :]).reshape(-1, m))
            total += (-1) ** (m - size) * _volume(acc)
    return int(round(total))
