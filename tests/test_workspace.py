"""The workspace tree and the aspects: certified leaves checked by sampling, the paper's two
aspects of the 3-RPR holding Table 1's solutions 2, 3, 6 and 1, 4, 5, and rpr2's aspects
against the closed-form area of two annuli."""

import math

import numpy as np
import pytest

from analyser import solve_dkm
from analyser.sets.aspects import find_aspects
from analyser.sets.workspace import INSIDE_NEG, INSIDE_POS, OUTSIDE, build_workspace

TABLE_1_Q = [14.98, 15.38, 12.0]


@pytest.fixture(scope="module")
def ws_rpr3(rpr3):
    return build_workspace(rpr3, depth=6)


def test_certified_leaves_hold_at_sampled_points(rpr3, ws_rpr3):
    ws, kin = ws_rpr3, rpr3
    rng = np.random.default_rng(0)
    lo_q, hi_q = np.array(kin.robot.joint_limits).T
    for cls, check in [(INSIDE_POS, lambda q, d: np.all((q >= lo_q) & (q <= hi_q), axis=1) & (d > 0)),
                       (INSIDE_NEG, lambda q, d: np.all((q >= lo_q) & (q <= hi_q), axis=1) & (d < 0)),
                       (OUTSIDE, lambda q, d: np.any((q < lo_q) | (q > hi_q), axis=1))]:
        leaves = np.flatnonzero((ws.cls == cls) & ~ws.undecided)
        leaves = rng.choice(leaves, min(3000, leaves.size), replace=False)
        lo, hi = ws.tree.bounds(leaves)
        for _ in range(5):
            X = lo + rng.random(lo.shape) * (hi - lo)
            q = kin.g(X)
            assert check(q, kin.det_A(q, X)).all(), cls


def test_singular_leaves_cover_the_singular_surface(rpr3, ws_rpr3):
    """At random poses of W the certified sign of det A is the sign there; so every segment
    crossing det A = 0 has an end in a singular leaf or leaves of opposite signs."""
    ws, kin = ws_rpr3, rpr3
    rng = np.random.default_rng(1)
    X = rng.uniform(*np.array(kin.robot.pose_bounds).T, size=(200000, 3))
    q = kin.g(X)
    lim = np.array(kin.robot.joint_limits)
    in_w = np.all((q >= lim[:, 0]) & (q <= lim[:, 1]), axis=1)
    leaf = ws.tree.locate(X[in_w])
    sign = ws.sign[leaf]
    true = np.sign(kin.det_A(q[in_w], X[in_w]))
    assert np.all((sign == 0) | (sign == true))
    assert (ws.cls[leaf] != OUTSIDE).all()
    step = np.array([0.1, 0.1, 0.01])
    crossing = np.sign(kin.det_A(X + step)) != np.sign(kin.det_A(X))
    crossing &= in_w & np.all((kin.g(X + step) >= lim[:, 0]) & (kin.g(X + step) <= lim[:, 1]), axis=1)
    assert crossing.sum() > 50
    a, b = ws.sign[ws.tree.locate(X[crossing])], ws.sign[ws.tree.locate(X[crossing] + step)]
    assert np.all((a == 0) | (b == 0) | (a != b))


def test_two_aspects_hold_table_1_as_in_the_paper(rpr3, ws_rpr3):
    asp = find_aspects(ws_rpr3)
    assert len(asp.aspects) == 2
    assert {a.sign for a in asp.aspects} == {1, -1}
    sols = solve_dkm(rpr3, TABLE_1_Q)
    ids = asp.of_leaves(ws_rpr3.tree.locate(sols.poses))
    assert ids[1] == ids[2] == ids[5] != ids[0] == ids[3] == ids[4]
    assert (ids >= 0).all()
    plus = next(a for a in asp.aspects if a.sign > 0)
    assert ids[1] == plus.id          # solutions 2, 3, 6 in WA1, det A > 0
    total = sum(a.volume for a in asp.aspects) + sum(a.volume for a in asp.specks)
    assert total <= ws_rpr3.volume()


