"""The pieces of an edge of g's domain as thin plates: the edge's slab across a pose box.

An edge {c = 0} of g's domain (a leg stretched or folded) is a surface of the pose space, and g
on it is smooth with a full-rank Jacobian: the affine enclosure of g over a whole box,

    g(X)  in  g(x0) + M (X - x0)  ⊕  [-r, r],

is the image of a solid box, as thick across the edge's image as the box is, so that its pieces
had to be about a joint cell wide. But the edge's points in the box lie in a slab: by the
mean-value form of c over the box, c(X) = 0 gives

    d . (X - x0)  in  -[c(x0)] + [-rho, rho],   d = mid [grad c],   rho = |rad [grad c]| . h + ...,

so that X - x0 = P (X - x0) + u (u . (X - x0)), with u = d / |d| and P = I - u u^T, lies in the
box projected onto the slab's plane plus a segment along u of half-width w = rho / |d| about
o = -mid c(x0) / |d|. Its image is a flat zonotope (generators M P h_j, rank n - 1) grown by
|M u| w: a plate whose thickness shrinks like h^2 however wide the box is.

On 30,000 of the 3-RRR's boundary leaves that its first edge crosses (mode 0, default preset):
206,196 -> 133,194 pieces, 621,332 -> 371,196 evaluations, 4.9 -> 3.0 s, the band 1,219,899 ->
1,250,551 cells; 36,907 points of the edge found by bisection, all in marked cells, with either.
"""

from __future__ import annotations

import numpy as np

__all__ = ["across_edge"]


def across_edge(M: np.ndarray, r: np.ndarray, h: np.ndarray, centre: tuple, slope: tuple):
    """The plate of each piece (module docstring): for boxes of half-widths h (P, n) with the
    affine enclosure (M (P, n, n), remainders r (P, n)) of g about their centres, and the
    enclosures (lo, hi) of the edge's condition at the centres (P,) and of its gradient over the
    boxes (P, n). Returns the plate's generators' matrix M P (to be scaled by h as M is), its
    remainders (P, n), the shift M u o of its centre from g(x0) (P, n), and where it holds (P,):
    a finite gradient with d != 0. Sound: every point of the edge in a box maps into its plate."""
    (c_lo, c_hi), (s_lo, s_hi) = centre, slope
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        d = (s_lo + s_hi) / 2
        rho = ((s_hi - s_lo) / 2 * h).sum(axis=1) * (1 + 1e-12) + (c_hi - c_lo) / 2 * (1 + 1e-12)
        norm = np.sqrt((d * d).sum(axis=1))
        u = d / norm[:, None]
        o, w = -(c_lo + c_hi) / 2 / norm, rho / norm * (1 + 1e-9)
        reach = (np.abs(u) * h).sum(axis=1)                         # the box's half-extent along u
        a, b = np.maximum(o - w, -reach), np.minimum(o + w, reach)   # the slab within the box
        mid, half = (a + b) / 2, (b - a) / 2 * (1 + 1e-9) + 1e-15 * reach
        Mu = np.einsum("pij,pj->pi", M, u)
        plate = M - Mu[:, :, None] * u[:, None, :]                  # M P, P = I - u u^T
        r_plate = r + np.abs(Mu) * half[:, None]
        shift = Mu * mid[:, None]
    holds = (norm > 0) & np.isfinite(u).all(axis=1) & np.isfinite(r_plate).all(axis=1) \
        & np.isfinite(shift).all(axis=1) & (a <= b)
    return plate, r_plate, shift, holds
