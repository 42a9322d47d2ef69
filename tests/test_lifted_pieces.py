"""The pieces of S cut in the space of (X, q) where g is not Lipschitz (a leg almost stretched):
points of S in such pose boxes, found by bisection without the analysis, map into the cells
their plates mark, and those plates are a small part of the needles that the boxes' interval
images are."""

import numpy as np
import pytest

from analyser.model.loader import load_robot
from analyser.numerics.kinematics import compile_robot
from analyser.sets.lifted_pieces import lifted_pieces
from analyser.sets.singular_image import SingularPieces, mark_singular_image, wrap_copies, zonotope_tests
from analyser.sets.tree import morton
from analyser.sets.workspace import build_workspace
from singular_points import poses_on_s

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
        q = kin.g(poses_on_s(kin, lo[k], hi[k], rng))
        q = kin.wrap_joints(q[np.isfinite(q).all(axis=1)])
        q = q[np.all((q >= jlo) & (q <= jhi), axis=1)]
        cells = np.minimum(np.floor((q - jlo) / cell).astype(np.int64), 2 ** FINE - 1)
        assert np.isin(morton(cells, FINE), band).all(), f"a point of S in box {k} maps outside the band"
        mine = np.flatnonzero(pieces.source == k)   # and inside a plate cut from its own box (plates a
        inside = np.abs(np.einsum("pan,mn->mpa", axes[mine], q) - np.einsum("pan,pn->pa", axes[mine], z[mine])) \
            <= radii[mine] * (1 + 1e-9) + 1e-9                  # tenth as thick fail)
        assert inside.all(axis=2).any(axis=1).all(), f"a point of S in box {k} maps outside its plates"
        checked += len(q)
    assert checked > 1000
