"""The image cut (`analyser.sets.image_cut`): the image boxes of pieces of S taken by their interval
box, cut along the joints where det A(X, q) keeps its sign, lose no point of S, also across the
window of periodic joints."""

import dataclasses
import math

import numpy as np

from analyser.model.loader import load_robot
from analyser.numerics.kinematics import compile_robot
from analyser.sets.image_cut import cut_images, halves
from analyser.sets.singular_image import mark_singular_image, singular_pieces, wrap_copies
from analyser.sets.tree import morton
from analyser.sets.workspace import build_workspace
from singular_points import poses_on_s


def test_cut_images_keeps_every_part_where_the_surface_passes():
    """A sign test certified exactly where a box misses the plane q1 + 2 q2 = X1 (its sign over
    the box is that of an interval): every point of the plane in a piece's image box lies in a kept
    part (thousands of points checked), no kept part is certified, and most of the boxes is
    dropped."""
    rng = np.random.default_rng(0)
    m = 200
    lo = rng.uniform(-1, 1, size=(m, 2))
    hi = lo + rng.uniform(0.01, 0.1, size=(m, 2))
    q_lo = rng.uniform(-1, 1, size=(m, 2))
    q_hi = q_lo + rng.uniform(0.5, 2, size=(m, 2))

    def sign(xl, xh, ql, qh):   # of q1 + 2 q2 - X1 over the box times the part
        low = ql[:, 0] + 2 * ql[:, 1] - xh[:, 0]
        high = qh[:, 0] + 2 * qh[:, 1] - xl[:, 0]
        return np.where(low > 0, 1, np.where(high < 0, -1, 0))

    width = np.array([0.1, 0.1])
    p_lo, p_hi, of = cut_images(sign, lo, hi, q_lo, q_hi, width)
    assert np.all(sign(lo[of], hi[of], p_lo, p_hi) == 0)       # no certified part kept
    checked = 0
    for k in range(m):   # points of the plane over the piece, in its image box
        X1 = rng.uniform(lo[k, 0], hi[k, 0], 500)
        q1 = rng.uniform(q_lo[k, 0], q_hi[k, 0], 500)
        q2 = (X1 - q1) / 2
        q = np.stack([q1, q2], axis=1)[(q2 >= q_lo[k, 1]) & (q2 <= q_hi[k, 1])]
        mine = of == k
        inside = ((q[:, None] >= p_lo[mine][None] - 1e-12) & (q[:, None] <= p_hi[mine][None] + 1e-12)).all(axis=2)
        assert inside.any(axis=1).all(), f"a point of the plane in box {k} lies in no kept part"
        checked += len(q)
    assert checked > 10_000
    area = lambda a, b: np.prod(b - a, axis=1).sum()
    assert area(p_lo, p_hi) < 0.5 * area(q_lo, q_hi)


def _fivebar_across_its_windows():
    """The five-bar (periodic actuated angles) with windows that start just below where S meets
    the legs' edges (theta1 = 1.15928, theta2 = 1.98231 with the default geometry), so that the
    images of pieces where a leg is almost stretched or folded straddle the windows' edges; its
    compiled kinematics, the windows and the leaves of W that may meet S."""
    robot = load_robot("fivebar").in_mode(0)
    windows = tuple((a, a + 2 * math.pi) for a in (1.159, 1.982))
    kin = compile_robot(dataclasses.replace(robot, joint_limits=windows))
    ws = build_workspace(kin, 6, 2, True, singular_depth=8)
    return kin, np.array(windows).T, ws.tree.bounds(ws.may_meet_singular)


def _images_of_s(kin, jlo, rng):
    def images(box_lo, box_hi):   # g at points of S, their joints taken into the windows
        q = kin.g(poses_on_s(kin, box_lo, box_hi, rng))
        return jlo + np.mod(q[np.isfinite(q).all(axis=1)] - jlo, 2 * math.pi)
    return images