def _lens(r1, r2, d):
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        return math.pi * min(r1, r2) ** 2
    a = r1**2 * math.acos((d**2 + r1**2 - r2**2) / (2 * d * r1))
    b = r2**2 * math.acos((d**2 + r2**2 - r1**2) / (2 * d * r2))
    return a + b - 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))


def test_rpr2_aspects_against_the_annuli(rpr2):
    """W is the intersection of two annuli 4 <= |P - A_i| <= 12; its halves y > 0 and y < 0 are the aspects."""
    d, r, R = 10.0, 4.0, 12.0
    area = _lens(R, R, d) - 2 * _lens(r, R, d) + _lens(r, r, d)
    errors = []
    for depth in (7, 9, 11):
        ws = build_workspace(rpr2, depth=depth)
        lo, hi = ws.volume_bounds()
        assert lo <= area <= hi
        asp = find_aspects(ws)
        assert len(asp.aspects) == 2 and {a.sign for a in asp.aspects} == {1, -1}
        c = ws.tree.centres()
        for a in asp.aspects:
            members = asp.label == a.id
            assert np.all(np.sign(c[members, 1]) == a.sign)     # det A > 0 is y > 0
            assert math.isclose(a.volume, asp.aspects[0].volume, rel_tol=1e-12)   # mirror symmetry
        errors.append(abs(sum(a.volume for a in asp.aspects) - area))
    assert errors[2] < errors[1] < errors[0]
    assert errors[2] < 0.005 * area


def test_boundary_leaves_outside_w_link_an_aspect_without_joining_it():
    """A 2-D workspace: an inside region, then a strip of boundary leaves of the same certified
    sign whose centres lie outside W, then boundary leaves whose centres lie in W. The far
    boundary leaves are W along its edge, reached through the strip: one aspect, whose volume
    counts only the leaves with their centre in W."""
    from analyser.sets.tree import tree_from_grid
    from analyser.sets.workspace import LIMIT, Workspace

    grid = np.zeros((8, 8), dtype=np.int8)       # columns: 0-3 inside, 4 strip, 5 far boundary, 6-7 outside
    grid[:, 4], grid[:, 5] = 1, 2
    tree, label = tree_from_grid(np.zeros(2), np.full(2, 8.0), [False, False], grid.T.copy())
    cls = np.where(label == 0, INSIDE_POS, LIMIT).astype(np.int8)
    centre = tree.centres(np.arange(len(tree)))
    cls[centre[:, 0] > 6] = OUTSIDE
    inside = (cls == INSIDE_POS) | ((cls == LIMIT) & (centre[:, 0] > 5))
    sign = np.where(cls == OUTSIDE, 0, 1).astype(np.int8)
    n = len(tree)
    ws = Workspace(tree=tree, cls=cls, sign=sign, undecided=np.zeros(n, bool), centre_inside=inside,
                   centre_sign=sign, type1=np.zeros(n, bool))
    asp = find_aspects(ws)
    assert len(asp.aspects) == 1 and asp.specks == ()
    assert asp.aspects[0].volume == pytest.approx(tree.volumes()[inside].sum())
    strip = (cls == LIMIT) & ~inside
    assert np.all(asp.label[strip] == -1) and np.all(asp.label[inside] == 0)


