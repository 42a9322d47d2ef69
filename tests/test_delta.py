"""Clavel's Delta (robots/delta.py) against references written here.

The references: the direct kinematics as the intersection of three spheres of radius L2 about
the centres C_i(theta_i), in closed form (two plane equations give a line, the first sphere a
quadratic on it); each leg's two elbows from its own equation a cos t + b sin t + c = 0 solved as
t = atan2(b, a) +- acos(-c / sqrt(a^2 + b^2)); the workspace from the distance of X + r e_i to the
arm's circle, which must span L2 (a geometric test, not the IKM's radicand), by Monte Carlo;
det A = 8 det[P_i - E_i].
"""

import numpy as np
import pytest

from analyser import compile_robot, load_robot, solve_dkm
from analyser.sets.workspace import OUTSIDE, build_workspace

R, r, L1, L2 = 10.0, 4.0, 8.0, 14.0
T = np.radians([0.0, 120.0, 240.0])
E = np.column_stack([np.cos(T), np.sin(T), np.zeros(3)])          # e_i
EZ = np.array([0.0, 0.0, 1.0])
TANG = np.cross(EZ, E)                                             # e_z x e_i


def centres(q):
    """(N, 3, 3) the centres C_i(theta_i) of the forearms' spheres: P_i - E_i = X - C_i."""
    q = np.atleast_2d(q)
    return (R - r + L1 * np.cos(q))[:, :, None] * E[None] - (L1 * np.sin(q))[:, :, None] * EZ


def three_spheres(q):
    """Closed-form DKM: (N, 2, 3) the two intersections of the three spheres and (N,) the
    discriminant of the quadratic on the line (< 0: none), relative to its scale."""
    C = centres(q)
    M = 2 * (C[:, 1:] - C[:, :1])                                   # 2 (C_i - C_1) . X = |C_i|^2 - |C_1|^2
    rhs = (C[:, 1:] ** 2).sum(axis=2) - (C[:, :1] ** 2).sum(axis=2)
    d = np.cross(M[:, 0], M[:, 1])                                  # the line's direction
    X0 = np.stack([np.linalg.lstsq(m, b, rcond=None)[0] for m, b in zip(M, rhs)])
    p = X0 - C[:, 0]
    a2, a1, a0 = (d * d).sum(1), 2 * (p * d).sum(1), (p * p).sum(1) - L2**2
    disc = a1**2 - 4 * a2 * a0
    t = (-a1[:, None] + np.array([1, -1]) * np.sqrt(np.maximum(disc, 0))[:, None]) / (2 * a2[:, None])
    return X0[:, None] + t[:, :, None] * d[:, None], disc / (a2 * L2**2)


def local(X):
    """(N, 3, 3): the coordinates (u, w, h) of X + r e_i - A_i along e_i, e_z x e_i and e_z."""
    X = np.atleast_2d(X)
    v = X[:, None, :] + (r - R) * E[None]
    return np.stack([(v * E).sum(2), (v * TANG).sum(2), v[:, :, 2]], axis=2)


def in_w(X):
    """Each leg reaches X: the distance from X + r e_i to the arm's circle (radius L1 about A_i in
    the leg's vertical plane) spans L2."""
    u, w, h = np.moveaxis(local(X), 2, 0)
    rad = np.hypot(u, h)
    near, far = np.hypot(rad - L1, w), np.hypot(rad + L1, w)
    return np.all((near <= L2) & (L2 <= far), axis=1)


def elbows(X):
    """(N, 3, 2) each leg's two arm angles reaching X (NaN where it does not)."""
    u, w, h = np.moveaxis(local(X), 2, 0)
    a, b, c = -2 * L1 * u, 2 * L1 * h, u**2 + w**2 + h**2 + L1**2 - L2**2
    with np.errstate(invalid="ignore"):
        half = np.arccos(-c / np.hypot(a, b))
    phi = np.arctan2(b, a)
    return np.stack([phi + half, phi - half], axis=2)


