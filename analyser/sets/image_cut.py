"""The image cut: the image boxes of pieces of S taken by their interval box, cut along the joints.

Near an edge of g's domain (a leg almost stretched) g is not Lipschitz, so a piece of S there
is enclosed by the interval box of its image (`analyser.sets.singular_image`). That box is a
needle along the joint of the leg almost stretched (g's square root: about 23 fine cells long
and 1 wide on the 3-PRR), and S crosses a short stretch of it. Where det A has a sign test of
its own as a function of (X, q) (`analyser.numerics.regularity.SignEnclosure.lifted_sign`), the
needle is halved along the joints and the parts where det A(X, q) keeps its sign over the
piece times the part are dropped.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cut_images", "halves", "IMAGE_CELLS", "IMAGE_ROUNDS"]

IMAGE_CELLS = 2.0     # a boxed piece's image is cut until at most this many fine cells wide per joint
IMAGE_ROUNDS = 5      # halvings of a boxed piece's image at most: 32 parts
FRUITLESS = 1         # rounds after which a piece none of whose parts a round certified stops
# (3-RRR at depth 5, 20,000 leaves of S: 33 s and a band of 164,000 cells; 42 s and 160,000 at
# 2; 41.5 s and 204,000 without the cut. The 3-PRR's sample: 885,000 cells, 882,000 at 2)
CUT_CHUNK = 1 << 16   # parts tested at a time (the test's gradients take about 1 kB a part)


def cut_images(sign, lo: np.ndarray, hi: np.ndarray, q_lo: np.ndarray, q_hi: np.ndarray, width: np.ndarray,
               rounds: int = IMAGE_ROUNDS):
    """The image boxes [q_lo, q_hi] (M, n) of pieces [lo, hi] of S taken by their interval box,
    cut along the joints: each part halved along the joint where it is widest in units of
    ``width`` (n,), until at most one width wide in every joint or after ``rounds`` halvings,
    and dropped where ``sign(lo, hi, q_lo, q_hi)``, det A(X, q)'s sign over the piece times the
    part (`SignEnclosure.lifted_sign`), is certified. A piece none of whose parts is certified in
    a round, from the round after the first halving on (``FRUITLESS``), is not cut further.
    Sound: a point X of S in a piece has det A(X, g(X)) = 0 with g(X) in one of the parts, which
    is then not certified. Returns the parts' q_lo, q_hi and the piece each comes from."""
    if len(lo) == 0:
        return q_lo[:0], q_hi[:0], np.zeros(0, dtype=np.int64)
    keep_lo, keep_hi, keep_of = [], [], []
    of = np.arange(len(lo))
    for it in range(rounds + 1):
        if len(of) == 0:
            break
        finite = np.isfinite(q_lo).all(axis=1) & np.isfinite(q_hi).all(axis=1)
        open_ = np.flatnonzero(finite)
        certified = np.zeros(len(of), dtype=bool)
        for k in range(0, len(open_), CUT_CHUNK):
            rows = open_[k:k + CUT_CHUNK]
            certified[rows] = sign(lo[of[rows]], hi[of[rows]], q_lo[rows], q_hi[rows]) != 0
        wide = (q_hi - q_lo) / width
        # a piece none of whose parts was certified this round (after the first halving) is not
        # cut further: its pose box is too coarse for the test (the 3-RRR at depth 5)
        fruitless = np.ones(len(lo), dtype=bool)
        fruitless[of[certified]] = False
        final = ~certified & (~finite | np.all(wide <= 1.0, axis=1) | (it == rounds)
                              | ((it >= FRUITLESS) & fruitless[of]))
        keep_lo.append(q_lo[final]), keep_hi.append(q_hi[final]), keep_of.append(of[final])
        go = ~certified & ~final
        q_lo, q_hi, of, wide = q_lo[go], q_hi[go], of[go], wide[go]
        q_lo, q_hi = halves(q_lo, q_hi, np.argmax(wide, axis=1))
        of = np.concatenate([of, of])
    return np.concatenate(keep_lo), np.concatenate(keep_hi), np.concatenate(keep_of)


def halves(lo: np.ndarray, hi: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The boxes [lo, hi] (M, k) halved, each along its ``axis`` (M,): the lower halves, then the
    upper (new arrays: lo and hi are left as they are)."""
    rows = np.arange(len(lo))
    mid = (lo[rows, axis] + hi[rows, axis]) / 2
    out_lo, out_hi = np.concatenate([lo, lo]), np.concatenate([hi, hi])
    out_hi[rows, axis] = mid
    out_lo[len(lo) + rows, axis] = mid
    return out_lo, out_hi
