"""The 3-RPS (robots/rps3.py) against references written here.

The references: the full six-coordinate pose of the platform built from z-y-z Euler angles, with
the parasitic motion (x, y, psi) solved numerically from the three constraints "leg i stays in
the plane of its revolute joint", which checks the file's closed form; leg lengths from that
geometry for the workspace (Monte Carlo) and the direct kinematics (a multi-start Newton oracle);
the bounds on the number of assembly modes (16 for the 3-RPS, 8 in this operation mode).
"""

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from analyser import Options, analyse, compile_robot, load_robot, solve_dkm

A_, B_, RMIN, RMAX = 10.0, 5.0, 9.0, 12.0
T = np.radians([0.0, 120.0, 240.0])
E = np.column_stack([np.cos(T), np.sin(T), np.zeros(3)])      # radial directions
TAN = np.column_stack([-np.sin(T), np.cos(T), np.zeros(3)])   # the revolute axes, tangent to the base circle
BASE = A_ * E


def rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def ry(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def six_dof(z, phi, theta):
    """The platform joints B_i (3, 3) at height z, tilted by theta about the horizontal axis at
    azimuth phi + 90 degrees, with the parasitic (x, y, psi) solved from t_i . B_i = 0; and psi."""
    def platform(x, y, psi):
        R = rz(phi) @ ry(theta) @ rz(psi)
        return np.array([x, y, z]) + B_ * (R @ E.T).T

    def constraints(v):
        return np.einsum("ij,ij->i", TAN, platform(*v))

    v = fsolve(constraints, [0.0, 0.0, -phi + 0.2], xtol=1e-12)
    assert np.abs(constraints(v)).max() < 1e-12
    return platform(*v), v


def euler_to_e(phi, theta):
    """(e1, e2) of the rotation Rz(phi) Ry(theta) Rz(-phi): by theta about (-sin phi, cos phi, 0)."""
    s = math.sin(theta / 2)
    return -s * math.sin(phi), s * math.cos(phi)


def legs(X):
    """(N, 3) leg lengths of poses X = (z, e1, e2), by the rotation about the horizontal axis
    (Rodrigues' formula, not the file's quaternion matrix) and the parasitic shift."""
    X = np.atleast_2d(X)
    out = np.empty((len(X), 3))
    for k, (z, e1, e2) in enumerate(X):
        s = math.hypot(e1, e2)
        theta = 2 * math.asin(min(s, 1.0))
        u = np.array([e1, e2, 0.0]) / s if s > 0 else np.array([1.0, 0, 0])
        K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        R = np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * K @ K
        P = np.array([B_ * s * s * math.cos(2 * math.atan2(e2, e1)), -B_ * s * s * math.sin(2 * math.atan2(e2, e1)), z])
        out[k] = np.linalg.norm(P + B_ * (R @ E.T).T - BASE, axis=1)
    return out


def legs_fast(X):
    """The same leg lengths, vectorised (the quaternion matrix; checked against `legs`)."""
    z, e1, e2 = np.atleast_2d(X).T
    w = np.sqrt(np.maximum(1 - e1**2 - e2**2, 0))
    R = np.empty((len(z), 3, 3))
    R[:, 0] = np.stack([1 - 2 * e2**2, 2 * e1 * e2, 2 * w * e2], axis=1)
    R[:, 1] = np.stack([2 * e1 * e2, 1 - 2 * e1**2, -2 * w * e1], axis=1)
    R[:, 2] = np.stack([-2 * w * e2, 2 * w * e1, 1 - 2 * (e1**2 + e2**2)], axis=1)
    P = np.stack([B_ * (e1**2 - e2**2), -2 * B_ * e1 * e2, z], axis=1)
    Bp = P[:, None, :] + B_ * np.einsum("nij,kj->nki", R, E)
    return np.linalg.norm(Bp - BASE[None], axis=2)


def in_w(X):
    d = legs_fast(X)
    return np.all((d >= RMIN) & (d <= RMAX), axis=1) & (np.sum(np.atleast_2d(X)[:, 1:] ** 2, axis=1) < 1)


def samples_in_w(rng, n, lo, hi):
    out = []
    while sum(len(o) for o in out) < n:
        X = rng.uniform(lo, hi, (200_000, 3))
        out.append(X[in_w(X)])
    return np.vstack(out)[:n]


@pytest.fixture(scope="module")
def kin():
    return compile_robot(load_robot("rps3"))


@pytest.fixture(scope="module")
def analysis(kin):
    return analyse(kin.robot, Options(depth=5), progress=False)


def test_the_parasitic_motion_keeps_each_leg_in_its_revolute_joints_plane(kin):
    """From z and a tilt, the six-coordinate pose whose legs stay in their planes has psi = -phi
    (zero torsion) and the file's closed-form (x, y); its platform joints are the file's drawing
    points and its leg lengths the file's IKM."""
    import sympy as sp
    robot = kin.robot
    f_platform = sp.lambdify(robot.pose, robot.drawing["platform"], "numpy")
    rng = np.random.default_rng(4)
    for _ in range(40):
        z, phi, theta = rng.uniform(5, 11), rng.uniform(-math.pi, math.pi), rng.uniform(0.02, 1.4)
        B, (x, y, psi) = six_dof(z, phi, theta)
        assert abs(math.remainder(psi + phi, 2 * math.pi)) < 1e-9
        e1, e2 = euler_to_e(phi, theta)
        assert abs(x - B_ * (e1**2 - e2**2)) < 1e-9 and abs(y + 2 * B_ * e1 * e2) < 1e-9
        mine = np.array(f_platform(z, e1, e2), dtype=float)
        assert np.allclose(mine, B, atol=1e-9)
        assert np.abs(np.einsum("ij,ij->i", TAN, mine - BASE)).max() < 1e-9   # legs in their planes
        assert np.allclose(kin.g(np.array([[z, e1, e2]]))[0], np.linalg.norm(B - BASE, axis=1), atol=1e-9)
        assert np.allclose(legs([z, e1, e2])[0], np.linalg.norm(B - BASE, axis=1), atol=1e-9)
    X = rng.uniform([4, -0.7, -0.7], [12, 0.7, 0.7], (50, 3))
    assert np.allclose(legs(X), legs_fast(X), atol=1e-9)


def test_the_pose_box_holds_w_and_w_avoids_the_base_plane(kin):
    rng = np.random.default_rng(8)
    X = rng.uniform([-RMAX - 1, -1, -1], [RMAX + 1, 1, 1], (1_000_000, 3))
    W = X[in_w(X)]
    assert len(W) > 5_000
    up = W[W[:, 0] > 0]
    assert np.abs(W[:, 0]).min() > 4.9          # no pose of W near the base plane
    (zl, zh), (al, ah), (bl, bh) = kin.robot.pose_bounds
    assert zl < up[:, 0].min() and up[:, 0].max() < zh
    assert al < up[:, 1].min() and up[:, 1].max() < ah and bl < up[:, 2].min() and up[:, 2].max() < bh
    assert max(al**2, ah**2) + max(bl**2, bh**2) < 1        # the IKM is real on the whole box
    # the mirror image (z, e1, e2) -> (-z, -e1, -e2) has the same legs
    assert np.allclose(legs_fast(up[:100]), legs_fast(-up[:100]), atol=1e-9)


def newton_oracle(q, rng, starts=600):
    """Real solutions (z, e1, e2) of legs(X) = q with e1^2 + e2^2 < 1, by Newton from many starts
    (finite-difference Jacobian), deduplicated."""
    Z = np.column_stack([rng.uniform(-13, 13, starts), rng.uniform(-0.8, 0.8, (starts, 2))])
    for _ in range(60):
        f = legs_fast(Z) ** 2 - q**2
        J = np.empty((len(Z), 3, 3))
        for k in range(3):
            dZ = Z.copy()
            dZ[:, k] += 1e-7
            J[:, :, k] = (legs_fast(dZ) ** 2 - q**2 - f) / 1e-7
        ok = np.abs(np.linalg.det(J)) > 1e-12
        step = np.zeros_like(Z)
        step[ok] = np.linalg.solve(J[ok], f[ok][..., None])[..., 0]
        Z = Z - np.clip(step, -2, 2)
        Z[:, 1:] = np.clip(Z[:, 1:], -0.99, 0.99)
    good = (np.abs(legs_fast(Z) ** 2 - q**2).max(axis=1) < 1e-8) & (np.sum(Z[:, 1:] ** 2, axis=1) < 0.999)
    sols = []
    for s in Z[good]:
        if not any(np.abs(s - t).max() < 1e-6 for t in sols):
            sols.append(s)
    return np.array(sols).reshape(-1, 3)


def test_dkm_recovers_poses_of_w_within_the_bounds(kin):
    rng = np.random.default_rng(6)
    lo, hi = np.array(kin.robot.pose_bounds).T
    X = samples_in_w(rng, 300, lo, hi)
    q = legs_fast(X)
    batch = solve_dkm(kin, q)
    assert batch.residual.max() <= 1e-9
    in_box = np.all((batch.poses >= lo) & (batch.poses <= hi), axis=1)
    for i in range(len(q)):
        mine = batch.poses[batch.owner == i]
        assert np.abs(mine - X[i]).max(axis=1).min() < 1e-9               # X is among the solutions
        assert np.abs(legs_fast(mine) - q[i]).max() < 1e-9                # each solves the legs here
        # mirror pairs, at most 8 real solutions in this operation mode (16 for the 3-RPS), 4 above the base
        for s in mine:
            assert np.abs(mine + s).max(axis=1).min() < 1e-8
        assert len(mine) <= 8 <= 16
        assert np.count_nonzero(in_box[batch.owner == i]) <= 4
    hom = kin.start_system()
    assert hom.start_system.record()["root_count"] == 16   # 8 solutions, each with the sign of e0 flipped
    # the multi-start Newton oracle finds the same solutions for some of these joint vectors
    for i in range(0, len(q), 30):
        ref = newton_oracle(q[i], rng)
        mine = batch.poses[batch.owner == i]
        assert len(ref) == len(mine), (q[i], ref, mine)
        assert np.abs(ref[:, None, :] - mine[None]).max(axis=2).min(axis=1).max() < 1e-6


def test_det_a_is_decided_on_the_boxes_where_it_keeps_one_sign(kin):
    """The sign of det A over the pose boxes of the depth-5 grid, against 300 samples per box:
    never wrong, and decided on most boxes where the samples keep one sign (the rotation's
    entries fill their interval hull, so the hull's regularity test alone decided 0.2 % of
    them; the mean-value determinant decides 93 %)."""
    lo_b, hi_b = np.array(kin.robot.pose_bounds).T
    rng = np.random.default_rng(5)
    w = (hi_b - lo_b) / 32
    lo = lo_b + rng.integers(0, 32, (3000, 3)) * w
    hi = lo + w
    P = (lo[:, None] + rng.random((len(lo), 300, 3)) * w).reshape(-1, 3)
    q = kin.g(P)
    real = np.isfinite(q).all(axis=1)
    det = np.full(len(P), np.nan)
    det[real] = kin.det_A(q[real], P[real])
    det = det.reshape(len(lo), 300)
    inside = np.isfinite(det).all(axis=1)
    L, H = kin.enclosure(centred=True)(lo[inside], hi[inside])
    sign = np.where(L[:, 3] > 0, 1, np.where(H[:, 3] < 0, -1, 0))
    sampled = np.where((det[inside] > 0).all(axis=1), 1, np.where((det[inside] < 0).all(axis=1), -1, 0))
    assert inside.sum() > 1000
    assert np.all((sign == 0) | (sign == sampled))
    assert np.sum(sign != 0) >= 0.8 * np.sum(sampled != 0)


def test_vol_w_matches_monte_carlo(kin, analysis):
    lo, hi = np.array(kin.robot.pose_bounds).T
    rng = np.random.default_rng(1)
    N = 2_000_000
    X = lo + rng.random((N, 3)) * (hi - lo)
    mc = in_w(X).mean() * np.prod(hi - lo)
    assert abs(analysis.workspace.volume() - mc) <= 0.02 * mc, (analysis.workspace.volume(), mc)


def test_the_analysis_at_depth_5_is_consistent(analysis):
    a = analysis
    assert a.problems() == [], a.problems()
    assert a.checks["checked"] > 9000 and a.checks["count_mismatch"] == 0
    counts = [d.solutions for d in a.domains.joint_domains]
    assert max(counts) <= 4
    # the home aspect (det A > 0, the platform parallel to the base) and three tilted ones
    signs = sorted(asp.sign for asp in a.aspects.aspects)
    assert len(signs) == 4 and signs == [-1, -1, -1, 1]
    assert len(a.domains.uniqueness_domains) == 4