def turn(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(scope="module")
def kin():
    return compile_robot(load_robot("delta"))


def test_the_file_declares_eight_modes_and_a_box_that_holds_w(kin):
    robot = kin.robot
    assert robot.n == 3 and len(robot.modes) == 8 and all(p is not None for p in robot.joint_periods)
    lo, hi = np.array(robot.pose_bounds).T
    rng = np.random.default_rng(3)
    X = rng.uniform(2 * lo, 2 * hi, (400_000, 3))
    w = X[in_w(X)]
    assert len(w) > 1000 and np.all((w > lo) & (w < hi))


def test_dkm_counts_and_poses_match_three_spheres(kin):
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (800, 3))
    ref, disc = three_spheres(q)
    clear = np.abs(disc) > 1e-6                       # no two solutions about to merge
    q, ref, disc = q[clear], ref[clear], disc[clear]
    assert len(q) > 700 and (disc > 0).sum() > 300 and (disc < 0).sum() > 30
    batch = solve_dkm(kin, q)
    assert np.array_equal(batch.counts, np.where(disc > 0, 2, 0))
    assert batch.residual.max() <= 1e-9
    for i in np.flatnonzero(disc > 0):
        got = batch.poses[batch.owner == i]
        err = np.abs(got[:, None, :] - ref[i][None]).max(axis=2)
        assert err.min(axis=1).max() < 1e-8 and err.min(axis=0).max() < 1e-8


def test_each_solution_lies_in_the_working_mode_of_its_elbows(kin):
    """The DKM's solutions of random joint vectors are attributed to exactly one working mode,
    whose IKM gives back q to 1e-9, and each leg's angle is one of its two elbows; the usual
    assembly (below the base, the arms out and down) is mode 0."""
    rng = np.random.default_rng(5)
    q = rng.uniform(-np.pi, np.pi, (300, 3))
    batch = solve_dkm(kin, q)
    X, qq = batch.poses, q[batch.owner]
    assert len(X) > 150
    modes = kin.modes_of(qq, X)
    assert np.all(modes.sum(axis=1) == 1)
    robot = kin.robot
    for k in range(8):
        sel = modes[:, k]
        if sel.any():
            mk = compile_robot(robot.in_mode(k))
            assert np.abs(turn(mk.g(X[sel]) - qq[sel])).max() < 1e-9
    two = elbows(X)
    assert np.all(np.abs(turn(two - qq[:, :, None])).min(axis=2) < 1e-8)
    usual = np.array([[0.5, 0.6, 0.4], [1.0, 0.2, 0.7]])
    b = solve_dkm(kin, usual)
    low = b.poses[:, 2] < 0
    assert low.sum() == 2 and np.all(kin.modes_of(usual[b.owner[low]], b.poses[low])[:, 0])


def test_det_a_is_eight_times_the_forearms_determinant(kin):
    rng = np.random.default_rng(11)
    X = rng.uniform(*np.array(kin.robot.pose_bounds).T, (20000, 3))
    X = X[in_w(X)][:300]
    q = kin.g(X)
    forearms = X[:, None, :] - centres(q)
    assert np.allclose(kin.det_A(q, X), 8 * np.linalg.det(forearms), rtol=1e-9, atol=1e-9)
    # the forearms flat at theta = 0 (R - r + L1 = L2): the two assemblies meet at X = 0
    assert abs(kin.det_A(np.zeros(3), np.zeros(3))) < 1e-9


def test_w_is_where_each_leg_spans_its_forearm(kin):
    """vol W at depth 5 against a Monte Carlo estimate of the geometric reach (within 2 %), inside
    the certified bounds, and no sampled point of W in a leaf certified outside it."""
    ws = build_workspace(kin, 5, singular_depth=5)
    lo, hi = np.array(kin.robot.pose_bounds).T
    rng = np.random.default_rng(2)
    X = lo + rng.random((1_000_000, 3)) * (hi - lo)
    inside = in_w(X)
    mc = inside.mean() * np.prod(hi - lo)
    assert abs(ws.volume() - mc) <= 0.02 * mc, (ws.volume(), mc)
    v_lo, v_hi = ws.volume_bounds()
    assert v_lo < mc < v_hi
    assert not inside[ws.cls[ws.tree.locate(X)] == OUTSIDE].any()