def test_aspects_cut_by_a_false_barrier_are_joined_by_certified_paths_and_never_across_s(rpr2):
    """rpr2's aspects are W's halves y > 0 and y < 0 (S is y = 0). Leaves across a slab
    2.6 < x < 3.4 marked singular (as leaves too coarse to certify det A's sign along a thin
    passage) cut each half in two: four aspects. Pose segments between the neighbours of a grid
    over the whole pose box are tried: those certified in W - S join each half's two parts again,
    and none joins the halves (the vertical segments across y = 0 cross S), nor certifies a
    segment that leaves W."""
    from dataclasses import replace

    from analyser.sets.aspects import certified_segments, join_aspects
    from analyser.sets.workspace import SINGULAR

    ws = build_workspace(rpr2, depth=7)
    lo, hi = ws.tree.bounds()
    slab = (lo[:, 0] < 3.4) & (hi[:, 0] > 2.6) & (ws.cls != OUTSIDE)
    cut = replace(ws, cls=np.where(slab, SINGULAR, ws.cls).astype(np.int8), sign=np.where(slab, 0, ws.sign).astype(np.int8))
    before = find_aspects(cut)
    assert len(before.aspects) == 4 and len(find_aspects(ws).aspects) == 2

    x, y = np.meshgrid(np.linspace(-11.9, 21.9, 69), np.linspace(-11.9, 11.9, 49), indexing="ij")
    points = np.stack([x.ravel(), y.ravel()], axis=1)
    index = np.arange(points.shape[0]).reshape(x.shape)
    edges = np.concatenate([np.stack([index[:-1].ravel(), index[1:].ravel()], axis=1),
                            np.stack([index[:, :-1].ravel(), index[:, 1:].ravel()], axis=1)])
    sign = certified_segments(rpr2, cut, points[edges[:, 0]], points[edges[:, 1]])
    a, b = points[edges[:, 0]], points[edges[:, 1]]
    assert np.all(sign[(a[:, 1] < 0) != (b[:, 1] < 0)] == 0)            # across S: never
    t = np.linspace(0, 1, 33)[:, None, None]
    along = a + t * (b - a)                                               # (33, E, 2)
    q = rpr2.g(along.reshape(-1, 2)).reshape(33, -1, 2)
    in_w = np.all((q >= 4) & (q <= 12), axis=2).all(axis=0)
    assert np.all(in_w[sign != 0])                                        # a certified segment stays in W
    assert np.all(sign[sign != 0] == np.sign(a[sign != 0, 1]))           # with det A's sign: y's
    assert (sign != 0).sum() > 0.5 * in_w.sum()

    # diagonal chords, four grid steps long: a box hull may leave W where the chord does not, and
    # its halves' hulls do not: more certified with halvings than without, each in W with y's sign
    far = np.concatenate([np.stack([index[:-4, :-4].ravel(), index[4:, 4:].ravel()], axis=1),
                          np.stack([index[:-4, 4:].ravel(), index[4:, :-4].ravel()], axis=1)])
    whole, halved = (certified_segments(rpr2, cut, points[far[:, 0]], points[far[:, 1]], halvings=k) for k in (0, 6))
    assert np.all(whole[whole != 0] == halved[whole != 0]) and (halved != 0).sum() > (whole != 0).sum() + 20
    a4, b4 = points[far[:, 0]], points[far[:, 1]]
    q4 = rpr2.g((a4 + t * (b4 - a4)).reshape(-1, 2)).reshape(33, -1, 2)
    assert np.all(np.all((q4 >= 4) & (q4 <= 12), axis=2).all(axis=0)[halved != 0])
    assert np.all(halved[halved != 0] == np.sign(a4[halved != 0, 1]))

    joined, report = join_aspects(rpr2, cut, before, points, edges)
    assert report["segments"] == len(edges) and report["certified"] == int((sign != 0).sum())
    assert len(joined.aspects) == 2 and {a.sign for a in joined.aspects} == {1, -1}
    assert sorted(len(g) for g in joined.joined) == [2, 2]
    c = ws.tree.centres()
    for a_ in joined.aspects:
        members = joined.label == a_.id
        assert np.all(np.sign(c[members, 1]) == a_.sign)
        assert a_.volume == pytest.approx(sum(b_.volume for b_ in before.aspects
                                              if np.any(before.label[members] == b_.id)))
    assert np.array_equal(joined.label >= 0, before.label >= 0)
    # the same segments with those across the slab left out join nothing
    keep = ~((np.minimum(a[:, 0], b[:, 0]) < 3.4) & (np.maximum(a[:, 0], b[:, 0]) > 2.6))
    same, report = join_aspects(rpr2, cut, before, points, edges[keep])
    assert len(same.aspects) == 4 and same.joined == () and report["joined"] == []


