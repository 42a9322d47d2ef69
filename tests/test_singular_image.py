"""The band covering g(S): points of the singular surface map into it (whatever the sampling), the
affine enclosure of a box holds the images of its points, and the compiled marking and the
numpy one mark the same cells."""

import numpy as np
import pytest

from analyser.model.loader import load_robot
from analyser.numerics.kinematics import compile_robot
from analyser.sets.workspace import build_workspace
from singular_points import bisect_sign, images_of_s, in_band, poses_on_s
from analyser.sets.raster_c import mark_numpy, separating_axes, start_cells
from analyser.sets.tree import morton
from analyser.sets import singular_image
from analyser.sets.singular_image import (affine_enclosure, mark_singular_image, singular_pieces, thin_across,
                                         zonotope_tests)


def points_on_s(kin, count, seed):
    """Poses on the type-2 singular surface inside W: random poses pulled onto det A = 0 by Newton
    along the gradient (finite differences), kept where the IKM lies within the joint limits."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(kin.robot.pose_bounds).T
    X = rng.uniform(lo, hi, size=(count, kin.robot.n))
    lim = np.array(kin.robot.joint_limits)
    for _ in range(30):
        d = kin.det_A(X)
        grad = np.stack([(kin.det_A(X + e) - kin.det_A(X - e)) / 2e-6 for e in np.eye(kin.robot.n) * 1e-6], axis=1)
        X = X - (d / np.maximum((grad ** 2).sum(axis=1), 1e-300))[:, None] * grad
    ok = np.abs(kin.det_A(X)) < 1e-9 * (1 + np.abs(grad).max(axis=1))
    q = kin.g(X)
    ok &= np.all((q >= lim[:, 0]) & (q <= lim[:, 1]), axis=1)
    return X[ok], q[ok]


@pytest.mark.parametrize("fixture", ["rpr3_fast", "rpr3_default"])
def test_images_of_singular_points_lie_in_the_band(rpr3, fixture, request):
    js = request.getfixturevalue(fixture).joint_space
    X, q = points_on_s(rpr3, 60_000, seed=2)
    assert len(q) > 5000
    assert (js.locate(q) == -1).all()


def test_the_band_is_thin(rpr3_default):
    """About one to two fine cells thick: its volume over the area of g(S) (2,400, measured by
    counting sign changes of the DKM count along random short segments in the joint box)."""
    js = rpr3_default.joint_space
    thickness = js.band_volume() / 2400.0
    w = js.span[0] / (1 << js.fine)
    assert 1.0 * w < thickness < 2.5 * w


def test_affine_enclosure_holds_the_images(rpr3):
    """For points in random pose boxes, g(point) is in the zonotope grown by the remainder box:
    the separating axes are the facet normals of that Minkowski sum, so the test is exact."""
    rng = np.random.default_rng(4)
    lo = rng.uniform([-25, -25, -3], [20, 20, 2.9], size=(400, 3))
    hi = lo + rng.uniform(0.01, 1.0, size=(400, 3)) * [1, 1, 0.1]
    z, G, r = affine_enclosure(rpr3, lo, hi)
    axes = separating_axes(G)
    zrad = np.abs(np.einsum("pak,pkj->paj", axes, G)).sum(axis=2) + np.einsum("pak,pk->pa", np.abs(axes), r)
    for _ in range(20):
        X = lo + rng.random(lo.shape) * (hi - lo)
        d = np.einsum("pak,pk->pa", axes, rpr3.g(X) - z)
        assert np.all(np.abs(d) <= zrad * (1 + 1e-9) + 1e-12)


def test_compiled_and_numpy_marking_agree(rpr3_fast, rpr3):
    ws = rpr3_fast.workspace
    leaves = ws.may_meet_singular[:300]
    lo, hi = ws.tree.bounds(leaves)
    jlo, jhi = np.array(rpr3.robot.joint_limits).T
    fine = 7
    pieces = singular_pieces(rpr3, lo, hi, 0.25 * (jhi - jlo) / (1 << fine))
    band = mark_singular_image(pieces, jlo, jhi, fine, start=3)
    axes, zrad, half = zonotope_tests(pieces.z, pieces.G, pieces.r, (jhi - jlo) / (1 << fine) / 2)
    a, b, inside = start_cells(pieces.z, half, jlo, jhi - jlo, 3)
    ref = mark_numpy(pieces.z[inside], axes[inside], zrad[inside], a[inside], b[inside], jlo, jhi - jlo, fine, 3)
    assert len(band) > 100
    np.testing.assert_array_equal(band, ref)


def test_a_plate_with_its_remainder_along_it_is_thin_across():
    """A piece's enclosure is thin when it lies close to a plane, whatever its remainder along the
    plane: a plate spanned by the x and z axes with a remainder of 5 along z is thin (the test
    joint by joint, r <= target, would cut it on), one with that remainder along y is not."""
    target = np.array([0.1, 0.1, 0.1])
    M = np.array([[[1.0, 0.0, 0.0], [0.0, 0.001, 0.0], [0.0, 0.0, 1.0]]])
    h = np.array([[2.0, 1.0, 2.0]])
    along = np.array([[0.001, 0.001, 0.5]])
    across = np.array([[0.001, 0.5, 0.001]])
    assert thin_across(M, h, along, target)[0]
    assert not thin_across(M, h, across, target)[0]
    tilted = np.array([[[1.0, 0.0, 0.0], [0.0, 0.001, 0.3], [0.0, 0.0, 1.0]]])   # its plane turned: r_z across it
    assert not thin_across(tilted, h, along, target)[0]
    for n in (2, 4):     # the other sizes: the normal of the generators, by perpendiculars or SVD
        M = np.eye(n)[None].copy()
        M[0, 1, 1] = 1e-4
        r = np.full((1, n), 1e-3)
        r[0, 0] = 0.5
        assert thin_across(M, np.ones((1, n)), r, np.full(n, 0.1))[0]
        r[0, 0], r[0, 1] = 1e-3, 0.5
        assert not thin_across(M, np.ones((1, n)), r, np.full(n, 0.1))[0]


def test_pieces_thin_across_still_cover_g_of_s(rpr3_fast, rpr3):
    """With an overhang (the analysis's: one fine cell), fewer pieces, a band about as thin (a
    piece taken whenever its remainder is within the overhang would mark far more cells), and
    the images of points on S in the leaves they are cut from still lie in the cells they mark."""
    ws = rpr3_fast.workspace
    leaves = ws.may_meet_singular[:3000]
    lo, hi = ws.tree.bounds(leaves)
    jlo, jhi = np.array(rpr3.robot.joint_limits).T
    fine = 8
    cell = (jhi - jlo) / (1 << fine)
    strict = singular_pieces(rpr3, lo, hi, 0.15 * cell)
    pieces = singular_pieces(rpr3, lo, hi, 0.15 * cell, overhang=cell)
    assert len(pieces) < len(strict)
    band = mark_singular_image(pieces, jlo, jhi, fine)
    assert len(band) < 1.15 * len(mark_singular_image(strict, jlo, jhi, fine))   # as thin, across (+9 %)
    X, q = points_on_s(rpr3, 60_000, seed=5)
    inside = np.zeros(len(X), dtype=bool)
    for a, b in zip(lo, hi):
        inside |= np.all((X >= a) & (X <= b), axis=1)
    assert inside.sum() > 200
    cells = np.floor((q[inside] - jlo) / cell).astype(np.int64)
    assert np.isin(morton(cells, fine), band).all()


def test_boxed_pieces_images_are_cut_soundly_near_the_edges():
    """Where a leg is almost stretched (a radicand of the 3-PRR's g straddles 0 on a piece) and
    the pieces are not cut in (X, q) (here turned off: a robot whose F has no centred form), a
    piece is taken by its interval box, whose image is a needle along that leg's joint; the
    pieces keep the parts of it where det A(X, q) may vanish (`image_cut.cut_images`). Points of S in such
    pieces (found by bisecting det A(X, g(X)) between sampled poses of opposite signs) map into
    the parts kept for their piece, which are a fraction of the needle."""
    kin = compile_robot(load_robot("prr3").in_mode(2))
    n = kin.robot.n

    ws = build_workspace(kin, 5, 2, True, singular_depth=7)
    lo, hi = ws.tree.bounds(ws.may_meet_singular)
    jlo, jhi = np.array(kin.robot.joint_limits).T
    cell = (jhi - jlo) / 2 ** 8
    lifted = kin.lifted_f
    kin.__dict__["lifted_f"] = None   # (the boxes, as where F has no centred form)
    try:
        pieces = singular_pieces(kin, lo, hi, 0.15 * cell, overhang=cell)
    finally:
        kin.__dict__["lifted_f"] = lifted
    boxed = np.flatnonzero(~pieces.G.any(axis=(1, 2)))
    boxes, of = np.unique(np.hstack([pieces.lo[boxed], pieces.hi[boxed]]), axis=0, return_inverse=True)
    of = of.ravel()
    q_lo, q_hi = pieces.z[boxed] - pieces.r[boxed], pieces.z[boxed] + pieces.r[boxed]
    assert len(boxes) > 300
    L, H = kin.singular_enclosure(boxes[:, :n], boxes[:, n:], det_b=False)
    cells = lambda a, b: np.prod((b - a) / cell + 1, axis=1)   # about the fine cells a box meets
    needles = cells(np.maximum(L[:, :n], jlo), np.minimum(H[:, :n], jhi))
    assert np.bincount(of, weights=cells(q_lo, q_hi)).sum() < 0.7 * needles.sum()
    rng = np.random.default_rng(3)

    def images_of_s(box_lo, box_hi):   # g at points of S in a box, within the joint limits
        q = kin.g(poses_on_s(kin, box_lo, box_hi, rng))
        return q[np.isfinite(q).all(axis=1) & np.all((q >= jlo) & (q <= jhi), axis=1)]

    checked = 0
    for k in rng.permutation(len(boxes))[:300]:
        q = images_of_s(boxes[k, :n], boxes[k, n:])
        mine = np.flatnonzero(of == k)
        inside = ((q[:, None, :] >= q_lo[mine][None] - 1e-9) & (q[:, None, :] <= q_hi[mine][None] + 1e-9)).all(axis=2)
        assert inside.any(axis=1).all(), f"a point of S in piece {k} maps outside the parts kept for it"
        checked += len(q)
    assert checked > 1000
    # and no piece lost on the way: points of S in the leaves the boxed pieces come from lie in the band
    band = mark_singular_image(pieces, jlo, jhi, 8)
    checked = 0
    for k in rng.permutation(np.unique(pieces.source[boxed]))[:150]:
        q = images_of_s(lo[k], hi[k])
        cells = np.minimum(np.floor((q - jlo) / cell).astype(np.int64), 2 ** 8 - 1)
        assert np.isin(morton(cells, 8), band).all(), f"a point of S in leaf {k} maps outside the band"
        checked += len(q)
    assert checked > 1000


@pytest.mark.parametrize("name, mode, depth, fine", [("prr3", 0, 4, 7), ("fivebar", 1, 5, 8)])   # (modes other tests compile)
def test_images_of_the_edges_of_gs_domain_lie_in_the_band(name, mode, depth, fine):
    """Where a leg is stretched or folded (a radicand c of g vanishes: an edge of g's domain, whose
    image bounds Q inside the joint box), the edges' pieces cover its image: points of each edge,
    found by bisecting c between sampled poses of W's boundary leaves, where g is real and within
    the joint limits, map into cells their band marks. Each edge is cut only from the leaves where
    its condition may vanish (`singular_image._edge_rows`): a leaf wrongly dropped loses its points."""
    kin = compile_robot(load_robot(name).in_mode(mode))
    n = kin.robot.n
    assert kin.edges
    ws = build_workspace(kin, depth, 2, True, singular_depth=depth + 2)
    blo, bhi = ws.tree.bounds(ws.boundary)
    jlo, jhi = np.array(kin.robot.joint_limits, dtype=float).T
    cell = (jhi - jlo) / 2 ** fine
    pieces = singular_pieces(kin, blo[:0], bhi[:0], 0.15 * cell, edge_boxes=(blo, bhi), overhang=cell)
    assert len(pieces) and (pieces.surface > 0).all()
    band = mark_singular_image(pieces, jlo, jhi, fine)
    rng = np.random.default_rng(5)
    boxes = rng.permutation(len(blo))[:600]
    a = rng.uniform(blo[boxes], bhi[boxes], size=(24, len(boxes), n)).reshape(-1, n)   # pairs in one box
    z = rng.uniform(blo[boxes], bhi[boxes], size=(24, len(boxes), n)).reshape(-1, n)
    checked = 0
    for k, edge in enumerate(kin.edges):
        j = kin.conditions.index(edge.condition)
        on_edge = lambda X: kin.g_real(X, X)[0][:, n + j]   # c at points (degenerate boxes)
        X, keep = bisect_sign(on_edge, a, z, 50)
        X = X[keep]
        L, H = edge.enclosure(X, X)   # g on the edge, its condition, the other conditions
        q = (L[:, :n] + H[:, :n]) / 2
        ok = np.isfinite(q).all(axis=1) & np.all((q >= jlo) & (q <= jhi), axis=1) & np.all(L[:, n + 1:] > 0, axis=1)
        cells = np.minimum(np.floor((q[ok] - jlo) / cell).astype(np.int64), 2 ** fine - 1)
        assert np.isin(morton(cells, fine), band).all(), f"edge {k}: a point's image is not in the band"
        checked += int(ok.sum())
    assert checked > 1000, checked


def test_an_edges_plate_holds_its_curved_stretch():
    """g = identity (M = I, no remainder of its own) and the edge the unit circle: in boxes it
    crosses, the circle's arc bulges off the plate's chord by about h^2 / 2, which only the
    plate's remainder from the gradient's width covers (dropped, the arc leaves the plate), and
    the plate is far thinner across than the box."""
    from analyser.sets.edge_plates import flatten_on_edge
    rng = np.random.default_rng(2)
    t = rng.uniform(0.1, 1.4, 300)
    h = np.full((300, 2), 0.05)
    m = np.stack([np.cos(t), np.sin(t)], axis=1) * rng.uniform(0.98, 1.02, (300, 1))   # centres near the circle
    d_lo, d_hi = 2 * (m - h), 2 * (m + h)                       # dc/dX = 2X over the box (X > 0 here)
    c = (m ** 2).sum(axis=1) - 1
    c_lo, c_hi = c - 1e-15, c + 1e-15
    M = np.broadcast_to(np.eye(2), (300, 2, 2)).copy()
    shift, G, r, ok = flatten_on_edge(M, h, np.zeros((300, 2)), d_lo, d_hi, c_lo, c_hi)
    assert ok.all() and (np.abs(G).sum(axis=1).min(axis=1) == 0).all()
    assert thin_across(G, np.ones((300, 2)), r, np.full(2, 0.02)).all()     # the box is 0.1 wide
    z = m + shift
    for dropped in (False, True):
        rr = np.zeros_like(r) + 1e-12 if dropped else r
        axes = separating_axes(G)
        zrad = np.abs(np.einsum("pak,pkj->paj", axes, G)).sum(axis=2) + np.einsum("pak,pk->pa", np.abs(axes), rr)
        inside = np.ones(300, dtype=bool)
        for s in np.linspace(0, 1, 41):   # points of the arc within each box
            a = np.arctan2(m[:, 1], m[:, 0]) + (s - 0.5) * 0.2
            X = np.stack([np.cos(a), np.sin(a)], axis=1)
            within = np.all(np.abs(X - m) <= h, axis=1)
            d = np.einsum("pak,pk->pa", axes, X - z)
            inside &= ~within | np.all(np.abs(d) <= zrad * (1 + 1e-9) + 1e-12, axis=1)
        assert inside.all() != dropped


def test_edge_plates_hold_random_curved_edges_in_three_dimensions():
    """g = A X (no remainder of its own) and random quadric edges c = X'QX + b.X + e crossing
    random boxes, c's gradient enclosed over each box (2 Q m + b, widened by 2 |Q| h): every point
    of the edge in a box maps into its plate, which the plate's remainder from the gradient's
    width is needed for (without it, points fall outside)."""
    from analyser.sets.edge_plates import flatten_on_edge
    rng = np.random.default_rng(0)
    n, P = 3, 2000
    A = rng.normal(size=(P, n, n))
    Q = rng.normal(size=(P, n, n)) * rng.uniform(0, 3, (P, 1, 1))
    Q = (Q + Q.transpose(0, 2, 1)) / 2
    b, m, h = rng.normal(size=(P, n)), rng.normal(size=(P, n)), rng.uniform(0.01, 0.5, (P, n))
    e = -(np.einsum("pi,pij,pj->p", m, Q, m) + (b * m).sum(axis=1)) + rng.normal(size=P) * 0.3
    c = lambda X: np.einsum("pi,pij,pj->p", X, Q, X) + (b * X).sum(axis=1) + e
    cm, dc = c(m), 2 * np.einsum("pij,pj->pi", Q, m) + b
    dr = 2 * np.einsum("pij,pj->pi", np.abs(Q), h) * (1 + 1e-9) + 1e-12
    shift, G, r, ok = flatten_on_edge(A, h, np.zeros((P, n)), dc - dr, dc + dr, cm - 1e-12, cm + 1e-12)
    assert ok.mean() > 0.5
    axes = separating_axes(G)
    z = np.einsum("pij,pj->pi", A, m) + shift
    inside = {False: np.ones(P, dtype=bool), True: np.ones(P, dtype=bool)}
    points = 0
    for _ in range(10):   # points of the edge in each box: c bisected between two poses of the box
        a, z2 = m + rng.uniform(-1, 1, (P, n)) * h, m + rng.uniform(-1, 1, (P, n)) * h
        X, crosses = bisect_sign(c, a, z2, 60)
        d = np.einsum("pak,pk->pa", axes, np.einsum("pij,pj->pi", A, X) - z)
        for dropped in (False, True):
            rr = np.full_like(r, 1e-12) if dropped else r
            zrad = np.abs(np.einsum("pak,pkj->paj", axes, G)).sum(axis=2) + np.einsum("pak,pk->pa", np.abs(axes), rr)
            inside[dropped] &= ~(crosses & ok) | np.all(np.abs(d) <= zrad * (1 + 1e-9) + 1e-12, axis=1)
        points += int((crosses & ok).sum())
    assert points > 5000 and inside[False].all() and not inside[True].all()


@pytest.mark.parametrize("name, mode, depth", [("prr3", 0, 4), ("fivebar", 1, 5)])
def test_each_edge_piece_holds_the_images_of_its_points_of_the_edge(name, mode, depth, monkeypatch):
    """An edge's pieces are plates of n - 1 generators in the tangent plane of the edge's image
    (`flatten_on_edge`), not the images of whole boxes: points of the edge {c = 0} in a piece's
    box (bisection of c between sampled poses of the box) map into that piece's own enclosure,
    by the exact separating-axis test of test_affine_enclosure_holds_the_images, and the band of
    the plates is thinner than that of the images of the boxes."""
    kin = compile_robot(load_robot(name).in_mode(mode))
    n = kin.robot.n
    ws = build_workspace(kin, depth, 2, True, singular_depth=depth + 2)
    blo, bhi = ws.tree.bounds(ws.boundary)
    jlo, jhi = np.array(kin.robot.joint_limits, dtype=float).T
    target = 0.15 * (jhi - jlo) / 2 ** (depth + 3)
    pieces = singular_pieces(kin, blo[:0], bhi[:0], target, edge_boxes=(blo, bhi), overhang=target / 0.15)
    norms = np.abs(pieces.G).sum(axis=1)
    plate = (norms.min(axis=1) == 0) & (norms.max(axis=1) > 0)     # a zero generator and others: flattened
    assert plate.mean() > 0.4
    rng = np.random.default_rng(8)
    checked = 0
    for k, edge in enumerate(kin.edges):
        rows = rng.permutation(np.flatnonzero(pieces.surface == k + 1))[:400]
        lo, hi = pieces.lo[rows], pieces.hi[rows]
        c = lambda X: edge.condition_value(X, X)[0][:, 0]
        a, b = rng.uniform(lo, hi, size=(16,) + lo.shape), rng.uniform(lo, hi, size=(16,) + lo.shape)
        a, b = a.reshape(-1, n), b.reshape(-1, n)
        owner = np.tile(rows, 16)
        X, keep = bisect_sign(c, a, b, 50)
        X, owner = X[keep], owner[keep]
        L, H = edge.enclosure(X, X)
        q = (L[:, :n] + H[:, :n]) / 2
        ok = np.isfinite(q).all(axis=1)
        q, owner = q[ok], owner[ok]
        z, G, r = pieces.z[owner], pieces.G[owner], pieces.r[owner]
        axes = separating_axes(G)
        zrad = np.abs(np.einsum("pak,pkj->paj", axes, G)).sum(axis=2) + np.einsum("pak,pk->pa", np.abs(axes), r)
        diff = q - z
        for j, period in enumerate(kin.robot.joint_periods):   # (a periodic joint's centres lie in its window)
            if period is not None:
                diff[:, j] -= period * np.round(diff[:, j] / period)
        d = np.einsum("pak,pk->pa", axes, diff)
        assert np.all(np.abs(d) <= zrad * (1 + 1e-9) + 1e-12), f"edge {k}: a point maps outside its piece"
        checked += len(q)
    assert checked > 2000, checked
    # thinner than the images of the boxes: the band of the same boxes cut without the plates
    monkeypatch.setattr(singular_image, "edge_plates", lambda edge: None)
    boxes = singular_pieces(kin, blo[:0], bhi[:0], target, edge_boxes=(blo, bhi), overhang=target / 0.15)
    fine = depth + 3
    assert len(mark_singular_image(pieces, jlo, jhi, fine)) < 0.85 * len(mark_singular_image(boxes, jlo, jhi, fine))


def test_without_the_centred_form_the_band_still_covers_g_of_s():
    """With ``mean_value=False`` (the natural interval form alone: no pieces cut in (X, q), no image
    cut) the pieces of S near the five-bar's edges are taken by their boxes after a few splits:
    points of S in its leaves, within the joint limits, still map into cells the band marks (the
    edges' pieces cut beside them, as the analysis cuts them)."""
    kin = compile_robot(load_robot("fivebar").in_mode(1))
    fine = 8
    ws = build_workspace(kin, 5, 2, False, singular_depth=7)
    lo, hi = ws.tree.bounds(ws.may_meet_singular)
    jlo, jhi = np.array(kin.robot.joint_limits, dtype=float).T
    cell = (jhi - jlo) / 2 ** fine
    pieces = singular_pieces(kin, lo, hi, 0.15 * cell, mean_value=False, edge_boxes=ws.tree.bounds(ws.boundary),
                             overhang=cell)
    assert (pieces.surface == 0).any() and (pieces.surface > 0).any()
    assert (~pieces.G[pieces.surface == 0].any(axis=(1, 2))).any()   # some pieces of S taken by their boxes
    band = mark_singular_image(pieces, jlo, jhi, fine)
    rng = np.random.default_rng(8)
    checked = 0
    for k in rng.permutation(len(lo))[:500]:
        q = images_of_s(kin, lo[k], hi[k], rng, jlo, jhi)
        assert in_band(q, jlo, cell, fine, band).all(), f"a point of S in leaf {k} maps outside the band"
        checked += len(q)
    assert checked > 1000, checked