def test_boxed_pieces_of_a_periodic_robot_cover_s_across_the_window_edge():
    """The five-bar across its windows (`_fivebar_across_its_windows`), its pieces near the legs'
    edges taken by their interval boxes (cutting them in (X, q) turned off): points of S in a
    boxed piece, their joints taken modulo 2 pi into the window, lie in the parts kept for it
    (their copies one period over included), and points of S in the leaves that boxed pieces come
    from lie in the band; the cut dropped part of the boxed pieces' images."""
    kin, (jlo, jhi), (lo, hi) = _fivebar_across_its_windows()
    n, fine = 2, 9
    cell = (jhi - jlo) / 2 ** fine
    pieces = _without_lifting(kin, lo, hi, 0.15 * cell, overhang=cell)
    boxed = np.flatnonzero(~pieces.G.any(axis=(1, 2)))
    boxes, of = np.unique(np.hstack([pieces.lo[boxed], pieces.hi[boxed]]), axis=0, return_inverse=True)
    of = of.ravel()
    z, r = pieces.z[boxed], pieces.r[boxed]
    assert len(boxes) > 200   # (280 measured: the rest of the leaves at the edges have bounded Jacobians)
    assert (((z - r) < jlo) | ((z + r) > jhi)).any(axis=1).sum() > 50   # parts across the windows' edges
    # the cut dropped part of the images: the kept parts are thinner than g's interval boxes
    # (0.88 of them, measured; 1 without the cut)
    L, H = kin.enclosure(centred=True)(boxes[:, :n], boxes[:, n:])
    cells = lambda a, b: np.prod((b - a) / cell + 1, axis=1)
    assert cells(z - r, z + r).sum() < 0.95 * cells(L[:, :n], H[:, :n]).sum()

    images_of_s = _images_of_s(kin, jlo, np.random.default_rng(5))
    checked = 0
    for k in range(len(boxes)):
        q = images_of_s(boxes[k, :n], boxes[k, n:])
        mine = np.flatnonzero(of == k)
        inside = ((q[:, None] >= (z - r)[mine][None] - 1e-9) & (q[:, None] <= (z + r)[mine][None] + 1e-9)).all(axis=2)
        assert inside.any(axis=1).all(), f"a point of S in boxed piece {k} maps outside the parts kept for it"
        checked += len(q)
    assert checked > 1000
    band = mark_singular_image(pieces, jlo, jhi, fine)
    checked = 0
    for k in np.unique(pieces.source[boxed]):
        q = images_of_s(lo[k], hi[k])
        cells = np.minimum(np.floor((q - jlo) / cell).astype(np.int64), 2 ** fine - 1)
        assert np.isin(morton(cells, fine), band).all(), f"a point of S in leaf {k} maps outside the band"
        checked += len(q)
    assert checked > 1000


def _without_lifting(kin, *args, **kwargs):
    lifted = kin.lifted_f
    kin.__dict__["lifted_f"] = None   # (the boxes, as where F has no centred form)
    try:
        return singular_pieces(kin, *args, **kwargs)
    finally:
        kin.__dict__["lifted_f"] = lifted


def test_lifted_pieces_of_a_periodic_robot_cover_s_across_the_window_edge():
    """The five-bar across its windows, its pieces near the legs' edges cut in (X, q) (the
    default; the leaves where this happens are those that give boxed pieces without it): their
    enclosures cross the windows' edges, and points of S in those leaves, their joints taken
    modulo 2 pi into the window, lie in the band."""
    kin, (jlo, jhi), (lo, hi) = _fivebar_across_its_windows()
    fine = 9
    cell = (jhi - jlo) / 2 ** fine
    pieces = singular_pieces(kin, lo, hi, 0.15 * cell, overhang=cell)
    boxes = _without_lifting(kin, lo, hi, 0.15 * cell, overhang=cell)
    leaves = np.unique(boxes.source[~boxes.G.any(axis=(1, 2))])
    assert len(leaves) > 30
    lifted = np.isin(pieces.source, leaves)
    assert pieces.G[lifted].any(axis=(1, 2)).all()   # none of them a box
    z, reach = pieces.z[lifted], np.abs(pieces.G[lifted]).sum(axis=2) + pieces.r[lifted]
    assert (((z - reach) < jlo) | ((z + reach) > jhi)).any(axis=1).sum() > 100   # across the windows' edges
    band = mark_singular_image(pieces, jlo, jhi, fine)
    images_of_s = _images_of_s(kin, jlo, np.random.default_rng(6))
    checked = 0
    for k in leaves:
        q = images_of_s(lo[k], hi[k])
        cells = np.minimum(np.floor((q - jlo) / cell).astype(np.int64), 2 ** fine - 1)
        assert np.isin(morton(cells, fine), band).all(), f"a point of S in leaf {k} maps outside the band"
        checked += len(q)
    assert checked > 1000


