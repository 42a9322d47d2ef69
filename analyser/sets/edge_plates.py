"""An edge of g's domain within a pose box, enclosed as a plate in the tangent plane of its image.

The edges {c = 0} of g's domain (c a radicand of g: a leg stretched or folded) bound Q inside the
joint box, and `analyser.sets.singular_image` covers their images as it covers g(S). g is not
singular on an edge, so g's affine enclosure over a box the edge crosses is a solid as thick as
the box's image; on the edge one coordinate follows from c's value at the box's centre and its
interval gradient over the box, which leaves a plate of n - 1 generators (`flatten_on_edge`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["edge_plates", "flatten_on_edge"]


def edge_plates(edge):
    """The plates of an edge's pieces (`flatten_on_edge`): c's interval gradient over each box and
    its value at the box's centre, evaluated here."""
    def plates(lo, hi, M, h, r):
        dL, dH = edge.condition_gradient(lo, hi)
        m = (lo + hi) / 2
        cL, cH = edge.condition_value(m, m)
        return flatten_on_edge(M, h, r, dL, dH, cL[:, 0], cH[:, 0])
    return plates


def flatten_on_edge(M: np.ndarray, h: np.ndarray, r: np.ndarray, d_lo: np.ndarray, d_hi: np.ndarray,
                    c_lo: np.ndarray, c_hi: np.ndarray):
    """The image of an edge {c = 0} of g's domain within boxes P of centres m and half-widths h
    (P, n), as plates: g's affine enclosure g(m) + M u ⊕ [-r, r] (u = X - m) is the image of
    the whole box, a parallelepiped as thick as the box, but on the edge c(m) + d . u = 0 for
    some d in the interval gradient [d_lo, d_hi] of c over P (mean-value theorem; [c_lo, c_hi]
    encloses c(m)). Where d_k keeps its sign, u_k = -γ - sum_{j != k} ρ_j u_j with γ = c(m) / d_k
    and ρ_j = d_j / d_k, so that

        g(X)  ∈  g(m) - M_k mid γ + sum_{j != k} (M_j - M_k mid ρ_j) u_j  ⊕  [-r', r'],
        r' = r + |M_k| (rad γ + sum_{j != k} rad ρ_j h_j),

    a plate of n - 1 generators in the edge image's tangent plane, where d_k keeps its sign (k:
    the axis of the largest mig(d_k) h_k). u_k's own bound |u_k| <= h_k is dropped: the plate is
    the image of the plane's slice over the box's shadow along axis k, which may reach past the
    edge's image by a few times the box (at most about (2n - 1) h_k where the gradient's width is
    small). Taking plates only where they stay within the box (|γ| + sum_{j != k} |ρ_j| h_j <=
    h_k) left twice as many cells in the 3-PRR's band and three thin 1-solution domains of its mode 0
    inside it, which a grid of DKM solutions finds (README). Returns the centre's shift -M_k mid
    γ (P, n), the generators (P, n, n) (column j: (M_j - M_k mid ρ_j) h_j, column k zero), r'
    (P, n) and where the plate holds (P,) bool.
    """
    P, n = h.shape
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        mig = np.where((d_lo > 0) | (d_hi < 0), np.fmin(np.abs(d_lo), np.abs(d_hi)), 0.0)
        k = np.argmax(np.nan_to_num(mig * h), axis=1)
        rows = np.arange(P)
        bl, bh = d_lo[rows, k], d_hi[rows, k]
        ok = mig[rows, k] > 0

        def ratio(al, ah):   # [al, ah] / [bl, bh] (0 not in [bl, bh] where ok): midpoint, outward radius
            q = np.stack([al / bl, al / bh, ah / bl, ah / bh])
            lo, hi = q.min(axis=0), q.max(axis=0)
            return (lo + hi) / 2, (hi - lo) / 2 + 1e-12 * (np.abs(lo) + np.abs(hi))

        gm, gr = ratio(c_lo, c_hi)
        Mk = M[rows, :, k]                                    # (P, n): column k of M
        G = M * h[:, None, :]
        extra = np.abs(Mk) * gr[:, None]
        for j in range(n):
            rm, rr = ratio(d_lo[:, j], d_hi[:, j])
            other = k != j
            G[:, :, j] = np.where(other[:, None], G[:, :, j] - Mk * (rm * h[:, j])[:, None], 0.0)
            extra += np.where(other[:, None], np.abs(Mk) * (rr * h[:, j])[:, None], 0.0)
        shift = -Mk * gm[:, None]
        # (the rounding of the generators and of the shift, far below the remainders)
        r2 = (r + extra) * (1 + 1e-12) + 1e-12 * (np.abs(shift) + np.abs(G).sum(axis=2))
        ok &= np.isfinite(r2).all(axis=1) & np.isfinite(G).all(axis=(1, 2)) & np.isfinite(shift).all(axis=1)
    return shift, G, r2, ok
