"""Points of S in pose boxes, found without the analysis: bisection of det A(X, g(X)) between
sampled poses of opposite signs (for the tests that check where the pieces of S map)."""

import numpy as np


def det_a_on_g(kin, X: np.ndarray) -> np.ndarray:
    """det A(X, g(X)) at the poses X (M, n), NaN where g is not real."""
    q = kin.g(X)
    real = np.isfinite(q).all(axis=1)
    out = np.full(len(X), np.nan)
    out[real] = kin.det_A(q[real], X[real])
    return out


def poses_on_s(kin, box_lo: np.ndarray, box_hi: np.ndarray, rng, samples: int = 400, steps: int = 45) -> np.ndarray:
    """Poses of S in the box [box_lo, box_hi]: ``samples`` uniform poses, paired positive with
    negative det A, each pair bisected ``steps`` times (pairs that meet a pose where g is not
    real are dropped)."""
    P = rng.uniform(box_lo, box_hi, size=(samples, len(box_lo)))
    d = det_a_on_g(kin, P)
    pos, neg = P[d > 0], P[d < 0]
    m = min(len(pos), len(neg))
    a, b = pos[:m], neg[:m]
    for _ in range(steps):
        mid = (a + b) / 2
        dm = det_a_on_g(kin, mid)
        ok = np.isfinite(dm)
        a, b = np.where((dm > 0)[:, None], mid, a)[ok], np.where((dm < 0)[:, None], mid, b)[ok]
    return (a + b) / 2


def bisect_sign(f, a: np.ndarray, b: np.ndarray, steps: int):
    """Points where f (row by row) changes sign between the poses a and b (M, n): each pair
    bisected ``steps`` times, f > 0 against f <= 0. Returns the points (M, n) and which pairs
    straddle the sign change (M,) bool (the others' points mean nothing)."""
    fa, fb = f(a), f(b)
    pos, neg = np.where((fa > 0)[:, None], a, b), np.where((fa > 0)[:, None], b, a)
    for _ in range(steps):
        mid = (pos + neg) / 2
        up = f(mid) > 0
        pos, neg = np.where(up[:, None], mid, pos), np.where(up[:, None], neg, mid)
    return (pos + neg) / 2, (fa > 0) != (fb > 0)


def images_of_s(kin, box_lo: np.ndarray, box_hi: np.ndarray, rng, joint_lo: np.ndarray, joint_hi: np.ndarray):
    """g at poses of S in the box (`poses_on_s`), wrapped into the joint window, within the limits."""
    q = kin.g(poses_on_s(kin, box_lo, box_hi, rng))
    q = kin.wrap_joints(q[np.isfinite(q).all(axis=1)])
    return q[np.all((q >= joint_lo) & (q <= joint_hi), axis=1)]


def in_band(q: np.ndarray, joint_lo: np.ndarray, cell: np.ndarray, fine: int, band: np.ndarray) -> np.ndarray:
    """(M,) bool: the fine cell of each joint vector is one of the band's (sorted Morton indices)."""
    from analyser.sets.tree import morton
    cells = np.minimum(np.floor((q - joint_lo) / cell).astype(np.int64), 2 ** fine - 1)
    return np.isin(morton(cells, fine), band)