def test_wrap_copies_hold_every_point_modulo_the_period():
    """Zonotopes of the lifted g straddling a periodic joint's window (the five-bar's): every point
    of each, taken modulo 2 pi into the window, lies in a copy of it moved into the window."""
    robot = load_robot("fivebar")
    windows = ((0.5, 0.5 + 2 * math.pi), (-1.0, -1.0 + 2 * math.pi))
    kin = compile_robot(dataclasses.replace(robot, joint_limits=windows))
    rng = np.random.default_rng(1)
    m = 300
    z = rng.uniform(-8, 8, size=(m, 2))
    G = rng.normal(0, 0.3, size=(m, 2, 2))
    r = rng.uniform(0, 0.2, size=(m, 2))
    z2, G2, r2, owner = wrap_copies(kin, z, G, r)
    jlo = np.array(windows)[:, 0]
    hull = np.abs(G).sum(axis=2) + r
    assert (((z - hull) < jlo - 2 * math.pi * np.floor((z - jlo) / (2 * math.pi)))).any()   # some straddle
    assert len(z2) > m and np.all(owner[:m] == np.arange(m))
    v = rng.uniform(-1, 1, size=(m, 50, 2))
    w = rng.uniform(-1, 1, size=(m, 50, 2))
    points = z[:, None] + np.einsum("mij,mkj->mki", G, v) + r[:, None] * w
    points = jlo + np.mod(points - jlo, 2 * math.pi)
    for k in range(m):
        copies = np.flatnonzero(owner == k)
        # each copy is the original moved by a multiple of the period, and a point p lies in the copy
        # moved by s where p - s is a point of the original: the point that p was wrapped from
        shifts = z2[copies] - z[k]
        assert np.allclose(np.round(shifts / (2 * math.pi)) * 2 * math.pi, shifts)
        assert np.all(G2[copies] == G[k]) and np.all(r2[copies] == r[k])
        lifted = points[k][:, None, :] - shifts[None]                  # back where the original lies
        original = z[k] + np.einsum("ij,kj->ki", G[k], v[k]) + r[k] * w[k]
        hit = np.isclose(lifted, original[:, None, :], atol=1e-9).all(axis=2).any(axis=1)
        assert hit.all(), f"a point of zonotope {k}, modulo the period, lies in none of its copies"


def test_halves_split_each_box_in_two_along_its_axis_and_leave_the_boxes_as_they_are():
    rng = np.random.default_rng(3)
    lo = rng.uniform(-1, 0, (50, 3))
    hi = lo + rng.uniform(0.1, 1, (50, 3))
    axis = rng.integers(0, 3, 50)
    before = lo.copy(), hi.copy()
    L, H = halves(lo, hi, axis)
    assert np.array_equal(lo, before[0]) and np.array_equal(hi, before[1])
    rows = np.arange(50)
    mid = (lo[rows, axis] + hi[rows, axis]) / 2
    assert np.array_equal(H[rows, axis], mid) and np.array_equal(L[50 + rows, axis], mid)
    assert np.array_equal(L[:50], lo) and np.array_equal(H[50:], hi)
    other = np.ones((50, 3), dtype=bool)
    other[rows, axis] = False
    assert np.array_equal(H[:50][other], hi[other]) and np.array_equal(L[50:][other], lo[other])
