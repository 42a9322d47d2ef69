"""The pieces of S cut in the space of (X, q) where g is not Lipschitz (a leg almost stretched):
points of S in such pose boxes, found by bisection without the analysis, map into the cells
their plates mark, and those plates are a small part of the needles that the boxes' interval
images are."""

import numpy as np
import pytest
import sympy as sp

from analyser.model.loader import load_robot
from analyser.numerics.kinematics import compile_robot
from analyser.numerics.enclosure import IntervalFunction
from analyser.numerics.expression_facts import domain_conditions
from analyser.numerics.pose_boxes import RootedJacobian
from analyser.sets.image_cut import halves
from analyser.sets.lifted_pieces import contract_joints, left_null, lifted_pieces
from analyser.sets.singular_image import SingularPieces, mark_singular_image, wrap_copies, zonotope_tests
from analyser.sets.workspace import build_workspace
from singular_points import images_of_s, in_band

FINE = 8   # the plates' target: 0.15 of a cell of this grid


def edge_boxes(kin, depth):
    """Leaves of S (workspace at ``depth``, S at depth + 2) that an edge of g's domain crosses (a
    radicand straddles 0), with the enclosure of g over each."""
    ws = build_workspace(kin, depth, 2, True, singular_depth=depth + 2)
    lo, hi = ws.tree.bounds(ws.may_meet_singular)
    L, H = kin.g_real(lo, hi)
    n = kin.robot.n
    edge = np.any((L[:, n:] < 0) & (H[:, n:] >= 0), axis=1)
    return lo[edge], hi[edge], L[edge, :n], H[edge, :n]


@pytest.mark.parametrize("name, mode, depth", [("prr3", 2, 5), ("fivebar", 1, 6)])
def test_points_of_s_near_the_edges_map_into_their_plates(name, mode, depth):
    kin = compile_robot(load_robot(name).in_mode(mode))
    n = kin.robot.n
    jlo, jhi = np.array(kin.robot.joint_limits, dtype=float).T
    cell = (jhi - jlo) / 2 ** FINE
    lo, hi, q_lo, q_hi = edge_boxes(kin, depth)
    assert len(lo) > 100
    z, G, r, p_lo, p_hi, of, evaluations = lifted_pieces(kin, lo, hi, q_lo, q_hi, 0.15 * cell)
    assert evaluations >= len(lo) and len(z) > 0
    assert np.all((p_lo >= lo[of] - 1e-12) & (p_hi <= hi[of] + 1e-12))   # each piece within its box
    z, G, r, own = wrap_copies(kin, z, G, r)
    e = np.empty((len(z), n))
    pieces = SingularPieces(z=z, G=G, r=r, lo=e, hi=e, source=of[own], surface=np.zeros(len(z), dtype=np.int64),
                            evaluations=evaluations)
    band = mark_singular_image(pieces, jlo, jhi, FINE)
    # thin: far fewer cells than the needles, the boxes' interval images (0.04 to 0.06 measured)
    span = lambda a, b: np.prod((np.minimum(b, jhi) - np.maximum(a, jlo)).clip(0) / cell + 1, axis=1)
    assert len(band) < 0.25 * span(q_lo, q_hi).sum()
    axes, radii, _ = zonotope_tests(z, G, r, np.zeros(n))   # a point is in a plate iff within it on every axis
    rng = np.random.default_rng(4)
    checked = 0
    for k in rng.permutation(len(lo))[:800]:
        q = images_of_s(kin, lo[k], hi[k], rng, jlo, jhi)
        assert in_band(q, jlo, cell, FINE, band).all(), f"a point of S in box {k} maps outside the band"
        mine = np.flatnonzero(pieces.source == k)   # and inside a plate cut from its own box (plates a
        inside = np.abs(np.einsum("pan,mn->mpa", axes[mine], q) - np.einsum("pan,pn->pa", axes[mine], z[mine])) \
            <= radii[mine] * (1 + 1e-9) + 1e-9                  # tenth as thick fail)
        assert inside.all(axis=2).any(axis=1).all(), f"a point of S in box {k} maps outside its plates"
        checked += len(q)
    assert checked > 1000


def _near(q, centre, periods):
    """q with each periodic joint moved by whole periods to lie within half a period of ``centre``
    (the lifted branch's values, which need not lie in the joint window)."""
    out = q.copy()
    for j, p in enumerate(periods):
        if p is not None:
            out[:, j] = centre[j] + np.mod(q[:, j] - centre[j] + p / 2, p) - p / 2
    return out