def test_sheet_paths_join_a_mixed_sheets_poses_at_face_adjacent_cells_of_its_domain():
    """`sheet_paths`: the poses of a sheet found in two aspects, at the reached cells of its
    domain, paired where the cells share a face; other domains, other sheets and cells not
    reached are left out."""
    from analyser.sets.sheets import Sheets, sheet_paths
    from analyser.sets.tree import tree_from_grid

    grid = np.arange(16).reshape(4, 4)            # 16 distinct labels: 16 leaves of one cell
    tree, _ = tree_from_grid(np.zeros(2), np.full(2, 4.0), [False, False], grid)
    c = tree.centres()
    dom = np.where(c[:, 0] < 2, 0, 1)             # domain 0: the left half, 8 cells
    reached = ~((c[:, 0] == 0.5) & (c[:, 1] == 0.5))  # one cell of domain 0 not reached
    solutions = np.stack([c, c + 100], axis=1)    # two sheets
    sheets = Sheets(tree=tree, node_domain=dom, reached=reached, solutions=solutions, seeds={0: 1, 1: 8},
                    sheet_aspect={}, orbit={}, loops={}, nontrivial=[], failures={}, unreached_volume={},
                    mixed_aspects=[(0, 1, [0, 2])])
    points, edges = sheet_paths(sheets)
    cells = np.flatnonzero((dom == 0) & reached)
    assert np.array_equal(points, c[cells] + 100)
    a, b = points[edges[:, 0]] - 100, points[edges[:, 1]] - 100
    assert np.allclose(np.abs(a - b).sum(axis=1), 1.0)   # face neighbours, one cell apart
    assert len(edges) == 10 - 2                           # the left half's 10 inner faces, less the 2 of the cell left out


def test_cells_at_the_seam_of_a_periodic_axis_reach_past_it():
    """The window [-pi, pi] of a periodic angle in floating point spans less than 2 pi (pi rounds
    down): the cells at its seam reach one ulp past it; the other cells and the other axes span
    lo + c w .. lo + (c + 1) w, so that neighbours' faces are the same floats at any levels (c w + w
    left 27,000 one-ulp gaps on [-pi, pi] over levels 1 to 15, the true -pi/4 in one at level 5)."""
    from analyser.sets.tree import corners
    lo, hi = np.array([-2.0, -math.pi]), np.array([3.0, math.pi])
    coords = np.array([[0, 0], [3, 7], [5, 3]])
    c_lo, c_hi = corners(lo, hi, (False, True), 3, coords)
    assert c_lo[0, 1] < -math.pi and c_hi[1, 1] > math.pi     # past float(pi): the true pi is inside
    width = (hi - lo) / 8
    assert np.array_equal(c_lo[1:], (lo + coords * width)[1:]) and c_lo[0, 0] == lo[0]
    assert np.array_equal(c_hi[[0, 2]], (lo + (coords + 1) * width)[[0, 2]])
    for level in (5, 10, 15):   # every face, and faces across two levels
        k = np.arange(1 << level)[:, None].repeat(2, axis=1)
        a_lo, a_hi = corners(lo, hi, (False, True), level, k)
        assert np.array_equal(a_hi[:-1], a_lo[1:])
        _, b_hi = corners(lo, hi, (False, True), level + 1, 2 * k + 1)   # the upper child's upper face
        assert np.array_equal(a_hi, b_hi)


def test_a_singular_plane_on_the_seam_of_a_periodic_angle_is_found():
    """tests/robots/rpr3_similar.py (the platform its base scaled by 1/2) is singular on the whole
    plane phi = pi, the seam of phi's window. The cells on its two sides had been certified
    det A > 0 and det A < 0 (float(pi) < pi: the plane fell between them), the band missed the
    plane's image, and the joint space lost its 2-solution domains: 4,000 of 10,000 checks
    mismatched (a user's robot, found by a user-acceptance pass)."""
    from pathlib import Path

    from analyser import Options, analyse, load_robot
    robot = load_robot(Path(__file__).parent / "robots" / "rpr3_similar.py")
    a = analyse(robot, Options(depth=4), progress=False)
    assert a.problems() == [] and a.checks["count_mismatch"] == 0
    assert sorted({j.solutions for j in a.domains.joint_domains}) == [0, 2, 4]
