"""An elimination oracle for the 3-RPR's direct kinematics, independent of analyser (DESIGN.md section 5).

Subtracting equation (1) from (2) and (3) leaves two equations linear in x and y; Cramer's
rule gives x(phi), y(phi), and substituting into (1) leaves one trigonometric polynomial
P(phi), of degree 4 at first sight but 3 in fact (the degree-4 terms cancel: this is the
sextic of Gosselin et al.). Its coefficients come exactly from 16 samples by FFT; the
roots of the sextic w^3 P in w = exp(i phi) on the unit circle are the real solutions (companion matrices,
all joint vectors at once). Each root is polished by Newton on the three leg equations.
"""

from __future__ import annotations

import math

import numpy as np

GEOMETRY = dict(c2=15.91, c3=0.0, d3=10.0, b1b2=17.04, b2b3=16.54, b3b1=20.84)


def _theta(g, mirrored):
    l2, l3 = g["b1b2"], g["b3b1"]
    th = math.acos((l2**2 + l3**2 - g["b2b3"]**2) / (2 * l2 * l3))
    return -th if mirrored else th


def legs(X, mirrored=False, g=GEOMETRY):
    """Squared leg lengths (N, 3) at poses X (N, 3), and their Jacobian (N, 3, 3)."""
    th = _theta(g, mirrored)
    l2, l3 = g["b1b2"], g["b3b1"]
    x, y, p = X[:, 0], X[:, 1], X[:, 2]
    u2, v2 = x + l2 * np.cos(p) - g["c2"], y + l2 * np.sin(p)
    u3, v3 = x + l3 * np.cos(p + th) - g["c3"], y + l3 * np.sin(p + th) - g["d3"]
    f = np.stack([x**2 + y**2, u2**2 + v2**2, u3**2 + v3**2], axis=1)
    J = np.zeros((len(X), 3, 3))
    J[:, 0] = np.stack([2 * x, 2 * y, 0 * x], axis=1)
    J[:, 1] = np.stack([2 * u2, 2 * v2, 2 * (-u2 * l2 * np.sin(p) + v2 * l2 * np.cos(p))], axis=1)
    J[:, 2] = np.stack([2 * u3, 2 * v3, 2 * (-u3 * l3 * np.sin(p + th) + v3 * l3 * np.cos(p + th))], axis=1)
    return f, J


def _xy(q, phi, th, g):
    """x, y from the two linear equations, for arrays q (N, 1, 3)-broadcastable and phi."""
    l2, l3 = g["b1b2"], g["b3b1"]
    r1s, r2s, r3s = q[..., 0] ** 2, q[..., 1] ** 2, q[..., 2] ** 2
    a, b = l2 * np.cos(phi) - g["c2"], l2 * np.sin(phi)
    a3, b3 = l3 * np.cos(phi + th) - g["c3"], l3 * np.sin(phi + th) - g["d3"]
    R2, R3 = r2s - r1s - a**2 - b**2, r3s - r1s - a3**2 - b3**2
    D = 4 * (a * b3 - b * a3)
    xn, yn = 2 * b3 * R2 - 2 * b * R3, 2 * a * R3 - 2 * a3 * R2
    return xn, yn, D, r1s


def _roots(q, th, g, circle_tol, ambiguous_tol):
    """The roots w (N, 6) of the sextic, which of them lie on the unit circle, and whether a
    root lies near but not on it."""
    N = len(q)
    phis = np.arange(16) * (2 * np.pi / 16)
    xn, yn, D, r1s = _xy(q[:, None, :], phis[None, :], th, g)
    P = xn**2 + yn**2 - r1s * D**2                    # (N, 16) samples
    c = np.fft.fft(P, axis=1) / 16                               # c[k] ~ coefficient of w^k
    assert np.all(np.abs(c[:, 4]) <= 1e-9 * np.abs(c).max(axis=1)), "degree-4 terms do not cancel"
    coeffs = np.concatenate([c[:, -3:], c[:, :4]], axis=1)       # w^-3 .. w^3
    lead = coeffs[:, -1]
    comp = np.zeros((N, 6, 6), dtype=complex)
    comp[:, 0, :] = -coeffs[:, -2::-1] / lead[:, None]
    comp[:, np.arange(1, 6), np.arange(5)] = 1.0
    w = np.linalg.eigvals(comp)                                  # (N, 6)
    off = np.abs(np.abs(w) - 1)
    return w, off < circle_tol, ((off >= circle_tol) & (off < ambiguous_tol)).any(axis=1)


def count_solutions(q, mirrored=False, g=GEOMETRY, chunk=100_000):
    """The number of real solutions (N,) of an (N, 3) array of joint vectors and whether each is
    ambiguous (`solve`), in chunks, for large grids."""
    q = np.asarray(q, dtype=float)
    counts, ambiguous = np.empty(len(q), dtype=np.int64), np.empty(len(q), dtype=bool)
    for s in range(0, len(q), chunk):
        solutions, ambiguous[s:s + chunk] = solve(q[s:s + chunk], mirrored, g)
        counts[s:s + chunk] = [len(x) for x in solutions]
    return counts, ambiguous


def solve(q, mirrored=False, g=GEOMETRY, circle_tol=1e-6, ambiguous_tol=1e-3):
    """All real solutions of an (N, 3) array of joint vectors.

    Returns
    -------
    solutions : list of N arrays (k_i, 3) of poses (x, y, phi), phi in [-pi, pi), sorted by phi.
    ambiguous : (N,) bool, a root lies near but not on the unit circle (a near-singular q), or a
        root on it does not polish into a pose of the legs' lengths (a near-double root that is
        in fact a complex pair, or one where the linear system in x and y is singular), or two
        polish into one pose: such a root is dropped.
    """
    q = np.asarray(q, dtype=float)
    th = _theta(g, mirrored)
    N = len(q)
    w, on, ambiguous = _roots(q, th, g, circle_tol, ambiguous_tol)
    owner, col = np.nonzero(on)
    phi = np.angle(w[owner, col])
    xn, yn, D, _ = _xy(q[owner], phi, th, g)
    X = np.stack([xn / D, yn / D, phi], axis=1)
    target = q[owner] ** 2
    for _ in range(5):
        f, J = legs(X, mirrored, g)
        X = X - np.linalg.solve(J, (f - target)[..., None])[..., 0]
    f, _ = legs(X, mirrored, g)
    real = np.all(np.abs(f - target) <= 1e-8 * target, axis=1)
    ambiguous = ambiguous.copy()
    ambiguous[owner[~real]] = True
    X, owner = X[real], owner[real]
    X[:, 2] = (X[:, 2] + np.pi) % (2 * np.pi) - np.pi
    order = np.lexsort((X[:, 2], owner))
    X, owner = X[order], owner[order]
    twice = np.zeros(len(X), dtype=bool)
    for k in range(1, 6):   # every pair of one joint vector's (at most 6) poses, phi taken modulo 2 pi
        step = X[k:] - X[:-k]
        step[:, 2] -= 2 * np.pi * np.round(step[:, 2] / (2 * np.pi))
        twice[k:] |= (owner[k:] == owner[:-k]) & np.all(np.abs(step) < 1e-7, axis=1)
    twice = np.flatnonzero(twice)
    ambiguous[owner[twice]] = True               # two roots polished into one pose
    X, owner = np.delete(X, twice, axis=0), np.delete(owner, twice)
    out = np.split(X, np.cumsum(np.bincount(owner, minlength=N))[:-1])
    return out, ambiguous