@pytest.mark.parametrize("name, mode, depth", [("prr3", 2, 5), ("fivebar", 1, 6)])
def test_joint_boxes_narrowed_by_fs_mean_value_form_keep_every_zero_of_f(name, mode, depth):
    """`contract_joints` on boxes of (X, q) at the edges of g's domain, their joint boxes halved
    twice along the widest joint as the cutting does: every (X, g(X)) with X sampled in the pose
    box and g(X) in the joint box (a zero of F there) keeps g(X) in the narrowed joint box, and
    some joint boxes narrow or empty (the 3-PRR's: 7.5 % narrowed, 1 % emptied; the five-bar's:
    67 % narrowed, to 0.61 of their widths on average, 15 % emptied; measured)."""
    kin = compile_robot(load_robot(name).in_mode(mode))
    n, periods = kin.robot.n, kin.robot.joint_periods
    lo, hi, q_lo, q_hi = edge_boxes(kin, depth)
    q_lo, q_hi = np.maximum(q_lo, kin.stops[0]), np.minimum(q_hi, kin.stops[1])
    ok = np.all(np.isfinite(q_lo) & np.isfinite(q_hi) & (q_lo <= q_hi), axis=1)
    lo, hi, q_lo, q_hi = lo[ok], hi[ok], q_lo[ok], q_hi[ok]
    for _ in range(2):
        b_lo, b_hi = halves(np.hstack([lo, q_lo]), np.hstack([hi, q_hi]), n + np.argmax(q_hi - q_lo, axis=1))
        lo, hi, q_lo, q_hi = b_lo[:, :n], b_hi[:, :n], b_lo[:, n:], b_hi[:, n:]
    _, _, cL, cH, JL, JH = kin.lifted_f.derivatives(np.hstack([lo, q_lo]), np.hstack([hi, q_hi]))
    c_lo, c_hi = contract_joints(cL, cH, JL, JH, lo, hi, q_lo, q_hi)
    assert np.all((c_lo >= q_lo) & (c_hi <= q_hi))
    narrowed = np.any((c_lo > q_lo) | (c_hi < q_hi), axis=1)
    assert narrowed.mean() > 0.05 and np.any(c_lo > c_hi, axis=1).mean() > 0.005
    rng = np.random.default_rng(6)
    checked = 0
    for k in rng.permutation(len(lo))[:1500]:
        X = rng.uniform(lo[k], hi[k], size=(300, n))
        q = kin.g(X)
        real = np.isfinite(q).all(axis=1)
        q = _near(q[real], (q_lo[k] + q_hi[k]) / 2, periods)
        q = q[np.all((q >= q_lo[k]) & (q <= q_hi[k]), axis=1)]
        tol = 1e-12 * (1 + np.abs(q))
        assert np.all((q >= c_lo[k] - tol) & (q <= c_hi[k] + tol)), f"a zero of F in box {k} left its narrowed joints"
        checked += len(q)
    assert checked > 5000


def test_g_jacobians_with_roots_as_inputs_hold_the_jacobian_and_are_bounded_where_the_natural_form_is_not():
    """The 3-RRR's dg/dX over its leaves of S (`RootedJacobian`: each leg's sqrt(l1^2 d^2 - k^2)
    from the radicand's centred form): point Jacobians at poses sampled in the boxes lie in the
    enclosures; against the natural form of the same entries (the square roots evaluated in
    place), every box bounded there is bounded here, and most of those unbounded there are
    bounded here (46 % on these leaves of depth 7, 73 % on the default preset's of depth 9; measured)."""
    kin = compile_robot(load_robot("rrr3").in_mode(0))
    n = 3
    ws = build_workspace(kin, 5, 2, True, singular_depth=7)
    lo, hi = ws.tree.bounds(ws.may_meet_singular)
    rooted = kin.g_jacobian_enclosure()
    assert rooted.n_roots == 3
    natural = IntervalFunction(list(sp.Matrix(kin.symbolic.g).jacobian(kin.robot.pose)), kin.robot.pose)
    L, H = rooted(lo, hi)
    nL, nH = natural(lo, hi)
    bounded = np.isfinite(L).all(axis=1) & np.isfinite(H).all(axis=1)
    was = np.isfinite(nL).all(axis=1) & np.isfinite(nH).all(axis=1)
    assert np.all(bounded[was]) and (bounded & ~was).sum() > 0.3 * (~was).sum() > 100
    both = bounded & was
    assert np.median(((H - L)[both] / (nH - nL)[both]).max(axis=1)) < 1.0   # and narrower
    # the radicands given by the caller (as the pieces of S give those of their own enclosure)
    gL, gH = kin.g_real(lo, hi)
    L2, H2 = rooted(lo, hi, (gL[:, n:], gH[:, n:]))
    rng = np.random.default_rng(7)
    checked = 0
    for k in rng.permutation(len(lo))[:500]:
        X = rng.uniform(lo[k], hi[k], size=(50, n))
        J = kin.g_jacobian(X).reshape(len(X), n * n)
        J = J[np.isfinite(J).all(axis=1)]
        tol = 1e-9 * (1 + np.abs(J))
        for a, b in ((L, H), (L2, H2)):
            assert np.all((J >= a[k] - tol) & (J <= b[k] + tol)), f"dg/dX at a pose of box {k} lies outside its enclosure"
        checked += len(J)
    assert checked > 5000


