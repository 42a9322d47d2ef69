"""The 3-PRR: IKM branches real on part of the pose box, eight working modes, the regularity test.

The references are written here: the closed-form IKM of each leg (its slider at the foot of
the platform vertex on the guide, -+ sqrt(l^2 - distance^2)) for a Monte Carlo volume of W,
and the equations themselves for the DKM's solutions.
"""

import math

import numpy as np
import pytest

from analyser import Options, analyse, compile_robot, load_robot, solve_dkm
from analyser.sets.sampling import dkm_solutions
from analyser.sets.workspace import OUTSIDE

R, r, L, STROKE = 10.0, 4.0, 12.0, 16.0


def legs(X: np.ndarray):
    """(along, across) (N, 3) of each platform vertex relative to its guide."""
    x, y, phi = X.T
    along, across = [], []
    for i in range(3):
        a = math.radians(90 + 120 * i)
        A = np.array([R * math.cos(a), R * math.sin(a)])
        u = np.array([-math.sin(a), math.cos(a)])
        dx, dy = x + r * np.cos(phi + a) - A[0], y + r * np.sin(phi + a) - A[1]
        along.append(u[0] * dx + u[1] * dy)
        across.append(dx * u[1] - dy * u[0])
    return np.stack(along, axis=1), np.stack(across, axis=1)


def closed_form_ikm(X, mode):
    along, across = legs(X)
    with np.errstate(invalid="ignore"):
        reach = np.sqrt(L**2 - across**2)
    return along + np.array([(-1, 1)[b] for b in mode]) * reach


@pytest.fixture(scope="module")
def mode0():
    return analyse(load_robot("prr3").in_mode(0), Options(depth=6), progress=False)


def test_a_mode_is_analysed_without_nan_and_consistent(mode0):
    a = mode0
    assert a.problems() == [], a.problems()
    assert a.checks["checked"] > 5000 and a.checks["count_mismatch"] == 0
    assert max(d.solutions for d in a.domains.joint_domains) >= 2   # a mode with two assembly modes somewhere
    assert np.isfinite(a.joint_space.reachable_volume())


def test_its_workspace_matches_monte_carlo(mode0):
    rng = np.random.default_rng(2)
    half = 2 * (L + r - R)
    N = 1_000_000
    X = np.column_stack([rng.uniform(-half, half, N), rng.uniform(-half, half, N), rng.uniform(-np.pi, np.pi, N)])
    q = closed_form_ikm(X, (0, 0, 0))
    p = np.all((q >= -STROKE) & (q <= STROKE), axis=1).mean()   # NaN (out of reach) is outside
    mc = p * (2 * half) ** 2 * 2 * np.pi
    assert abs(mode0.workspace.volume() - mc) <= 0.02 * mc


def test_the_stretched_legs_bound_w(mode0):
    """Leaves whose platform vertex is certainly farther than l from its guide are outside, and
    the leaves crossed by that edge are boundary leaves; the DKM agrees on both sides."""
    ws = mode0.workspace
    c = ws.tree.centres(np.arange(len(ws.tree)))
    _, across = legs(c)
    far = np.abs(across).max(axis=1) > L + 1.0
    assert far.any() and np.all(ws.cls[far] == OUTSIDE)
    edge_leaves = ws.boundary
    _, across_b = legs(ws.tree.centres(edge_leaves))
    assert np.any(np.abs(np.abs(across_b) - L).min(axis=1) < 0.2)   # leaves on the edge |across| = l


def test_dkm_solutions_are_attributed_to_modes_that_reproduce_q():
    robot = load_robot("prr3")
    kin = compile_robot(robot)
    rng = np.random.default_rng(5)
    half = 2 * (L + r - R)
    X = np.column_stack([rng.uniform(-half, half, 400), rng.uniform(-half, half, 400), rng.uniform(-np.pi, np.pi, 400)])
    mode = (1, 0, 1)
    q = closed_form_ikm(X, mode)
    ok = np.isfinite(q).all(axis=1)
    q = q[ok][:100]
    batch = solve_dkm(kin, q)
    modes = kin.modes_of(q[batch.owner], batch.poses)
    assert modes.any(axis=1).all()
    for m, branches in enumerate(robot.modes):
        sel = modes[:, m]
        err = np.abs(closed_form_ikm(batch.poses[sel], branches) - q[batch.owner[sel]])
        assert err.max(initial=0.0) < 1e-9
    m = robot.modes.index(mode)
    assert np.bincount(batch.owner[modes[:, m]], minlength=len(q)).min() >= 1   # each q has its own pose


