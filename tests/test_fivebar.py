"""The planar five-bar (robots/fivebar.py) against closed forms written here.

The references: leg i of the five-bar (base joint A_i, proximal link l1, distal link l2)
reaches P where the triangle A_i E_i P closes, |l1 - l2| <= |P - A_i| <= l1 + l2, with
theta_i = atan2(P - A_i) +- alpha_i, cos alpha_i = (r^2 + l1^2 - l2^2) / (2 l1 r) (law of
cosines; + for the elbow counter-clockwise from A_i P, branch 0). The actuators have no
stops, so W is where both legs reach, in every working mode; its volume is estimated by
Monte Carlo. The DKM of a joint vector is two circles of radius l2 about the elbows E_i =
A_i + l1 (cos theta_i, sin theta_i): two solutions where |E1 E2| < 2 l2, mirror images across
the line E1 E2, none where |E1 E2| > 2 l2.

The published fact (Liu, Wang and Pritschow, Mech. Mach. Theory 2006; the five-bar
literature generally): the DKM has at most two solutions, the two assembly modes, one on
each side of the line of the elbows; they meet only where the distal links are aligned (the
type-2 singularity), so in every working mode each aspect holds at most one solution of a
joint vector: the aspects are the uniqueness domains.
"""

import numpy as np
import pytest

from analyser import Options, analyse, compile_robot, load_robot, solve_dkm

D, L1, L2 = 8.0, 10.0, 12.0          # the defaults of robots/fivebar.py, given explicitly
BASE = np.array([[-D / 2, 0.0], [D / 2, 0.0]])
R = L1 + L2
POSE_BOX = np.array([[-D / 2 - R, -R], [D / 2 + R, R]])
MODES = ((0, 0), (0, 1), (1, 0), (1, 1))
TWO_PI = 2 * np.pi


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi)."""
    return (a + np.pi) % TWO_PI - np.pi


def closed_form_ikm(X: np.ndarray, mode) -> np.ndarray:
    """(N, 2) the actuated angles of ``mode`` at poses X (N, 2), NaN where a leg cannot reach."""
    out = np.empty((len(X), 2))
    for i, branch in enumerate(mode):
        dx, dy = X[:, 0] - BASE[i, 0], X[:, 1] - BASE[i, 1]
        r = np.hypot(dx, dy)
        with np.errstate(invalid="ignore", divide="ignore"):
            alpha = np.arccos((r**2 + L1**2 - L2**2) / (2 * L1 * r))   # NaN outside [-1, 1]
        out[:, i] = wrap(np.arctan2(dy, dx) + (1 if branch == 0 else -1) * alpha)
    return out


def elbows(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return tuple(BASE[i] + L1 * np.column_stack([np.cos(q[:, i]), np.sin(q[:, i])]) for i in range(2))


def closed_form_dkm(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) the number of solutions and (N, 2, 2) both candidate poses (NaN where none)."""
    E1, E2 = elbows(q)
    u = E2 - E1
    c = np.linalg.norm(u, axis=1)
    with np.errstate(invalid="ignore"):
        h = np.sqrt(L2**2 - c**2 / 4)
    normal = np.column_stack([-u[:, 1], u[:, 0]]) / c[:, None]
    mid = (E1 + E2) / 2
    poses = np.stack([mid + h[:, None] * normal, mid - h[:, None] * normal], axis=1)
    return np.where(c < 2 * L2, 2, 0), poses


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def monte_carlo_volume(mode, samples=400_000, seed=1) -> tuple[float, float]:
    """vol W of ``mode`` and its standard error, from poses uniform in the pose box."""
    rng = np.random.default_rng(seed)
    X = POSE_BOX[0] + rng.random((samples, 2)) * (POSE_BOX[1] - POSE_BOX[0])
    inside = ~np.isnan(closed_form_ikm(X, mode)).any(axis=1)
    box = float(np.prod(POSE_BOX[1] - POSE_BOX[0]))
    p = inside.mean()
    return box * p, box * np.sqrt(p * (1 - p) / samples)