def test_rooted_jacobians_take_nested_and_acos_roots_and_hold_the_jacobian():
    """A radicand holding another's root (sqrt(x - sqrt(y)), as the 3-RPS's do) and an acos's
    1 - u^2: every odd half-power of a condition becomes a root input, the enclosures hold the
    Jacobian at sampled points (radicands computed, or given as the pieces give them), and
    conditions of the wrong number are refused."""
    x, y = sp.symbols("x y", real=True)
    g = (sp.sqrt(x - sp.sqrt(y)) + y, sp.acos(y / 4) * x)
    conditions = domain_conditions(g)
    J = sp.Matrix(g).jacobian((x, y))
    rooted = RootedJacobian(J, (x, y), conditions, f"test-nested-{abs(hash(sp.srepr(J))):x}")
    assert rooted.n_roots == 3
    for order in (conditions[::-1], conditions[1:] + conditions[:1]):   # matched whatever the order
        assert RootedJacobian(J, (x, y), order, f"test-nested-{abs(hash(sp.srepr(order))):x}").n_roots == 3
    left = [a for e in rooted.entries.exprs for a in e.atoms(sp.Pow) if a.base in conditions]
    assert left == [], left
    point = sp.lambdify((x, y), J, "numpy")
    rng = np.random.default_rng(8)
    c = rng.uniform([1.5, 0.1], [3.0, 1.5], size=(300, 2))
    w = rng.uniform(0.001, 0.3, size=(300, 2))
    lo, hi = c - w, c + w
    cL, cH = IntervalFunction(list(conditions), (x, y), mean_value=True)(lo, hi)
    for L, H in (rooted(lo, hi), rooted(lo, hi, (cL, cH))):
        assert np.isfinite(L).all(axis=1).mean() > 0.5
        for k in range(len(lo)):
            X = rng.uniform(lo[k], hi[k], size=(40, 2))
            X = X[(X[:, 1] >= 0) & (X[:, 0] > np.sqrt(np.abs(X[:, 1])))]
            Jp = np.array([np.array(point(*p), dtype=float).ravel() for p in X]).reshape(-1, 4)
            tol = 1e-9 * (1 + np.abs(Jp))
            assert np.all((Jp >= L[k] - tol) & (Jp <= H[k] + tol)), f"the Jacobian at a point of box {k} lies outside"
    with pytest.raises(ValueError):
        rooted(lo, hi, (cL[:, :2], cH[:, :2]))


@pytest.mark.parametrize("n", [2, 3, 4])
def test_left_null_vectors_are_as_good_as_the_svds(n):
    """The plates' row combination w (`left_null`, cofactors and a power step for n <= 3): a unit
    vector whose |w^T A| is within 1 % of the least singular value, on matrices near singular (the
    pieces of S), exactly singular, and of rank n - 2 (where the cofactors vanish: the SVD)."""
    rng = np.random.default_rng(n)
    U, S, Vt = np.linalg.svd(rng.normal(size=(20000, n, n)))
    S[:, -1] *= rng.uniform(0, 0.3, len(S))
    S[:100, -1] = 0.0
    S[100:110, -2:] = 0.0
    A = np.einsum("pij,pj,pjk->pik", U, S, Vt)
    w = left_null(A)
    assert np.allclose(np.linalg.norm(w, axis=1), 1.0, atol=1e-12)
    residual = np.linalg.norm(np.einsum("pi,pij->pj", w, A), axis=1)
    least = np.linalg.svd(A, compute_uv=False)[:, -1]
    assert np.all(residual <= 1.01 * least + 1e-12 * np.abs(A).max(axis=(1, 2)))
    assert np.median(residual / np.maximum(least, 1e-300)) < 1.001