def grid(lo, hi, m: int) -> np.ndarray:
    """The (m^3, 3) centres of an m^3 grid of the box [lo, hi]."""
    axes = [lo[i] + (np.arange(m) + 0.5) / m * (hi[i] - lo[i]) for i in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def test_each_domain_holds_its_dkm_count_on_a_grid(mode0):
    """Every node of a 40^3 grid of the joint box that lies in a joint-space domain of mode 0 has
    that domain's DKM count (analyser's DKM, node by node: the test is of the band, not of the
    DKM): a band with a gap, where a domain leaks across g(S) or across a leg's edge, would fail."""
    q = grid(np.full(3, -STROKE), np.full(3, STROKE), 40)
    counts = dkm_solutions(compile_robot(mode0.robot), q).counts
    where = mode0.joint_space.locate(q)
    count_of = {j.id: j.solutions for j in mode0.domains.joint_domains}
    inside = np.isin(where, list(count_of))
    assert inside.mean() > 0.9 and set(where[inside]) == set(count_of)
    expected = np.array([count_of.get(int(d), -1) for d in where])
    assert np.array_equal(counts[inside], expected[inside])


def newton_solutions(q: np.ndarray, rng, starts: int = 300) -> list[np.ndarray]:
    """The real solutions X (k, 3) in the pose box of each joint vector of q (N, 3), independent of
    analyser: Newton on the legs' equations (along - rho)^2 + across^2 = l^2 (`legs`) from
    ``starts`` random poses each (finite-difference Jacobian), deduplicated."""
    half = 2 * (L + r - R)
    N = len(q)
    Z = np.column_stack([rng.uniform(-half, half, N * starts), rng.uniform(-half, half, N * starts),
                         rng.uniform(-np.pi, np.pi, N * starts)])
    Q = np.repeat(q, starts, axis=0)

    def F(X):
        along, across = legs(X)
        return (along - Q) ** 2 + across**2 - L**2

    for _ in range(60):
        f = F(Z)
        J = np.empty((len(Z), 3, 3))
        for k in range(3):
            dZ = Z.copy()
            dZ[:, k] += 1e-7
            J[:, :, k] = (F(dZ) - f) / 1e-7
        ok = np.abs(np.linalg.det(J)) > 1e-12
        step = np.zeros_like(Z)
        step[ok] = np.linalg.solve(J[ok], f[ok][..., None])[..., 0]
        Z = Z - np.clip(step, -2, 2)
    Z[:, 2] = (Z[:, 2] + np.pi) % (2 * np.pi) - np.pi
    good = (np.abs(F(Z)).max(axis=1) < 1e-8) & np.all(np.abs(Z[:, :2]) <= half, axis=1)
    out = []
    for i in range(N):
        sols = []
        for x in Z[i * starts:(i + 1) * starts][good[i * starts:(i + 1) * starts]]:
            if not any(np.abs(x - t).max() < 1e-6 for t in sols):
                sols.append(x)
        out.append(np.array(sols).reshape(-1, 3))
    return out


def test_mode_0_has_three_thin_domains_whose_one_solution_has_det_a_negative():
    """Near the lower end of each stroke, mode 0 has a thin domain whose only solution lies in the
    aspect det A < 0 (beside the 2-solution domain, across a leg's edge where its other solution
    leaves the mode). At the default preset the band is thin enough near the legs' edges (their
    pieces as plates, `flatten_on_edge`) to find the three as domains, related by the robot's
    symmetry (the joints permuted cyclically); with the edges' pieces taken as the images of
    their boxes, the three lay inside the band. Newton from 300 starts on the legs' own equations
    (`newton_solutions`, not analyser's DKM) finds one solution of mode 0, of det A < 0, at joint
    vectors sampled in each; and a grid of the DKM's solutions over the first one's neighbourhood
    finds one component of such joint vectors, of volume about 1.8, that the domain holds."""
    a = analyse(load_robot("prr3").in_mode(0), Options(), progress=False)
    assert a.problems() == []
    negative = [k for k, asp in enumerate(a.aspects.aspects) if asp.sign < 0]
    thin = [j for j in a.domains.joint_domains
            if j.solutions == 1 and sum(j.solutions_per_aspect[k] for k in negative) == 1]
    assert len(thin) == 3
    volumes = np.array([j.volume for j in thin])
    assert volumes.max() < 1.2 * volumes.min() and 1.0 < volumes.mean() < 3.0
    rng = np.random.default_rng(0)
    q = rng.uniform(-STROKE, STROKE, (3_000_000, 3))
    where = a.joint_space.locate(q)
    centres = np.array([q[where == j.id].mean(axis=0) for j in thin])
    first = centres[np.argmin(centres[:, 0])]                         # the one near rho1 = -16
    assert first[0] < -14
    for k in range(3):                                                # the others: its joints permuted
        assert np.abs(centres - np.roll(first, k)).max(axis=1).min() < 0.3
    kin = compile_robot(a.robot)
    samples = np.concatenate([q[where == j.id][:10] for j in thin])
    for x, qq in zip(newton_solutions(samples, rng), samples):
        mine = x[np.all(np.abs(closed_form_ikm(x, (0, 0, 0)) - qq) < 1e-6, axis=1)]
        assert len(mine) == 1 and kin.det_A(qq[None], mine)[0] < 0
    # the DKM's own grid around the first: one component of joint vectors with one solution, det A < 0
    from scipy import ndimage
    m = 48
    lo, hi = np.maximum(first - [1.3, 1.8, 2.2], -STROKE), np.minimum(first + [1.3, 1.8, 2.2], STROKE)
    nodes = grid(lo, hi, m)
    sols = dkm_solutions(kin, nodes)
    negative_solutions = np.bincount(sols.owner, weights=sols.det_A < 0, minlength=len(nodes))
    pocket = ((sols.counts == 1) & (negative_solutions == 1)).reshape(m, m, m)
    label, _ = ndimage.label(pocket)
    sizes = np.bincount(label.ravel())[1:] * np.prod((hi - lo) / m)
    assert (sizes > 0.2).sum() == 1 and 1.2 < sizes.max() < 2.6
    biggest = (label == 1 + np.argmax(sizes)).ravel()
    in_thin = a.joint_space.locate(nodes[biggest])
    ids = [j.id for j in thin]
    assert np.isin(in_thin, ids).mean() > 0.6 and len(set(in_thin[np.isin(in_thin, ids)])) == 1