def monte_carlo_counts(samples=200_000, seed=2) -> np.ndarray:
    """(4, 3): per working mode, the share of the joint torus where that mode has 0, 1, 2 solutions."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (samples, 2))
    count, poses = closed_form_dkm(q)
    per_mode = np.zeros((len(MODES), samples), dtype=int)
    for k in range(2):
        X = poses[:, k]
        for m, mode in enumerate(MODES):
            per_mode[m] += (count == 2) & (np.abs(wrap(closed_form_ikm(X, mode) - q)) < 1e-9).all(axis=1)
    return np.array([[np.mean(c == k) for k in range(3)] for c in per_mode])


@pytest.fixture(scope="module")
def robot():
    return load_robot("fivebar", d=D, l1=L1, l2=L2)


@pytest.fixture(scope="module")
def kin(robot):
    return compile_robot(robot)


@pytest.fixture(scope="module")
def analyses(robot):
    """Every working mode at the default preset (depth 7)."""
    return [analyse(robot.in_mode(m), Options(depth=7), progress=False) for m in range(len(robot.modes))]


@pytest.fixture(scope="module")
def random_dkm(kin):
    """Random joint vectors clear of the degenerate ones (circles tangent, elbows coinciding) and their DKM."""
    q = np.random.default_rng(5).uniform(-np.pi, np.pi, (3000, 2))
    E1, E2 = elbows(q)
    c = np.linalg.norm(E2 - E1, axis=1)
    q = q[(np.abs(c - 2 * L2) > 1e-3) & (c > 1e-3)]
    return q, solve_dkm(kin, q)


def test_the_robot_file(robot):
    assert robot.modes == MODES
    assert robot.periodic == {robot.joints[0]: TWO_PI, robot.joints[1]: TWO_PI}
    np.testing.assert_allclose(robot.joint_limits, [(-np.pi, np.pi)] * 2)
    np.testing.assert_allclose(robot.drawing["base"], BASE)
    assert load_robot("fivebar").fingerprint() == robot.fingerprint()      # the defaults are the test's


def test_each_mode_has_the_monte_carlo_workspace_and_no_problem(analyses):
    shares = monte_carlo_counts()
    torus = TWO_PI**2
    for a, share in zip(analyses, shares):
        mode = a.robot.modes[a.robot.mode]
        mc, se = monte_carlo_volume(mode)
        v = a.workspace.volume()
        lo, hi = a.workspace.volume_bounds()
        assert lo - 4 * se <= mc <= hi + 4 * se
        assert abs(v - mc) <= 0.02 * mc, (mode, v, mc)
        assert a.problems() == [], (mode, a.problems())
        # the joint-space domains by DKM count cover what the closed form says of the torus
        for k in (1, 2):
            vol = sum(d.volume for d in a.domains.joint_domains if d.solutions == k)
            assert abs(vol - share[k] * torus) <= 0.01 * torus, (mode, k, vol, share[k] * torus)


def test_w_is_the_intersection_of_two_annuli():
    """The reference itself: the Monte Carlo volume against the lens of the two discs of radius
    l1 + l2 (centres d apart) less the two holes of radius |l1 - l2| (inside the lens here)."""
    lens = 2 * R**2 * np.arccos(D / (2 * R)) - D / 2 * np.sqrt(4 * R**2 - D**2)
    exact = lens - 2 * np.pi * (L1 - L2)**2
    mc, se = monte_carlo_volume(MODES[0])
    assert abs(mc - exact) <= 4 * se


def test_dkm_counts_and_modes_against_the_closed_form(kin, random_dkm):
    q, batch = random_dkm
    count, candidates = closed_form_dkm(q)
    assert np.array_equal(batch.counts, count)
    assert 0 < np.mean(count == 2) < 1
    # each solution is one of the two closed-form poses
    X, owner = batch.poses, batch.owner
    gap = np.min(np.linalg.norm(candidates[owner] - X[:, None, :], axis=2), axis=1)
    assert np.max(gap) < 1e-9 * R
    # and lies in the modes whose closed-form IKM reproduces q (modulo 2 pi), in no other
    modes = kin.modes_of(q[owner], X)
    assert np.all(modes.sum(axis=1) == 1)             # generic joint vectors: one working mode each
    for m, mode in enumerate(MODES):
        err = np.abs(wrap(closed_form_ikm(X, mode) - q[owner]))
        assert np.max(err[modes[:, m]], initial=0.0) < 1e-9, mode
        assert np.all(~(err[~modes[:, m]] < 1e-6).all(axis=1)), mode
    assert set(np.flatnonzero(modes.any(axis=0))) == set(range(4))


def test_a_periodic_joint_takes_its_values_modulo_its_period(kin, random_dkm):
    q, batch = random_dkm
    q, batch = q[:300], solve_dkm(kin, q[:300])
    for shift in ([TWO_PI, 0.0], [-TWO_PI, TWO_PI], [2 * TWO_PI, 0.0]):
        other = solve_dkm(kin, q + shift)
        assert np.array_equal(other.counts, batch.counts)
        np.testing.assert_allclose(other.poses, batch.poses, atol=1e-9 * R)
        assert not any("outside-limits" in f for f in other.flags)
        assert np.array_equal(kin.modes_of((q + shift)[other.owner], other.poses),
                              kin.modes_of(q[batch.owner], batch.poses))


def test_two_assembly_modes_on_either_side_of_the_aligned_distal_links(kin, random_dkm):
    """At most two solutions; det A is 4 (P - E1) x (P - E2), so its sign is the side of the line
    E1 E2 that P lies on: the two solutions of a joint vector, mirror images across that line,
    have opposite signs. det A vanishes where the distal links are aligned (|E1 E2| = 2 l2)."""
    q, batch = random_dkm
    assert batch.counts.max() == 2
    E1, E2 = elbows(q[batch.owner])
    P = batch.poses
    det = 4 * cross(P - E1, P - E2)
    np.testing.assert_allclose(batch.det_A, det, rtol=1e-9, atol=1e-9 * R**2)
    two = np.flatnonzero(batch.counts == 2)
    first = batch.offsets[two]
    assert np.all(np.sign(batch.det_A[first]) == -np.sign(batch.det_A[first + 1]))
    assert np.all(np.sign(batch.det_A) == np.sign(cross(E2 - E1, P - E1)))
    # aligned distal links: theta2 with |E1 E2| = 2 l2 (the circle about A2 of radius l1 meets the
    # circle about E1 of radius 2 l2: E1 at least 2 l2 - l1 from A2, theta1 beyond +-1.77 here)
    theta1 = wrap(np.linspace(1.9, TWO_PI - 1.9, 8))
    E1 = BASE[0] + L1 * np.column_stack([np.cos(theta1), np.sin(theta1)])
    v = E1 - BASE[1]
    c = np.linalg.norm(v, axis=1)
    beta = np.arccos((c**2 + L1**2 - (2 * L2)**2) / (2 * L1 * c))
    assert not np.isnan(beta).any()
    q_s = np.column_stack([theta1, wrap(np.arctan2(v[:, 1], v[:, 0]) + beta)])
    E1, E2 = elbows(q_s)
    np.testing.assert_allclose(np.linalg.norm(E2 - E1, axis=1), 2 * L2, rtol=1e-12)
    P = (E1 + E2) / 2
    assert np.max(np.abs(kin.det_A(q_s, P))) < 1e-9 * 4 * L2**2     # |det A| <= 4 l2^2 everywhere

def aspects_on_a_grid(mode, n=1200) -> list[tuple[int, float]]:
    """(side, area) of the connected components of W minus the aligned distal links, on an n x n
    grid of the pose box, largest first: W from the closed-form IKM, the side of P with respect
    to the line E1 E2 (the sign of det A, up to one sign for the whole robot)."""
    from scipy import ndimage

    xs, ys = (np.linspace(POSE_BOX[0, i], POSE_BOX[1, i], n) for i in range(2))
    X = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    q = closed_form_ikm(X, mode)
    inside = ~np.isnan(q).any(axis=1)
    E1, E2 = elbows(np.nan_to_num(q))
    side = np.where(inside, np.sign(cross(E2 - E1, X - E1)), 0).reshape(n, n)
    cell = (xs[1] - xs[0]) * (ys[1] - ys[0])
    out = []
    for sign in (1, -1):
        label, count = ndimage.label(side == sign)
        out += [(sign, float(a) * cell) for a in np.bincount(label.ravel())[1:]]
    return sorted(out, key=lambda c: -c[1])


def test_the_aspects_are_the_components_found_on_a_fine_grid(analyses):
    """Working modes 1 and 2 have a third aspect, a thin sliver of about 1.5 along the far reach
    (y near -21 or +21), apart from the two large ones; modes 0 and 3 have two. The analysis
    finds each component of the grid above its speck size, with the grid's sides, and the large
    ones with their areas (the sliver is thinner than a leaf at depth 7: found, not measured)."""
    for a in analyses:
        mode = MODES[a.robot.mode]
        threshold = 1e-4 * a.workspace.volume()   # find_aspects' speck size
        grid = [c for c in aspects_on_a_grid(mode) if c[1] > threshold]
        found = sorted(a.aspects.aspects, key=lambda c: -c.volume)
        assert len(found) == len(grid) == (3 if mode in ((0, 1), (1, 0)) else 2), (mode, grid, found)
        orientation = found[0].sign * grid[0][0]   # det A's sign against the side of E1 E2
        assert [c.sign for c in found] == [orientation * g[0] for g in grid], (mode, grid, found)
        for c, g in zip(found[:2], grid[:2]):
            assert c.volume == pytest.approx(g[1], rel=0.1), (mode, grid, found)


def test_each_aspect_holds_at_most_one_solution_of_a_joint_vector(analyses):
    """The analysis finds the same: in every working mode, no domain has more than two solutions
    or more than one in an aspect; over the domains with two, they lie in two aspects; so the
    lower bound on the uniqueness domains is one per aspect."""
    for a in analyses:
        mode = a.robot.modes[a.robot.mode]
        doms = a.domains.joint_domains
        assert max(d.solutions for d in doms) == 2, mode
        for d in doms:
            assert max(d.solutions_per_aspect, default=0) <= 1, (mode, d)
            if d.solutions == 2 and min(d.solutions_per_aspect) >= 0:
                assert sum(d.solutions_per_aspect) == 2, (mode, d)
        assert set(a.domains.lower_bound) == {1}, mode


def domains_on_a_grid(mode, n=1000) -> list[tuple[tuple[int, int], float]]:
    """((solutions with det A > 0, with det A < 0), area) of the connected components of the
    joint torus by that pair, on an n x n grid (joined across the seams), largest first: the
    closed-form DKM, the closed-form branches of ``mode``, the side of E1 E2 for the aspect."""
    from scipy import ndimage

    t = np.linspace(-np.pi, np.pi, n, endpoint=False) + np.pi / n
    q = np.stack(np.meshgrid(t, t, indexing="ij"), axis=-1).reshape(-1, 2)
    count, poses = closed_form_dkm(q)
    E1, E2 = elbows(q)
    pair = np.zeros((len(q), 2), dtype=int)
    for k in range(2):
        X = poses[:, k]
        mine = (count == 2) & (np.abs(wrap(closed_form_ikm(X, mode) - q)) < 1e-9).all(axis=1)
        side = np.sign(cross(E2 - E1, X - E1))
        pair[:, 0] += mine & (side > 0)
        pair[:, 1] += mine & (side < 0)
    code = (3 * pair[:, 0] + pair[:, 1]).reshape(n, n)
    out = []
    for c in np.unique(code):
        label, k = ndimage.label(code == c)
        parent = np.arange(k + 1)

        def root(a):
            while parent[a] != a:
                a = parent[a]
            return a
        for a, b in [*zip(label[0], label[-1]), *zip(label[:, 0], label[:, -1])]:   # the torus' seams
            if a and b:
                parent[root(a)] = root(b)
        roots = np.array([root(i) for i in range(k + 1)])
        areas = np.bincount(roots[label.ravel()], minlength=k + 1)[1:] * (TWO_PI / n) ** 2
        out += [(divmod(int(c), 3), float(a)) for a in areas if a > 0]
    return sorted(out, key=lambda c: -c[1])


def test_the_joint_space_domains_are_the_components_found_on_a_fine_grid(analyses):
    """Every working mode: the domains (by their DKM count, and per aspect where measured) are the
    components of the torus by the closed-form count per side, with their areas. The band of g(S) once cut the
    1-solution domains in three (a base joint's point, outside W, was kept as a piece of S with
    theta_i spanning the circle: its reach condition, 100 - 1936 / (4 |P - A|^2), had no upper
    bound before interval reciprocals over [0, b] were half-unbounded)."""
    for a in analyses:
        mode = MODES[a.robot.mode]
        grid = [c for c in domains_on_a_grid(mode) if c[1] > 0.01]
        found = sorted(a.domains.joint_domains, key=lambda d: -d.volume)
        assert len(found) == len(grid), (mode, grid, [(d.solutions_per_aspect, d.volume) for d in found])
        signs = [asp.sign for asp in a.aspects.aspects]
        by_side = [(sum(c for c, sg in zip(d.solutions_per_aspect, signs) if sg > 0),
                    sum(c for c, sg in zip(d.solutions_per_aspect, signs) if sg < 0)) for d in found]
        measured = [min(d.solutions_per_aspect) >= 0 for d in found]   # else "not measured" (-1)
        assert sum(measured) >= len(found) - 1, (mode, found)
        # det A's sign against the side of E1 E2: one orientation for the whole robot
        assert any(all(b == (g[0] if o else g[0][::-1]) for b, g, m in zip(by_side, grid, measured) if m)
                   for o in (True, False)), (mode, grid, by_side)
        for d, (pair, area) in zip(found, grid):
            assert d.solutions == sum(pair) and d.volume == pytest.approx(area, rel=0.05, abs=0.01), (mode, grid, found)


def test_the_aspects_are_the_uniqueness_domains(analyses):
    for a in analyses:
        assert len(a.domains.uniqueness_domains) == len(a.aspects.aspects), a.robot.mode_name


def test_the_start_system_is_certified_over_free_cos_sin_pairs(kin):
    """The actuated angles enter F through cos and sin: the trace test runs on the family lifted
    to free (C, S) pairs (2 solutions there, as on the circle), and a fibre short of one solution
    fails it."""
    from analyser.numerics.homotopy import CONSERVATIVE_TRACKER
    from analyser.numerics.monodromy import median_scale, trace_test
    from analyser.numerics.tolerances import TRACE

    hom = kin.start_system()
    st = hom.start_system
    assert st.certified and st.moved and st.root_count == st.lifted_root_count == 2, repr(st)
    assert "free (cos, sin) pairs" in repr(st)
    rng = np.random.default_rng(4)
    family, c_star = hom._lifted_family, hom._lifted_sample(rng)
    c0 = np.concatenate([hom.lift(st.q), np.zeros(2)])
    S, status = family.track(st.solutions, c0, c_star, CONSERVATIVE_TRACKER, median_scale(family, st.solutions, c0))
    assert (status == 0).all()
    assert trace_test(family, S, c_star, hom._lifted_sample, rng, 5, 200, "fivebar_t").passed
    cut = trace_test(family, S[1:], c_star, hom._lifted_sample, rng, 5, 200, "fivebar_t")
    assert not cut.passed and cut.residual > 1e2 * TRACE   # 4.7e-6 here: far above rounding (1e-8)


def test_no_cusps_in_any_mode(analyses):
    """Three DKM solutions meet at a cusp of g(S), and the five-bar has at most two: no cusps in
    any working mode. The cusp system's roots do include a continuum, the poses on the circle
    about coinciding elbows (theta = +-(1.159, 1.982), det A = 0 all along it), which is no
    cusp: rejected as not isolated (635 such "cusps" were listed before)."""
    import analyser.cusps as cusps

    for a in analyses:
        assert len(cusps.cusp_points(a, compile_robot(a.robot)).q) == 0, a.robot.mode_name
    with pytest.MonkeyPatch.context() as mp:      # the continuum is there: only isolation rejects it
        mp.setattr(cusps, "_isolated", lambda J, Z, tol=1e-9: np.ones(len(Z), dtype=bool))
        found = cusps.cusp_points(analyses[0], compile_robot(analyses[0].robot))
    assert len(found.q) > 10
    E1, E2 = elbows(found.q)
    np.testing.assert_allclose(E1, E2, atol=1e-6)   # every one of them with the elbows together
