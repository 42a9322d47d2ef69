"""The plates of an edge of g's domain across its slab in a box (`analyser.sets.edge_plates`):
g at points of the edge in a box lies in the plate, with the point's own offset as the witness
(every point X of the box on the edge has g(X) in g(x0) + shift + plate (X - x0) + [-r, r]), and
the slab adds a small part of the boxes' images' thickness to g's own remainder."""

import numpy as np
import pytest

from analyser.model.loader import load_robot
from analyser.numerics.kinematics import compile_robot
from analyser.sets.edge_plates import across_edge


def points_on_edge(kin, k, lo, hi, rng, pairs=64, steps=60):
    """Points of edge k (its condition c = 0) in the boxes [lo, hi] (M, n), by bisecting c between
    sampled poses of opposite signs in each box: (points (P, n), their box (P,))."""
    n = kin.robot.n
    j = kin.conditions.index(kin.edges[k].condition)
    c = lambda X: kin.g_real(X, X)[0][:, n + j]
    box = np.repeat(np.arange(len(lo)), pairs)
    a, b = rng.uniform(lo[box], hi[box]), rng.uniform(lo[box], hi[box])
    ca, cb = c(a), c(b)
    keep = (ca > 0) != (cb > 0)
    pos, neg, box = np.where((ca > 0)[:, None], a, b)[keep], np.where((ca > 0)[:, None], b, a)[keep], box[keep]
    for _ in range(steps):
        mid = (pos + neg) / 2
        up = c(mid) > 0
        pos, neg = np.where(up[:, None], mid, pos), np.where(up[:, None], neg, mid)
    return (pos + neg) / 2, box


@pytest.mark.parametrize("name, mode", [("prr3", 2), ("fivebar", 1)])
def test_points_of_an_edge_lie_in_its_plates(name, mode):
    kin = compile_robot(load_robot(name).in_mode(mode))
    n = kin.robot.n
    rng = np.random.default_rng(11)
    blo, bhi = np.array(kin.robot.pose_bounds, dtype=float).T
    checked, thinner = 0, []
    for k, edge in enumerate(kin.edges):
        # boxes about points of the edge, off-centre, of 1/1000 to 1/100 of the pose box
        X0, _ = points_on_edge(kin, k, np.tile(blo, (200, 1)), np.tile(bhi, (200, 1)), rng, pairs=4)
        h = (bhi - blo) * rng.uniform(1 / 2000, 1 / 200, size=(len(X0), 1))
        centre = X0 + rng.uniform(-0.7, 0.7, size=X0.shape) * h
        lo, hi = centre - h, centre + h
        L, H, cL, cH, gL, gH = edge.enclosure.derivatives(lo, hi)
        row = int(np.sum(edge.enclosure.centred[:n]))
        JL, JH = edge.jacobian(lo, hi, (L[:, n + 1:], H[:, n + 1:]))
        JL, JH = JL.reshape(-1, n, n), JH.reshape(-1, n, n)
        with np.errstate(invalid="ignore"):   # (unbounded Jacobians: not used)
            M = (JL + JH) / 2
            r = (np.maximum(JH - M, M - JL) * h[:, None, :]).sum(axis=2)
        plate, r_plate, shift, holds = across_edge(M, r, h, (cL[:, row], cH[:, row]), (gL[:, row], gH[:, row]))
        use = holds & np.isfinite(r).all(axis=1)
        X, box = points_on_edge(kin, k, lo, hi, rng)
        L1, H1 = edge.enclosure(X, X)
        real = np.all(L1[:, n + 1:] > 0, axis=1) & use[box]
        X, box, q = X[real], box[real], ((L1[:, :n] + H1[:, :n]) / 2)[real]
        L0, H0 = edge.enclosure(centre, centre)
        q0 = (L0[:, :n] + H0[:, :n]) / 2
        # the witness: v = (X - x0) / h for the plate's generators
        residual = q - q0[box] - shift[box] - np.einsum("pij,pj->pi", plate[box], X - centre[box])
        for j, period in enumerate(kin.robot.joint_periods):   # g's angles across their cut: a turn apart
            if period is not None:
                residual[:, j] -= period * np.round(residual[:, j] / period)
        assert np.all(np.abs(residual) <= r_plate[box] + 1e-9 * (1 + np.abs(q))), f"edge {k}: a point off its plate"
        checked += len(X)
        # the slab's share of the plate's thickness against the box's image across it
        solid = np.abs(M[use]).sum(axis=2).max(axis=1) * h[use].max(axis=1)
        thinner.append(np.median((r_plate[use] - r[use]).max(axis=1) / solid))
    assert checked > 1000
    assert max(thinner) < 0.2, thinner   # a plate, not the box's image
